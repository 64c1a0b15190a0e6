"""Mesh convergence and locking on a divergence-free manufactured solution
(REFERENCE.md §D: H1 rates T3 1.00, T6 2.03; error ratio nu 0.4999 / 0.3:
T3-ANP 1.15, T6 P2/P0 1.00).

Unit square, u = 0 on the boundary, linear material, body force
-mu Laplacian(u) (independent of lambda since div u = 0).  Meshes: every
cell split along the same diagonal (the pattern of §D, on which plain T3
locks), smoothly distorted plus 5 % random node noise; T3 N = 8, 16, 32
cells per side, T6 N = 4, 8, 16 (the same node counts).  Rates from the
two finest meshes.
"""

import numpy as np
import pytest

from deckrun.fem import Material
from deckrun.testing import manufactured as ms
from deckrun.fem.norms import error_norms
from deckrun.fem.statics import solve_static
from deckrun.testing.meshes import unit_square

LEVELS = {"T3": (8, 16, 32), "T3-ANP": (8, 16, 32), "T3-ES": (8, 16, 32), "T6": (4, 8, 16), "T6-ANP": (4, 8, 16)}
_cache = {}


def h1_errors(form, nu):
    key = (form, nu)
    if key not in _cache:
        et = "T6" if form.startswith("T6") else "T3"
        mat = Material("linear", 1.0, nu, 1.0)
        errs = []
        for N in LEVELS[form]:
            m = unit_square(N, element_type=et, distort=0.06, perturb=0.05, seed=N,
                            pattern="uniform")
            bnd = m.sides["boundary"]
            r = solve_static(form, mat, m.nodes, m.elements,
                             fixed_dofs=np.concatenate([2 * bnd, 2 * bnd + 1]),
                             body_force=lambda Xq: ms.body_force(Xq, mat.mu))
            errs.append(error_norms(et, m.nodes, m.elements, r.u, ms.displacement, ms.gradient)[1])
        _cache[key] = np.array(errs)
    return _cache[key]


def rate(e):
    return np.log2(e[-2] / e[-1])


@pytest.mark.parametrize("form,nu,min_rate", [
    ("T3", 0.3, 0.9), ("T3-ANP", 0.3, 0.9), ("T3-ANP", 0.4999, 0.9),
    ("T3-ES", 0.3, 0.9), ("T3-ES", 0.4999, 0.9),
    ("T6", 0.3, 1.8), ("T6", 0.4999, 1.8), ("T6-ANP", 0.3, 1.8), ("T6-ANP", 0.4999, 1.8)])
def test_h1_rate(form, nu, min_rate):
    # theoretical rates 1 (T3) and 2 (T6); 10 % margin for pre-asymptotic meshes
    assert rate(h1_errors(form, nu)) >= min_rate


def test_locking_ratios():
    ratio = {f: h1_errors(f, 0.4999)[-1] / h1_errors(f, 0.3)[-1]
             for f in ("T3", "T3-ANP", "T3-ES", "T6", "T6-ANP")}
    # §D: T3 ~10 (locked; measured 8.9), T3-ANP 1.15 (measured 1.17),
    # T6 P2/P0 1.00 (measured 1.000), T6-ANP (P2 with a P1 dilatation)
    # measured 1.0007, T3-ES 1.18; margins cover mesh-noise differences
    assert ratio["T3"] > 5.0
    assert ratio["T3-ANP"] < 1.3
    assert ratio["T3-ES"] < 1.3
    assert ratio["T6"] < 1.02
    assert ratio["T6-ANP"] < 1.02
    # the locked T3 does not converge at the expected rate
    assert rate(h1_errors("T3", 0.4999)) < 0.5
