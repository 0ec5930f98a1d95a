"""The examples in the documentation stay true (the README's own blocks: ``test_readme.py``).

- Every ``python`` block under ``docs/`` runs, in a scratch folder.
- Every ``toml`` block of ``docs/studies.md`` is a study file ``load_study`` accepts; a fragment
  (a table or two, without ``[study]``) is checked inside a small host study of its kind.
- Every ``json`` block is a record the run store reads back.
- Every ``tiremodels`` command in a ``bash`` block of the README and the docs parses with the
  command line's own parser, and what it names (bundled studies, tires, files) exists; the
  quick ones run. The long studies (minutes to an hour) are run by their own tests
  (``tests/**/test_*study*.py``) on coarse settings, not from here.
"""

from __future__ import annotations

import re
import shlex
import tomllib
from pathlib import Path

import pytest

from tiremodels.calibrate.spec import parse_model_spec
from tiremodels.cli import _parser, main
from tiremodels.doe.runner import RunRecord
from tiremodels.study import bundled_studies, load_study

from .conftest import REPO_ROOT, SHARED_DATA

DOCS = REPO_ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", flags=re.DOTALL | re.MULTILINE)


def _blocks(language: str, pages: list[Path]) -> list[tuple[str, str]]:
    found = []
    for page in pages:
        text = page.read_text(encoding="utf-8")
        for index, match in enumerate(FENCE.finditer(text)):
            if match.group(1) == language:
                found.append((f"{page.relative_to(REPO_ROOT)}#{index}", match.group(2)))
    return found


PYTHON = _blocks("python", PAGES)
TOML = _blocks("toml", [DOCS / "studies.md"])
JSON = _blocks("json", PAGES)
BASH = _blocks("bash", [REPO_ROOT / "README.md", *PAGES])


def test_the_docs_have_examples_of_every_kind() -> None:
    assert PYTHON and TOML and JSON and BASH


#: Blocks that a test of their own runs (and checks the numbers of), so they are not run twice.
RUN_ELSEWHERE = {
    "docs/theory/calibration.md#0": REPO_ROOT / "tests" / "calibrate" / "test_calibration.py",
}


@pytest.mark.parametrize(("where", "block"), PYTHON, ids=[w for w, _ in PYTHON])
def test_a_python_block_runs(
    where: str, block: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if where in RUN_ELSEWHERE:  # that test must still read this page's block
        page = Path(where.split("#")[0]).name
        test = RUN_ELSEWHERE[where].read_text(encoding="utf-8")
        assert f'"{page}"' in test, f"{RUN_ELSEWHERE[where]} no longer runs {where}"
        return
    monkeypatch.chdir(tmp_path)  # blocks that write files write them here
    namespace = {"__name__": "docs_example"}
    exec(compile(block, where, "exec"), namespace)


#: Host studies for the fragments of docs/studies.md, by their first table.
HOSTS = {
    "reference": """
[study]
name = "host"
fidelity = "rigid-ring"
array = "L4"
[[factors]]
name = "ELLIPS_SHIFT"
levels = [0.7, 0.95]
[noise]
tire = ["205/60R15"]
road = ["trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1.0"]
load = [4000.0]
[rig]
speed_kph = 1.12
[response]
kind = "correlation"
""",
    "model": """
[study]
name = "host"
fidelity = "fe-mem"
array = "L4"
[[factors]]
name = "inflation_pressure"
levels = [2.0e5, 2.4e5]
[noise]
tire = ["205/55R16"]
road = ["trapezoid:height=0.01,top_length=0.05,ramp_length=0.01,start=1.0"]
load = [4000.0]
[rig]
speed_kph = 30.0
[response]
kind = "spectrum"
""",
}


@pytest.mark.parametrize(("where", "block"), TOML, ids=[w for w, _ in TOML])
def test_a_toml_block_is_a_study_file_that_loads(where: str, block: str, tmp_path: Path) -> None:
    data = tomllib.loads(block)  # valid TOML first
    text = block
    if "study" not in data:
        first = next(iter(data))
        assert first in HOSTS, f"{where}: a fragment starting with [{first}] has no host study"
        text = HOSTS[first] + "\n" + block
    path = tmp_path / "study.toml"
    path.write_text(text, encoding="utf-8")
    if "crg:belgian_block.crg" in block:  # the example's road file, beside the study
        crg = SHARED_DATA / "crg" / "belgian_block.crg"
        if not crg.is_file():
            pytest.skip("../shared/data not present: the example names its OpenCRG road")
        (tmp_path / "belgian_block.crg").symlink_to(crg)
    load_study(path)


@pytest.mark.parametrize(("where", "block"), JSON, ids=[w for w, _ in JSON])
def test_a_json_block_is_a_run_record(where: str, block: str) -> None:
    import json

    record = RunRecord.from_json(json.loads(block))
    assert RunRecord.from_json(record.to_json()) == record


def _commands(block: str) -> list[list[str]]:
    """The ``tiremodels`` command lines of a bash block (continuations joined)."""
    joined = block.replace("\\\n", " ")
    commands = []
    for line in joined.splitlines():
        for part in line.split("&&"):
            words = shlex.split(part, comments=True)
            if words and words[0] == "tiremodels":
                commands.append(words[1:])
    return commands


def _unique_commands() -> list[tuple[str, list[str]]]:
    """Each documented command once (pages repeat the README's), where it first appears."""
    seen: dict[tuple[str, ...], tuple[str, list[str]]] = {}
    for where, block in BASH:
        for words in _commands(block):
            seen.setdefault(tuple(words), (where, words))
    return list(seen.values())


COMMANDS = _unique_commands()
#: Commands quick enough to run here (seconds; the main job about half a minute), by prefix;
#: their outputs go to a scratch folder.
QUICK = (
    ("tir", "show"),
    ("road", "plot"),
    ("run", "cleat"),
    ("study", "list"),
    ("study", "run", "rigid_ring_dynamics_l18"),
    ("study", "run", "rigid_ring_enveloping_l18"),
)


@pytest.mark.parametrize(
    ("where", "words"), COMMANDS, ids=[f"{w}:{' '.join(c[:3])}" for w, c in COMMANDS]
)
def test_a_documented_command_parses_and_names_what_exists(
    where: str, words: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args = _parser().parse_args(words)  # exits (a failure here) on an unknown option
    if words[:2] == ["study", "run"] and not args.file.endswith(".toml"):  # a bundled study
        assert args.file in bundled_studies(), f"{where}: no bundled study {args.file!r}"
    if words[0] == "calibrate":
        parse_model_spec(args.from_model)  # raises on a spec the command would refuse
    for word in words:
        if word.startswith("tiremodels/") or word.startswith("docs/"):
            assert (REPO_ROOT / word).exists(), f"{where}: {word} does not exist"
    needs_cluster = "--scheduler" in words  # an example address of a cluster to run on
    if not needs_cluster and any(tuple(words[: len(prefix)]) == prefix for prefix in QUICK):
        monkeypatch.chdir(tmp_path)
        resolved = [str(REPO_ROOT / w) if (REPO_ROOT / w).is_file() else w for w in words]
        assert main(resolved) == 0


def test_the_tutorial_commands_name_existing_tutorials() -> None:
    scripts = [
        word
        for _where, block in BASH
        for line in block.splitlines()
        for word in line.split()
        if word.startswith("docs/tutorials/") and word.endswith(".py")
    ]
    assert scripts
    for script in scripts:
        assert (REPO_ROOT / script).is_file(), script
