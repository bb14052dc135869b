"""One sweep point on a Dask worker: run its scene in its folder, write its records and row.

:func:`run_point` is the function each Dask task calls; only the point's row travels
back. The folder's files (``docs/sweeps.md``) make a point resumable: a finished
one (``done.json``) is not run again, a stopped one continues from its checkpoint,
and one whose folder holds the checkpoint of the same point's run to a smaller
``run.strain`` (copied there by :mod:`workflows.sweep.extend`) is extended from it.
"""

from __future__ import annotations

import json
import math
import shutil
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analysis.loops import decompose
from framework.atomic_files import atomic_write_text
from framework.checkpoint import (
    CHECKPOINT_NAME,
    Checkpoint,
    checkpointed_scene,
    find_checkpoint,
    restore,
)
from framework.config import SceneConfig, dump_scene, parse_scene
from framework.errors import ConfigError, RunInterrupted
from framework.json_data import jsonable
from framework.observer import Observer
from framework.scene_hash import checkpoint_hash, point_hash
from framework.snapshot import Snapshot
from observers.loops import Loops
from observers.rheology import Rheology
from observers.rigidity import Rigidity
from workflows.build import build_simulation
from workflows.extension import continuation_problem
from workflows.run_folder import LOCK_NAME, RunLock, loopdem_version
from workflows.runner import attach_checkpoints
from workflows.sweep import store as sweep_store
from workflows.sweep.table import mark_jammed, mark_undecided, point_row, row_from_records

#: Marker file of a finished point (written last).
DONE_FILE = "done.json"
#: Wall seconds spent on a point in the segments before its resume.
SPENT_FILE = "wall_spent.json"
#: The keys in which a point may differ from the run it continues: its id and its end.
EXTENSION_KEYS = ("name", "run.strain")


@dataclass(frozen=True)
class PointTask:
    """What a worker needs to run one point (small and picklable).

    Attributes
    ----------
    point_id : str
        The point id.
    label : str
        Short description for progress messages.
    folder : str
        The point's folder (must be visible to the worker).
    scene : dict
        The resolved scene (JSON mode).
    transient : float
        Strain discarded before averaging.
    blocks : int
        Blocks of the standard error.
    values : dict
        Varied and derived values (table columns).
    topic : str or None
        Dask event topic for progress messages (None: no messages).
    walltime : float or None
        Wall-clock limit of the run [s]; a point that reaches it stops there and
        is averaged over the strain it reached (``truncated`` in its row).
    cancel_event : str or None
        Name of the Dask ``Event`` the client sets to stop the running points.
    store : str or None
        The sweep's store: a point another sweep (or another driver) has stored
        since this sweep started is taken from there instead of run again.
    """

    point_id: str
    label: str
    folder: str
    scene: dict[str, Any]
    transient: float
    blocks: int
    values: dict[str, Any] = field(default_factory=dict)
    topic: str | None = None
    walltime: float | None = None
    cancel_event: str | None = None
    store: str | None = None


class _ProgressReporter(Observer):
    """Sends the strain reached to the client, at most every ``interval`` seconds.

    It samples at the interval of the scene's rheology observer, whose sample
    strains it shares, so adding it does not change the steps of the run.
    """

    priority = 100
    name = "sweep_progress"

    def __init__(
        self,
        every: float,
        report: Callable[[dict[str, Any]], None],
        interval: float,
        cancelled: Callable[[], bool] | None = None,
    ) -> None:
        super().__init__(every)
        self.report = report
        self.interval = interval
        self.cancelled = cancelled
        self.last = -math.inf

    def on_sample(self, snapshot: Snapshot) -> None:
        now = time.monotonic()
        if now - self.last < self.interval:
            return
        self.last = now
        if self.cancelled is not None and self.cancelled():
            raise SweepCancelled("the sweep was cancelled by its client")
        self.report(
            {"event": "progress", "strain": snapshot.strain, "eta_r": snapshot.scalars["eta_r"]}
        )


def _reporter(task: PointTask) -> Callable[[dict[str, Any]], None]:
    def report(message: dict[str, Any]) -> None:
        if task.topic is None:
            return
        try:
            from distributed import get_worker

            worker = get_worker()
        except (ImportError, ValueError):
            return
        worker.log_event(task.topic, {"point": task.point_id, "time": time.time(), **message})

    return report


