"""Report folders: an offline HTML page with figures and tables, plus the tables as CSV.

Layout of a report folder::

    report.html          the page, figures embedded (no external assets: works offline, alone)
    figures/NAME.png     every figure
    tables/NAME.csv      every table, full precision

A report is assembled in memory and written at once into a temporary sibling folder that is then
renamed into place, so an interrupted write never leaves a half-written report behind.
"""

from __future__ import annotations

import base64
import html
import logging
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

logger = logging.getLogger(__name__)

__all__ = ["Report", "atomic_folder"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem;
       color: #1b1b1b; line-height: 1.45; }
h1 { font-size: 1.6rem; }
h2 { font-size: 1.25rem; margin-top: 2rem; border-bottom: 1px solid #ddd; }
figure { margin: 1rem 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption, .caption { color: #555; font-size: 0.9rem; }
table { border-collapse: collapse; font-size: 0.85rem; margin: 0.5rem 0; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; text-align: left; }
th { background: #f3f3f3; } td { font-variant-numeric: tabular-nums; }
.meta { color: #666; font-size: 0.85rem; }
"""


@contextmanager
def atomic_folder(target: Path) -> Iterator[Path]:
    """Fill a temporary sibling folder, then put it in place of ``target`` in one rename.

    On any error the temporary folder is removed and ``target`` is left as it was, so a reader
    never sees a half-written folder.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=target.parent))
    try:
        yield staging
        if target.exists():
            backup = target.with_name(f".{target.name}.old")
            if backup.exists():
                shutil.rmtree(backup)
            target.rename(backup)
            staging.rename(target)
            shutil.rmtree(backup)
        else:
            staging.rename(target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


@dataclass
class _Block:
    kind: str
    name: str
    caption: str
    figure: Figure | None = None
    table: pd.DataFrame | None = None
    float_format: str = "{:.4g}"


@dataclass
class Report:
    """An HTML report under construction.

    Parameters
    ----------
    title : str
        Page title.
    summary : str, optional
        Opening paragraph.
    """

    title: str
    summary: str = ""
    _blocks: list[_Block] = field(default_factory=list, repr=False)

    def _check_name(self, name: str) -> None:
        if not _NAME.match(name):
            raise ValueError(
                f"name = {name!r} must be letters, digits, '_', '.' or '-' (used as a file name)"
            )
        if any(b.name == name and b.kind != "section" for b in self._blocks):
            raise ValueError(f"name = {name!r} is already used in this report")

    def add_section(self, heading: str, text: str = "") -> None:
        """Start a new section with a heading and an optional paragraph."""
        self._blocks.append(_Block("section", heading, text))

    def add_text(self, text: str) -> None:
        """Add a paragraph of plain text."""
        self._blocks.append(_Block("text", "", text))

    def add_figure(self, name: str, figure: Figure, caption: str = "") -> None:
        """Add a matplotlib figure, saved as ``figures/NAME.png``."""
        self._check_name(name)
        self._blocks.append(_Block("figure", name, caption, figure=figure))

    def add_table(
        self, name: str, table: pd.DataFrame, caption: str = "", float_format: str = "{:.4g}"
    ) -> None:
        """Add a table, shown on the page and saved in full as ``tables/NAME.csv``."""
        self._check_name(name)
        self._blocks.append(
            _Block("table", name, caption, table=table.copy(), float_format=float_format)
        )

    def _render(self, images: dict[str, str] | None = None) -> str:
        """The page; ``images`` maps figure names to data URIs (embedded) or is None (linked)."""
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{html.escape(self.title)}</title>",
            f"<style>{_STYLE}</style></head><body>",
            f"<h1>{html.escape(self.title)}</h1>",
        ]
        if self.summary:
            parts.append(f"<p>{html.escape(self.summary)}</p>")
        for block in self._blocks:
            if block.kind == "section":
                parts.append(f"<h2>{html.escape(block.name)}</h2>")
                if block.caption:
                    parts.append(f"<p>{html.escape(block.caption)}</p>")
            elif block.kind == "text":
                parts.append(f"<p>{html.escape(block.caption)}</p>")
            elif block.kind == "figure":
                source = (images or {}).get(block.name, f"figures/{block.name}.png")
                parts.append(
                    f'<figure id="figure-{block.name}"><img src="{source}" '
                    f'alt="{html.escape(block.caption or block.name)}">'
                    f"<figcaption>{html.escape(block.caption)} "
                    f'<a href="figures/{block.name}.png">{block.name}.png</a></figcaption></figure>'
                )
            else:
                assert block.table is not None
                shown = block.table.to_html(
                    index=False, border=0, float_format=block.float_format.format, escape=True
                )
                parts.append(f'<div class="table" id="table-{block.name}">')
                if block.caption:
                    parts.append(f'<p class="caption">{html.escape(block.caption)}</p>')
                parts.append(shown)
                parts.append(
                    f'<p class="meta"><a href="tables/{block.name}.csv">{block.name}.csv</a></p>'
                )
                parts.append("</div>")
        parts.append("</body></html>")
        return "\n".join(parts)

    def write(self, folder: str | os.PathLike[str], *, overwrite: bool = True) -> Path:
        """Write the report folder atomically and return the path of ``report.html``.

        Parameters
        ----------
        folder : path
            Destination folder; replaced as a whole when ``overwrite`` is True.
        overwrite : bool
            Whether an existing folder may be replaced.

        Raises
        ------
        FileExistsError
            If the folder exists and ``overwrite`` is False.
        """
        target = Path(folder)
        if target.exists() and not overwrite:
            raise FileExistsError(f"report folder {target} exists (overwrite=False)")
        with atomic_folder(target) as staging:
            self._write_parts(staging)
        logger.info("report written to %s", target / "report.html")
        return target / "report.html"

    def write_into(self, folder: str | os.PathLike[str]) -> Path:
        """Write ``report.html``, ``figures/`` and ``tables/`` into an existing folder.

        Other content of the folder (a study's run store) is kept. The three parts are made in a
        temporary folder and then moved in, ``report.html`` last, so the page never points at
        figures that are not there yet.
        """
        target = Path(folder)
        target.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=".report-", dir=target))
        try:
            self._write_parts(staging)
            for part in ("figures", "tables"):
                destination = target / part
                if destination.exists():
                    shutil.rmtree(destination)
                (staging / part).rename(destination)
            os.replace(staging / "report.html", target / "report.html")
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        logger.info("report written to %s", target / "report.html")
        return target / "report.html"

    def _write_parts(self, folder: Path) -> None:
        """figures/*.png, tables/*.csv and report.html, the figures also embedded in the page."""
        (folder / "figures").mkdir()
        (folder / "tables").mkdir()
        images: dict[str, str] = {}
        for block in self._blocks:
            if block.figure is not None:
                path = folder / "figures" / f"{block.name}.png"
                block.figure.savefig(path, dpi=110)
                encoded = base64.b64encode(path.read_bytes()).decode("ascii")
                images[block.name] = f"data:image/png;base64,{encoded}"
            if block.table is not None:
                block.table.to_csv(folder / "tables" / f"{block.name}.csv", index=False)
        (folder / "report.html").write_text(self._render(images), encoding="utf-8")
