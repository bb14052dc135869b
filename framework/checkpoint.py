"""Checkpoints: the complete state of a run in one portable file, written atomically.

A checkpoint (``.npz``) holds the simulation's :meth:`~framework.simulation.Simulation.state_dict`
arrays and a JSON header: format version, the resolved scene and its hash, the
observers' accumulators, the run status. It is written to a temporary file in
the same folder, flushed and fsync'ed, then renamed over the old one (an atomic
replace on POSIX), keeping the previous checkpoint as ``checkpoint.prev.npz``.

Every checkpoint holds a SHA-256 checksum of its arrays and header (the entry
``checksum``). :func:`read_checkpoint` verifies it: a damaged ``checkpoint.npz``
(truncated, overwritten, bit flips) is reported with a warning and
``checkpoint.prev.npz`` is read instead; when both are damaged the error names
both files. (Checkpoints written before the checksum existed are read unverified.)
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from framework.config import (
    SceneConfig,
    apply_overrides,
    dump_scene,
    parse_scene,
    scene_identity,
)
from framework.errors import ConfigError, LoopdemWarning
from framework.json_data import LosslessEncoder
from framework.scene_hash import checkpoint_hash

if TYPE_CHECKING:
    from framework.observer import RunContext
    from framework.simulation import Simulation

FORMAT = "loopdem.checkpoint"
FORMAT_VERSION = 1
CHECKPOINT_NAME = "checkpoint.npz"
PREVIOUS_NAME = "checkpoint.prev.npz"
#: the state at a numerical failure, for post-mortems (never resumed from by default)
FAILED_NAME = "checkpoint.failed.npz"


#: what reading a damaged .npz can raise
_DAMAGE = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error)


#: Observer classes renamed since checkpoints were first written: old name -> new name
#: (a checkpoint lists its observers by class name; resuming compares the lists).
RENAMED_OBSERVERS = {"Checkpoint": "CheckpointWriter"}


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint read back.

    Attributes
    ----------
    arrays : dict[str, ndarray]
        The simulation's state dict.
    header : dict
        ``format``, ``version``, ``scene`` (YAML), ``scene_hash``, ``observers``
        (one state dict per observer, in order), ``status``, ``step``, ``strain``.
    path : Path
        Where it was read from.
    """

    arrays: dict[str, np.ndarray]
    header: dict[str, Any]
    path: Path

    @property
    def strain(self) -> float:
        """Strain at the checkpoint."""
        return float(self.header["strain"])

    @property
    def step(self) -> int:
        """Step count at the checkpoint."""
        return int(self.header["step"])


