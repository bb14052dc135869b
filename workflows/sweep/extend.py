"""A sweep run again with a larger ``run.strain``: its points continue from the shorter run's.

A point id hashes the resolved scene, end strain included, so a raised
``run.strain`` gives every point a new id and a new folder in ``--out``. Before the
points run, :func:`continue_shorter_runs` looks, for each point without a checkpoint
of its own, in the same ``points/`` folder for the point of the shorter run: a folder
whose checkpoint's scene differs from the point's in its end strain and its
``name`` (the id) alone, and lies before the new end. It copies that checkpoint and
the logs written up to it into the new point's folder (the old folder is only read);
the worker then extends the run from there (:func:`workflows.sweep.worker.run_point`),
as ``loopdem run --resume DIR --strain S`` does a single run. Where the old end lies on
the sample grid, the point's row, ``series.npz`` and ``rheology.csv`` equal those of a
fresh run to the new end (:func:`workflows.extension.extend_scene` says which).

A shorter run that ended jammed or undecided (its budget spent) stopped before its
end for a reason a later end does not change: the new point takes that result (its
records, marked jammed or undecided at the same strain) without running. Every
other point runs from its start; where a folder of the same varied values (the
id's slug) exists but cannot be continued, the progress output says why.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from framework.checkpoint import (
    CHECKPOINT_NAME,
    FAILED_NAME,
    PREVIOUS_NAME,
    Checkpoint,
    differing_keys,
    find_checkpoint,
)
from framework.config import SceneConfig, parse_scene
from framework.errors import ConfigError
from framework.safe_yaml import read_yaml_file
from framework.scene_hash import checkpoint_hash
from workflows.extension import continuation_problem, extend_scene
from workflows.run_folder import LOCK_NAME
from workflows.sweep import store as sweep_store
from workflows.sweep.points import SweepPoint
from workflows.sweep.worker import DONE_FILE, EXTENSION_KEYS, checkpoint_to_resume

#: The files of a point folder that are the point's own records, not copied to its
#: extension (which writes its own); every other file (the observers' logs, the
#: wall time spent so far) is copied with the checkpoint.
OWN_RECORDS = frozenset(
    {
        "scene.yaml",
        DONE_FILE,
        "summary.json",
        "series.npz",
        "snapshot.npz",
        "error.txt",
        LOCK_NAME,
        CHECKPOINT_NAME,
        PREVIOUS_NAME,
        FAILED_NAME,
    }
)


@dataclass(frozen=True)
class Extension:
    """The shorter run a sweep point continues from.

    Attributes
    ----------
    source : Path
        The folder of the shorter run's point (read, never written).
    checkpoint : Checkpoint
        Its latest intact checkpoint.
    note : str
        What continuing gives, for the progress output.
    """

    source: Path
    checkpoint: Checkpoint
    note: str


def _slug(point_id: str) -> str:
    """The varied values of a point id (``<slug>-<hash>``)."""
    return point_id.rsplit("-", 1)[0]


def _note(scene: SceneConfig, checkpoint: Checkpoint) -> str:
    """What continuing ``scene`` from ``checkpoint`` gives (one line)."""
    status = checkpoint.header.get("status")
    if status in ("jammed", "undecided"):
        reason = "jammed" if status == "jammed" else "undecided (its budget spent)"
        return (
            f"it ended {reason} at strain {checkpoint.strain:.6g}, before its end; a later "
            "end does not change that, so this point takes that result and is not run on"
        )
    return extend_scene(scene, checkpoint, float(scene.run.strain or 0.0))[1]


def find_extension(
    points_dir: Path, point_id: str, scene: SceneConfig
) -> tuple[Extension | None, list[str]]:
    """The shorter run in ``points_dir`` a point continues from, and why others are not.

    Parameters
    ----------
    points_dir : Path
        The sweep's ``points/`` folder.
    point_id : str
        The point's id (its own folder is not a candidate).
    scene : SceneConfig
        The point's resolved scene.

    Returns
    -------
    (Extension or None, list of str)
        The folder whose checkpoint lies furthest along before the point's end strain
        among those of the same scene but for ``name`` and ``run.strain``; and, for the
        other folders of the point's varied values (its id's slug), why the point does
        not continue from them.
    """
    found: Extension | None = None
    refusals: list[str] = []
    for folder in sorted(p for p in points_dir.iterdir() if p.is_dir() and p.name != point_id):
        same_values = _slug(folder.name) == _slug(point_id)
        try:
            other = parse_scene(read_yaml_file(folder / "scene.yaml", "scene"), str(folder))
        except (OSError, ConfigError):
            continue  # not a point folder of this loopdem
        changed = differing_keys(other, scene, EXTENSION_KEYS)
        if changed:
            if same_values:
                refusals.append(
                    f"not continued from {folder.name}: its scene differs in "
                    f"{', '.join(changed)}, not only in its end strain"
                )
            continue
        try:
            checkpoint = find_checkpoint(folder)
        except ConfigError:
            checkpoint = None
        if checkpoint is None:
            refusals.append(f"not continued from {folder.name}: it holds no intact checkpoint")
            continue
        problem = continuation_problem(scene, checkpoint, EXTENSION_KEYS)
        if problem is not None:
            refusals.append(f"not continued from {folder.name}: {problem}")
        elif found is None or checkpoint.strain > found.checkpoint.strain:
            found = Extension(folder, checkpoint, _note(scene, checkpoint))
    return found, refusals


def copy_extension(extension: Extension, folder: Path) -> None:
    """Copy the shorter run's checkpoint and logs into a point's folder (emptied first).

    The point's ``scene.yaml`` and lock stay; the source folder is only read.
    """
    for entry in folder.iterdir():
        if entry.name in ("scene.yaml", LOCK_NAME):
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    for entry in extension.source.iterdir():
        if entry.name in OWN_RECORDS or entry.name.endswith(".tmp"):
            continue
        if entry.is_dir():
            shutil.copytree(entry, folder / entry.name)
        else:
            shutil.copy2(entry, folder / entry.name)
    shutil.copy2(extension.checkpoint.path, folder / CHECKPOINT_NAME)


def continue_shorter_runs(
    pending: Sequence[SweepPoint],
    points_dir: Path,
    store: Path | None,
    write: Callable[[str], None],
) -> list[str]:
    """Prepare every pending point that can continue from a shorter run; their ids.

    A point with a checkpoint of its own (in its folder, or in the store's
    ``in-progress/``) continues from that and is left alone. For the others,
    :func:`find_extension`; a point with an extension gets the shorter run's files
    (:func:`copy_extension`). Each decision goes to ``write`` as one line.

    Parameters
    ----------
    pending : sequence of SweepPoint
        The points about to run (their folders exist).
    points_dir : Path
        The sweep's ``points/`` folder.
    store : Path or None
        The sweep's store.
    write : callable
        Takes one line of progress output.

    Returns
    -------
    list of str
        The ids of the points that continue from a shorter run.
    """
    continued = []
    for point in pending:
        folder = points_dir / point.id
        if checkpoint_to_resume(folder, point.scene) is not None:
            continue
        digest = checkpoint_hash(point.scene)
        if store is not None and sweep_store.progress_checkpoint(store, point.id, digest):
            continue
        extension, refusals = find_extension(points_dir, point.id, point.scene)
        label = point.label or point.id
        if extension is None:
            for refusal in refusals:
                write(f"loopdem sweep: {label} runs from its start, {refusal}")
            continue
        copy_extension(extension, folder)
        continued.append(point.id)
        write(f"loopdem sweep: {label} continues from {extension.source.name}: {extension.note}")
    return continued