def _clear(folder: Path, keep: Iterable[str]) -> None:
    kept = set(keep)
    for entry in folder.iterdir():
        if entry.name in kept:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def _series(sim: Any) -> dict[str, np.ndarray]:
    """The per-sample records of a point (``series.npz``): the first observer of each kind."""
    series: dict[str, np.ndarray] = {"n_particles": np.array(sim.state.n_particles)}
    for observer in sim.observers:
        if isinstance(observer, Rheology) and "rheology/eta_r" not in series:
            for key, values in observer.columns().items():
                series[f"rheology/{key}"] = np.asarray(values, dtype=np.float64)
        elif isinstance(observer, Loops) and "loops/strain" not in series:
            for key, values in observer.as_arrays().items():
                series[f"loops/{key}"] = np.asarray(values)
        elif isinstance(observer, Rigidity) and "rigidity/strain" not in series:
            for key, values in observer.as_arrays().items():
                series[f"rigidity/{key}"] = np.asarray(values)
    return series


def _final_snapshot(sim: Any, scene: SceneConfig) -> dict[str, np.ndarray]:
    """Positions, radii, box, frictional contacts and their loops at the end of a run."""
    snap = sim.snapshot()
    contacts = snap.contacts
    frictional = np.asarray(contacts.frictional, dtype=bool)
    edges = np.column_stack([contacts.i[frictional], contacts.j[frictional]]).astype(np.int64)
    separation = np.asarray(contacts.separation, dtype=np.float64)[frictional]
    loops_config = [o for o in scene.observers if o.type == "loops"]
    max_order = loops_config[0].max_order if loops_config else 8
    method = loops_config[0].method if loops_config else "paper"
    decomposition = decompose(
        snap.n_particles, edges, max_order=max_order, method=method, separations=separation
    )
    return {
        "strain": np.array(snap.strain),
        "positions": np.asarray(snap.positions),
        "radii": np.asarray(snap.radii),
        "box": np.array([snap.box.lx, snap.box.ly, snap.box.offset]),
        "contact_i": edges[:, 0],
        "contact_j": edges[:, 1],
        "contact_separation": separation,
        "contact_normal_force": np.asarray(contacts.normal_force)[frictional],
        "loop_nodes": decomposition.loop_nodes,
        "loop_offsets": decomposition.loop_offsets,
        "loop_order": decomposition.loop_order,
        "n_l": decomposition.loop_number,
    }


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Write strict JSON (NaN and infinities as null) atomically."""
    atomic_write_text(path, json.dumps(jsonable(data), indent=1, allow_nan=False) + "\n")


def checkpoint_to_resume(folder: Path, scene: SceneConfig) -> Checkpoint | None:
    """The folder's latest intact checkpoint to continue ``scene`` from, else None.

    A checkpoint of this very scene, or of the same scene to a smaller end strain
    under another point id (:data:`EXTENSION_KEYS`, :mod:`workflows.sweep.extend`).
    """
    try:
        checkpoint = find_checkpoint(folder)
    except ConfigError:  # every checkpoint damaged: start again
        return None
    if checkpoint is None:
        return None
    if checkpoint.header.get("scene_hash") == checkpoint_hash(scene):
        return checkpoint
    if continuation_problem(scene, checkpoint, EXTENSION_KEYS) is None:
        return checkpoint
    return None


def _extended_from(scene: SceneConfig, checkpoint: Checkpoint | None) -> str | None:
    """The id of the shorter run ``checkpoint`` belongs to, when it is not of ``scene``."""
    if checkpoint is None or checkpoint.header.get("scene_hash") == checkpoint_hash(scene):
        return None
    return checkpointed_scene(checkpoint).name


def _checkpoint_from_store(
    store: Path, point_id: str, folder: Path, scene: SceneConfig
) -> Checkpoint | None:
    """The store's in-progress checkpoint of the point, copied into its folder, else None."""
    source = sweep_store.progress_checkpoint(store, point_id, checkpoint_hash(scene))
    if source is None:
        return None
    _clear(folder, keep=["scene.yaml", LOCK_NAME])
    shutil.copyfile(source, folder / CHECKPOINT_NAME)
    return checkpoint_to_resume(folder, scene)


class SweepCancelled(RunInterrupted):
    """The client of the sweep cancelled it (Ctrl-C): the point stopped with a checkpoint."""


def _cancel_check(task: PointTask) -> Callable[[], bool]:
    """Whether the sweep's client asked the points to stop (its Dask ``Event`` is set)."""
    event: Any = None

    def cancelled() -> bool:
        nonlocal event
        if task.cancel_event is None:
            return False
        try:
            if event is None:
                from distributed import Event

                event = Event(task.cancel_event)
            return bool(event.is_set())
        except (ImportError, ValueError, OSError):  # not on a Dask worker
            return False

    return cancelled


