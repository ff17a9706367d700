"""Write a file completely or not at all, and say before the work whether it can be written.

A regular file (or a path not there yet) is written to a temporary file in its folder and
renamed onto it only when the writer finished; a symbolic link is followed, so its target is
what gets replaced. A character device (``/dev/null``), a FIFO or ``-`` (standard output) is
written through, since a rename would replace the device itself. A directory is refused.
Write errors (a full disk) become a clean GcodetrajError naming the path; an error, Ctrl-C
or SIGTERM (turned into exit status 143 while a temporary file exists) leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import stat
import sys
import tempfile
import threading

from gcodetraj.errors import GcodetrajError, SourceSpot


def resolve(path) -> tuple[str, bool]:
    """(the path written, whether it is streamed through) for an output path; ``-`` streams."""
    path = os.fspath(path)
    if path == "-":
        return path, True
    real = os.path.realpath(path)
    try:
        mode = os.stat(real).st_mode
    except FileNotFoundError:
        return real, False
    except OSError as e:
        raise GcodetrajError(f"cannot write here: {e.strerror}", SourceSpot(path)) from None
    if stat.S_ISDIR(mode):
        raise GcodetrajError("is a directory; give a file name", SourceSpot(path))
    return real, stat.S_ISCHR(mode) or stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode)


def check_writable(path, needs_file: str | None = None) -> str:
    """Fail now, before any planning, if ``path`` cannot be written: a missing folder (never
    made silently, as for cp), a folder without write permission, a directory; with
    ``needs_file`` (the reason, e.g. "npz is a zip archive"), a stream is refused too.
    Returns the folder a regular file will be written in, or "" for a stream."""
    real, through = resolve(path)
    if through:
        if needs_file:
            raise GcodetrajError(f"{needs_file}: give -o FILE, not a stream or device", SourceSpot(os.fspath(path)))
        if real != "-" and not os.access(real, os.W_OK):
            raise GcodetrajError("cannot write here: permission denied", SourceSpot(os.fspath(path)))
        return ""
    folder = os.path.dirname(real)
    if not os.path.isdir(folder):
        raise GcodetrajError(f"the folder {folder} does not exist; make it first", SourceSpot(os.fspath(path)))
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".gcodetraj-probe.")
    except OSError as e:
        raise GcodetrajError(f"cannot write in the folder {folder}: {e.strerror}", SourceSpot(os.fspath(path))) from None
    os.close(fd)
    os.unlink(probe)
    return folder


@contextlib.contextmanager
def sigterm_exits():
    """While inside, SIGTERM raises SystemExit(143), so the cleanup below runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def write_errors(path):
    """An OSError while writing (ENOSPC, EIO, a closed reader of a FIFO) as a clean error."""
    try:
        yield
    except BrokenPipeError:
        raise
    except OSError as e:
        raise GcodetrajError(f"cannot write the file: {e.strerror or e}", SourceSpot(os.fspath(path))) from None


@contextlib.contextmanager
def atomic_write(path, mode: str = "w"):
    """Yield a file object; on success it replaces ``path`` in one step, on error nothing is left
    (module notes). A stream target is written through."""
    text = {} if "b" in mode else {"encoding": "utf-8", "newline": "\n"}
    real, through = resolve(path)
    if real == "-":
        out = sys.stdout.buffer if "b" in mode else sys.stdout
        yield out
        out.flush()
        return
    if through:
        with write_errors(path), open(real, mode, **text) as f:
            yield f
        return
    with temporary(path, real) as tmp, write_errors(path):
        with open(tmp, mode, **text) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, real)
        fsync_folder(os.path.dirname(real))


@contextlib.contextmanager
def temporary(path, real: str, folder: bool = False):
    """A temporary file (or folder) beside ``real``, removed unless renamed; SIGTERM exits cleanly."""
    where = os.path.dirname(real)
    with sigterm_exits():
        try:
            with _signals_held():  # an interrupt between the creation and the try below would leak it
                tmp = _create(where, os.path.basename(real), folder)
        except OSError as e:
            raise GcodetrajError(f"cannot write here: {e.strerror}", SourceSpot(os.fspath(path))) from None
        try:
            yield tmp
        finally:
            _remove(tmp, folder)


def _create(where: str, name: str, folder: bool) -> str:
    if folder:
        return tempfile.mkdtemp(dir=where, prefix=f".{name}.", suffix=".tmp")
    fd, tmp = tempfile.mkstemp(dir=where, prefix=f".{name}.", suffix=".tmp")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
    os.close(fd)
    return tmp


def _remove(tmp: str, folder: bool) -> None:
    """Remove ``tmp`` even when an interrupt lands inside the removal: after Ctrl-C the CLI raises
    it again every 0.1 s (cli/common.py), and a loaded machine can stall the unwinding that long.
    The interrupt is passed on once the file is gone."""
    interrupt = None
    while True:
        try:
            if folder:
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(tmp)
            break
        except (KeyboardInterrupt, SystemExit) as e:
            interrupt = e
    if interrupt is not None:
        raise interrupt


@contextlib.contextmanager
def _signals_held():
    """SIGINT, SIGTERM and SIGALRM wait (POSIX) until the block is done."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM, signal.SIGALRM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def fsync_folder(folder: str) -> None:
    """Make a rename in ``folder`` durable."""
    dir_fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
