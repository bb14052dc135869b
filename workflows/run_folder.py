"""One writer per run folder: the folder lock and the manifest of the files a run wrote.

:class:`RunLock` is an exclusive lock on a run folder (``.loopdem.lock``, held
with ``flock`` for as long as the run lives; the file names the holder: host,
PID, start time and command). A second writer is refused with an error naming
the holder. The kernel drops the lock when its process dies however it dies,
so a lock file left by a killed run is stale: the next writer takes it over and
warns, naming the dead holder. On a file system without ``flock`` the holder's
PID is checked instead (on the same host). ``loopdem run``, ``--resume`` and
every sweep point hold it.

:class:`RunManifest` (``manifest.json``) lists the files a run wrote into its
folder (its own and its resumes'): the resolved scene, the files its built-in
observers name, and anything new in the folder at each checkpoint and at the
end. ``--overwrite`` removes exactly those files and leaves everything else;
the summary of a run lists them.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import sys
import time
import warnings
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path
from typing import Any

from framework.config import SceneConfig
from framework.errors import ConfigError, LoopdemWarning

LOCK_NAME = ".loopdem.lock"
MANIFEST_NAME = "manifest.json"
#: bookkeeping files of the folder itself (never listed as a run's output)
FOLDER_FILES = frozenset({LOCK_NAME, MANIFEST_NAME, f".{MANIFEST_NAME}.tmp"})


def describe_holder(info: dict[str, Any]) -> str:
    """``PID 123 on host x (since 2024-01-01T10:00:00, loopdem run ...)``."""
    command = f", {info['command']}" if info.get("command") else ""
    return (
        f"PID {info.get('pid', '?')} on host {info.get('host', '?')} "
        f"(since {info.get('started', '?')}{command})"
    )


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _read_info(descriptor: int) -> dict[str, Any]:
    os.lseek(descriptor, 0, os.SEEK_SET)
    raw = os.read(descriptor, 65536)
    try:
        info = json.loads(raw.decode()) if raw.strip() else {}
    except (UnicodeDecodeError, ValueError):
        return {"pid": "?", "host": "?", "started": "unknown (unreadable lock file)"}
    return info if isinstance(info, dict) else {}


class RunLock:
    """An exclusive lock on a run folder (module docstring); a context manager.

    Parameters
    ----------
    folder : str or Path
        The run folder (it must exist when the lock is acquired).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder, RunLock(folder) as lock:
    ...     lock.held
    True
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self._descriptor: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._descriptor is not None

    def acquire(self) -> None:
        """Take the lock; take over a stale one with a warning.

        Raises
        ------
        ConfigError
            When another live process holds it (the message names it).
        """
        while True:
            descriptor = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                locked = self._flock(descriptor)
                if not locked:
                    holder = _read_info(descriptor)
                    raise ConfigError(
                        f"run folder {str(self.folder)!r} is being written by "
                        f"{describe_holder(holder)}; wait for that run to end, stop it, or "
                        "choose another --out"
                    )
                try:
                    current = os.stat(self.path)
                except FileNotFoundError:
                    current = None
                opened = os.fstat(descriptor)
                if current is None or (current.st_ino, current.st_dev) != (
                    opened.st_ino,
                    opened.st_dev,
                ):
                    os.close(descriptor)  # the holder removed the file meanwhile: retry
                    continue
            except BaseException:
                os.close(descriptor)
                raise
            break
        previous = _read_info(descriptor)
        if previous:
            warnings.warn(
                f"{self.folder}: took over the lock left by {describe_holder(previous)}, which "
                "is no longer running",
                LoopdemWarning,
                stacklevel=2,
            )
        info = {
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "command": " ".join(["loopdem", *sys.argv[1:]])[:300],
        }
        os.ftruncate(descriptor, 0)
        os.lseek(descriptor, 0, os.SEEK_SET)
        os.write(descriptor, (json.dumps(info) + "\n").encode())
        os.fsync(descriptor)
        self._descriptor = descriptor

    def _flock(self, descriptor: int) -> bool:
        """Lock the open file; False when another process holds it."""
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            return False
        except OSError as error:
            if error.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS):
                raise
        # no flock on this file system: a holder on this host must be dead to be replaced
        holder = _read_info(descriptor)
        same_host = holder.get("host") == socket.gethostname()
        pid = holder.get("pid")
        return not (same_host and isinstance(pid, int) and pid != os.getpid() and _pid_alive(pid))

    def release(self) -> None:
        """Remove the lock file and drop the lock (a no-op when not held)."""
        if self._descriptor is None:
            return
        descriptor, self._descriptor = self._descriptor, None
        try:
            opened = os.fstat(descriptor)
            current = os.stat(self.path)
            if (current.st_ino, current.st_dev) == (opened.st_ino, opened.st_dev):
                os.unlink(self.path)  # before unlocking: a waiting writer then retries
        except OSError:
            pass
        finally:
            os.close(descriptor)

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def live_holder(folder: str | Path) -> dict[str, Any] | None:
    """Who holds the lock of ``folder`` now, or None (free, stale or no lock file)."""
    path = Path(folder) / LOCK_NAME
    try:
        descriptor = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _read_info(descriptor)
        except OSError:
            return None
        return None
    finally:
        os.close(descriptor)


