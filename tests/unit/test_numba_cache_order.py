"""The NLGS solver loops load from a numba cache written in any order of
use without crashing.

numba segfaults when it loads a cached function that calls a parallel
function if the process that cached it had loaded that parallel callee
from the cache itself (numba issue #8578). The solver loops once called
the split sweep that way: an Anderson solve, then a plain solve, then a
plain solve again, each in its own process sharing one cache, crashed the
third. Each step here is a fresh interpreter on a fresh cache folder."""

import os
import subprocess
import sys

import pytest

SOLVE = """
import numpy as np
from deckrun.solver.nlgs import solve_nlgs
from deckrun.testing.contact_problems import random_problem
prob, *_ = random_problem(np.random.default_rng(3))
out = solve_nlgs(prob, tol=1e-10, max_sweeps=20000, check_every=1, anderson={anderson})
assert out.converged, out
print("solved", out.sweeps)
"""


@pytest.mark.slow
def test_a_cache_written_by_anderson_then_plain_solves_loads(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    for anderson in (5, 0, 0):
        done = subprocess.run([sys.executable, "-c", SOLVE.format(anderson=anderson)], env=env,
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, (f"anderson={anderson} exited {done.returncode}:\n"
                                      f"{done.stderr[-2000:]}")
        assert "solved" in done.stdout