def write_checkpoint(
    sim: RunContext, directory: str | Path, status: str = "running", keep_previous: bool = True
) -> Path:
    """Write ``directory/checkpoint.npz`` atomically; the old one becomes ``checkpoint.prev.npz``.

    A ``"failed"`` state goes to ``checkpoint.failed.npz`` instead, so the last
    good checkpoint stays the one a resume starts from. A write that fails (a full
    disk) removes its temporary files and leaves the checkpoints there were.

    Parameters
    ----------
    sim : RunContext
        The simulation (its observers' ``state_dict`` are saved too).
    directory : str or Path
        The run folder.
    status : str
        ``"running"``, ``"completed"``, ``"interrupted"`` or ``"failed"``.
    keep_previous : bool
        Keep the checkpoint being replaced as ``checkpoint.prev.npz``.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    scene_yaml = dump_scene(sim.scene) if sim.scene is not None else ""
    header = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "scene": scene_yaml,
        "scene_hash": checkpoint_hash(sim.scene),
        "observers": [{"class": type(o).__name__, "state": o.state_dict()} for o in sim.observers],
        "status": status,
        "step": sim.state.step,
        "strain": sim.state.strain,
        "time": sim.state.time,
        "cpu_seconds": sim.cpu_seconds(),
        "cpu_steps": sim.cpu_steps(),
    }
    arrays = dict(sim.state_dict())
    arrays["header"] = np.array(json.dumps(header, cls=LosslessEncoder))
    arrays["checksum"] = np.array(checksum(arrays))
    target = directory / (FAILED_NAME if status == "failed" else CHECKPOINT_NAME)
    keep_previous = keep_previous and status != "failed"
    temporary = directory / f".{CHECKPOINT_NAME}.{os.getpid()}.tmp"
    link = directory / f".{PREVIOUS_NAME}.{os.getpid()}.tmp"
    try:
        with open(temporary, "wb") as handle:
            np.savez(handle, **arrays)  # type: ignore[arg-type]  # numpy stub: kwargs are arrays
            handle.flush()
            os.fsync(handle.fileno())
        if keep_previous and target.exists():
            # the current checkpoint becomes the previous one without ever leaving the
            # folder without a checkpoint.npz: hard link, then atomic renames
            link.unlink(missing_ok=True)
            os.link(target, link)
            os.replace(link, directory / PREVIOUS_NAME)
        os.replace(temporary, target)
    except BaseException as error:  # a full disk: no temporary file stays, the old ones do
        temporary.unlink(missing_ok=True)
        link.unlink(missing_ok=True)
        if isinstance(error, OSError) and error.filename is None:
            error.filename = str(target)  # the message names the file being written
        raise
    descriptor = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)
    return target


def remove_stale_temporaries(directory: str | Path) -> None:
    """Delete the temporary files of checkpoint writers that died mid-write (not this process's)."""
    own = f".{os.getpid()}.tmp"
    for name in (CHECKPOINT_NAME, PREVIOUS_NAME):
        for path in Path(directory).glob(f".{name}.*.tmp"):
            if not path.name.endswith(own):
                path.unlink(missing_ok=True)


def checksum(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) of a checkpoint's entries but ``checksum``: names, dtypes, shapes, bytes.

    Examples
    --------
    >>> len(checksum({"a": np.arange(3)}))
    64
    """
    digest = hashlib.sha256()
    for name in sorted(k for k in arrays if k != "checksum"):
        value = np.ascontiguousarray(arrays[name])
        digest.update(f"{name}|{value.dtype.str}|{value.shape}|".encode())
        digest.update(value.tobytes())
    return digest.hexdigest()


class DamagedCheckpoint(ConfigError):
    """A checkpoint file that cannot be read or fails its checksum."""


#: how a file of another kind begins: its first bytes -> what it is
_OTHER_KINDS = {b"\x93NUMPY": "a single numpy array (.npy)", b"\x89HDF": "an HDF5 file"}


def _not_a_checkpoint(path: Path) -> str | None:
    """Why ``path`` is no checkpoint at all (its first bytes are not a zip archive's), or None."""
    try:
        with open(path, "rb") as handle:
            start = handle.read(512)
    except OSError:
        return None  # reported by the reader below with its cause
    if start.startswith(b"PK"):
        return None
    if not start:
        found = "an empty file"
    else:
        found = next((kind for magic, kind in _OTHER_KINDS.items() if start.startswith(magic)), "")
        if not found:
            try:
                start.decode("utf-8")
                found = "a text file"
            except UnicodeDecodeError:
                found = "a file of another kind"
    return (
        f"not a loopdem checkpoint ({path}): expected the .npz archive (a zip file) that "
        f"loopdem writes as checkpoint.npz, found {found}"
    )


def _read_file(path: Path) -> Checkpoint:
    """Read and verify one checkpoint file; raise :class:`DamagedCheckpoint` naming the damage."""
    other = _not_a_checkpoint(path)
    if other is not None:
        raise DamagedCheckpoint(other)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except _DAMAGE as error:
        raise DamagedCheckpoint(f"{path}: unreadable ({type(error).__name__}: {error})") from None
    if "header" not in arrays:
        raise DamagedCheckpoint(
            f"not a loopdem checkpoint ({path}): a .npz archive without the header entry "
            "every loopdem checkpoint holds"
        )
    try:
        header = json.loads(str(arrays["header"]))
    except _DAMAGE as error:
        raise DamagedCheckpoint(f"{path}: unreadable ({type(error).__name__}: {error})") from None
    stored = arrays.pop("checksum", None)
    if stored is not None and str(stored) != checksum(arrays):
        raise DamagedCheckpoint(f"{path}: its checksum does not match its contents")
    arrays.pop("header")
    if (
        not isinstance(header, dict)
        or header.get("format") != FORMAT
        or header.get("version") != FORMAT_VERSION
    ):
        raise DamagedCheckpoint(f"{path} is not a loopdem checkpoint of version {FORMAT_VERSION}")
    return Checkpoint(arrays, header, path)


def find_checkpoint(directory: str | Path) -> Checkpoint | None:
    """The latest intact checkpoint of a run folder, or None when it has none.

    ``checkpoint.npz`` is read first; if it is damaged, a warning names the
    damage and ``checkpoint.prev.npz`` is read instead.

    Parameters
    ----------
    directory : str or Path
        The run folder.

    Returns
    -------
    Checkpoint or None
        None when the folder holds neither file.

    Raises
    ------
    ConfigError
        When every checkpoint the folder holds is damaged (naming each file).
    """
    directory = Path(directory)
    candidates = [directory / CHECKPOINT_NAME, directory / PREVIOUS_NAME]
    present = [p for p in candidates if p.exists()]
    problems: list[str] = []
    for path in present:
        try:
            checkpoint = _read_file(path)
        except DamagedCheckpoint as error:
            problems.append(str(error))
            continue
        if problems:
            warnings.warn(
                f"{problems[0]}; continuing from the previous checkpoint {path.name} "
                f"(strain {checkpoint.strain:.6g})",
                LoopdemWarning,
                stacklevel=2,
            )
        return checkpoint
    if problems:
        raise ConfigError(
            "every checkpoint in the run folder is damaged: "
            + "; ".join(problems)
            + ". Start the run again (loopdem run SCENE --out DIR --overwrite)"
        )
    return None


def read_checkpoint(path: str | Path) -> Checkpoint:
    """A checkpoint file, or the latest intact one of a run folder (:func:`find_checkpoint`)."""
    path = Path(path)
    if path.is_dir():
        found = find_checkpoint(path)
        if found is None:
            raise ConfigError(
                f"no checkpoint in {str(path)!r}: the run stopped before its first checkpoint"
            )
        return found
    if not path.is_file():
        raise ConfigError(f"no checkpoint at {str(path)!r}")
    return _read_file(path)


#: the keys in which a run may continue from a checkpoint of another scene: its end
END_KEYS = ("run.strain",)


def checkpointed_scene(
    checkpoint: Checkpoint, overrides: dict[str, Any] | None = None
) -> SceneConfig:
    """The resolved scene a checkpoint was written by (its header's ``scene``).

    ``overrides`` are dotted keys to replace, as :func:`framework.config.load_scene`'s.
    """
    data, source = yaml.safe_load(checkpoint.header["scene"]), str(checkpoint.path)
    return parse_scene(data, source, apply_overrides(data, source, overrides))


def scene_differences(
    scene: SceneConfig, checkpoint: Checkpoint, ignore: tuple[str, ...] = END_KEYS
) -> list[str]:
    """The dotted keys in which ``scene`` differs from the checkpoint's, ``ignore`` aside.

    Both scenes are compared by their identity (:func:`framework.config.scene_identity`).

    Parameters
    ----------
    scene : SceneConfig
        The scene to continue with.
    checkpoint : Checkpoint
        The checkpoint to continue from.
    ignore : tuple of str
        Keys that may differ (by default the end strain).

    Returns
    -------
    list of str
        Sorted keys, e.g. ``["control.stress", "seed"]`` (empty: the same run).
    """
    return differing_keys(checkpointed_scene(checkpoint), scene, ignore)


def differing_keys(
    old: SceneConfig, new: SceneConfig, ignore: tuple[str, ...] = END_KEYS
) -> list[str]:
    """The dotted keys in which two scenes' identities differ, ``ignore`` aside (sorted).

    Examples
    --------
    >>> from framework.config import parse_scene
    >>> scene = parse_scene({"name": "a", "particles": {"n": 10, "area_fraction": 0.7},
    ...                      "control": {"type": "stress", "stress": 1.0},
    ...                      "models": [{"type": "stokes_drag"}], "run": {"strain": 1.0}})
    >>> later = scene.model_copy(update={"name": "b", "seed": 3})
    >>> differing_keys(scene, later), differing_keys(scene, later, ignore=("name",))
    (['name', 'seed'], ['seed'])
    """
    found = _differing(scene_identity(old), scene_identity(new), "")
    return sorted(k for k in found if k not in ignore)


def _differing(old: Any, new: Any, prefix: str) -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        found: list[str] = []
        for key in sorted(set(old) | set(new)):
            path = f"{prefix}.{key}" if prefix else str(key)
            found += _differing(old.get(key, _MISSING), new.get(key, _MISSING), path)
        return found
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        found = []
        for k, (a, b) in enumerate(zip(old, new, strict=True)):
            found += _differing(a, b, f"{prefix}.{k}")
        return found
    return [] if old == new else [prefix]


_MISSING = object()


def restore(
    sim: Simulation,
    checkpoint: Checkpoint,
    new_end: bool = False,
    ignore: tuple[str, ...] = END_KEYS,
) -> None:
    """Load a checkpoint into a simulation built from the same scene.

    Raises :class:`~framework.errors.ConfigError` when the scene differs from the
    checkpoint's (its hash) or the observers do not match. With ``new_end`` the scene
    may differ in its end strain (``run.strain``, a run extended to a later end) and
    the other keys of ``ignore`` (a sweep point's ``name``, its id), in nothing else:
    the error names the keys that differ.
    """
    if sim.scene is not None:
        expected = checkpoint.header["scene_hash"]
        if new_end:
            changed = scene_differences(sim.scene, checkpoint, ignore)
            if changed:
                raise ConfigError(
                    f"the scene differs from the one checkpointed in {checkpoint.path} in "
                    f"{', '.join(changed)}, not only in its end strain (run.strain): a run "
                    "can be extended, not changed; start a new run for another scene"
                )
        elif checkpoint_hash(sim.scene) != expected:
            raise ConfigError(
                f"the scene differs from the one checkpointed in {checkpoint.path}; resume "
                "with the run folder's scene.resolved.yaml"
            )
    saved = checkpoint.header["observers"]
    classes = [RENAMED_OBSERVERS.get(s["class"], s["class"]) for s in saved]
    if classes != [type(o).__name__ for o in sim.observers]:
        raise ConfigError(
            f"the observers differ from those checkpointed in {checkpoint.path}: {classes}"
        )
    sim.load_state_dict(checkpoint.arrays)
    sim.cpu_seconds_before = float(checkpoint.header.get("cpu_seconds", 0.0))
    # (a header with the seconds but not the steps counted every step before it)
    recorded = checkpoint.header["step"] if "cpu_seconds" in checkpoint.header else 0
    sim.cpu_steps_before = int(checkpoint.header.get("cpu_steps", recorded))
    for observer, entry in zip(sim.observers, saved, strict=True):
        observer.load_state_dict(entry["state"])
