"""Running a sweep on dask.distributed: the points not finished yet, then the results table.

The points run as Dask tasks (:func:`workflows.sweep.worker.run_point`) on an
embedded ``LocalCluster`` by default, any scheduler by address, or a dask-jobqueue
cluster passed as a client; each writes its own files, and only its row travels
back. A sweep with a ``store`` copies every finished point there
(:mod:`workflows.sweep.store`). The sweep file, the output folder and the store are
described in ``docs/sweeps.md``.
"""

from __future__ import annotations

import json
import os
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import yaml

from framework.config import dump_scene
from framework.errors import ConfigError
from framework.json_data import jsonable
from framework.scene_hash import point_hash
from workflows.progress import format_duration
from workflows.run_folder import RunLock
from workflows.sweep import store as sweep_store
from workflows.sweep.extend import continue_shorter_runs
from workflows.sweep.points import SweepPoint, expand
from workflows.sweep.spec import SweepConfig, load_sweep
from workflows.sweep.table import UNDECIDED, failed_row, write_table
from workflows.sweep.worker import DONE_FILE, PointTask, is_done, run_point, stored_row

if TYPE_CHECKING:
    from distributed import Client, Future

__all__ = ["SweepResult", "run_sweep"]


@dataclass
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out_dir : Path
        The sweep's output folder.
    rows : list of dict
        The results-table rows, in sweep order.
    completed, skipped, failed : list of str
        Ids of points run now, points already finished, points that failed.
    errors : dict
        Point id -> error message of the failed points.
    table : Path or None
        The CSV table (the Parquet one is next to it).
    wall_s : float
        Wall-clock duration [s].
    """

    out_dir: Path
    rows: list[dict[str, Any]] = field(default_factory=list)
    completed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    errors: dict[str, str] = field(default_factory=dict)
    table: Path | None = None
    wall_s: float = 0.0


#: the statuses of a point that has its result (stored; no in-progress checkpoint)
FINISHED = ("completed", "jammed", UNDECIDED)


def _update_store(
    sweep: SweepConfig,
    points: Sequence[SweepPoint],
    out: Path,
    rows: Mapping[str, Mapping[str, Any]],
    stored: set[str],
) -> None:
    """Copy the newly finished points into the sweep's store and rewrite its table."""
    if sweep.store is None:
        return
    for point in points:
        row = rows.get(point.id)
        if point.id in stored or row is None or row.get("status") not in FINISHED:
            continue
        folder = out / "points" / point.id
        marker = folder / DONE_FILE
        if not marker.is_file():
            continue
        sweep_store.save(
            sweep.store, point.id, folder, jsonable(dict(row)), json.loads(marker.read_text())
        )
        sweep_store.drop_progress(sweep.store, point.id)
        stored.add(point.id)
    kept = [rows[p.id] for p in points if p.id in stored and p.id in rows]
    if kept:
        write_table(kept, sweep.store, parquet=False, stem=sweep.name)


def _save_progress(
    sweep: SweepConfig,
    points: Sequence[SweepPoint],
    out: Path,
    rows: Mapping[str, Mapping[str, Any]],
) -> None:
    """Keep the latest checkpoint of every unfinished point in the store (a clone continues it)."""
    if sweep.store is None:
        return
    for point in points:
        if rows.get(point.id, {}).get("status") not in FINISHED:
            sweep_store.save_progress(sweep.store, point.id, out / "points" / point.id)