class RunManifest:
    """The files a run wrote into its folder (module docstring).

    Parameters
    ----------
    folder : str or Path
        The run folder.
    files : iterable of str
        File names (relative to the folder) already listed.
    """

    def __init__(
        self, folder: str | Path, files: Iterable[str] = (), provenance: dict | None = None
    ) -> None:
        self.folder = Path(folder)
        self.files: list[str] = sorted(set(files) - FOLDER_FILES)
        #: what wrote the files (:func:`run_provenance`), saved as ``run``
        self.provenance = provenance
        self._before: set[str] = set()

    @property
    def path(self) -> Path:
        """``folder/manifest.json``."""
        return self.folder / MANIFEST_NAME

    @classmethod
    def load(cls, folder: str | Path) -> RunManifest | None:
        """The folder's manifest, or None when it has none (or an unreadable one)."""
        path = Path(folder) / MANIFEST_NAME
        try:
            data = json.loads(path.read_text())
            files = data["files"]
        except (OSError, ValueError, KeyError, TypeError):
            return None
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            return None
        provenance = data.get("run")
        return cls(folder, files, provenance if isinstance(provenance, dict) else None)

    def _listing(self) -> set[str]:
        return {p.name for p in self.folder.iterdir()} - FOLDER_FILES

    def start(self, expected: Iterable[str]) -> None:
        """Note the folder's contents now (not this run's) and list ``expected`` files."""
        self._before = self._listing() - set(self.files)
        self.add(expected)

    def add(self, names: Iterable[str]) -> None:
        """List more files and save the manifest atomically."""
        self.files = sorted((set(self.files) | set(names)) - FOLDER_FILES)
        temporary = self.folder / f".{MANIFEST_NAME}.tmp"
        record: dict[str, Any] = {"format": "loopdem.manifest", "files": self.files}
        if self.provenance is not None:
            record["run"] = self.provenance
        temporary.write_text(json.dumps(record, indent=1) + "\n")
        os.replace(temporary, self.path)

    def update(self) -> None:
        """List every file that appeared in the folder since :meth:`start`."""
        self.add(self._listing() - self._before)

    def existing(self) -> list[str]:
        """The listed files that exist, sorted."""
        return [name for name in self.files if (self.folder / name).exists()]

    def remove_files(self) -> list[str]:
        """Delete the listed files and the manifest; return the names deleted."""
        removed = []
        for name in self.files:
            target = self.folder / name
            if target.is_file() or target.is_symlink():
                target.unlink()
                removed.append(name)
        self.path.unlink(missing_ok=True)
        self.files = []
        return removed


def loopdem_version() -> str:
    """The installed project's version ("unknown" when it runs from an uninstalled tree)."""
    try:
        return metadata.version("loopdem")
    except metadata.PackageNotFoundError:
        return "unknown"


def run_provenance(scene: SceneConfig) -> dict[str, Any]:
    """What no table or figure may mix unnoticed: the project version and the integrator.

    Recorded in every run's manifest (``run``) and, flattened as ``loopdem_version`` and
    ``integrator.<key>``, in every sweep row.

    Parameters
    ----------
    scene : SceneConfig
        The run's scene.

    Returns
    -------
    dict
        ``loopdem_version`` and ``integrator`` (the resolved integrator settings).
    """
    return {
        "loopdem_version": loopdem_version(),
        "integrator": scene.integrator.model_dump(mode="json"),
    }
