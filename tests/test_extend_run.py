"""``loopdem run --resume DIR --strain S``: a run continued to a later end (issue 27 item 3).

Where the old end lies on the sample grid the extended run is bit-identical to a
fresh run to ``S``: rheology.csv, the MCAP samples and the final checkpoint.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from helpers import small_contact_scene

from framework.checkpoint import read_checkpoint
from observers.log_reader import read_run
from workflows.cli import main

SCENE = small_contact_scene(
    name="extend", seed=6, particles={"n": 30, "area_fraction": 0.75}, run={"strain": 0.01},
    observers=[{"type": "rheology", "every": 0.002}, {"type": "mcap", "every": 0.002}],
)  # fmt: skip


def run_to(folder, out, *extra):
    path = folder / "scene.yaml"
    path.write_text(yaml.safe_dump(SCENE))
    return main(["run", str(path), "--out", str(out), "--no-progress", *extra])


def final_state(out):
    checkpoint = read_checkpoint(out / "checkpoint.npz")
    return checkpoint.arrays, checkpoint.header


def test_a_finished_run_extended_on_the_grid_is_bit_identical_to_a_fresh_one(tmp_path, capsys):
    fresh, extended = tmp_path / "fresh", tmp_path / "extended"
    assert run_to(tmp_path, fresh, "--strain", "0.02") == 0
    assert run_to(tmp_path, extended) == 0
    capsys.readouterr()
    assert main(["run", "--resume", str(extended), "--strain", "0.02", "--no-progress"]) == 0
    said = capsys.readouterr().out
    assert "extending the finished run from strain 0.01 to 0.02" in said
    assert "bit-identical to a fresh run to 0.02" in said
    assert (fresh / "rheology.csv").read_bytes() == (extended / "rheology.csv").read_bytes()
    a, b = read_run(fresh), read_run(extended)
    assert a.n_samples == b.n_samples == 10
    for key in ("strain", "eta_r", "Z"):
        assert np.array_equal(a.rheology[key], b.rheology[key]), key
    for k in range(a.n_samples):  # every sample's particles and contacts, bit for bit
        one, other = a.sample(k), b.sample(k)
        assert one.particles.tobytes() == other.particles.tobytes(), k
        assert one.contacts.tobytes() == other.contacts.tobytes(), k
    arrays_a, header_a = final_state(fresh)
    arrays_b, header_b = final_state(extended)
    assert arrays_a.keys() == arrays_b.keys()
    for key in arrays_a:
        assert np.array_equal(arrays_a[key], arrays_b[key]), key
    for key in ("step", "strain", "time", "scene", "scene_hash", "status"):
        assert header_a[key] == header_b[key], key
    # the folder's scene now ends at 0.02: a plain resume has nothing left to do
    assert yaml.safe_load((extended / "scene.resolved.yaml").read_text())["run"]["strain"] == 0.02
    assert main(["run", "--resume", str(extended), "--no-progress"]) == 0
    assert "is complete" in capsys.readouterr().out


def test_an_end_off_the_grid_says_the_result_differs(tmp_path, capsys):
    out = tmp_path / "run"
    assert run_to(tmp_path, out, "--strain", "0.0105") == 0
    capsys.readouterr()
    assert main(["run", "--resume", str(out), "--strain", "0.014", "--no-progress"]) == 0
    said = capsys.readouterr().out
    assert "its end is not on the sample grid" in said and "not bit for bit" in said


def test_an_extension_that_is_no_extension_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert run_to(tmp_path, out) == 0
    capsys.readouterr()
    assert main(["run", "--resume", str(out), "--strain", "0.005", "--no-progress"]) == 2
    assert "has already reached strain 0.01; give a later end strain" in capsys.readouterr().err
    # a scene changed in anything but its end: refused, naming the keys
    scene = yaml.safe_load((out / "scene.resolved.yaml").read_text())
    scene["control"]["stress"] = 7.0
    (out / "scene.resolved.yaml").write_text(yaml.safe_dump(scene))
    assert main(["run", "--resume", str(out), "--strain", "0.02", "--no-progress"]) == 2
    message = capsys.readouterr().err
    assert "differs from the one checkpointed" in message and "in control.stress, not only" in (
        message
    )


def test_a_jammed_run_is_not_extended(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    assert run_to(tmp_path, out) == 0
    checkpoint = read_checkpoint(out / "checkpoint.npz")
    import framework.checkpoint as checkpoints

    real = checkpoints._read_file

    def jammed(path):
        found = real(path)
        return type(found)(found.arrays, {**found.header, "status": "jammed"}, found.path)

    monkeypatch.setattr(checkpoints, "_read_file", jammed)
    capsys.readouterr()
    assert main(["run", "--resume", str(out), "--strain", "0.02", "--no-progress"]) == 4
    said = capsys.readouterr().out
    assert f"ended jammed at strain {checkpoint.strain:.6g} and is not extended" in said
    assert yaml.safe_load((out / "scene.resolved.yaml").read_text())["run"]["strain"] == 0.01


@pytest.mark.parametrize("extra", [["--set", "seed=2"], ["--live"]])
def test_resume_takes_no_other_change(tmp_path, capsys, extra):
    assert main(["run", "--resume", str(tmp_path), *extra]) == 2
    assert "--strain S extends it" in capsys.readouterr().err
