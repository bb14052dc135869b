"""``loopdem export``: a run log as GSD and extended XYZ, read back by gsd, ASE, freud, OVITO.

The geometry checked: the Lees–Edwards box ``[0, lx) x [0, ly)`` with offset ``o`` is
the same lattice as HOOMD's tilted box ``[lx, ly, 0, xy, 0, 0]``, ``xy = o' / ly``
with ``o'`` the offset reduced to ``[-lx/2, lx/2)`` (PHYSICS.md §7: the image above
is displaced by ``o`` along x). So the minimal image of a tool that knows only the
tilted box finds exactly our contacts: every pair with ``|r| < a_i + a_j``.
"""

from __future__ import annotations

import math
import sys

import ase.io
import freud
import gsd.hoomd
import numpy as np
import pytest
from helpers import make_state, tiny_scene

from framework.box import LeesEdwardsBox
from framework.neighbours import find_pairs
from observers.log_format import CONTACT_DTYPE, PARTICLE_DTYPE, Sample
from observers.log_reader import read_run
from workflows.build import build_simulation
from workflows.cli import main
from workflows.export import BOND_TYPES, export_run, write_extxyz, write_gsd


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    """The tiny frictional scene logged every 0.02 strain, loops at 0.04 only (3 samples)."""
    out = tmp_path_factory.mktemp("export")
    scene = tiny_scene(
        observers=[{"type": "loops", "every": 0.04}, {"type": "mcap", "every": 0.02}]
    )
    build_simulation(scene, out).run(strain=scene.run.strain)
    return out / "run.mcap"


