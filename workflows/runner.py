"""Running a scene from the command line: output folder, signals, wall clock, resume.

``loopdem run`` makes every check before it writes a file (:func:`prepare_run`,
which ``loopdem validate`` runs too), so a bad scene never leaves a half-written
run folder. It then holds the folder's lock (:class:`workflows.run_folder.RunLock`:
one writer per folder) and lists what it writes in the folder's manifest
(``--overwrite`` removes exactly the files of the previous run). Every run writes
periodic checkpoints (``run.checkpoints``, by default every tenth of its length
and at least every 10 minutes of wall clock, and one at its end), so a killed
run can be continued. A run catches SIGINT and SIGTERM (and stops at
``--walltime``): it finishes the current step, every observer closes its files,
a checkpoint is written, and the exit message says how to resume. ``loopdem run
--resume DIR`` continues from the folder's latest intact checkpoint to the
scene's end; the continued trajectory is bit-identical. A folder killed before
its first checkpoint starts again from its scene, with a warning.

Exit codes: :mod:`workflows.exit_codes`.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from framework.atomic_files import atomic_write_text, write_cause, write_failure
from framework.checkpoint import (
    CHECKPOINT_NAME,
    FAILED_NAME,
    PREVIOUS_NAME,
    find_checkpoint,
    remove_stale_temporaries,
    restore,
)
from framework.config import RateControlConfig, SceneConfig, dump_scene, load_scene
from framework.errors import ConfigError, LoopdemWarning, ObserverError, RunInterrupted
from framework.interrupts import deferred_interrupt
from framework.simulation import Simulation
from observers.checkpoint_writer import CheckpointWriter
from observers.rheology import Rheology
from workflows.build import build_simulation
from workflows.exit_codes import (
    EXIT_IO,
    EXIT_JAMMED,
    EXIT_OBSERVER,
    EXIT_SIGINT,
    EXIT_SIGTERM,
    EXIT_UNDECIDED,
    EXIT_WALLTIME,
)
from workflows.extension import extend_scene
from workflows.memory_estimate import check_memory, particle_count
from workflows.progress import RunProgress
from workflows.run_folder import (
    FOLDER_FILES,
    RunLock,
    RunManifest,
    describe_holder,
    live_holder,
    run_provenance,
)

SCENE_FILE = "scene.resolved.yaml"
#: from this many particles the build says that it started (it can take minutes)
LARGE_SCENE = 10_000


def parse_walltime(text: str) -> float:
    """Seconds of a wall-clock limit given as ``HH:MM:SS``, ``MM:SS`` or seconds."""
    if re.fullmatch(r"\d+(\.\d*)?", text):
        return float(text)
    match = re.fullmatch(r"(?:(\d+):)?(\d{1,2}):(\d{2})", text)
    if not match:
        raise ConfigError(f"--walltime expects HH:MM:SS, MM:SS or seconds, got {text!r}")
    hours, minutes, seconds = (int(g) if g else 0 for g in match.groups())
    return 3600.0 * hours + 60.0 * minutes + seconds


def check_output_folder(directory: Path, overwrite: bool) -> None:
    """Refuse a folder that is a file, non-empty (unless ``overwrite``), locked or not writable.

    A folder holding only the lock or manifest of a run that never wrote a file
    counts as empty.
    """
    if directory.exists() and not directory.is_dir():
        raise ConfigError(f"output folder {str(directory)!r} is a file; choose another --out")
    if directory.is_dir():
        holder = live_holder(directory)
        if holder is not None:
            raise ConfigError(
                f"output folder {str(directory)!r} is being written by {describe_holder(holder)}; "
                "wait for that run to end, stop it, or choose another --out"
            )
        if not overwrite and any(p.name not in FOLDER_FILES for p in directory.iterdir()):
            raise ConfigError(
                f"output folder {str(directory)!r} exists and is not empty; choose another "
                "--out or pass --overwrite"
            )
    parent = directory
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(f"cannot create output folder {str(directory)!r}: {parent} is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(
            f"cannot write into {str(directory)!r}: {parent} is not writable; choose another --out"
        )


def _create_output_folder(directory: Path) -> None:
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(
            f"cannot create output folder {str(directory)!r}: {error.strerror}"
        ) from None


def attach_checkpoints(sim: Simulation, scene: SceneConfig) -> None:
    """Give a run its checkpoints: periodic ones (``run.checkpoints``) and one at the end.

    A scene with its own ``checkpoint`` observer keeps it as it is. Otherwise a
    :class:`~observers.checkpoint_writer.CheckpointWriter` samples at the strains of the
    scene's most frequent observer (so that no step changes) and writes once
    ``strain_fraction`` of the run's length or ``wall_minutes`` have passed;
    with ``run.checkpoints: false`` it writes only when the run ends or stops.
    """
    if any(isinstance(o, CheckpointWriter) for o in sim.observers):
        return
    schedule = scene.run.checkpoints
    if schedule is False:
        sim.attach(CheckpointWriter(every=math.inf))
        return
    run = scene.run
    strain_interval = None if run.strain is None else schedule.strain_fraction * run.strain
    time_interval = None if run.time is None else schedule.strain_fraction * run.time
    every = min((o.every for o in sim.observers), default=strain_interval or 0.1)
    sim.attach(
        CheckpointWriter(
            every=every,
            strain_interval=strain_interval,
            time_interval=time_interval,
            wall_minutes=schedule.wall_minutes,
        )
    )


def prepare_run(scene: SceneConfig, out: Path | None = None, force: bool = False) -> Simulation:
    """Every check a run makes before its first step; the built simulation (nothing written).

    The memory estimate (:func:`workflows.memory_estimate.check_memory`, skipped
    with ``force``), then the build: the custom observers imported and
    constructed, the particle file read or the packing made, the models and
    the first neighbour search and overlap check (:func:`build_simulation`).

    Parameters
    ----------
    scene : SceneConfig
        A validated scene.
    out : Path, optional
        The run folder (where the observers will write).
    force : bool
        Run even when the estimate exceeds the machine's memory.

    Returns
    -------
    Simulation
        With its checkpoints attached (:func:`attach_checkpoints`).
    """
    warn_size_ratio(scene)
    with deferred_interrupt():  # Ctrl-C stops the build at the next kernel boundary
        estimate = check_memory(scene, force)
        count = particle_count(scene)
        if count >= LARGE_SCENE:
            print(
                f"loopdem: building {count} particles (about {estimate / 2**30:.2g} GiB of "
                "memory; Ctrl-C stops it)",
                file=sys.stderr,
                flush=True,
            )
        sim = build_simulation(scene, out)
        attach_checkpoints(sim, scene)
    return sim


#: largest size ratio run without a word about its cost
COSTLY_SIZE_RATIO = 10.0


def warn_size_ratio(scene: SceneConfig) -> None:
    """Warn about a packing's size ratio above :data:`COSTLY_SIZE_RATIO`, with its cost.

    The neighbour cells are at least as wide as the largest disk's reach, so each
    holds about ``size_ratio**2`` small disks: the neighbour search and the pair
    checks of a step cost about ``(size_ratio / 1.4)**2`` times the default's.
    """
    ratio = scene.particles.size_ratio
    if scene.particles.file is not None or ratio <= COSTLY_SIZE_RATIO:
        return
    warnings.warn(
        f"particles.size_ratio {ratio:g} is above {COSTLY_SIZE_RATIO:g}: the neighbour cells "
        f"are as wide as the large disks, so each holds about {ratio**2:.0f} small ones, and "
        f"the neighbour search and pair checks of every step cost about "
        f"{(ratio / 1.4) ** 2:.0f}x those at the default 1.4; the seed's scenes use 1.4",
        LoopdemWarning,
        stacklevel=2,
    )


def expected_files(scene: SceneConfig) -> list[str]:
    """The files a run of ``scene`` writes into its folder (besides log segments of resumes)."""
    names = [SCENE_FILE, CHECKPOINT_NAME, PREVIOUS_NAME, FAILED_NAME]
    for observer in scene.observers:
        if observer.type == "rheology":
            names.append("rheology.csv")
        elif observer.type == "mcap" or (observer.type == "rerun" and not observer.live):
            if not Path(observer.filename).is_absolute():
                names.append(observer.filename)
    return names


def _remove_previous_run(directory: Path) -> None:
    """Delete the files of the run that wrote ``directory`` (its manifest), nothing else.

    A folder written before manifests existed: the files its resolved scene names
    and their log segments.
    """
    manifest = RunManifest.load(directory)
    if manifest is None and (directory / SCENE_FILE).is_file():
        try:
            previous = load_scene(directory / SCENE_FILE)
        except ConfigError:
            previous = None
        names = set(expected_files(previous)) if previous is not None else {SCENE_FILE}
        for name in list(names):
            stem, suffix = Path(name).stem, Path(name).suffix
            names.update(
                p.name
                for p in directory.glob(f"{stem}.run*{suffix}")
                if re.fullmatch(rf"{re.escape(stem)}\.run\d+{re.escape(suffix)}", p.name)
            )
        manifest = RunManifest(directory, names)
    if manifest is not None:
        manifest.remove_files()


def _write_scene(directory: Path, scene: SceneConfig) -> None:
    atomic_write_text(directory / SCENE_FILE, dump_scene(scene))


def run_scene(
    scene: SceneConfig,
    out: Path,
    overwrite: bool = False,
    progress: bool = True,
    walltime: float | None = None,
    force: bool = False,
    break_lock: bool = False,
) -> int:
    """Check, build and run a scene into ``out``; return the exit code.

    Parameters
    ----------
    scene : SceneConfig
        A validated scene.
    out : Path
        The run folder; an existing non-empty one needs ``overwrite``, which
        removes the files of the run that wrote it (its manifest) first.
    overwrite : bool
        Reuse a non-empty folder.
    progress : bool
        Show a progress bar.
    walltime : float, optional
        Wall-clock limit [s]; the run stops there with exit code 75.
    force : bool
        Run even when the memory estimate exceeds the machine's memory.
    break_lock : bool
        Take over a lock that a run on another host left in ``out``.

    Raises
    ------
    WriteError
        When the folder cannot be written (exit code 74).
    """
    check_output_folder(out, overwrite)
    sim = prepare_run(scene, out, force)  # every input error is raised here, before any file
    _create_output_folder(out)
    with RunLock(out, break_lock=break_lock), _writing(out):
        if overwrite:
            _remove_previous_run(out)
        manifest = RunManifest(out, provenance=run_provenance(scene))
        manifest.start(expected_files(scene))
        _write_scene(out, scene)
        print(f"loopdem: running {scene.name!r} ({sim.state.n_particles} particles) -> {out}")
        return _execute(sim, scene, manifest, scene.run.strain, progress, walltime)


@contextlib.contextmanager
def _writing(folder: Path) -> Iterator[None]:
    """Turn a failed write (a full disk, read-only, a quota) into a :class:`WriteError`."""
    try:
        yield
    except OSError as error:
        if isinstance(error, FileNotFoundError):
            raise
        raise write_failure(folder, error) from error


def resume_run(
    directory: Path,
    progress: bool = True,
    walltime: float | None = None,
    force: bool = False,
    break_lock: bool = False,
    strain: float | None = None,
) -> int:
    """Continue the run in ``directory`` from its latest intact checkpoint to the scene's end.

    A folder without a checkpoint (killed before its first) starts again from its
    scene, with a warning; a damaged ``checkpoint.npz`` falls back to
    ``checkpoint.prev.npz`` with a warning. A ``checkpoint.failed.npz`` of an earlier
    failure is removed (this resume replaces what it recorded).

    With ``strain`` the run goes on to that end strain instead: a finished run is
    extended (its scene's ``run.strain`` becomes ``strain``), an interrupted one runs
    to the new end. Where the old end lies on the sample grid the result is
    bit-identical to a fresh run to ``strain``; otherwise the message says where it
    differs (:func:`workflows.extension.extend_scene`). A jammed run is not extended.
    """
    if not directory.is_dir():
        raise ConfigError(f"run folder {str(directory)!r} does not exist")
    if not (directory / SCENE_FILE).is_file():
        raise ConfigError(f"{str(directory)!r} is not a loopdem run folder (no {SCENE_FILE})")
    with RunLock(directory, break_lock=break_lock), _writing(directory):
        scene = load_scene(directory / SCENE_FILE)
        remove_stale_temporaries(directory)
        checkpoint = find_checkpoint(directory)
        if checkpoint is not None and checkpoint.header.get("status") == "jammed":
            extend = f" and is not extended to strain {strain:.6g}" if strain is not None else ""
            print(
                f"loopdem: {directory} ended jammed at strain {checkpoint.strain:.6g}{extend}; "
                "nothing to resume (raise run.jam_viscosity in a new run to push on)"
            )
            return EXIT_JAMMED
        note = None
        if strain is not None:
            scene, note = extend_scene(scene, checkpoint, strain)
        sim = prepare_run(scene, directory, force)
        (directory / FAILED_NAME).unlink(missing_ok=True)
        manifest = RunManifest.load(directory) or RunManifest(directory, [SCENE_FILE])
        manifest.provenance = run_provenance(scene)
        if checkpoint is None:
            warnings.warn(
                f"{directory} has no checkpoint (the run was stopped before its first one); "
                "starting again from its scene",
                LoopdemWarning,
                stacklevel=2,
            )
            manifest.start(expected_files(scene))
            _write_scene(directory, scene)
            print(f"loopdem: running {scene.name!r} again from its start -> {directory}")
            return _execute(sim, scene, manifest, scene.run.strain, progress, walltime)
        restore(sim, checkpoint, new_end=strain is not None)
        manifest.start(expected_files(scene))
        strain_left = None if scene.run.strain is None else scene.run.strain - checkpoint.strain
        time_left = (
            None if scene.run.time is None else scene.run.time - float(checkpoint.header["time"])
        )
        if (strain_left is not None and strain_left <= 1e-12) or (
            time_left is not None and time_left <= 1e-12
        ):
            print(
                f"loopdem: {directory} is complete (strain {checkpoint.strain:.6g}); nothing to do"
            )
            return 0
        if strain is not None:
            _write_scene(directory, scene)
            print(f"loopdem: {note}")
        print(
            f"loopdem: resuming {scene.name!r} at step {checkpoint.step}, strain "
            f"{checkpoint.strain:.6g} -> {directory}"
        )
        return _execute(sim, scene, manifest, strain_left, progress, walltime)


def _execute(
    sim: Simulation,
    scene: SceneConfig,
    manifest: RunManifest,
    strain_left: float | None,
    progress: bool,
    walltime: float | None,
) -> int:
    """Run the prepared simulation in its folder; the exit code (:mod:`workflows.exit_codes`).

    The run goes to the scene's end (``run.strain``, ``run.time``) itself, so that a
    resumed one lands on it exactly; ``strain_left`` is for the progress bar.
    """
    out = manifest.folder
    for observer in sim.observers:
        if isinstance(observer, CheckpointWriter):
            observer.after_write = manifest.update
    started = time.perf_counter()
    steps_before = sim.state.step
    try:
        summary = sim.run(
            until_strain=scene.run.strain,
            until_time=scene.run.time,
            monitor=RunProgress(strain_left) if progress else None,
            walltime=walltime,
            handle_signals=True,
        )
    except RunInterrupted as stop:
        _save_manifest(manifest)
        print(
            f"loopdem: stopped at step {sim.state.step}, strain {sim.state.strain:.6g} "
            f"({stop}); a checkpoint is in {out}. Resume with: loopdem run --resume {out}"
        )
        if stop.signal_number == signal.SIGINT:
            return EXIT_SIGINT
        if stop.signal_number == signal.SIGTERM:
            return EXIT_SIGTERM
        return EXIT_WALLTIME
    except ObserverError as error:
        _save_manifest(manifest)
        written = write_cause(error)
        if written is not None:
            failure = write_failure(out, written)
            print(
                f"loopdem: run stopped at strain {sim.state.strain:.6g}: {failure}. What was "
                "written before is intact (the checkpoints, the logs up to their last whole "
                f"sample); {failure.fix}, then loopdem run --resume {out}",
                file=sys.stderr,
            )
            return EXIT_IO
        print(
            f"loopdem: run {error}. Every log ends at that sample and the last periodic "
            f"checkpoint is in {out}: fix the observer, then loopdem run --resume {out}",
            file=sys.stderr,
        )
        return EXIT_OBSERVER
    except BaseException:
        _save_manifest(manifest)
        raise
    manifest.update()
    for line in summary_lines(
        sim, scene, time.perf_counter() - started, sim.state.step - steps_before
    ):
        print(line)
    print("wrote: " + ", ".join(manifest.existing()))
    if summary.status == "jammed":
        print(f"loopdem: {summary.error}; the run stopped there (exit code {EXIT_JAMMED})")
        return EXIT_JAMMED
    if summary.status == "undecided":
        print(f"loopdem: {summary.error} (exit code {EXIT_UNDECIDED})")
        return EXIT_UNDECIDED
    return 0


def _save_manifest(manifest: RunManifest) -> None:
    """List the files of a run that stopped; a manifest that cannot be saved stays as it was."""
    with contextlib.suppress(OSError):  # the run's own error is the one reported
        manifest.update()


def summary_lines(sim: Simulation, scene: SceneConfig | None, wall: float, steps: int) -> list[str]:
    """The one-screen summary printed at the end of a run."""
    scalars = sim.snapshot().scalars
    lines = [
        f"steps {steps}  wall {wall:.1f} s  ({steps / max(wall, 1e-9):.0f} steps/s)",
        f"strain {sim.state.strain:.4f}  time {sim.state.time:.4f}  final shear rate "
        f"{scalars['shear_rate']:.5g}  max overlap {scalars['max_overlap']:.3g}",
    ]
    rheology = [o for o in sim.observers if isinstance(o, Rheology)]
    columns: dict[str, Any] = rheology[0].columns() if rheology and rheology[0].records else {}
    if columns:
        for key in ("eta_r", "Z", "Z_mu", "max_overlap"):
            values = columns[key]
            lines.append(
                f"{key:<12} mean {np.mean(values):.5g}  min {np.min(values):.5g}  "
                f"max {np.max(values):.5g}  ({len(values)} samples)"
            )
        if scene is not None and not isinstance(scene.control, RateControlConfig):
            steady = scene.control.stress * sim.state.time / sim.state.strain
            lines.append(
                f"eta_r = sigma~ / <gd~>_t = {steady:.5g}, <gd~>_t = strain / time "
                "(the steady viscosity under imposed stress, PHYSICS.md §9)"
            )
    else:
        lines.append(
            f"eta_r {scalars['eta_r']:.5g}  Z {scalars['Z']:.4g}  Z_mu {scalars['Z_mu']:.4g}"
        )
    counters = getattr(sim.integrator, "counters", None)
    if sim.integrator.springs == "implicit" and counters is not None:
        lines.append(
            f"implicit springs: {counters.redone_for_speed} steps redone for a smaller dt, "
            f"{counters.redone_for_target} to land on a sample (of {steps})"
        )
    split = ", ".join(f"{name} {share:.0%}" for name, _, share in sim.timers.table(steps)[:5])
    lines.append(f"time split: {split}")
    return lines