def run_point(task: PointTask) -> dict[str, Any]:
    """Run one sweep point in its folder; the function each Dask task calls.

    The point holds its folder's lock (:class:`workflows.run_folder.RunLock`) while
    it works. A point that the sweep's store holds for this scene (stored by another
    sweep or driver after this sweep started) is not run: its stored row is returned,
    marked ``from_store``. A folder whose ``done.json`` belongs to this scene is finished: its
    stored row is returned as it is (Dask recomputes a task whose result was lost
    with its worker). Otherwise the folder is emptied (but for ``scene.yaml``), the
    scene is built with the folder as its output directory (so its observers write
    their files there) and run with periodic checkpoints; the per-sample records
    go to ``series.npz``, the final network to ``snapshot.npz``, the row to
    ``summary.json`` and finally ``done.json``. Any exception is caught: its
    traceback goes to ``error.txt`` and the point is reported as failed, so one
    point cannot stop the others.

    When the folder holds a checkpoint of this very scene (a point stopped by a
    killed worker, a batch job's end or a cancelled sweep), the run continues
    from it instead (bit-identically, as ``loopdem run --resume``), keeping the
    files of the first part. A checkpoint of the same scene to a smaller end strain
    (copied from the folder of the sweep's shorter run by :mod:`workflows.sweep.extend`)
    is extended to this point's end, as ``loopdem run --resume DIR --strain S``, and
    named in ``done.json`` (``extended_from``). A checkpoint of a run that ended jammed
    or undecided is that point's result: its records are written, nothing is run.

    Parameters
    ----------
    task : PointTask
        The point.

    Returns
    -------
    dict
        ``point_id``, ``status`` (``"completed"``, ``"failed"`` or ``"cancelled"``),
        ``error`` (message or None), ``row`` (the results-table row, whose ``status``
        is ``"jammed"`` when the run stopped flowing, :mod:`framework.jamming`) and
        ``wall_s`` [s]: for a point resumed from a checkpoint, summed over the
        segments that ran it (one killed by SIGKILL is not counted).
    """
    started = time.perf_counter()
    folder = Path(task.folder)
    folder.mkdir(parents=True, exist_ok=True)
    scene = parse_scene(task.scene, f"point {task.point_id}")
    # the sweep's lock on its output folder makes its driver the only one to run this
    # point: a lock a killed worker left on another host is taken over
    lock = RunLock(folder, kind="sweep point", break_lock=True)
    try:
        lock.acquire()
    except ConfigError as error:  # another task writes this point
        wall = time.perf_counter() - started
        return {"point_id": task.point_id, "status": "failed", "error": str(error), "wall_s": wall}
    try:
        kept = None
        if task.store is not None:
            digest = point_hash(scene)
            kept = sweep_store.lookup(Path(task.store), task.point_id, digest, task.walltime)
        if kept is not None:
            row = kept.row(scene, task.transient, task.blocks, task.values, task.point_id)
            return {**_completed(task, row), "from_store": True, "wall_s": 0.0}
        if is_done(folder, scene, task.walltime):
            row = stored_row(folder, scene, task.transient, task.blocks, task.values, task.point_id)
            return _completed(task, row)
        return _run_point_in(folder, scene, task, started)
    finally:
        lock.release()


def _run_point_in(folder: Path, scene: SceneConfig, task: PointTask, started: float) -> dict:
    """:func:`run_point` once the folder is locked and the point is not finished."""
    checkpoint = checkpoint_to_resume(folder, scene)
    if checkpoint is None and task.store is not None:  # continued from another clone's run
        checkpoint = _checkpoint_from_store(Path(task.store), task.point_id, folder, scene)
    if checkpoint is None:
        _clear(folder, keep=["scene.yaml", LOCK_NAME])
    (folder / "scene.yaml").write_text(dump_scene(scene))
    spent = _spent_before(folder) if checkpoint is not None else 0.0
    try:
        return _run_segment(folder, scene, task, started - spent, checkpoint)
    finally:
        _write_json(folder / SPENT_FILE, {"wall_s": spent + time.perf_counter() - started})


def _spent_before(folder: Path) -> float:
    """Wall seconds of the earlier segments of a resumed point (0 when unknown)."""
    try:
        return float(json.loads((folder / SPENT_FILE).read_text())["wall_s"])
    except (OSError, ValueError, KeyError, TypeError):
        return 0.0


