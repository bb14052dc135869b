"""The README is a front page (issue 26, item 4), and what it points to exists.

At most 150 lines; its test command is the one CI runs (the line after the marker in
`.ci/run`), on the README and on the getting-started page alike; its picture and every
relative link resolve to a file of the checkout; and every page of the user guide is
linked from it, so a section moved out of the README is still one link away.
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
MARKER = "# --- README test command"


def relative_links(text: str) -> list[str]:
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    return [t for t in targets if "://" not in t]


def ci_install_line() -> str:
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    marker = next(k for k, line in enumerate(lines) if line.startswith(MARKER))
    return lines[marker + 1].replace(" --quiet", "")


def test_the_readme_is_a_front_page_of_at_most_150_lines():
    assert len(README.read_text().splitlines()) <= 150


def test_the_readme_test_command_is_what_ci_installs_and_runs():
    command = f"{ci_install_line()} && python -m pytest"
    for page in (README, ROOT / "docs" / "getting-started.md"):
        blocks = re.findall(r"```bash\n(.*?)```", page.read_text(), flags=re.S)
        assert command in [b.strip() for b in blocks], page.name


def test_the_readme_links_resolve_and_reach_every_guide_page():
    links = relative_links(README.read_text())
    missing = [t for t in links if not (ROOT / t).exists()]
    assert missing == []
    guide = {p.relative_to(ROOT).as_posix() for p in (ROOT / "docs" / "guide").glob("*.md")}
    assert guide - {"docs/guide/index.md"} <= set(links)
    assert "docs/figures/movie_frame.png" in links


def test_the_link_check_can_fail():
    assert relative_links(
        "[a](docs/nowhere.md) [b](https://x.org/y) [c](docs/PHYSICS.md#units)"
    ) == [
        "docs/nowhere.md",
        "docs/PHYSICS.md",
    ]
    assert not (ROOT / "docs/nowhere.md").exists()
