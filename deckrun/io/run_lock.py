"""One run per output folder: the lock file ``OUTDIR/deckrun.lock``.

Two runs writing into one folder interleave their thermo.csv rows, replace
each other's dumps and delete each other's checkpoints. ``deckrun DECK``
therefore takes the folder's lock before it writes anything there and
gives it back when it ends (normally, on an error, on Ctrl-C / SIGTERM);
a second run into a locked folder stops at once with a message naming the
run that holds it (:class:`OutputFolderLocked`, exit status 2).

The lock file is created with ``O_CREAT | O_EXCL`` (it appears only if no
other exists, so two runs starting together cannot both get it) and holds
one JSON object: ``pid``, ``host``, ``started`` (UTC, ISO 8601),
``command`` (the command line, a list of words), ``cwd``, and where the
system says them (Linux) ``boot_id`` and ``process_start`` (the process's
start time in clock ticks since boot), which tell a live holder from an
unrelated process that got the same pid later.

A lock whose process is gone (a run killed with SIGKILL, a node that lost
power and came back) is *stale*: the next run takes it over and says so
(:func:`acquire`'s ``note``). Whether the holder is alive is checked with
``os.kill(pid, 0)`` on the same host; a zombie (exited, not yet reaped by
its parent) counts as gone. A lock held on another host cannot be checked
from here: it counts as held, and the message says which file to delete
once that run is known to be gone.
"""

from __future__ import annotations

import datetime as _dt
import errno
import json
import os
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from deckrun.errors import EXIT_DECK_ERROR, DeckrunError
from deckrun.io.run_layout import LOCK_FILE

#: how long (s) a reader waits for a lock file that another run has just
#: created to get its content, before it counts as damaged (and stale)
WRITE_GRACE_S = 2.0


class OutputFolderLocked(DeckrunError):
    """The output folder is in use by another run (``holder``: its lock record)."""

    exit_status = EXIT_DECK_ERROR

    def __init__(self, message: str, holder: dict, path: Path):
        super().__init__(message)
        self.holder = holder
        self.path = path


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def _boot_id() -> str | None:
    try:
        with open("/proc/sys/kernel/random/boot_id", encoding="ascii") as handle:
            return handle.read().strip() or None
    except OSError:
        return None


def _proc_stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/PID/stat`` after the command name (field 3,
    the state, first); None where there is no such file."""
    try:
        with open(f"/proc/{int(pid)}/stat", encoding="ascii", errors="replace") as handle:
            text = handle.read()
    except OSError:
        return None
    # the command name (field 2) is in parentheses and may hold spaces
    return text[text.rfind(")") + 2:].split()


def _process_start(pid: int) -> int | None:
    """Start time of process ``pid`` in clock ticks since boot (Linux), else None."""
    fields = _proc_stat(pid)
    try:
        return int(fields[19]) if fields is not None else None     # field 22 of stat
    except (IndexError, ValueError):
        return None


def lock_record(command=None) -> dict:
    """The lock record of this process (see the module doc)."""
    pid = os.getpid()
    return {"pid": pid, "host": socket.gethostname(), "started": _now(),
            "command": list(sys.argv if command is None else command), "cwd": os.getcwd(),
            "boot_id": _boot_id(), "process_start": _process_start(pid)}


def holder_alive(holder: dict) -> bool | None:
    """Whether the run of lock record ``holder`` is still running: True,
    False (gone), or None (held on another host: cannot be checked)."""
    if holder.get("host") != socket.gethostname():
        return None
    try:
        pid = int(holder["pid"])
    except (KeyError, TypeError, ValueError):
        return False
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass                        # alive, another user's
    except OSError:
        return False
    fields = _proc_stat(pid)
    if fields is not None and fields[:1] == ["Z"]:
        return False                # exited; its parent has not reaped it yet
    # the same pid after a reboot, or reused by another process later
    boot = holder.get("boot_id")
    if boot is not None and _boot_id() not in (None, boot):
        return False
    start = holder.get("process_start")
    now = _process_start(pid)
    if start is not None and now is not None and int(start) != now:
        return False
    return True


def read_lock(path) -> dict | None:
    """The lock record in ``path``; None when there is no lock file; ``{}``
    when it is empty or not a lock record (damaged, or just created and not
    yet written: see :data:`WRITE_GRACE_S`)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError):
        return {}
    try:
        data = json.loads(text)
    except ValueError:
        return {}
    return data if isinstance(data, dict) and "pid" in data else {}