def _run_segment(
    folder: Path, scene: SceneConfig, task: PointTask, started: float, checkpoint: Checkpoint | None
) -> dict:
    """Run (or resume) the point; ``started`` is the point's start, earlier segments included."""
    report = _reporter(task)
    total = float(scene.run.strain or 0.0)
    report({"event": "start", "total": total})
    try:
        sim = build_simulation(scene, folder)
        attach_checkpoints(sim, scene)
        every = min(o.every for o in scene.observers if o.type == "rheology")
        sim.attach(_ProgressReporter(every, report, interval=2.0, cancelled=_cancel_check(task)))
        strain = scene.run.strain
        extended_from = _extended_from(scene, checkpoint)
        ended = None
        if checkpoint is not None:
            restore(sim, checkpoint, new_end=extended_from is not None, ignore=EXTENSION_KEYS)
            strain = (scene.run.strain or 0.0) - sim.state.strain
            ended = checkpoint.header.get("status")
            report({"event": "progress", "strain": sim.state.strain, "eta_r": float("nan")})
        truncated = jammed = undecided = False
        if ended in ("jammed", "undecided"):
            # the run stopped before its end for a reason its end strain does not change
            # (a jam, a spent budget): that stop is the point's result, not run on
            jammed, undecided = ended == "jammed", ended == "undecided"
        elif strain is None or strain > 1e-9 * max(1.0, total):
            try:
                # to the scene's strain itself, so that a resumed point lands on it exactly
                summary = sim.run(until_strain=scene.run.strain, walltime=task.walltime)
                jammed = summary.status == "jammed"
                undecided = summary.status == "undecided"
            except SweepCancelled:
                raise
            except RunInterrupted as stop:
                if stop.signal_number is not None or task.walltime is None:
                    raise
                truncated = True
        series = _series(sim)
        np.savez_compressed(folder / "series.npz", **series)  # type: ignore[arg-type]
        np.savez_compressed(folder / "snapshot.npz", **_final_snapshot(sim, scene))  # type: ignore[arg-type]
        row = point_row(
            series, scene, task.transient, task.blocks, values=task.values, point_id=task.point_id
        )
        row.update(
            steps=sim.state.step, wall_s=time.perf_counter() - started, truncated=int(truncated)
        )
        # the counters are of this segment (a resumed point's start at zero); the CPU
        # seconds are the stepping's, earlier segments included, over cpu_steps steps
        # (Simulation.cpu_seconds: fewer than steps after a resume from a checkpoint
        # written before loopdem recorded its CPU time)
        records = {
            "loopdem_version": loopdem_version(),
            "cpu_s": sim.cpu_seconds(),
            "cpu_steps": sim.cpu_steps(),
            **sim.integrator.counters.as_dict(),
        }
        row.update(records)
        if jammed:
            mark_jammed(row, sim.state.strain)
        elif undecided:
            mark_undecided(row, sim.state.strain, series)
        _write_json(folder / "summary.json", row)
        _write_json(
            folder / DONE_FILE,
            {
                "point_id": task.point_id,
                "scene_hash": point_hash(scene),
                "steps": sim.state.step,
                "strain": sim.state.strain,
                "resumed_from_strain": None if checkpoint is None else checkpoint.strain,
                "extended_from": extended_from,
                "truncated": truncated,
                "jammed": jammed,
                "undecided": undecided,
                "walltime": task.walltime,
                "wall_s": row["wall_s"],
                **records,
                "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            },
        )
    except SweepCancelled as stop:
        report({"event": "failed", "error": str(stop)})
        wall = time.perf_counter() - started
        return {
            "point_id": task.point_id,
            "status": "cancelled",
            "error": str(stop),
            "wall_s": wall,
        }
    except Exception as error:  # noqa: BLE001 - a failed point must not stop the sweep
        message = f"{type(error).__name__}: {error}"
        (folder / "error.txt").write_text(traceback.format_exc())
        report({"event": "failed", "error": message})
        wall = time.perf_counter() - started
        return {"point_id": task.point_id, "status": "failed", "error": message, "wall_s": wall}
    report({"event": "done"})
    return _completed(task, row)


def _completed(task: PointTask, row: dict[str, Any]) -> dict[str, Any]:
    """The outcome of a finished point (what :func:`run_point` returns)."""
    return {
        "point_id": task.point_id,
        "status": "completed",
        "error": None,
        "row": row,
        "wall_s": row["wall_s"],
    }


def is_done(folder: Path, scene: SceneConfig, walltime: float | None = None) -> bool:
    """Finished: a marker of this scene (a truncated point only under the same or a lower cap)."""
    marker = folder / DONE_FILE
    if not (marker.is_file() and (folder / "series.npz").is_file()):
        return False
    try:
        recorded = json.loads(marker.read_text())
    except (OSError, ValueError):
        return False
    if recorded.get("scene_hash") != point_hash(scene):
        return False
    if recorded.get("truncated"):
        cap = recorded.get("walltime") or 0.0
        return walltime is not None and walltime <= cap
    return True


def stored_row(
    folder: Path,
    scene: SceneConfig,
    transient: float,
    blocks: int,
    values: Mapping[str, Any],
    point_id: str,
) -> dict[str, Any]:
    """The row of a finished point from its ``series.npz`` (current averaging) and ``done.json``."""
    marker = json.loads((folder / DONE_FILE).read_text())
    return row_from_records(
        folder / "series.npz", marker, scene, transient, blocks, values, point_id
    )
