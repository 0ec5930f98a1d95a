"""The documentation site (docs/conf.py) cannot silently drop a page, a module or a rig.

CI builds the site itself (``sphinx-build -W``); these checks only read the sources.
"""

from __future__ import annotations

import fnmatch
import pkgutil
import re

import tiremodels
from tiremodels.rigs import ALL_RIGS, result_type_for

from .conftest import REPO_ROOT

DOCS = REPO_ROOT / "docs"
#: Folders of docs/ that hold no pages (conf.py's exclude_patterns).
NOT_PAGES = ("_build", "_ext", "figures")
TOCTREE = re.compile(r"```\{toctree\}\n(.*?)```", re.DOTALL)


def _pages() -> set[str]:
    """Every page of the site, as a docname (path below docs/ without suffix)."""
    sources = [*DOCS.rglob("*.md"), *(DOCS / "tutorials").glob("*.py")]
    return {
        path.relative_to(DOCS).with_suffix("").as_posix()
        for path in sources
        if path.relative_to(DOCS).parts[0] not in NOT_PAGES
    }


def _toctree_entries(docname: str, pages: set[str]) -> set[str]:
    """The docnames a page's toctrees list (relative entries, ``:glob:`` patterns expanded)."""
    text = (DOCS / f"{docname}.md").read_text(encoding="utf-8")
    folder = docname.rpartition("/")[0]
    found: set[str] = set()
    for block in TOCTREE.findall(text):
        lines = [line.strip() for line in block.splitlines() if line.strip()]
        glob = ":glob:" in lines
        for entry in (line for line in lines if not line.startswith(":")):
            target = entry[1:] if entry.startswith("/") else f"{folder}/{entry}".lstrip("/")
            if glob:
                found |= {page for page in pages if fnmatch.fnmatch(page, target)}
            else:
                found.add(target)
    return found


def test_every_page_is_reachable_from_the_index_toctree() -> None:
    pages = _pages()
    reached, queue = {"index"}, ["index"]
    while queue:
        docname = queue.pop()
        if not (DOCS / f"{docname}.md").is_file():
            continue  # a notebook: it has no toctree
        for entry in _toctree_entries(docname, pages):
            assert entry in pages, f"{docname} lists {entry!r}, which is not a page"
            if entry not in reached:
                reached.add(entry)
                queue.append(entry)
    assert sorted(pages - reached) == []


def test_every_public_module_is_in_the_api_reference() -> None:
    text = "\n".join(p.read_text(encoding="utf-8") for p in (DOCS / "api").glob("*.md"))
    documented = set(re.findall(r"\.\. automodule:: (\S+)", text))
    modules = {
        info.name
        for info in pkgutil.walk_packages(tiremodels.__path__, prefix="tiremodels.")
        if not any(part.startswith("_") for part in info.name.split("."))
    }
    assert sorted(modules - documented) == []
    assert sorted(documented - modules - {"tiremodels"}) == []


def test_every_rig_result_has_its_column_tables_on_the_contract_page() -> None:
    text = (DOCS / "contract.md").read_text(encoding="utf-8")
    shown = set(re.findall(r"```\{result-columns\} (\w+)", text))
    assert shown == {result_type_for(rig).__name__ for rig in ALL_RIGS}
