"""Scene files, the builder and the command line."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import clm_models

from framework.config import dump_scene, load_scene, parse_scene
from framework.configuration_files import save_packing
from framework.errors import ConfigError
from framework.packing import random_packing
from workflows.build import build_simulation
from workflows.cli import main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
DATA = Path(__file__).resolve().parent / "data" / "lfdem_phi076"

BASE = {
    "name": "t",
    "seed": 1,
    "particles": {"n": 40, "area_fraction": 0.7},
    "control": {"type": "stress", "stress": 5.0},
    "models": clm_models(kn=1000.0),
    "run": {"strain": 0.01},
    "observers": [{"type": "rheology", "every": 0.005}],
}


def edited(path, value):
    scene = copy.deepcopy(BASE)
    node = scene
    keys = path.split(".")
    for key in keys[:-1]:
        node = node[int(key)] if isinstance(node, list) else node[key]
    last = keys[-1]
    if value is KeyError:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return scene


# each bad scene and the words the error must contain (the key and the problem)
BAD_SCENES = [
    (edited("particles.radius", 1.0), ["particles.radius", "Extra inputs"]),
    (edited("particles.n", "many"), ["particles.n", "integer"]),
    (edited("particles.area_fraction", 0.95), ["particles.area_fraction", "0.9"]),
    (edited("particles.area_fraction", 0.0), ["particles.area_fraction", "greater than 0"]),
    (edited("particles.size_ratio", 0.8), ["particles.size_ratio", "greater than or equal to 1"]),
    (edited("particles.n", 1), ["particles.n", "greater than or equal to 2"]),
    (edited("models.1.kn", -5.0), ["kn", "greater than 0"]),
    (edited("models.1.kt", 0.0), ["kt", "greater than 0"]),
    (edited("control.stress", 0.0), ["control.stress", "greater than 0"]),
    (edited("control", {"type": "rate", "shear_rate": 0.0}), ["shear_rate", "non-zero"]),
    (edited("control.type", "strain"), ["control", "stress", "rate"]),
    (edited("integrator", {"disp_max": 0.0}), ["integrator.disp_max", "greater than 0"]),
    (edited("models.0", {"type": "stokes_drag", "coeff": 1}), ["models.0", "coeff"]),
    (edited("models", [{"type": "linear_spring_contact", "kn": 1.0}]), ["stokes_drag"]),
    (edited("run", {}), ["run", "strain"]),
    (edited("observers.0", {"type": "loops", "max_order": 2}), ["max_order", "3"]),
    (edited("observers.0", {"type": "custom", "path": "not a path"}), ["observers.0", "path"]),
    (edited("particles", {"file": "x.npz", "n": 10}), ["particles", "file"]),
    (edited("models.1.friction", {"type": "critical_load", "mu": -1}), ["mu", "greater than"]),
    (edited("name", "a/b"), ["name", "pattern"]),
    (edited("integrator", {"dt_min": 1.0, "dt_max": 0.1}), ["integrator"]),
    (edited("observers.0.every", 0.0), ["observers.0", "every", "greater than 0"]),
    (edited("models.1", {"type": "lubrication", "cutoff_gap": 1.5}), ["cutoff_gap", "less than 1"]),
    (edited("models.1", {"type": "lubrication", "regularization": 0.0}), ["regularization"]),
    (edited("schema_version", 2), ["schema_version", "1"]),
    (edited("seed", -1), ["seed", "greater than or equal to 0"]),
    (edited("models", []), ["models", "at least 1"]),
    (
        edited("models", [{"type": "stokes_drag"}, {"type": "lubrication"}]),
        ["lubrication", "linear_spring_contact"],
    ),  # fmt: skip
    (edited("models.1.type", "hertz_contact"), ["models.1", "hertz_contact"]),
    (edited("models.1.friction", {"type": "sticky", "mu": 1}), ["friction", "sticky"]),
    (edited("run.overlap_limit", 2.0), ["overlap_limit", "less than or equal to 1"]),
    (edited("control", {"type": "stress", "stress": -3.0}), ["control.stress"]),
    (edited("models.0.coefficient", 0.0), ["coefficient", "greater than 0"]),
    (edited("particles.aspect_ratio", 0.0), ["aspect_ratio", "greater than 0"]),
]


@pytest.mark.parametrize("scene, words", BAD_SCENES)
def test_bad_scene_names_the_problem(scene, words):
    with pytest.raises(ConfigError) as error:
        parse_scene(scene, "bad.yaml")
    message = str(error.value)
    for word in words:
        assert word in message, f"{word!r} not in:\n{message}"


@pytest.mark.parametrize(
    "scene, path",
    [
        (edited("control.stress", -1.0), "control.stress"),
        (edited("models.1.kn", -3.0), "models.1.kn"),
        (edited("models.1.friction.mu", -1.0), "models.1.friction.mu"),
        (edited("observers.0.every", 0.0), "observers.0.every"),
    ],
)
def test_the_key_path_of_a_tagged_entry_is_given_once(scene, path):
    # pydantic puts the ``type`` of a tagged-union entry into its error locations
    # (control.stress.stress, models.2.linear_spring_contact.kn): the message gives the
    # key the user wrote, which is also the one ``--set`` takes
    with pytest.raises(ConfigError) as error:
        parse_scene(scene, "bad.yaml")
    message = str(error.value)
    assert message.startswith(f"bad.yaml: {path}: "), message


def test_malformed_yaml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("particles: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_scene(bad)
    with pytest.raises(ConfigError, match="does not exist"):
        load_scene(tmp_path / "nope.yaml")


def test_scene_must_be_a_mapping():
    with pytest.raises(ConfigError, match="mapping"):
        parse_scene([1, 2, 3], "list.yaml")


def bad_file_scene(tmp_path, packing):
    path = tmp_path / "start.npz"
    save_packing(path, packing)
    return parse_scene(edited("particles", {"file": str(path)}))


def test_configuration_file_with_nan_positions(tmp_path):
    packing = random_packing(40, 0.7, seed=3)
    packing.positions[5, 0] = np.nan
    with pytest.raises(ConfigError, match="start.npz"):
        build_simulation(bad_file_scene(tmp_path, packing))


def test_configuration_file_with_overlaps_beyond_the_limit(tmp_path):
    packing = random_packing(40, 0.7, seed=3)
    packing.positions[1] = packing.positions[0] + [0.5, 0.0]  # overlap 1.5 a: d/a_bar >= 0.6
    packing.positions[1] %= [packing.lx, packing.ly]
    with pytest.raises(ConfigError, match="overlap_limit"):
        build_simulation(bad_file_scene(tmp_path, packing))


def test_lfdem_file_whose_radii_do_not_match_its_header(tmp_path):
    lines = (DATA / "D2N500VF0.76Bidi1.4_0.5Square_1_.dat").read_text().splitlines()
    lines[2] = lines[2].replace(" 1 ", " 1.4 ")  # a large radius among the small ones
    path = tmp_path / "bad.dat"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match="radi"):
        build_simulation(parse_scene(edited("particles", {"file": str(path)})))


def test_missing_configuration_file_is_named(tmp_path):
    scene = parse_scene(edited("particles", {"file": str(tmp_path / "start.npz")}))
    with pytest.raises(ConfigError, match="start.npz"):
        build_simulation(scene)


def test_unknown_observer_import_path():
    scene = parse_scene(edited("observers.0", {"type": "custom", "path": "nowhere.mod:Thing"}))
    with pytest.raises(ConfigError, match="nowhere.mod"):
        build_simulation(scene)


def test_custom_observer_by_import_path(tmp_path, monkeypatch):
    module = tmp_path / "my_watchers.py"
    module.write_text(
        "from observers import Observer\n"
        "class Count(Observer):\n"
        "    def __init__(self, every=0.1, label='x'):\n"
        "        super().__init__(every)\n"
        "        self.label, self.n = label, 0\n"
        "    def on_sample(self, snapshot):\n"
        "        self.n += 1\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    scene = parse_scene(
        edited(
            "observers.0",
            {
                "type": "custom",
                "path": "my_watchers:Count",
                "every": 0.002,
                "options": {"label": "y"},
            },
        )
    )
    sim = build_simulation(scene)
    sim.run(strain=scene.run.strain)
    (watcher,) = sim.observers
    assert watcher.label == "y" and watcher.n == 5


def test_resolved_scene_round_trips():
    scene = load_scene(CONFIGS / "quickstart.yaml")
    again = parse_scene(yaml.safe_load(dump_scene(scene)))
    assert again == scene


@pytest.mark.parametrize(
    "name", ["quickstart.yaml", "tests/contact_only.yaml", "tests/frictionless.yaml"]
)
def test_shipped_scenes_validate(name):
    load_scene(CONFIGS / name)


def test_cli_run_writes_outputs_and_refuses_overwrite(tmp_path, capsys):
    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(BASE))
    out = tmp_path / "out"
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 0
    rheology = np.genfromtxt(out / "rheology.csv", delimiter=",", names=True)
    np.testing.assert_allclose(rheology["strain"], [0.005, 0.01], rtol=0, atol=1e-15)
    np.testing.assert_allclose(rheology["sigma_xy"], 5.0, rtol=1e-10)
    assert main(["run", str(scene), "--out", str(out), "--no-progress"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["validate", str(scene)]) == 0
    assert main(["run", str(scene), "--out", str(out), "--overwrite", "--strain", "0.005",
                 "--no-progress"]) == 0  # fmt: skip
    assert np.atleast_1d(np.genfromtxt(out / "rheology.csv", delimiter=",", names=True)).size == 1


def test_cli_schema_and_progress_bar(tmp_path, capsys):
    # the JSON schema names every top-level key; a run with the progress bar shows eta_r
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert {"particles", "control", "models", "run", "observers"} <= set(schema["properties"])
    scene = tmp_path / "s.yaml"
    scene.write_text(yaml.safe_dump(BASE))
    assert main(["run", str(scene), "--out", str(tmp_path / "out")]) == 0
    assert "eta_r=" in capsys.readouterr().err


def test_an_observer_key_at_its_identity_neutral_default_leaves_the_identity():
    """rerun's scalars_every came later: at None a scene hashes as before, set it does not."""
    from framework.config import identity_text, scene_identity

    observers = [
        {"type": "mcap", "every": 0.02},
        {"type": "rerun", "every": 0.02},
        {"type": "rerun", "every": 0.04, "filename": "b.rrd"},
        {"type": "checkpoint", "every": 1.0},
    ]
    scene = parse_scene({**BASE, "observers": observers})
    before = scene.model_dump(mode="json")  # as a scene was hashed when the keys did not exist
    for entry in before["observers"]:
        if entry["type"] == "rerun":
            del entry["scalars_every"]
        if entry["type"] == "checkpoint":
            del entry["wall_minutes"]
    for section, key in [("integrator", "springs"), ("integrator", "error_tolerance"),
                         ("integrator", "step_rule"), ("integrator", "relative_tolerance"),
                         ("integrator", "reversal_floor"), ("run", "jam_viscosity"),
                         ("run", "jam_strain"),
                         ("run", "checkpoints"), ("run", "jam_test"), ("run", "jam_window"),
                         ("run", "jam_still_strain"), ("run", "jam_still_displacement"),
                         ("run", "jam_still_cycle"), ("run", "budget_steps"),
                         ("run", "budget_cpu_minutes")]:  # fmt: skip
        del before[section][key]
    assert scene_identity(scene) == before
    assert scene_identity(scene)["observers"][0]["scalars_every"] is None  # mcap's stays
    assert identity_text(scene) == yaml.safe_dump(before, sort_keys=False)
    observers[1] = {"type": "rerun", "every": 0.02, "scalars_every": 0.01}
    changed = parse_scene({**BASE, "observers": observers})
    assert scene_identity(changed)["observers"][1]["scalars_every"] == 0.01
    assert identity_text(changed) != identity_text(scene)
    observers[3] = {"type": "checkpoint", "every": 1.0, "wall_minutes": None}
    assert identity_text(parse_scene({**BASE, "observers": observers})) != identity_text(scene)


@pytest.mark.parametrize("logger", ["mcap", "rerun"])
def test_a_logger_refuses_scalars_coarser_than_its_samples(logger):
    scene = {**copy.deepcopy(BASE), "observers": [{"type": logger, "every": 0.1,
                                                   "scalars_every": 0.2}]}  # fmt: skip
    with pytest.raises(ConfigError, match=r"scalars_every \(0.2\) must not exceed every \(0.1\)"):
        parse_scene(scene)
    scene["observers"][0]["scalars_every"] = 0.01
    assert parse_scene(scene).observers[0].scalars_every == 0.01
