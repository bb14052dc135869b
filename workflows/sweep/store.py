"""The committed store of a sweep: its finished points, kept where a fresh clone finds them.

A sweep file's ``store:`` names a folder (kept in version control); every point that
finishes is copied there as its row, its done marker and its per-sample records
(:func:`save`), and a later sweep skips every point the store holds for its scene
(:func:`lookup`). A point still running keeps its latest checkpoint there too
(:func:`save_progress`, ``in-progress/<id>.checkpoint.npz``), so that a fresh clone
continues it where it stopped (:func:`progress_checkpoint`) instead of starting it
again. A point that ended without reaching its strain (``jammed``, ``undecided``)
keeps its last checkpoint as ``points/<id>.checkpoint.npz``, so that it can be
continued or judged again from a fresh clone. The layout is in ``docs/sweeps.md``.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from framework.checkpoint import Checkpoint, find_checkpoint, read_checkpoint
from framework.config import SceneConfig
from framework.errors import ConfigError
from framework.json_data import jsonable
from workflows.sweep.table import UNDECIDED, row_from_records

#: the per-point files copied from a point folder into the store
STORED_FILES = ("series.npz", "snapshot.npz")
#: the statuses of a finished point whose last checkpoint is kept in the store
KEEPS_CHECKPOINT = ("jammed", UNDECIDED)


@dataclass(frozen=True)
class StoredPoint:
    """A point found in the store.

    Attributes
    ----------
    record : dict
        ``row`` (the results-table row) and ``done`` (the done marker).
    series : Path or None
        The stored per-sample records, when kept.
    """

    record: dict[str, Any]
    series: Path | None

    def row(
        self,
        scene: SceneConfig,
        transient: float,
        blocks: int,
        values: dict[str, Any],
        point_id: str,
    ) -> dict[str, Any]:
        """The point's results-table row under this sweep's analysis and id.

        Recomputed from the stored records when they were kept (so a changed
        ``analysis`` or another sweep's id gives this sweep's row); else the stored row.
        """
        if self.series is None:
            return dict(self.record["row"])
        done = self.record.get("done", {})
        return row_from_records(self.series, done, scene, transient, blocks, values, point_id)


def lookup(
    store: Path, point_id: str, digest: str, walltime: float | None = None
) -> StoredPoint | None:
    """The stored point ``point_id`` if it is a finished run of the scene hashed ``digest``.

    Parameters
    ----------
    store : Path
        The store folder.
    point_id : str
        The point's id.
    digest : str
        Hash of the point's resolved scene (must equal the stored one).
    walltime : float, optional
        The per-point cap of this run [s]: a record truncated under a lower cap is
        not finished for it.
    """
    own = store / "points" / f"{point_id}.json"
    # the same scene under another sweep's id (its slug names other keys): same hash
    for path in [own, *sorted((store / "points").glob(f"*-{digest}.json"))]:
        if not path.is_file():
            continue
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        done = record.get("done", {})
        if done.get("scene_hash") != digest:
            continue
        cap = done.get("walltime") or 0.0
        if done.get("truncated") and not (walltime is not None and walltime <= cap):
            continue
        series = path.with_name(path.name.removesuffix(".json") + ".series.npz")
        return StoredPoint(record, series if series.is_file() else None)
    return None


def save(
    store: Path, point_id: str, folder: Path, row: dict[str, Any], done: dict[str, Any]
) -> None:
    """Copy a finished point (its row, done marker and small files) into the store.

    Parameters
    ----------
    store : Path
        The store folder (created).
    point_id : str
        The point's id.
    folder : Path
        The point's run folder (``series.npz``, ``snapshot.npz``).
    row, done : dict
        The results-table row and the done marker (JSON-serialisable); with a
        status in :data:`KEEPS_CHECKPOINT` the folder's last intact checkpoint is
        kept too.
    """
    points = store / "points"
    points.mkdir(parents=True, exist_ok=True)
    sources = {name: folder / name for name in STORED_FILES}
    if row.get("status") in KEEPS_CHECKPOINT:
        try:
            checkpoint = find_checkpoint(folder)
        except ConfigError:
            checkpoint = None
        if checkpoint is not None:
            sources["checkpoint.npz"] = checkpoint.path
    for name, source in sources.items():
        if source.is_file():
            target = points / f"{point_id}.{name}"
            temporary = target.with_name(target.name + ".tmp")
            shutil.copyfile(source, temporary)
            temporary.replace(target)
    path = points / f"{point_id}.json"
    temporary = path.with_name(path.name + ".tmp")
    record = jsonable({"row": row, "done": done})
    text = json.dumps(record, indent=1, sort_keys=True, allow_nan=False)
    temporary.write_text(text + "\n")
    temporary.replace(path)


#: the store's folder of unfinished points' checkpoints
PROGRESS_FOLDER = "in-progress"


def _progress_path(store: Path, point_id: str) -> Path:
    return store / PROGRESS_FOLDER / f"{point_id}.checkpoint.npz"


def save_progress(store: Path, point_id: str, folder: Path) -> bool:
    """Copy an unfinished point's latest intact checkpoint into the store.

    Parameters
    ----------
    store : Path
        The store folder.
    point_id : str
        The point's id.
    folder : Path
        The point's run folder.

    Returns
    -------
    bool
        Whether a checkpoint was copied (False when the folder has none, or only
        damaged ones, or the store already holds one as far along).
    """
    try:
        checkpoint = find_checkpoint(folder)
    except ConfigError:
        return False
    if checkpoint is None:
        return False
    target = _progress_path(store, point_id)
    previous = _readable(target)
    if previous is not None and previous.step >= checkpoint.step:
        return False
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_name(target.name + ".tmp")
    shutil.copyfile(checkpoint.path, temporary)
    temporary.replace(target)
    return True


def progress_checkpoint(store: Path, point_id: str, scene_hash: str) -> Path | None:
    """The store's checkpoint of an unfinished point, if it is intact and of this scene.

    ``scene_hash`` is the checkpoint digest of the point's scene
    (:func:`framework.scene_hash.checkpoint_hash`).
    """
    path = _progress_path(store, point_id)
    checkpoint = _readable(path)
    if checkpoint is None or checkpoint.header.get("scene_hash") != scene_hash:
        return None
    return path


def drop_progress(store: Path, point_id: str) -> None:
    """Forget a point's in-progress checkpoint (it finished)."""
    _progress_path(store, point_id).unlink(missing_ok=True)


def _readable(path: Path) -> Checkpoint | None:
    if not path.is_file():
        return None
    try:
        return read_checkpoint(path)
    except ConfigError:
        return None