class _Progress:
    """Per-point and overall progress, as lines (fit for a terminal and a log file)."""

    def __init__(
        self, points: Sequence[SweepPoint], total: int, interval: float, stream: IO[str] | None
    ) -> None:
        self.labels = {p.id: p.label or p.id for p in points}
        self.strain_total = {p.id: float(p.scene.run.strain or 0.0) for p in points}
        self.total = total
        self.interval = interval
        self.stream = stream
        self.running: dict[str, dict[str, Any]] = {}
        self.finished = 0
        self.failed = 0
        self.started = time.monotonic()
        self.last_status = time.monotonic()

    def write(self, text: str) -> None:
        if self.stream is not None:
            print(text, file=self.stream, flush=True)

    def event(self, event: tuple[float, dict[str, Any]]) -> None:
        message = event[1]
        point = message.get("point")
        if not isinstance(point, str):
            return
        kind = message.get("event")
        if kind == "start":
            self.running[point] = {"strain": 0.0, "eta_r": float("nan"), "t0": time.monotonic()}
        elif kind == "progress":
            entry = self.running.setdefault(point, {"t0": time.monotonic()})
            entry.update(strain=message["strain"], eta_r=message["eta_r"])
        elif kind in ("done", "failed"):
            self.running.pop(point, None)

    def point_finished(self, point: SweepPoint, outcome: dict[str, Any]) -> None:
        self.running.pop(point.id, None)
        self.finished += 1
        count = f"[{self.finished}/{self.total}]"
        wall = format_duration(float(outcome.get("wall_s") or 0.0))
        if outcome["status"] == "completed":
            row = outcome["row"]
            cut = (
                f" truncated at strain {row['strain_reached']:.3g}," if row.get("truncated") else ""
            )
            if row.get("status") == "jammed":
                cut = f" JAMMED at strain {row['strain_reached']:.3g},"
            if row.get("status") == UNDECIDED:
                cut = f" UNDECIDED (creeping, budget spent) at strain {row['strain_reached']:.3g},"
            self.write(
                f"{count} done    {self.labels[point.id]}:{cut} eta_steady "
                f"{row['eta_steady_mean']:.4g} "
                f"± {row['eta_steady_err']:.2g}, Z_mu {row['Z_mu_mean']:.3g}, "
                f"n_3 {row.get('n_3_mean', float('nan')):.3g} ({wall})"
            )
        else:
            self.failed += 1
            self.write(f"{count} FAILED  {self.labels[point.id]}: {outcome['error']} ({wall})")

    def status(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.last_status < self.interval:
            return
        self.last_status = now
        lines = []
        fraction = float(self.finished)
        for point, entry in sorted(self.running.items()):
            total = self.strain_total.get(point, 0.0)
            strain = float(entry.get("strain", 0.0))
            done = strain / total if total > 0 else 0.0
            fraction += done
            elapsed = now - float(entry.get("t0", now))
            left = elapsed * (1 - done) / done if done > 0 else float("nan")
            lines.append(
                f"    running {self.labels.get(point, point)}: strain {strain:.3g}/{total:.3g} "
                f"({100 * done:.0f} %), eta_r {float(entry.get('eta_r', float('nan'))):.4g}, "
                f"{format_duration(elapsed)} elapsed, ~{format_duration(left)} left"
            )
        elapsed = now - self.started
        left = elapsed * (self.total - fraction) / fraction if fraction > 0 else float("nan")
        waiting = self.total - self.finished - len(self.running)
        lines.append(
            f"    overall: {self.finished}/{self.total} finished ({self.failed} failed), "
            f"{len(self.running)} running, {max(waiting, 0)} waiting; {format_duration(elapsed)} "
            f"elapsed, ~{format_duration(left)} left"
        )
        self.write("\n".join(lines))


def solver_thread_environment(workers: int) -> dict[str, str]:
    """Environment of a local worker process: MKL's threads shared out among the workers.

    The PARDISO backend (``run.solver: pardiso``) uses MKL's threads from N = 8000 on,
    one per core by default, so several workers on one machine would oversubscribe its
    cores: each gets ``cores // workers`` (at least 1) unless ``MKL_NUM_THREADS`` is set.
    """
    if "MKL_NUM_THREADS" in os.environ:
        return {"MKL_NUM_THREADS": os.environ["MKL_NUM_THREADS"]}
    return {"MKL_NUM_THREADS": str(max(1, (os.cpu_count() or 1) // workers))}


def _connect(
    client: Client | str | None,
    workers: int | None,
    stream: IO[str] | None,
    dashboard: bool = False,
) -> tuple[Client, Any]:
    """A Dask client: the given one, one connected to an address, or an embedded cluster.

    The embedded cluster serves no dashboard unless ``dashboard`` (``--dashboard``).
    """
    from distributed import Client, LocalCluster

    if isinstance(client, Client):
        return client, None
    if isinstance(client, str):
        if stream is not None:
            print(f"loopdem sweep: connecting to the Dask scheduler at {client}", file=stream)
        try:
            return Client(client), None
        except (OSError, ValueError) as error:
            raise ConfigError(
                f"--scheduler {client}: cannot connect to a Dask scheduler there ({error})"
            ) from None
    count = workers or max(1, min(2, os.cpu_count() or 1))
    with warnings.catch_warnings():
        # without a dashboard the scheduler still serves health routes on 8787 and
        # warns when another cluster has that port; it then takes a free one
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        cluster = LocalCluster(
            n_workers=count,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":8787" if dashboard else None,
            env=solver_thread_environment(count),
        )
    if stream is not None:
        print(f"loopdem sweep: local Dask cluster with {count} worker process(es)", file=stream)
        if dashboard:
            print(f"loopdem sweep: dashboard at {cluster.dashboard_link}", file=stream)
    return Client(cluster), cluster


def run_sweep(
    sweep: SweepConfig | str | Path,
    out_dir: str | Path,
    client: Client | str | None = None,
    workers: int | None = None,
    progress: bool = True,
    progress_interval: float = 30.0,
    stream: IO[str] | None = None,
    point_walltime: float | None = None,
    break_lock: bool = False,
    dashboard: bool = False,
) -> SweepResult:
    """Run every point of a sweep that is not finished yet, then write the results table.

    A point that ``out_dir`` holds run to a smaller ``run.strain`` (the same sweep run
    before with a shorter strain) continues from that run's folder instead of starting
    again (:mod:`workflows.sweep.extend`); the progress output names it.

    Parameters
    ----------
    sweep : SweepConfig or path
        The sweep, or its YAML file.
    out_dir : str or Path
        Output folder (created; an existing one is resumed).
    client : distributed.Client, str or None
        ``None``: an embedded ``LocalCluster`` (``workers`` processes with one
        thread each), closed at the end. A string: the address of a running
        scheduler (``tcp://host:8786``). A ``Client``: used as it is, e.g. on a
        dask-jobqueue ``SLURMCluster``. Workers must see ``out_dir`` under the same path.
    workers : int, optional
        Worker processes of the embedded cluster (default: min(2, cores)).
    progress : bool
        Print a line per finished point and, every ``progress_interval``
        seconds, the strain reached by each running point and the overall state.
    progress_interval : float
        Seconds between status blocks.
    stream : file, optional
        Where progress goes (default ``sys.stdout``).
    point_walltime : float, optional
        Wall-clock limit of each point [s]. A point that reaches it stops, is
        averaged over the strain it reached and marked ``truncated`` in the
        table; a later run with a higher limit (or none) runs it again.
    break_lock : bool
        Take over a lock of ``out_dir`` that a sweep on another host left.
    dashboard : bool
        Serve the embedded cluster's Dask dashboard (off by default: no port taken).

    Returns
    -------
    SweepResult
        Rows, ids of completed, skipped and failed points, the table path.
    """
    started = time.monotonic()
    if not isinstance(sweep, SweepConfig):
        sweep_file = Path(sweep)
        sweep = load_sweep(sweep_file)
        folder: Path | None = sweep_file.parent
    else:
        folder = None
    points = expand(sweep, folder)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with RunLock(out, kind="sweep", break_lock=break_lock):  # one sweep per output folder
        return _run_locked(
            sweep, points, out, client, workers, progress, progress_interval, stream,
            point_walltime, dashboard, started,
        )  # fmt: skip


def _run_locked(
    sweep: SweepConfig,
    points: Sequence[SweepPoint],
    out: Path,
    client: Client | str | None,
    workers: int | None,
    progress: bool,
    progress_interval: float,
    stream: IO[str] | None,
    point_walltime: float | None,
    dashboard: bool,
    started: float,
) -> SweepResult:
    """:func:`run_sweep` once it holds its output folder."""
    (out / "points").mkdir(exist_ok=True)
    stream = (stream or sys.stdout) if progress else None
    _write_sweep_record(out, sweep, points)
    result = SweepResult(out)
    rows: dict[str, dict[str, Any]] = {}
    pending: list[SweepPoint] = []
    stored: set[str] = set()
    for point in points:
        point_folder = out / "points" / point.id
        kept = (
            None
            if sweep.store is None
            else sweep_store.lookup(sweep.store, point.id, point_hash(point.scene), point_walltime)
        )
        if kept is not None:
            rows[point.id] = kept.row(
                point.scene,
                sweep.analysis.transient,
                sweep.analysis.blocks,
                {**point.values, **point.derived},
                point.id,
            )
            result.skipped.append(point.id)
            stored.add(point.id)
            continue
        point_folder.mkdir(exist_ok=True)
        (point_folder / "scene.yaml").write_text(dump_scene(point.scene))
        if is_done(point_folder, point.scene, point_walltime):
            rows[point.id] = stored_row(
                point_folder,
                point.scene,
                sweep.analysis.transient,
                sweep.analysis.blocks,
                {**point.values, **point.derived},
                point.id,
            )
            result.skipped.append(point.id)
        else:
            pending.append(point)
    _note_strays(out, points, stream)

    def write(line: str) -> None:
        if stream is not None:
            print(line, file=stream, flush=True)

    continued = continue_shorter_runs(pending, out / "points", sweep.store, write)
    longer = f" ({len(continued)} continue from a shorter run)" if continued else ""
    write(
        f"loopdem sweep {sweep.name!r}: {len(points)} point(s), {len(result.skipped)} "
        f"already finished, {len(pending)} to run{longer} -> {out}"
    )
    if pending:

        def partial_table() -> None:  # the table so far, after every finished point
            write_table([rows[p.id] for p in points if p.id in rows], out)
            _update_store(sweep, points, out, rows, stored)
            _save_progress(sweep, pending, out, rows)

        try:
            _run_pending(
                sweep,
                pending,
                out,
                client,
                workers,
                progress_interval,
                stream,
                rows,
                stored,
                result,
                partial_table,
                point_walltime,
                dashboard,
            )
        finally:  # also when interrupted: the stopped points' checkpoints go to the store
            _save_progress(sweep, pending, out, rows)
    result.rows = [rows[p.id] for p in points if p.id in rows]
    result.table, _ = write_table(result.rows, out)
    _update_store(sweep, points, out, rows, stored)
    result.wall_s = time.monotonic() - started
    if stream is not None:
        print(
            f"loopdem sweep: {len(result.completed)} run, {len(result.skipped)} skipped, "
            f"{len(result.failed)} failed in {format_duration(result.wall_s)}; "
            f"table {result.table}",
            file=stream,
            flush=True,
        )
        for point_id, message in result.errors.items():
            print(f"  failed {point_id}: {message}", file=stream)
    return result


def _run_pending(
    sweep: SweepConfig,
    pending: Sequence[SweepPoint],
    out: Path,
    client: Client | str | None,
    workers: int | None,
    interval: float,
    stream: IO[str] | None,
    rows: dict[str, dict[str, Any]],
    stored: set[str],
    result: SweepResult,
    on_row: Callable[[], None],
    walltime: float | None,
    dashboard: bool = False,
) -> None:
    from distributed import Event, wait

    dask_client, cluster = _connect(client, workers, stream, dashboard)
    topic = f"loopdem-sweep-{sweep.name}-{time.time_ns()}"
    cancel = Event(f"{topic}-cancel", client=dask_client)
    display = _Progress(pending, len(pending), interval, stream)
    futures: dict[Future, SweepPoint] = {}
    waiting: set[Future] = set()
    queue = list(pending)  # the file's order is the order they start in

    def submit_next() -> None:
        """Hand the next points to Dask while a worker thread is free (at least one).

        Submitting only what can start keeps every queued point on the driver, so the
        first free thread of any worker takes the next point of the file; Dask would
        otherwise spread all tasks over the workers' own queues at once, and a point
        queued behind a long one would start after later points.
        """
        slots = max(1, sum(dask_client.nthreads().values()))
        while queue and len(waiting) < slots:
            point = queue.pop(0)
            task = PointTask(
                point_id=point.id,
                label=point.label,
                folder=str((out / "points" / point.id).resolve()),
                scene=point.scene.model_dump(mode="json"),
                transient=sweep.analysis.transient,
                blocks=sweep.analysis.blocks,
                values={**point.values, **point.derived},
                topic=topic if stream is not None else None,
                walltime=walltime,
                cancel_event=cancel.name,
                store=None if sweep.store is None else str(sweep.store),
            )
            future = dask_client.submit(
                run_point, task, key=f"loopdem-{point.id}-{time.time_ns()}", pure=False
            )
            futures[future] = point
            waiting.add(future)

    finished = False
    try:
        if stream is not None:
            dask_client.subscribe_topic(topic, display.event)
        submit_next()
        while waiting:
            try:
                wait(list(waiting), timeout=min(interval, 5.0), return_when="FIRST_COMPLETED")
            except TimeoutError:
                pass
            done = [f for f in futures if f in waiting and f.done()]
            waiting.difference_update(done)
            for future in done:
                point = futures[future]
                try:
                    outcome = future.result()
                except Exception as error:  # noqa: BLE001 - e.g. a worker that died
                    outcome = {
                        "point_id": point.id,
                        "status": "failed",
                        "error": f"{type(error).__name__}: {error}",
                    }
                    (out / "points" / point.id / "error.txt").write_text(
                        f"the task failed outside the run: {outcome['error']}\n"
                    )
                if outcome["status"] == "completed" and outcome.get("from_store"):
                    rows[point.id] = outcome["row"]  # another sweep stored it meanwhile
                    result.skipped.append(point.id)
                    stored.add(point.id)
                elif outcome["status"] == "completed":
                    rows[point.id] = outcome["row"]
                    result.completed.append(point.id)
                elif outcome["status"] == "cancelled":
                    continue
                else:
                    rows[point.id] = failed_row(point, outcome["error"])
                    result.failed.append(point.id)
                    result.errors[point.id] = outcome["error"]
                display.point_finished(point, outcome)
            if done:
                on_row()
            submit_next()
            display.status()
        finished = True
    finally:
        unfinished = [f for f in futures if not f.done()]
        if unfinished or not finished:
            _cancel_points(dask_client, cancel, unfinished, stream)
        if stream is not None:
            try:
                dask_client.unsubscribe_topic(topic)
            except Exception:  # noqa: BLE001 - closing anyway
                pass
        if cluster is not None or isinstance(client, str):
            dask_client.close()
        if cluster is not None:
            cluster.close()


def _cancel_points(client: Client, cancel: Any, unfinished: list[Future], stream: Any) -> None:
    """Stop the points of an interrupted sweep: queued tasks are cancelled, running ones stop.

    A running task cannot be killed by Dask; the points watch ``cancel`` (a Dask
    ``Event``) at their samples and stop within a few seconds with a checkpoint,
    which a later run of the sweep continues from.
    """
    try:
        cancel.set()
        if unfinished:
            client.cancel(unfinished, force=True)
    except Exception as error:  # noqa: BLE001 - the scheduler may be gone already
        if stream is not None:
            print(f"loopdem sweep: could not cancel the points ({error})", file=stream)
        return
    if stream is not None and unfinished:
        print(
            f"loopdem sweep: cancelled {len(unfinished)} point(s); running ones stop at their "
            "next sample with a checkpoint, and running the sweep again continues them",
            file=stream,
            flush=True,
        )


def _write_sweep_record(out: Path, sweep: SweepConfig, points: Sequence[SweepPoint]) -> None:
    record = {
        "sweep": sweep.model_dump(mode="json"),
        "points": [{"id": p.id, "values": p.values, "derived": p.derived} for p in points],
    }
    (out / "sweep.yaml").write_text(yaml.safe_dump(jsonable(record), sort_keys=False))


def _note_strays(out: Path, points: Sequence[SweepPoint], stream: IO[str] | None) -> None:
    ids = {p.id for p in points}
    strays = [d.name for d in (out / "points").iterdir() if d.is_dir() and d.name not in ids]
    if strays and stream is not None:
        print(
            f"loopdem sweep: {len(strays)} folder(s) in {out / 'points'} belong to no point of "
            "this sweep (another version of it?); left alone",
            file=stream,
        )
