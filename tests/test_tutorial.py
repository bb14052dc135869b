"""The tutorial notebook (docs/tutorial.md, MyST-NB) executes from top to bottom.

The site's build executes it once with myst-nb; this test executes it again with
nbclient, in a fresh kernel started in docs/ (the build's working directory), so a
notebook broken by a change of the API fails the default tier and not only the docs
build. Each step of the tutorial is checked on its outputs: the scene read from YAML,
the run reaching its end strain, the rheology and loop tables as pandas frames, the
notebook's own observer, the plot, and the exported GSD trajectory read back. Without
the docs extra (nbclient, ipykernel, myst-nb, pandas, gsd) it skips with the reason.
"""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TUTORIAL = ROOT / "docs" / "tutorial.md"


def _outputs(cell) -> str:
    parts = []
    for output in cell.get("outputs", []):
        parts.append(output.get("text", ""))
        parts.append(output.get("data", {}).get("text/plain", ""))
        parts.append(output.get("data", {}).get("text/html", ""))
    return "\n".join(parts)


@pytest.fixture(scope="module")
def executed():
    for module in ("nbclient", "ipykernel", "myst_nb", "pandas", "gsd"):
        extra = "pip install -e '.[docs]'"
        pytest.importorskip(module, reason=f"{module} is in the docs extra: {extra}")
    from myst_nb.core.read import read_myst_markdown_notebook
    from nbclient import NotebookClient

    notebook = read_myst_markdown_notebook(TUTORIAL.read_text(), path=TUTORIAL)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    client = NotebookClient(
        notebook, timeout=300, kernel_name="python3",
        resources={"metadata": {"path": str(TUTORIAL.parent)}},
    )  # fmt: skip
    old = dict(os.environ)
    os.environ.update(env)  # the kernel inherits the environment
    try:
        client.execute()
    finally:
        os.environ.clear()
        os.environ.update(old)
    cells = [cell for cell in notebook.cells if cell.cell_type == "code"]
    for k, cell in enumerate(cells):
        print(f"--- cell {k}\n{_outputs(cell)[:1500]}")
    return cells


def test_the_tutorial_executes_and_each_step_shows_its_result(executed):
    texts = [_outputs(cell) for cell in executed]
    joined = "\n".join(texts)
    assert not any(o.get("output_type") == "error" for c in executed for o in c["outputs"])
    assert "tutorial 48 particles, sigma~ = 5.0" in texts[0]
    assert "strain 0.060 after" in joined and "eta_r steady:" in joined
    # the rheology table: one row per sample (every 0.006 strain up to 0.06)
    rheology = next(t for t in texts if "max_overlap" in t and "shear_rate" in t)
    assert "rows x 6 columns" in rheology or rheology.count("\n") >= 10
    assert any("count_3" in t and "n_4" in t for t in texts)  # the loop counts
    assert any("frictional share" in t for t in texts)  # the notebook's own observer
    assert any("image/png" in o.get("data", {}) for c in executed for o in c["outputs"])
    export = texts[-1]
    assert "frames; 48 particles of types ['small', 'large']" in export
    assert "contacts, of which frictional:" in export
