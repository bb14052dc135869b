"""One writer per run folder: the folder lock and the manifest of the files a run wrote.

:class:`RunLock` is an exclusive lock on a run folder, or a sweep's output folder
(``.loopdem.lock``, held with ``flock`` for as long as the run or sweep lives; the
file names the holder: host, PID, start time and command). A second writer is
refused at once with an error naming the holder. The kernel drops the lock when its
process dies however it dies, so a lock file left by a killed run on this host is
stale: the next writer takes it over and warns, naming the dead holder. A lock file
left by a process on another host is not taken over (this host cannot see whether
it still runs: the file systems that share a folder between hosts do not all pass
``flock`` on) unless the command is given ``--break-lock``. On a file system without
``flock`` the holder's PID is checked instead (on the same host). ``loopdem run``,
``--resume``, ``loopdem sweep`` (its ``--out``) and every sweep point hold it. A start
that fails (the lock file cannot be written) leaves no lock file.

:class:`RunManifest` (``manifest.json``) lists the files a run wrote into its
folder (its own and its resumes'): the resolved scene, the files its built-in
observers name, and anything new in the folder at each checkpoint and at the
end. Its ``files`` are the ones that exist when it is saved; the files a running
run may still write are under ``expected``. ``--overwrite`` removes exactly those
files and leaves everything else; the summary of a run lists them.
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

from framework.atomic_files import atomic_write_text, write_failure
from framework.config import SceneConfig
from framework.errors import ConfigError, LoopdemWarning

LOCK_NAME = ".loopdem.lock"
MANIFEST_NAME = "manifest.json"
#: bookkeeping files of the folder itself (never listed as a run's output)
FOLDER_FILES = frozenset({LOCK_NAME, MANIFEST_NAME})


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
    """An exclusive lock on a run or sweep folder (module docstring); a context manager.

    Parameters
    ----------
    folder : str or Path
        The folder (it must exist when the lock is acquired).
    kind : str
        What the folder is, for the messages: ``"run"`` or ``"sweep"``.
    break_lock : bool
        Take over a lock left on another host too (``--break-lock``), whose holder
        this host cannot see to be gone.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder, RunLock(folder) as lock:
    ...     lock.held
    True
    """

    def __init__(self, folder: str | Path, kind: str = "run", break_lock: bool = False) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.kind = kind
        self.break_lock = break_lock
        self._descriptor: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._descriptor is not None

    def acquire(self) -> None:
        """Take the lock; take over a stale one with a warning.

        A lock file that names a process of this host the kernel no longer sees
        holding it is stale. One that names another host is taken over only with
        ``break_lock``: its holder may be alive where this host cannot see it.

        Raises
        ------
        ConfigError
            When another live process holds it, or a process on another host left it
            (the message names the holder, and ``--break-lock`` for the latter).
        WriteError
            When the lock file cannot be written (no lock file is left behind).
        """
        while True:
            descriptor = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            locked = False
            try:
                locked = self._flock(descriptor)
                if not locked:
                    raise ConfigError(
                        f"{self.kind} folder {str(self.folder)!r} is being written by "
                        f"{describe_holder(_holder_info(descriptor))}; wait for that "
                        f"{self.kind} to end, stop it, or choose another --out"
                    )
                if not _same_file(descriptor, self.path):
                    os.close(descriptor)  # the holder removed the file meanwhile: retry
                    continue
                previous = _read_info(descriptor)
                self._check_foreign(previous)
                self._write_info(descriptor)
            except BaseException:
                if locked:  # a failed start leaves no empty lock file
                    _drop_empty(descriptor, self.path)
                else:
                    os.close(descriptor)
                raise
            break
        if previous:
            elsewhere = previous.get("host") != socket.gethostname()
            warnings.warn(
                f"{self.folder}: took over the lock left by {describe_holder(previous)}, "
                + ("as --break-lock asked" if elsewhere else "which is no longer running"),
                LoopdemWarning,
                stacklevel=2,
            )
        self._descriptor = descriptor

    def _check_foreign(self, previous: dict[str, Any]) -> None:
        """Refuse a lock left on another host unless ``break_lock``."""
        host = previous.get("host")
        if self.break_lock or not previous or host in (None, "?", socket.gethostname()):
            return
        raise ConfigError(
            f"{self.kind} folder {str(self.folder)!r} holds the lock of "
            f"{describe_holder(previous)}, on another host, where this one cannot see whether "
            f"it still runs; if that {self.kind} is no longer running, take the folder over "
            "by giving the same command with --break-lock"
        )

    def _write_info(self, descriptor: int) -> None:
        """Name this process in the lock file (a failed write raises :class:`WriteError`)."""
        info = {
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "command": " ".join(["loopdem", *sys.argv[1:]])[:300],
        }
        try:
            os.ftruncate(descriptor, 0)
            os.lseek(descriptor, 0, os.SEEK_SET)
            os.write(descriptor, (json.dumps(info) + "\n").encode())
            os.fsync(descriptor)
        except OSError as error:
            if error.filename is None:
                error.filename = str(self.path)
            raise write_failure(self.folder, error) from error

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
            if _same_file(descriptor, self.path):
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


def _same_file(descriptor: int, path: Path) -> bool:
    """Whether ``path`` is still the file open as ``descriptor``."""
    try:
        current = os.stat(path)
    except FileNotFoundError:
        return False
    opened = os.fstat(descriptor)
    return (current.st_ino, current.st_dev) == (opened.st_ino, opened.st_dev)


def _drop_empty(descriptor: int, path: Path) -> None:
    """Close a lock taken but not kept; remove its file when it names nobody (a failed start)."""
    try:
        if os.fstat(descriptor).st_size == 0 and _same_file(descriptor, path):
            os.unlink(path)
    except OSError:
        pass
    finally:
        os.close(descriptor)


def _holder_info(descriptor: int, patience: float = 2.0) -> dict[str, Any]:
    """The holder's record; waits up to ``patience`` s for a holder that is writing it."""
    deadline = time.monotonic() + patience
    info = _read_info(descriptor)
    while not info and time.monotonic() < deadline:
        time.sleep(0.02)  # between its flock and its write
        info = _read_info(descriptor)
    return info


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
            files = data["files"] + data.get("expected", [])
        except (OSError, ValueError, KeyError, TypeError):
            return None
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            return None
        provenance = data.get("run")
        return cls(folder, files, provenance if isinstance(provenance, dict) else None)

    def _listing(self) -> set[str]:
        names = {p.name for p in self.folder.iterdir()} - FOLDER_FILES
        return {n for n in names if not (n.startswith(".") and n.endswith(".tmp"))}

    def start(self, expected: Iterable[str]) -> None:
        """Note the folder's contents now (not this run's) and list ``expected`` files."""
        self._before = self._listing() - set(self.files)
        self.add(expected)

    def add(self, names: Iterable[str]) -> None:
        """List more files and save the manifest atomically.

        The saved ``files`` are those that exist; the others are ``expected``.
        """
        self.files = sorted((set(self.files) | set(names)) - FOLDER_FILES)
        existing = self.existing()
        record: dict[str, Any] = {
            "format": "loopdem.manifest",
            "files": existing,
            "expected": [name for name in self.files if name not in existing],
        }
        if self.provenance is not None:
            record["run"] = self.provenance
        atomic_write_text(self.path, json.dumps(record, indent=1) + "\n")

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
