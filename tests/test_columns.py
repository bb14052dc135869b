"""The documented output columns against what a run writes (rheology.csv and every MCAP channel)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from helpers import clm_models

from framework.config import parse_scene
from framework.observables import SCALAR_COLUMNS, STRESS_PARTS, Column
from observers.log_format import (
    CONTACT_COLUMNS,
    CONTACT_DTYPE,
    CYCLE_COLUMNS,
    PARTICLE_COLUMNS,
    PARTICLE_DTYPE,
)
from observers.log_reader import read_run
from workflows.build import build_simulation
from workflows.cli import main
from workflows.columns import CHANNEL_COLUMNS, markdown, undocumented, unwritten

DOCS = Path(__file__).resolve().parents[1] / "docs" / "output-columns.md"

#: Every stress part at once: lubrication, contact springs, dashpots, implicit springs and
#: the Einstein term; and every channel (loops, rigid clusters).
SCENE = {
    "name": "columns",
    "seed": 2,
    "particles": {"n": 60, "area_fraction": 0.82},
    "control": {"type": "stress", "stress": 10.0},
    "models": clm_models(kn=2000.0, lubricated=True),
    "integrator": {"springs": "implicit"},
    "stress": {"einstein": "consistent"},
    "run": {"strain": 0.02},
    "observers": [
        {"type": "rheology", "every": 0.01},
        {"type": "loops", "every": 0.01},
        {"type": "rigidity", "every": 0.01},
        {"type": "mcap", "every": 0.01, "scalars_every": 0.005},
    ],
}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("columns")
    scene = parse_scene(SCENE)
    build_simulation(scene, out).run(strain=scene.run.strain)
    with open(out / "rheology.csv") as handle:
        header = next(csv.reader(handle))
    return out, header, read_run(out)


def test_rheology_csv_has_exactly_the_documented_columns(written):
    _, header, _ = written
    assert undocumented(header, SCALAR_COLUMNS) == []
    assert unwritten(header, SCALAR_COLUMNS) == []  # every documented scalar is written
    # every stress part of the registry is one the engine writes (this scene has them all)
    parts = {name.removeprefix("eta_") for name in header if name.startswith("eta_")} - {"r"}
    assert parts == set(STRESS_PARTS)


def test_every_mcap_channel_has_exactly_the_documented_columns(written):
    _, header, run = written
    present = {
        "/rheology": list(run.rheology),
        "/rheology/fine": list(run.fine),
        "/loops": list(run.loops),
        "/particles": list(run.particles[0].dtype.names),
        "/contacts": list(run.contacts[0].dtype.names),
        "/loops/cycles": list(next(c for c in run.cycles if c is not None).dtype.names),
        "/rigidity": list(run.rigidity),
        "/rigidity/labels": list(next(r for r in run.rigidity_labels if r is not None).dtype.names),
    }
    for topic, names in present.items():
        assert names, topic
        assert undocumented(names, CHANNEL_COLUMNS[topic]) == [], topic
        assert unwritten(names, CHANNEL_COLUMNS[topic]) == [], topic
    assert set(header) < set(run.rheology)  # the csv is the scalars of /rheology
    assert tuple(c.name for c in PARTICLE_COLUMNS) == PARTICLE_DTYPE.names
    assert tuple(c.name for c in CONTACT_COLUMNS) == CONTACT_DTYPE.names
    assert [c.name for c in CYCLE_COLUMNS] == present["/loops/cycles"]


def test_the_docs_table_is_the_generated_one():
    assert DOCS.read_text() == markdown(), (
        "docs/output-columns.md is stale: python -m workflows.columns --write "
        "docs/output-columns.md"
    )
    for column in SCALAR_COLUMNS + PARTICLE_COLUMNS:
        assert f"| `{column.name}` | {column.unit} | {column.meaning} |" in DOCS.read_text()


def test_patterns_match_only_their_names():
    column = Column("sigma_{part}_{component}", "sigma0", "{component} of the {part} stress")
    assert column.matches("sigma_contact_xy") and not column.matches("sigma_contact_zz")
    assert not column.matches("sigma_friction_xy") and not column.matches("sigma_xy")
    assert column.meaning_of("sigma_dashpot_yy") == "yy of the dashpot stress"
    with pytest.raises(ValueError, match="not a name"):
        column.meaning_of("sigma_xy")
    assert Column("n_{l}", "loops", "").matches("n_12") and not Column("n_{l}", "", "").matches(
        "n_"
    )


def test_info_columns_lists_the_run(written, capsys):
    out, _, _ = written
    assert main(["info", str(out), "--columns"]) == 0
    text = capsys.readouterr().out
    assert "/rheology/fine" in text and "(undocumented)" not in text
    assert "eta_einstein" in text and "the einstein stress's share of eta_r" in text
    assert "count_8" in text and "number of loops of order 8" in text
    assert main(["info", str(out / "missing.mcap"), "--columns"]) == 2


def test_the_command_writes_and_prints_the_table(tmp_path, capsys):
    from workflows.columns import main as columns_main

    assert columns_main(["--write", str(tmp_path / "columns.md")]) == 0
    assert (tmp_path / "columns.md").read_text() == markdown()
    assert columns_main([]) == 0
    assert "| `eta_implicit_springs` |" not in capsys.readouterr().out  # a pattern, not a name
