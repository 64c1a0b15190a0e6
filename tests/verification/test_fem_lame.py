"""Lamé thick ring under inner pressure (REFERENCE.md §B, §D), small strain:
T3-ANP, T3-ES and T6 within 1 % at nu = 0.3, 0.49, 0.495, 0.4999; plain T3 locks.

Quarter ring a = 0.5 < r < b = 1 with roller conditions on the two cut
faces, linear material E = 1, p = 1e-3 applied as a dead load on the
reference inner arc (the closed form is a small-strain solution).  The
mesh splits every polar cell along the same diagonal, the pattern on which
plain linear triangles lock (alternating diagonals hide it, see
docs/validation.md).  T3 and T3-ANP: 16 x 32 cells; T6: 8 x 16 cells (the
same 561 nodes).
"""

import numpy as np
import pytest

from deckrun.fem import Material
from deckrun.fem.statics import solve_static
from deckrun.testing.meshes import ring_sector

A, B, P = 0.5, 1.0, 1e-3
LAME_TABLE = {0.3: (9.53333e-4, 6.06667e-4), 0.495: (9.99158e-4, 5.03317e-4),
              0.4999: (9.99983e-4, 5.00067e-4)}


#: the extremes matrix (docs/validation.md) also asks for nu = 0.49, which
#: REFERENCE.md does not tabulate: u_r_exact, checked against the table at
#: the other three, gives its closed form
NU_CASES = sorted({*LAME_TABLE, 0.49})


def u_r_exact(nu, r, E=1.0):
    return (1 + nu) * P * A * A / (E * (B * B - A * A)) * ((1 - 2 * nu) * r + B * B / r)


def lame_errors(form, nu):
    et = "T6" if form.startswith("T6") else "T3"
    nr, nt = (8, 16) if et == "T6" else (16, 32)
    m = ring_sector(A, B, nr, nt, element_type=et, pattern="uniform")
    mat = Material("linear", 1.0, nu, 1.0)
    fixed = np.concatenate([2 * m.sides["start"] + 1, 2 * m.sides["end"]])
    r = solve_static(form, mat, m.nodes, m.elements, fixed_dofs=fixed,
                     pressure=[(m.sides["inner"], P)], follower=False)

    def mean_ur(idx):
        return np.mean(np.sum(r.u[idx] * m.nodes[idx], axis=1) / np.hypot(*m.nodes[idx].T))

    return (mean_ur(m.sides["inner"]) / u_r_exact(nu, A) - 1,
            mean_ur(m.sides["outer"]) / u_r_exact(nu, B) - 1)


def test_closed_form_matches_reference_table():
    for nu, (ua, ub) in LAME_TABLE.items():
        assert abs(u_r_exact(nu, A) - ua) <= 5e-10 and abs(u_r_exact(nu, B) - ub) <= 5e-10


@pytest.mark.parametrize("nu", NU_CASES)
@pytest.mark.parametrize("form", ["T3-ANP", "T3-ES", "T6", "T6-ANP"])
def test_lame_ring_no_locking(form, nu):
    ea, eb = lame_errors(form, nu)
    # 1 %: the brief's bound; measured T3-ANP <= 0.27 %, T3-ES <= 0.07 %, T6 and T6-ANP <= 0.001 %
    assert abs(ea) < 0.01 and abs(eb) < 0.01


def test_plain_T3_locks_at_04999():
    e_t3 = max(abs(e) for e in lame_errors("T3", 0.4999))
    e_anp = max(abs(e) for e in lame_errors("T3-ANP", 0.4999))
    # measured: T3 ~24 %, T3-ANP ~0.26 %: locking, not a mesh too coarse
    assert e_t3 > 5 * e_anp and e_t3 > 0.05
    # and T3 is fine when the material is compressible
    assert max(abs(e) for e in lame_errors("T3", 0.3)) < 0.01
