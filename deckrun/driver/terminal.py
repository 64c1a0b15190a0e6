"""What a run shows on stderr while it steps.

* :class:`StatusLine` -- one line of status text (the progress bar, the
  state of ``prepare jam``) redrawn in place on a terminal. Each redraw is
  ``"\\r" + text`` padded with spaces to the length of the line it
  replaces, so that a shorter line leaves no characters of the longer one
  ("ETA 6:24" over "ETA 10:00" read "ETA 6:240"); it is cut to the
  terminal's width less one column, since ``"\\r"`` goes back to the start
  of the last row only and a wrapped line could not be redrawn. Spaces
  rather than the erase-line sequence ``ESC [ K``: every terminal,
  including a dumb one (an editor's shell), shows them right.
* :func:`clear_status` -- clears every status line drawn now; anything that
  writes to the terminal while a line is drawn calls it first. Within
  :func:`stepping`, Python warnings do so by themselves.
* The compile notice: within :func:`stepping`, the first time numba
  compiles a kernel (its cache holds no machine code for it: a fresh
  install, a new numba, an edited kernel source) the process says so, once
  (:data:`COMPILE_NOTICE`), before the minute of silence that follows.

On a stream that is no terminal (a log file, CI, a batch job:
``isatty()`` false) a status line draws nothing; its owner prints plain
lines at intervals instead (``deckrun.driver.outputs.Progress``: one every
5 % of the run).
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings

#: said once per process when numba first compiles a kernel (its cache is
#: cold). About a minute: 12 soft disks (particles create, prepare jam,
#: compress, run 30) took 79 s with an empty cache (NUMBA_CACHE_DIR a new
#: folder) and 6 s with the cache it left, on a shared 2-core machine; the
#: compilations start in the first step of ``prepare jam`` and of the soft run.
COMPILE_NOTICE = ("deckrun: compiling numba kernels (first run only: they are cached for "
                  "later runs; about a minute)...")

#: the status lines drawn now, in the order they were drawn
_SHOWN: list["StatusLine"] = []
#: whether this process has said COMPILE_NOTICE
_compile_noticed = False


def is_terminal(stream) -> bool:
    """Whether ``stream`` is an interactive terminal (False for a closed
    stream or one without ``isatty``)."""
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if isatty is not None else False
    except (ValueError, OSError):
        return False


def terminal_width(stream) -> int | None:
    """Columns of the terminal behind ``stream``; None when it has none
    (no file descriptor: the line is not cut)."""
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        return None


class StatusLine:
    """One line of status text on ``stream`` (default stderr), redrawn in
    place on a terminal and cleared before other output (module docstring).

    ``width``: the terminal's columns (default: asked from the stream's
    terminal; a line is cut to ``width - 1`` characters). On a stream that
    is no terminal, :meth:`draw` and :meth:`clear` write nothing."""

    def __init__(self, stream=None, width: int | None = None):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = is_terminal(self.stream)
        self.width = width if width is not None else (
            terminal_width(self.stream) if self.tty else None)
        self._drawn = ""          # the text on the terminal now ("": none)

    @property
    def shown(self) -> bool:
        """Whether the line is on the terminal now."""
        return bool(self._drawn)

    def draw(self, text: str) -> None:
        """Show ``text`` in place of the line drawn before (terminal only)."""
        if not self.tty:
            return
        if self.width is not None and self.width > 1:
            text = text[: self.width - 1]
        if text == self._drawn:
            return
        pad = " " * max(len(self._drawn) - len(text), 0)
        self.stream.write("\r" + text + pad)
        self.stream.flush()
        self._drawn = text
        if text and self not in _SHOWN:
            _SHOWN.append(self)
        elif not text and self in _SHOWN:
            _SHOWN.remove(self)

    def clear(self) -> None:
        """Blank the line and put the cursor at its start, ready for other
        output (nothing when no line is drawn)."""
        if self._drawn:
            self.stream.write("\r" + " " * len(self._drawn) + "\r")
            self.stream.flush()
            self._drawn = ""
        if self in _SHOWN:
            _SHOWN.remove(self)


def clear_status() -> None:
    """Clear every status line drawn now (call before writing to the terminal)."""
    for line in list(_SHOWN):
        line.clear()


def say_compiling(stream=None) -> bool:
    """Write COMPILE_NOTICE to ``stream`` (default stderr) unless this
    process has said it already; True when written."""
    global _compile_noticed
    if _compile_noticed:
        return False
    _compile_noticed = True
    clear_status()
    stream = stream if stream is not None else sys.stderr
    stream.write(COMPILE_NOTICE + "\n")
    stream.flush()
    return True


def _compile_listener(stream):
    """A numba event listener that says COMPILE_NOTICE when a compilation
    starts; None when this numba has no event API.

    numba raises the ``numba:compile`` event only when it compiles, never
    when it loads a kernel from its cache (``Dispatcher.compile``): the
    notice is said exactly when the cache is cold for a kernel the run
    calls, with none of the guessing of looking for the cache's files
    (their place moves with ``NUMBA_CACHE_DIR`` and with a read-only
    install, and a stale index file is there but useless) or of timing the
    first step (known only after the wait)."""
    try:
        from numba.core import event
    except ImportError:                     # pragma: no cover - numba < 0.53
        return None, None

    class CompileNotice(event.Listener):
        def on_start(self, ev):
            say_compiling(stream)

        def on_end(self, ev):
            pass

    return event, CompileNotice()


@contextlib.contextmanager
def stepping(stream=None):
    """While a run or ``prepare jam`` steps: Python warnings clear the
    status lines before they print, the first numba compilation of the
    process says COMPILE_NOTICE on ``stream`` (default stderr), and on the
    way out (an exception included) no status line is left drawn."""
    event, listener = (None, None) if _compile_noticed else _compile_listener(stream)
    if listener is not None:
        event.register("numba:compile", listener)
    shown_warning = warnings.showwarning

    def showwarning(*args, **kwargs):
        clear_status()
        return shown_warning(*args, **kwargs)

    warnings.showwarning = showwarning
    try:
        yield
    finally:
        if warnings.showwarning is showwarning:
            warnings.showwarning = shown_warning
        if listener is not None:
            event.unregister("numba:compile", listener)
        clear_status()
