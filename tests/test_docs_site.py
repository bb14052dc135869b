"""The documentation site renders in a real browser (issue 26, item 1).

`.ci/run` builds the site with ``python -m sphinx -W -b html docs docs/_build/html``
(warnings are errors) and installs Debian's ``chromium``; this test opens the built
index page in headless Chromium and checks what a reader sees: the page's own title
and text, the theme's navigation with the site's sections, the API reference
reachable, and a screenshot that is a picture (the front figure drawn), not a blank
or an error page. Outside CI, without Chromium or a built site, it skips with the
reason; in CI (``CI`` set) either one missing is a failure, so the test cannot be
skipped there silently.
"""

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
SITE = Path(os.environ.get("LOOPDEM_DOCS_HTML", ROOT / "docs" / "_build" / "html"))
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
#: the site's sections, as the theme's navigation names them
SECTIONS = ["Getting started", "Tutorial", "User guide", "API reference"]


def _chromium() -> str:
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        reason = "no chromium on this machine (.ci/run installs it: apt-get install -y chromium)"
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    return found


def _built_index() -> Path:
    index = SITE / "index.html"
    if not index.is_file():
        reason = f"no built site at {SITE} (python -m sphinx -W -b html docs docs/_build/html)"
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    return index


def open_in_chromium(chromium: str, page: Path, workdir: Path) -> tuple[str, np.ndarray]:
    """The DOM after scripts ran and a 1280 x 900 screenshot (RGB in [0, 1]) of a page."""
    import matplotlib.image

    url = page.resolve().as_uri()
    base = [chromium, *CHROMIUM_FLAGS, "--window-size=1280,900"]
    dom = subprocess.run(
        [*base, f"--user-data-dir={workdir / 'profile-dom'}", "--dump-dom", url],
        capture_output=True, text=True, timeout=120, check=True,
    ).stdout  # fmt: skip
    shot = workdir / "shot.png"
    subprocess.run(
        [*base, f"--user-data-dir={workdir / 'profile-shot'}", f"--screenshot={shot}", url],
        capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    return dom, matplotlib.image.imread(shot)[..., :3]


def rendering_problems(dom: str, pixels: np.ndarray) -> list[str]:
    """What is wrong with a rendered index page; empty when it looks as it should."""
    problems = []
    if "<title>loopdem" not in dom:
        problems.append("the page title is not loopdem's")
    if "sheared dense frictional suspensions" not in dom:
        problems.append("the front text is missing")
    if "bd-header" not in dom or "pydata" not in dom:
        problems.append("the pydata theme's header is missing")
    for section in SECTIONS:
        if section not in dom:
            problems.append(f"the navigation lacks {section!r}")
    if 'href="api.html"' not in dom:
        problems.append("no link to the API reference")
    if "movie_frame.png" not in dom:
        problems.append("the front figure is not on the page")
    # the figure drawn: a blank or plain-text page has a handful of colours and is
    # mostly background; the movie frame brings hundreds of colours over a large area
    colours = np.unique(np.round(pixels.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
    if len(colours) < 200:
        problems.append(f"the screenshot has only {len(colours)} colours (nothing drawn)")
    not_white = np.mean(np.any(pixels < 0.9, axis=-1))
    if not_white < 0.15:
        problems.append(f"only {not_white:.0%} of the screenshot is not background")
    return problems


def test_the_built_index_page_renders_in_headless_chromium(tmp_path):
    chromium = _chromium()
    index = _built_index()
    dom, pixels = open_in_chromium(chromium, index, tmp_path)
    assert rendering_problems(dom, pixels) == []


def test_the_rendering_check_fails_on_a_page_without_the_site(tmp_path):
    """The check can fail: a bare page with the title alone is refused, by name."""
    chromium = _chromium()
    page = tmp_path / "index.html"
    page.write_text("<html><head><title>loopdem</title></head><body>nothing</body></html>")
    dom, pixels = open_in_chromium(chromium, page, tmp_path)
    problems = rendering_problems(dom, pixels)
    assert "the front text is missing" in problems
    assert "the pydata theme's header is missing" in problems
    assert any("colours (nothing drawn)" in p for p in problems)
    assert len(problems) >= 8