def describe_holder(holder: dict) -> str:
    """``pid 123 on host h (started ..., command: deckrun in.x -o out)``."""
    command = holder.get("command")
    if isinstance(command, list):
        command = " ".join(str(c) for c in command)
    return (f"pid {holder.get('pid', '?')} on host {holder.get('host', '?')} (started "
            f"{holder.get('started', '?')}, command: {command or '?'})")


@dataclass
class RunLock:
    """The lock this process holds on one output folder (see :func:`acquire`)."""

    path: Path
    record: dict
    #: the stale lock record it replaced (None: the folder was free)
    took_over: dict | None = None
    released: bool = field(default=False, repr=False)

    def release(self) -> None:
        """Delete the lock file if it is still this process's (idempotent)."""
        if self.released:
            return
        self.released = True
        current = read_lock(self.path)
        if current and current.get("pid") == self.record["pid"] and \
                current.get("started") == self.record["started"] and \
                current.get("host") == self.record["host"]:
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def _create(path: Path, record: dict) -> bool:
    """Create the lock file holding ``record``; False when one exists."""
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return False
    try:
        os.write(fd, (json.dumps(record, indent=1) + "\n").encode("utf-8"))
        os.fsync(fd)
    except BaseException:
        os.close(fd)
        os.unlink(path)
        raise
    os.close(fd)
    return True


def _read_settled(path: Path) -> dict | None:
    """The lock record in ``path``, waiting up to :data:`WRITE_GRACE_S` for
    a lock file that was just created to get its content."""
    deadline = time.monotonic() + WRITE_GRACE_S
    while True:
        holder = read_lock(path)
        if holder != {}:
            return holder
        try:
            age = time.time() - path.stat().st_mtime
        except FileNotFoundError:
            return None
        if age > WRITE_GRACE_S or time.monotonic() > deadline:
            return {}
        time.sleep(0.05)


def _remove_stale(path: Path, stale: dict) -> None:
    """Remove the lock file if it still holds ``stale``: it is moved aside
    first (atomic), then checked, so that a lock another run has taken in
    the meantime is put back, not deleted."""
    aside = path.with_name(f".{path.name}.{os.getpid()}.stale")
    try:
        os.rename(path, aside)
    except FileNotFoundError:
        return                      # another run removed it first
    moved = read_lock(aside)
    if moved == stale or not moved:
        os.unlink(aside)
        return
    # a live lock, created after ours was read: give it back
    try:
        os.link(aside, path)
    except OSError as err:
        if err.errno != errno.EEXIST:
            raise
    os.unlink(aside)


def acquire(outdir, command=None, note=None) -> RunLock:
    """Take the lock of output folder ``outdir`` (which must exist) for this
    process, with ``command`` (default ``sys.argv``) in its record.

    Raises :class:`OutputFolderLocked` when a live run holds it (or one on
    another host). A stale lock is taken over; ``note(text)`` is told
    which run it was.
    """
    path = Path(outdir) / LOCK_FILE
    record = lock_record(command)
    took_over = None
    for _ in range(10):
        if _create(path, record):
            return RunLock(path, record, took_over)
        holder = _read_settled(path)
        if holder is None:
            continue                # released meanwhile: try again
        alive = holder_alive(holder) if holder else False
        if alive or alive is None:
            where = "" if alive else (f"; it runs on another host, so deckrun cannot tell "
                                      f"whether it is still running: delete {path} once it "
                                      f"is known to be gone")
            raise OutputFolderLocked(
                f"output folder '{outdir}' is in use by another run: {describe_holder(holder)}"
                f"{where}; wait for it to end, stop it, or give another output folder (-o)",
                holder, path)
        if note is not None:
            what = describe_holder(holder) if holder else "its lock file was unreadable"
            note(f"taking over the lock of '{outdir}' from a run that is gone: {what}")
        _remove_stale(path, holder)
        took_over = holder
    raise OutputFolderLocked(f"output folder '{outdir}': could not take its lock {path} "
                             f"(other runs keep taking it)", {}, path)


__all__ = ["OutputFolderLocked", "RunLock", "acquire", "describe_holder", "holder_alive",
           "lock_record", "read_lock"]
