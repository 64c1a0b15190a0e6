"""Atomic file writes: write to a temporary file in the target's folder, then
``os.replace`` it onto the target.

A reader (ParaView, a restart) therefore sees either the old file or the
complete new one, never a torn file, even when the run is killed mid-write.
The temporary file lives in the same folder because ``os.replace`` is only
atomic within one file system. Its name starts with a dot and ends in
``.tmp`` so that it is hidden and never matches a ``*.vtu`` series glob.

Every file written here gets the mode a plain ``open(path, "w")`` would
give, ``0o666 & ~umask`` (:data:`file_mode`), whatever the writer that
filled the temporary file used (``tempfile.mkstemp`` makes 0600 files): on
a shared cluster a colleague in the group reads the outputs when the umask
says so.

Usage::

    with atomic_path("out/p_000010.vtu") as tmp:
        writer.SetFileName(str(tmp)); writer.Write()

    with atomic_open("out/p.pvd", "w") as f:
        f.write(text)
"""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

TEMP_SUFFIX = ".tmp"


def current_umask() -> int:
    """The process umask (e.g. 0o022), read without changing it where the
    system says it (Linux ``/proc/self/status``), else by setting it back."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Permission bits of a new output file: ``0o666 & ~umask``."""
    return 0o666 & ~current_umask()


def temp_name_for(target) -> Path:
    """A fresh temporary path next to ``target`` (hidden, unique per call)."""
    target = Path(target)
    token = f"{os.getpid()}-{secrets.token_hex(4)}"
    return target.with_name(f".{target.name}.{token}{TEMP_SUFFIX}")


@contextlib.contextmanager
def atomic_path(target, fsync: bool = False):
    """Yield a temporary ``Path`` to write; on success move it onto ``target``.

    The folder of ``target`` is created if missing. If the body raises, or
    leaves no file at the temporary path, the temporary file is removed and
    ``target`` is left untouched (the exception propagates). With ``fsync``
    the data is flushed to disk before the rename (slower; for restarts).
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_name_for(target)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"nothing was written to the temporary file for {target}")
        os.chmod(tmp, file_mode())
        if fsync:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


@contextlib.contextmanager
def atomic_open(target, mode: str = "w", fsync: bool = False, **kwargs):
    """Like ``open(target, mode)`` but atomic: yields a file object on a
    temporary file that replaces ``target`` when the block exits normally.

    ``mode`` must be a write mode (``"w"``, ``"wb"``, ``"x"`` is not
    supported); ``kwargs`` go to ``open`` (``encoding``, ``newline``...).
    """
    if not mode.startswith("w"):
        raise ValueError(f"atomic_open writes whole files; mode must start with 'w', got {mode!r}")
    if "b" not in mode:
        kwargs.setdefault("encoding", "utf-8")
    with atomic_path(target, fsync=False) as tmp:
        with open(tmp, mode, **kwargs) as f:
            yield f
            if fsync:
                f.flush()
                os.fsync(f.fileno())
