"""A run's share of the cores, set from outside while it runs.

``deckrun sweep`` runs several cases side by side, each on a share of the
cores. Once no case is waiting, a case that ends leaves its cores idle
while the others go on (the last case of the N = 500 study ran 7 min alone
on one of the two cores). So each case's numba pool is started with every
core (``NUMBA_NUM_THREADS``) and uses the number of threads its file
(``$DECKRUN_THREADS_FILE``, one integer) says; the sweep raises that
number when cores fall idle. The answer does not depend on the number of
threads (the split sweeps depend on ``nlgs_parts`` only), so a case may
change its threads at any step. The BLAS and OpenMP pools keep the count
they started with.

numba's thread count is per calling thread: :meth:`ThreadShare.poll` is
called from the thread that steps (after each step, and once before the
deck runs), and reads the file at most every ``every`` seconds.
"""

from __future__ import annotations

import os
import time

from deckrun.io.run_layout import THREADS_FILE_VARIABLE

#: seconds between two reads of the threads file
POLL_EVERY_S = 2.0


class ThreadShare:
    """Sets numba's thread count from a file another process writes.

    path : the file (one integer: threads); every : s between reads;
    clock : the monotonic clock read, s (tests give their own). A missing,
    empty or malformed file changes nothing; the count is kept within
    [1, the numba pool's size]."""

    def __init__(self, path, every: float = POLL_EVERY_S, clock=time.monotonic):
        self.path = os.fspath(path)
        self.every = float(every)
        self.clock = clock
        self._next = -float("inf")
        #: the thread count last set here (None: none yet)
        self.threads: int | None = None

    @classmethod
    def from_environment(cls) -> "ThreadShare | None":
        """The share named by ``$DECKRUN_THREADS_FILE``, or None when unset."""
        path = os.environ.get(THREADS_FILE_VARIABLE)
        return cls(path) if path else None

    def poll(self, force: bool = False) -> int | None:
        """Read the file (if ``every`` s have passed, or ``force``) and set
        numba's thread count to what it says; returns the count in force
        (None until one was set)."""
        now = self.clock()
        if not force and now < self._next:
            return self.threads
        self._next = now + self.every
        try:
            with open(self.path, encoding="utf-8") as handle:
                wanted = int(handle.read().strip())
        except (OSError, ValueError):
            return self.threads
        import numba

        wanted = max(1, min(wanted, int(numba.config.NUMBA_NUM_THREADS)))
        if wanted != self.threads:
            numba.set_num_threads(wanted)
            self.threads = wanted
        return self.threads
