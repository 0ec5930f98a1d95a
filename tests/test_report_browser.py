"""A study's report in a real browser: headless Chromium, offline, every figure and table shown.

The page is copied alone (without ``figures/`` and ``tables/``) into a fresh folder, a small script
is injected that on ``load`` writes what the browser saw into ``<pre id="browser-check">``, and
Chromium is run twice with the network effectively off (every host unresolvable, every connection
sent to a closed proxy): once with ``--dump-dom`` to read that result back, once with
``--screenshot``. Needs only the chromium binary (Debian's ``chromium`` package); skips without it.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import matplotlib.image
import numpy as np
import pytest

from tests.test_study import SMALL_STUDY
from tiremodels.study import run_study

CHROMIUM = shutil.which("chromium")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium not found: the browser test needs Debian's chromium package "
    "(apt-get install chromium)",
)

WINDOW = (1280, 2600)  # width, height in CSS pixels: the first figures and tables fit

# This machine's closed network refuses Chromium's own background connections; the last two flags
# turn the page's network off: no host resolves, and IP literals go to a closed port.
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--hide-scrollbars", f"--window-size={WINDOW[0]},{WINDOW[1]}",
    "--virtual-time-budget=5000",
    "--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND",
]  # fmt: skip

CHECK_SCRIPT = """<script>
window.addEventListener('load', function () {
  var images = Array.from(document.images);
  var tables = Array.from(document.querySelectorAll('table'));
  var fetched = performance.getEntriesByType('resource').map(function (e) { return e.name; });
  var result = {
    images: images.map(function (image) {
      var box = image.getBoundingClientRect();  // the content box is inside the border
      var figure = image.closest('figure');
      return {figure: figure ? figure.id : null, loaded: image.complete && image.naturalWidth > 0,
              natural: [image.naturalWidth, image.naturalHeight],
              left: box.left + image.clientLeft, top: box.top + image.clientTop,
              width: image.clientWidth, height: image.clientHeight};
    }),
    table_rows: tables.map(function (table) { return table.querySelectorAll('tbody tr').length; }),
    external: fetched.filter(function (name) { return !/^(data|file|blob):/.test(name); })
  };
  var pre = document.createElement('pre');
  pre.id = 'browser-check';
  pre.textContent = JSON.stringify(result);
  document.body.appendChild(pre);
});
</script>"""

_URL_ATTRIBUTES = {"src", "href", "srcset", "poster", "data", "action", "background"}
_CSS_URL = re.compile(r"""url\(\s*['"]?([^'")\s]+)|@import\s+['"]([^'"]+)""", re.IGNORECASE)


class _References(HTMLParser):
    """Every URL a page refers to: in URL attributes, ``<style>`` blocks and ``style=``."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self._in_style = tag == "style"
        for name, value in attrs:
            if value is None:
                continue
            if name == "style":
                self._add_css(value)
            elif name == "srcset":
                self.urls += [part.split()[0] for part in value.split(",") if part.strip()]
            elif name in _URL_ATTRIBUTES:
                self.urls.append(value.strip())

    def handle_endtag(self, tag: str) -> None:
        self._in_style = False

    def handle_data(self, data: str) -> None:
        if self._in_style:
            self._add_css(data)

    def _add_css(self, css: str) -> None:
        self.urls += [url or imported for url, imported in _CSS_URL.findall(css)]


def _is_external(url: str) -> bool:
    """True for anything fetched from elsewhere: ``//host/...`` or a scheme other than data:."""
    scheme = re.match(r"^([A-Za-z][A-Za-z0-9+.-]*):", url)
    return url.startswith("//") or (scheme is not None and scheme.group(1).lower() != "data")


def _chromium(*arguments: str) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    with tempfile.TemporaryDirectory(prefix="chromium-profile-") as profile:
        return subprocess.run(
            [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *arguments],
            capture_output=True, text=True, timeout=90, check=True,
        )  # fmt: skip


@pytest.fixture(scope="module")
def report_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small rigid-ring DOE study's report folder (about a second to make)."""
    folder = tmp_path_factory.mktemp("browser-report")
    spec = folder / "small.toml"
    spec.write_text(SMALL_STUDY)
    result = run_study(spec, folder / "out", progress=False)
    assert result.report == folder / "out" / "report.html"
    return folder / "out"


@pytest.fixture(scope="module")
def alone_page(report_folder: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``report.html`` copied alone into an empty folder, with the check script injected."""
    page = (report_folder / "report.html").read_text(encoding="utf-8")
    assert page.count("</body>") == 1
    copy = tmp_path_factory.mktemp("alone") / "report.html"
    copy.write_text(page.replace("</body>", CHECK_SCRIPT + "</body>"), encoding="utf-8")
    return copy


@pytest.fixture(scope="module")
def browser_check(alone_page: Path) -> dict[str, Any]:
    """What Chromium saw after ``load``: images (loaded, box), rows per table, external fetches."""
    dom = _chromium("--dump-dom", alone_page.as_uri()).stdout
    found = re.search(r'<pre id="browser-check">(.*?)</pre>', dom, re.DOTALL)
    assert found is not None, f"the check script did not run; page dumped:\n{dom[:2000]}"
    result: dict[str, Any] = json.loads(found.group(1))
    return result


def test_the_report_page_refers_to_no_external_asset_and_its_links_resolve(
    report_folder: Path,
) -> None:
    parser = _References()
    parser.feed((report_folder / "report.html").read_text(encoding="utf-8"))
    assert parser.urls, "the parser found no reference at all"
    assert [url for url in parser.urls if _is_external(url)] == []
    local = {url for url in parser.urls if not url.startswith(("data:", "#"))}
    assert {url for url in local if not (report_folder / url).is_file()} == set()


@needs_chromium
def test_every_figure_loads_offline_in_headless_chromium(
    report_folder: Path, browser_check: dict[str, Any]
) -> None:
    figures = sorted((report_folder / "figures").glob("*.png"))
    assert len(figures) >= 2
    images = browser_check["images"]
    assert len(images) == len(figures)
    assert [image for image in images if not image["loaded"]] == []
    assert all(image["width"] > 100 and image["height"] > 100 for image in images)
    assert browser_check["external"] == []


@needs_chromium
def test_every_table_is_shown_with_rows_in_headless_chromium(
    report_folder: Path, browser_check: dict[str, Any]
) -> None:
    tables = sorted((report_folder / "tables").glob("*.csv"))
    assert len(tables) >= 5
    assert len(browser_check["table_rows"]) == len(tables)
    assert all(rows > 0 for rows in browser_check["table_rows"])


@needs_chromium
def test_a_screenshot_of_the_report_shows_its_figures(
    report_folder: Path, alone_page: Path, browser_check: dict[str, Any], tmp_path: Path
) -> None:
    screenshot = tmp_path / "report.png"
    _chromium(f"--screenshot={screenshot}", alone_page.as_uri())
    assert screenshot.stat().st_size > 20_000
    pixels = np.asarray(matplotlib.image.imread(screenshot))[..., :3]
    assert pixels.shape[:2] == (WINDOW[1], WINDOW[0])
    assert pixels.std() > 0.05  # not a blank page
    shown = 0
    for image in browser_check["images"]:  # the same window size, so the same layout
        top, left = round(image["top"]), round(image["left"])
        bottom, right = top + image["height"], left + image["width"]
        if (
            bottom > WINDOW[1]
            or right > WINDOW[0]
            or [right - left, bottom - top] != image["natural"]
        ):
            continue  # below the screenshot, or scaled (a broken image has natural size 0 x 0)
        name = image["figure"].removeprefix("figure-")
        saved = np.asarray(matplotlib.image.imread(report_folder / "figures" / f"{name}.png"))
        assert image["natural"] == [saved.shape[1], saved.shape[0]]
        difference = np.abs(pixels[top:bottom, left:right] - saved[..., :3]).mean()
        assert difference < 0.02, f"figure {name} does not look like figures/{name}.png"
        shown += 1
    assert shown >= 1  # at least one figure shown at its own size, pixel for pixel
