"""The command's error boundary and `validate` (workflows.cli, workflows.runner.prepare_run).

Every failure is one line on stderr and an exit code of workflows.exit_codes; validate
makes every check run makes before its first step.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import small_contact_scene

import workflows.memory_estimate as memory_estimate
from framework.configuration_files import write_lfdem_configuration
from framework.packing import random_packing
from observers.log_reader import read_run
from workflows.cli import main

SCENE = small_contact_scene(name="cli", seed=3)

WATCHERS = """
from framework.observer import Observer


class Boom(Observer):
    def on_sample(self, snapshot):
        if snapshot.strain > 0.011:
            raise RuntimeError("boom at strain %.3f" % snapshot.strain)


class Picky(Observer):
    def __init__(self, every=0.1, level=0):
        super().__init__(every)
        if level > 1:
            raise RuntimeError("level must be 0 or 1")
"""


def write_scene(folder, name="scene.yaml", **changes):
    path = Path(folder) / name
    path.write_text(yaml.safe_dump({**SCENE, **changes}))
    return path


def one_line(text):
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in text, text
    return lines[0]


@pytest.fixture
def watchers(tmp_path, monkeypatch):
    (tmp_path / "watchers_for_test.py").write_text(WATCHERS)
    monkeypatch.syspath_prepend(str(tmp_path))
    return "watchers_for_test:Boom"


def test_an_observer_that_raises_stops_the_run_cleanly(tmp_path, capsys, watchers, monkeypatch):
    observers = [*SCENE["observers"], {"type": "mcap", "every": 0.002},
                 {"type": "custom", "path": watchers, "every": 0.002}]  # fmt: skip
    scene = write_scene(tmp_path, observers=observers)
    out = tmp_path / "run"
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 5
    line = one_line(capsys.readouterr().err)
    failure = "failed at strain 0.012 in observer Boom (on_sample): RuntimeError: boom at strain"
    assert line.startswith(f"loopdem: run {failure} 0.012.") and "fix the observer" in line
    assert f"loopdem run --resume {out}" in line
    log = read_run(out / "run.mcap")
    assert log.complete and log.status == "failed"  # the log was closed, the status written
    assert log.error.startswith(failure)
    assert main(["info", str(out / "run.mcap")]) == 0
    assert f"state     complete (run {failure}" in capsys.readouterr().out
    assert (out / "checkpoint.failed.npz").is_file() and (out / "checkpoint.npz").is_file()
    rows = np.genfromtxt(out / "rheology.csv", delimiter=",", names=True)
    # every log ends at the failing sample: the CSV and the MCAP log alike
    assert rows["strain"][-1] == pytest.approx(0.012) == log.strain[-1]
    assert len(rows) == log.n_samples
    # a resume that fails before the checkpoint writer starts leaves no stale failure state
    import watchers_for_test

    def broken_start(self, sim):
        raise RuntimeError("cannot open its file")

    monkeypatch.setattr(watchers_for_test.Boom, "on_start", broken_start)
    assert main(["run", "--resume", str(out), "--no-progress"]) == 5
    assert "in observer Boom (on_start): RuntimeError: cannot open" in capsys.readouterr().err
    assert not (out / "checkpoint.failed.npz").exists()
    assert "checkpoint.failed.npz" not in json.loads((out / "manifest.json").read_text())["files"]


def test_set_takes_the_keys_of_sweep_files(tmp_path, capsys):
    scene = write_scene(tmp_path)
    assert main(["validate", str(scene), "--set", "models.linear_spring_contact.kn=3000",
                 "--set", "models.0.coefficient=2"]) == 0  # fmt: skip
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["models"][1]["kn"] == 3000 and printed["models"][0]["coefficient"] == 2
    for setting, words in [
        ("models.7.kn=1", "index 7 is beyond the 2 entries of 'models'"),
        ("seed.x=1", "'seed' is a value (3), not a mapping with 'x'"),
        ("models.lubrication.mode=normal", "0 entries of type 'lubrication'"),
        ("control..stress=1", "is not a dotted key"),
        ("control.stress=[1", "--set control.stress: line 1"),
        ("control.stress=.nan", "control.stress: nan is not a finite number"),
        ("control.stress", "expects KEY=VALUE"),
    ]:
        out = tmp_path / "never"
        assert main(["run", str(scene), "--set", setting, "--out", str(out)]) == 2
        assert words in one_line(capsys.readouterr().err), setting
        assert not out.exists()


def test_a_bad_set_value_is_blamed_on_the_set_not_the_scene_file(tmp_path, capsys):
    # the scene file is fine: the message names the command-line override that is not
    scene = write_scene(tmp_path)
    for arguments, words in [
        (["--set", "control.stress=-1"], "loopdem: error: --set control.stress: Input should be"),
        (["--set", "models.linear_spring_contact.kn=-1"],
         "loopdem: error: --set models.linear_spring_contact.kn: Input should be"),
        (["--set", "control={type: stress, stress: -2}"],
         "loopdem: error: --set control: control.stress: Input should be"),
        (["--set", "control.bogus=1"], "loopdem: error: --set control.bogus: Extra inputs"),
        (["--set", "control.stress=.inf"],
         "loopdem: error: --set control.stress: control.stress: inf"),
        (["--strain", "-1"], "loopdem: error: --strain: Input should be greater than 0"),
    ]:  # fmt: skip
        out = tmp_path / "never"
        assert main(["run", str(scene), *arguments, "--out", str(out)]) == 2
        line = one_line(capsys.readouterr().err)
        assert line.startswith(words), (arguments, line)
        assert str(scene) not in line, line
        assert not out.exists()


def test_validate_imports_observers_reads_files_and_refuses_non_finite(tmp_path, capsys):
    cases = [
        ({"observers": [{"type": "custom", "path": "no_such_package.watch:Watch"}]},
         "cannot import module 'no_such_package.watch'"),
        ({"particles": {"file": "missing.dat"}}, "missing.dat"),
        ({"control": {"type": "stress", "stress": float("inf")}}, "control.stress: inf is not"),
        ({"observers": [{"type": "custom", "path": "framework.observer:Observer",
                         "options": {"scale": float("nan")}}]}, "observers.0.options.scale"),
    ]  # fmt: skip
    for changes, words in cases:
        scene = write_scene(tmp_path, **changes)
        assert main(["validate", str(scene)]) == 2
        captured = capsys.readouterr()
        assert words in one_line(captured.err) and "valid" not in captured.out


def test_observers_that_fail_to_import_or_build_are_bad_input(tmp_path, capsys, watchers):
    (tmp_path / "broken_watchers.py").write_text("raise RuntimeError('half-written module')\n")
    picky = watchers.replace("Boom", "Picky")
    cases = [
        ("broken_watchers:Watch", {}, "importing module 'broken_watchers' failed: RuntimeError"),
        (picky, {"level": 2}, "cannot build Picky: RuntimeError: level must be 0 or 1"),
        (picky, {"colour": "red"}, "cannot build Picky"),
    ]
    for path, options, words in cases:
        observers = [{"type": "custom", "path": path, "options": options}]
        scene = write_scene(tmp_path, observers=observers)
        assert main(["validate", str(scene)]) == 2
        assert words in one_line(capsys.readouterr().err)


def test_validate_reads_the_particle_file_like_run(tmp_path, capsys):
    path = tmp_path / "start.dat"
    write_lfdem_configuration(path, random_packing(40, 0.75, seed=2))
    scene = write_scene(tmp_path, particles={"file": "start.dat"})
    assert main(["validate", str(scene)]) == 0
    assert capsys.readouterr().out.endswith("valid\n")
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:20] + [lines[20][: len(lines[20]) // 2]]) + "\n")
    assert main(["validate", str(scene)]) == 2
    line = one_line(capsys.readouterr().err)
    assert "line 21 of the particle table has 2 values" in line and "cut short" in line
    path.write_text("\n".join([lines[0], lines[1].replace(lines[1].split()[4], "inf"),
                               *lines[2:]]))  # fmt: skip
    assert main(["validate", str(scene)]) == 2
    assert "start.dat: header values ['lx', 'lz'] are not finite" in one_line(
        capsys.readouterr().err
    )
    path.write_text("\n".join(lines[:2]) + "\n")
    assert main(["validate", str(scene)]) == 2
    assert "found a table of shape" in one_line(capsys.readouterr().err)


def test_memory_beyond_the_machine_is_refused_unless_forced(tmp_path, capsys, monkeypatch):
    huge = write_scene(tmp_path, particles={"n": 10_000_000, "area_fraction": 0.75},
                       models=[*SCENE["models"], {"type": "lubrication"}])  # fmt: skip
    out = tmp_path / "huge"
    assert main(["run", str(huge), "--out", str(out)]) == 2
    line = one_line(capsys.readouterr().err)
    assert "10000000 particles with the sparse resistance matrix need about" in line
    assert "--force" in line and not out.exists()
    small = write_scene(tmp_path, name="small.yaml")
    monkeypatch.setattr(memory_estimate, "machine_bytes", lambda: 2**20)
    assert main(["validate", str(small)]) == 2
    assert "more than this machine's 0.000977 GiB" in one_line(capsys.readouterr().err)
    assert main(["validate", str(small), "--force"]) == 0


def test_a_solver_backend_this_machine_lacks_is_named_with_its_fix(tmp_path, capsys, monkeypatch):
    import framework.resistance as resistance

    monkeypatch.setattr(resistance, "pardiso_available", lambda: False)
    scene = write_scene(tmp_path, run={**SCENE["run"], "solver": "pardiso"},
                        models=[*SCENE["models"], {"type": "lubrication"}])  # fmt: skip
    out = tmp_path / "run"
    for command in (["validate", str(scene)], ["run", str(scene), "--out", str(out)]):
        assert main(command) == 2
        line = one_line(capsys.readouterr().err)
        assert "run.solver: solver backend 'pardiso' needs Intel MKL: pip install mkl" in line
        assert "overlap" not in line  # not mistaken for a bad initial configuration
    assert not (out / "run.mcap").exists()


def test_the_estimate_bounds_the_measured_memory(tmp_path):
    # the machine's peak memory of a build and three steps (benchmarks.memory_estimate)
    from benchmarks.memory_estimate import measure, scene
    from framework.config import parse_scene
    from framework.pardiso import pardiso_available

    cases = [(False, "auto"), (True, "auto")] + [(True, "pardiso")] * pardiso_available()
    for lubrication, solver in cases:
        data = scene(8000, lubrication, solver)
        measured = measure(data) * 2**20
        estimate = memory_estimate.estimate_bytes(parse_scene(data))
        assert measured < estimate < 2.0 * measured, (lubrication, solver, measured, estimate)


def test_paths_that_are_folders_or_unwritable(tmp_path, capsys):
    assert main(["validate", str(tmp_path)]) == 2
    assert "is a folder; give the YAML file in it" in one_line(capsys.readouterr().err)
    scene = write_scene(tmp_path)
    assert main(["info", str(tmp_path)]) == 2
    assert "no run.mcap in this folder" in one_line(capsys.readouterr().err)
    blocked = tmp_path / "blocked"
    blocked.mkdir()
    blocked.chmod(0o500)
    target = blocked / "run" if os.geteuid() != 0 else Path("/proc/self/loopdem-run")
    try:
        assert main(["run", str(scene), "--out", str(target), "--no-progress"]) == 2
    finally:
        blocked.chmod(0o700)
    assert str(target) in one_line(capsys.readouterr().err)
    out = tmp_path / "run"
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["info", str(out)]) == 2  # a run folder without an MCAP log


def test_info_of_a_run_folder(tmp_path, capsys):
    scene = write_scene(tmp_path, observers=[{"type": "mcap", "every": 0.005}])
    out = tmp_path / "run"
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["info", str(out)]) == 0
    assert "state     complete (run completed)" in capsys.readouterr().out


def test_a_closed_pipe_is_silent(tmp_path):
    scene = write_scene(tmp_path, observers=[{"type": "mcap", "every": 0.005}])
    out = tmp_path / "run"
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 0
    command = [sys.executable, "-m", "workflows.cli", "info", str(out / "run.mcap")]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()  # `| head -0`: every write of the command fails
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 141 and stderr == b""


def test_an_internal_error_is_one_line_and_debug_shows_the_traceback(capsys, monkeypatch):
    from framework.config import SceneConfig

    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(SceneConfig, "model_json_schema", broken)
    assert main(["schema"]) == 70
    line = one_line(capsys.readouterr().err)
    assert "internal error: RuntimeError: a bug" in line and "--debug" in line
    assert main(["schema", "--debug"]) == 70
    assert "Traceback (most recent call last)" in capsys.readouterr().err
    assert main(["--debug", "schema"]) == 70
    assert "Traceback" in capsys.readouterr().err


def test_warnings_are_one_line(tmp_path, capsys):
    scene = write_scene(tmp_path)
    out = tmp_path / "run"
    out.mkdir()
    (out / "scene.resolved.yaml").write_text(scene.read_text())  # killed before a checkpoint
    assert main(["run", "--resume", str(out), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert err.startswith("loopdem: warning: ") and "starting again from its scene" in err
    assert len(np.genfromtxt(out / "rheology.csv", delimiter=",", names=True)) == 10


def test_help_is_plain_text(capsys):
    for command in ([], ["run"], ["validate"], ["info"], ["sweep"], ["plot"], ["export"]):
        with pytest.raises(SystemExit):
            main([*command, "--help"])
        text = capsys.readouterr().out
        assert "``" not in text and text.strip(), command


def test_a_size_ratio_above_10_warns_with_its_cost(tmp_path, capsys):
    particles = {"n": 400, "area_fraction": 0.3, "size_ratio": 12.0}
    assert main(["validate", str(write_scene(tmp_path, particles=particles))]) == 0
    warning = one_line(capsys.readouterr().err)
    assert warning.startswith("loopdem: warning: particles.size_ratio 12 is above 10: the")
    assert "cost about 73x those at the default 1.4" in warning
    assert main(["validate", str(write_scene(tmp_path))]) == 0
    assert capsys.readouterr().err == ""
