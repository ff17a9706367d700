"""Write a file completely or not at all."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile

from gcodetraj.errors import GcodetrajError, SourceSpot


@contextlib.contextmanager
def atomic_write(path, mode: str = "w"):
    """Yield a file object; on success it replaces ``path`` in one step, on error nothing is left.

    The temporary file lives in the target folder, so ``os.replace`` never crosses file
    systems. ``-`` means standard output (text or binary buffer), written directly.
    """
    if str(path) == "-":
        yield sys.stdout.buffer if "b" in mode else sys.stdout
        return
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(path)}.", suffix=".tmp")
    except OSError as e:
        raise GcodetrajError(f"cannot write here: {e.strerror}", SourceSpot(path)) from None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        text = {} if "b" in mode else {"encoding": "utf-8", "newline": "\n"}
        with os.fdopen(fd, mode, **text) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    dir_fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(dir_fd)  # make the rename itself durable
    finally:
        os.close(dir_fd)
