"""Files written whole or not at all, and what a failed write means in words.

:func:`atomic_write` writes to a temporary file beside the target, flushes and
fsyncs it, then renames it over the target (an atomic replace on POSIX). When the
write fails (a full disk, a read-only file system, a quota), the temporary file is
removed and the target is left as it was, so a folder never keeps a ``.tmp`` file
of a failed write. :func:`write_failure` turns the :class:`OSError` into a
:class:`~framework.errors.WriteError` naming the folder, the file and the cause.
"""

from __future__ import annotations

import errno
import os
from collections.abc import Callable
from pathlib import Path
from typing import IO

from framework.errors import WriteError

#: the causes of a failed write that a user can act on: errno -> (in words, the fix)
WRITE_CAUSES = {
    errno.ENOSPC: ("no space left on the device", "free some space"),
    errno.EDQUOT: ("the disk quota is exceeded", "free some space or raise the quota"),
    errno.EROFS: ("the file system is read-only", "make it writable"),
    errno.EACCES: ("permission denied", "make the folder writable"),
    errno.EPERM: ("permission denied", "make the folder writable"),
    errno.EIO: ("an input/output error of the device", "check the disk"),
}


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], object]) -> Path:
    """Write ``path`` through a temporary file: whole or not at all.

    Parameters
    ----------
    path : str or Path
        The file to write.
    write : callable
        Writes the contents into the open binary file it is given.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        The write's own error, after the temporary file was removed.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     atomic_write(Path(folder) / "a.txt", lambda f: f.write(b"x")).read_text()
    'x'
    """
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(temporary, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_write`)."""
    return atomic_write(path, lambda handle: handle.write(text.encode()))


def write_failure(folder: str | Path, error: OSError) -> WriteError:
    """A :class:`WriteError` naming ``folder``, the file and the cause of ``error``.

    Examples
    --------
    >>> str(write_failure("runs/a", OSError(errno.ENOSPC, "No space", "runs/a/x.npz")))
    'cannot write into runs/a: no space left on the device (ENOSPC, writing x.npz)'
    """
    code = error.errno
    cause, fix = WRITE_CAUSES.get(code or 0, (error.strerror or str(error), "fix the cause"))
    details = [errno.errorcode[code]] if code is not None and code in errno.errorcode else []
    if error.filename:
        details.append(f"writing {Path(str(error.filename)).name}")
    suffix = f" ({', '.join(details)})" if details else ""
    return WriteError(f"cannot write into {folder}: {cause}{suffix}", str(folder), code, fix)


def write_cause(error: BaseException) -> OSError | None:
    """The :class:`OSError` of a failed write in the chain of ``error``, or None."""
    seen: set[int] = set()
    cause: BaseException | None = error
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, OSError) and not isinstance(cause, FileNotFoundError):
            return cause
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return None