@pytest.fixture(scope="module")
def sheared_sample():
    """Overlapping random disks in a box whose offset (0.7 lx) reduces to a negative tilt.

    The contacts are the engine's (``find_pairs`` at reduced gap 0: ``h <= 0``).
    """
    rng = np.random.default_rng(7)
    n, lx, ly = 60, 24.0, 19.2  # area fraction 0.6
    radii = np.where(np.arange(n) < n // 2, 1.0, 1.4)
    positions = rng.uniform(0.0, 1.0, (n, 2)) * [lx, ly]
    state = make_state(positions, radii, lx, ly, offset=0.7 * lx)
    pairs = find_pairs(state.positions, state.radii, state.box, 0.0)
    contacts = np.zeros(len(pairs), dtype=CONTACT_DTYPE)
    contacts["i"], contacts["j"] = pairs.i, pairs.j
    contacts["separation"], contacts["overlap"] = pairs.separation, -pairs.gap
    contacts["frictional"] = np.arange(len(pairs)) % 2 == 0
    particles = np.zeros(n, dtype=PARTICLE_DTYPE)
    particles["position"], particles["radius"] = state.positions, radii
    particles["velocity"] = rng.normal(size=(n, 2))
    rheology = {
        "sample": 0,
        "step": 12,
        "strain": 0.7 * lx / ly,
        "box_lx": lx,
        "box_ly": ly,
        "box_offset": state.box.offset,
    }
    return Sample(index=0, rheology=rheology, particles=particles, contacts=contacts)


def reduced_tilt(lx, ly, offset):
    """``xy`` from the issue's rule, written out apart from the code under test."""
    reduced = offset - lx * math.floor(offset / lx + 0.5)
    return reduced / ly


def lattice_coefficients(shift, lx, ly, xy):
    """``(m, n)`` with ``shift = m (xy ly, ly) + n (lx, 0)``."""
    m = shift[:, 1] / ly
    return m, (shift[:, 0] - m * xy * ly) / lx


def freud_contacts(box, positions, radii):
    """Pairs ``i < j`` with ``|r| < a_i + a_j`` found by freud on the box (r_max = 2 a_large)."""
    query = freud.locality.AABBQuery(box, positions)
    neighbours = query.query(positions, {"r_max": 2.0 * radii.max(), "exclude_ii": True})
    found = neighbours.toNeighborList()
    i, j, distance = found.query_point_indices, found.point_indices, found.distances
    keep = (i < j) & (distance < radii[i] + radii[j])
    return sorted(zip(i[keep].tolist(), j[keep].tolist(), strict=True))


def our_contacts(contacts):
    return sorted(zip(contacts["i"].tolist(), contacts["j"].tolist(), strict=True))


def test_gsd_frames_hold_the_samples_in_hoomds_tilted_box(logged, tmp_path):
    run = read_run(logged)
    path = export_run(logged, tmp_path / "run.gsd")
    with gsd.hoomd.open(path) as trajectory:
        assert len(trajectory) == run.n_samples == 3
        for k, frame in enumerate(trajectory):
            sample = run.sample(k)
            lx, ly, offset = sample.box
            xy = reduced_tilt(lx, ly, offset)
            assert offset > 0
            np.testing.assert_allclose(frame.configuration.box, [lx, ly, 0, xy, 0, 0], rtol=1e-7)
            assert frame.configuration.dimensions == 2
            assert frame.configuration.step == sample.rheology["step"]
            particles = sample.particles
            position = frame.particles.position
            assert np.all(position[:, 2] == 0)
            # a whole lattice vector away from the logged centre shifted by -L/2 ...
            shift = position[:, :2] - (particles["position"] - [lx / 2, ly / 2])
            m, n = lattice_coefficients(shift, lx, ly, xy)
            # written in double precision: whole periods to rounding of a shift by ~lx
            np.testing.assert_allclose(m, np.round(m), atol=1e-12)
            np.testing.assert_allclose(n, np.round(n), atol=1e-12)
            # ... and inside HOOMD's origin-centred cell
            fraction_y = position[:, 1] / ly
            fraction_x = (position[:, 0] - xy * position[:, 1]) / lx
            assert np.all((fraction_x >= -0.5 - 1e-12) & (fraction_x < 0.5 + 1e-12))
            assert np.all((fraction_y >= -0.5) & (fraction_y < 0.5))
            np.testing.assert_allclose(frame.particles.diameter, 2 * particles["radius"])
            assert frame.particles.types == ["small", "large"]
            np.testing.assert_array_equal(frame.particles.typeid, particles["radius"] > 1.2)
            np.testing.assert_array_equal(frame.particles.velocity[:, :2], particles["velocity"])
            contacts = sample.contacts
            assert frame.bonds.N == len(contacts) > 0
            assert frame.bonds.types == list(BOND_TYPES)
            np.testing.assert_array_equal(frame.bonds.group[:, 0], contacts["i"])
            np.testing.assert_array_equal(frame.bonds.group[:, 1], contacts["j"])
            np.testing.assert_array_equal(frame.bonds.typeid == 0, contacts["frictional"])
            assert 0 < np.sum(contacts["frictional"]) < len(contacts)
            assert frame.log["loopdem/rheology/strain"][0] == pytest.approx(sample.strain)
            count_4 = frame.log["loopdem/loops/count_4"][0]
            if sample.loops is None:  # 0.02 and 0.06: NaN, not frame 1's count
                assert math.isnan(count_4)
            else:
                assert count_4 == sample.loops["count_4"]
        assert sum(run.sample(k).loops is not None for k in range(3)) == 1


def float64_gap(sample, i, j):
    """Surface gap ``|r| - a_i - a_j`` [a] of pairs at the logged (float64) centres."""
    position, radius = sample.particles["position"], sample.particles["radius"]
    r, _ = LeesEdwardsBox(*sample.box).minimal_image(position[j] - position[i])
    return np.hypot(r[:, 0], r[:, 1]) - radius[i] - radius[j]


def test_freud_on_the_exported_box_finds_exactly_our_contacts(logged, sheared_sample, tmp_path):
    run = read_run(logged)
    samples = [*run.samples(), sheared_sample]
    assert sheared_sample.box[2] > sheared_sample.box[0] / 2  # reduced to a negative tilt
    gsd_path = write_gsd(samples, tmp_path / "all.gsd")
    xyz_path = write_extxyz(samples, tmp_path / "all.xyz")
    with gsd.hoomd.open(gsd_path) as trajectory:
        frames = list(trajectory)
    atoms = ase.io.read(xyz_path, index=":")
    assert len(frames) == len(atoms) == len(samples)
    for frame, structure, sample in zip(frames, atoms, samples, strict=True):
        radii = frame.particles.diameter / 2
        box = freud.box.Box.from_box(frame.configuration.box, dimensions=2)
        assert box.is2D
        # the same from the extended-XYZ frame, with freud's box from ASE's cell
        cell = structure.cell.array
        xyz_box = freud.box.Box(Lx=cell[0, 0], Ly=cell[1, 1], xy=cell[1, 0] / cell[1, 1], is2D=True)
        ours = set(our_contacts(sample.contacts))
        # freud computes in float32: |r| is off by a few float32 spacings of the largest
        # coordinate, so it may only disagree on a pair that close to touching (the
        # tiny run's last sample has a contact of overlap 1.1e-6 a, about one spacing)
        resolution = 4 * np.spacing(np.float32(np.abs(frame.particles.position).max()))
        for found in (
            freud_contacts(box, frame.particles.position, radii),
            freud_contacts(xyz_box, structure.positions, structure.arrays["radius"]),
        ):
            differ = np.array(sorted(ours.symmetric_difference(found)), dtype=np.int64)
            if len(differ):
                gaps = float64_gap(sample, differ[:, 0], differ[:, 1])
                assert np.all(np.abs(gaps) < resolution), (differ, gaps)
            assert len(found) > 0
    assert frames[-1].configuration.box[3] < 0


def test_ase_reads_the_extxyz_frames(logged, tmp_path):
    run = read_run(logged)
    path = export_run(logged, tmp_path / "run.xyz", format="extxyz")
    frames = ase.io.read(path, index=":")
    assert len(frames) == run.n_samples
    for k, atoms in enumerate(frames):
        sample = run.sample(k)
        lx, ly, offset = sample.box
        xy = reduced_tilt(lx, ly, offset)
        np.testing.assert_allclose(
            atoms.cell.array, [[lx, 0, 0], [xy * ly, ly, 0], [0, 0, 1]], rtol=1e-12
        )
        assert atoms.pbc.tolist() == [True, True, False]
        np.testing.assert_allclose(
            atoms.info["Origin"], [-(lx + xy * ly) / 2, -ly / 2, -0.5], rtol=1e-12
        )
        # written with repr: the centres come back to the last bit, in the tilted cell
        shift = atoms.positions[:, :2] - (sample.particles["position"] - [lx / 2, ly / 2])
        m, n = lattice_coefficients(shift, lx, ly, xy)
        np.testing.assert_allclose(m, np.round(m), atol=1e-12)
        np.testing.assert_allclose(n, np.round(n), atol=1e-12)
        assert atoms.arrays["radius"].tolist() == sample.particles["radius"].tolist()
        assert set(atoms.arrays["type"]) == {"small", "large"}
        assert atoms.arrays["velo"][:, :2].tolist() == sample.particles["velocity"].tolist()
        assert atoms.info["strain"] == sample.strain
        assert atoms.info["step"] == sample.rheology["step"]
        if sample.loops is not None:
            assert atoms.info["loops_count_4"] == sample.loops["count_4"]
        else:
            assert "loops_count_4" not in atoms.info


def ovito_io():
    """OVITO's ``import_file``, or a skip with the reason it does not import."""
    try:
        from ovito.io import import_file
    except Exception as error:  # noqa: BLE001 - any failure to import is a reason to skip
        pytest.skip(f"ovito does not import here: {type(error).__name__}: {error}")
    return import_file


def test_ovito_reads_the_tilted_2d_box_the_bonds_and_the_types(logged, tmp_path):
    import_file = ovito_io()
    run = read_run(logged)
    gsd_path = export_run(logged, tmp_path / "run.gsd")
    xyz_path = export_run(logged, tmp_path / "run.xyz", format="extxyz")
    for path in (gsd_path, xyz_path):
        pipeline = import_file(str(path))
        assert pipeline.num_frames == run.n_samples
        for k in range(run.n_samples):
            data = pipeline.compute(k)
            sample = run.sample(k)
            lx, ly, offset = sample.box
            xy = reduced_tilt(lx, ly, offset)
            cell = np.asarray(data.cell[...])
            np.testing.assert_allclose(cell[:2, 0], [lx, 0], rtol=1e-6)
            np.testing.assert_allclose(cell[:2, 1], [xy * ly, ly], rtol=1e-6, atol=1e-6)
            np.testing.assert_allclose(cell[:2, 3], [-(lx + xy * ly) / 2, -ly / 2], rtol=1e-6)
            assert data.cell.pbc[:2] == (True, True)
            assert data.particles.count == len(sample.particles)
            names = {t.name for t in data.particles.particle_types.types}
            assert names == {"small", "large"}
            # every centre inside OVITO's cell: reduced coordinates in [0, 1]
            reduced = np.linalg.solve(
                cell[:2, :2], (np.asarray(data.particles.positions)[:, :2] - cell[:2, 3]).T
            )
            assert np.all((reduced > -1e-6) & (reduced < 1 + 1e-6))
            if path.suffix == ".gsd":
                assert data.cell.is2D
                assert data.particles.bonds.count == len(sample.contacts)
                bond_names = {t.name for t in data.particles.bonds.bond_types.types}
                assert bond_names == set(BOND_TYPES)


def test_cli_export_writes_next_to_the_log_and_names_the_extra_without_gsd(
    logged, tmp_path, capsys, monkeypatch
):
    copy = tmp_path / "copy.mcap"
    copy.write_bytes(logged.read_bytes())
    assert main(["export", str(copy)]) == 0
    assert (tmp_path / "copy.gsd").is_file()
    assert "copy.gsd" in capsys.readouterr().out
    assert main(["export", str(copy)]) == 2  # exists, no --overwrite
    assert "--overwrite" in capsys.readouterr().err
    assert main(["export", str(copy), "--format", "extxyz", "--out", str(tmp_path / "t.xyz")]) == 0
    assert len(ase.io.read(tmp_path / "t.xyz", index=":")) == 3
    monkeypatch.setitem(sys.modules, "gsd.hoomd", None)  # import gsd.hoomd now fails
    assert main(["export", str(copy), "--out", str(tmp_path / "n.gsd")]) == 2
    err = capsys.readouterr().err
    assert "loopdem[export]" in err and "extxyz" in err
    assert not (tmp_path / "n.gsd").exists()
