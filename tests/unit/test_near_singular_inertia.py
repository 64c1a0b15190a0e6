"""The quasi-static integrator raises the inertia of a body whose K_eff is
positive definite but nearly singular (InertiaRaise.nearly_singular).

With inertia alone K_eff = M and the boundary compliance G = (K_eff^-1)_bb
has G_ii m_i = 1; a positive semi-definite tangent only lowers it. A body
whose dead loads' negative geometric stiffness cancels almost all of its
inertia along some mode has G_ii m_i >> 1 there: its contacts are so
compliant that NLGS stalls on them (measured at N = 500, P/E 0.2, see
NEAR_SINGULAR). Such a body gets the treatment of an indefinite one.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from deckrun.solver import condensation_kernels as CK
from deckrun.solver.integrators.quasistatic import QuasiStaticSettings
from deckrun.solver.moreau_jean import factor_keff
from deckrun.solver.records import StepStats
from deckrun.solver.step_policies import InertiaRaise

#: the quasi-static style's default policy
_QS = QuasiStaticSettings()
POLICY = InertiaRaise(_QS.inertia_raise, _QS.inertia_raises, _QS.near_singular)
INERTIA_RAISE, NEAR_SINGULAR = POLICY.factor, POLICY.near_singular

N_NODES = 3          # every node on the boundary: G is the whole inverse
NODE_MASS = 2.0      # kg/m


def group():
    return SimpleNamespace(mass=np.full((2, N_NODES), NODE_MASS), boundary=np.arange(N_NODES),
                           nb=N_NODES, n=N_NODES, ids=np.array([7, 8]))


def tangents(cancel):
    """Two bodies' tangents (2, 2n, 2n): body 0 negative along one dof,
    cancelling the fraction ``cancel`` of its inertia (c2 = 1); body 1 a
    positive semi-definite stiffness (a spring between nodes 0 and 1)."""
    n2 = 2 * N_NODES
    K = np.zeros((2, n2, n2))
    K[0, 2, 2] = -cancel * NODE_MASS
    k = 50.0
    for a, b in ((0, 2), (1, 3)):
        K[1, a, a] += k
        K[1, b, b] += k
        K[1, a, b] -= k
        K[1, b, a] -= k
    return K


def factor(K, raise_inertia):
    grp = group()
    B, n2 = K.shape[0], K.shape[1]
    perm = CK.boundary_last_permutation(N_NODES, grp.boundary)
    A = np.empty((B, n2, n2))
    G = np.empty((B, n2, n2))
    info = np.empty(B, np.int64)
    scale = np.ones(B)
    stats = StepStats()
    factor_keff(grp, K, np.arange(B), scale, 1.0, perm, A, G, info, stats,
                POLICY if raise_inertia else None)
    return scale, G, stats


def test_inertia_alone_and_a_stiffness_keep_the_compliance_at_most_free_nodes():
    scale, G, stats = factor(tangents(0.0), raise_inertia=True)
    ratio = np.diagonal(G, axis1=1, axis2=2) * NODE_MASS
    assert ratio[0] == pytest.approx(np.ones(2 * N_NODES), rel=1e-12)
    assert np.all(ratio[1] <= 1.0 + 1e-12)
    # the spring's dofs: two masses m joined by k, (m + k) / (m (m + 2k)) x m
    k, m = 50.0, NODE_MASS
    assert ratio[1, :4] == pytest.approx(np.full(4, (m + k) / (m + 2 * k)), rel=1e-12)
    assert stats.inertia_raised == 0 and np.all(scale == 1.0)


def test_a_nearly_singular_body_has_its_inertia_raised_and_only_it():
    # 98 % of the inertia cancelled: K_eff definite, G_ii m_i = 50 along dof 2
    K = tangents(0.98)
    scale, G, stats = factor(K.copy(), raise_inertia=True)
    assert 1.0 / (1.0 - 0.98) > NEAR_SINGULAR
    assert scale[0] == INERTIA_RAISE and scale[1] == 1.0
    assert stats.inertia_raised == 1
    # refactored with the raised inertia: (10 m - 0.98 m)^-1 m along dof 2
    assert G[0, 2, 2] * NODE_MASS == pytest.approx(1.0 / (INERTIA_RAISE - 0.98), rel=1e-12)


def test_below_the_threshold_and_in_the_dynamic_integrator_nothing_changes():
    # 80 % cancelled: G_ii m_i = 5 < NEAR_SINGULAR
    scale, _, stats = factor(tangents(0.8), raise_inertia=True)
    assert stats.inertia_raised == 0 and np.all(scale == 1.0)
    # Moreau-Jean (raise_inertia False) never changes a body's inertia
    scale, G, stats = factor(tangents(0.98), raise_inertia=False)
    assert stats.inertia_raised == 0 and np.all(scale == 1.0)
    assert G[0, 2, 2] * NODE_MASS == pytest.approx(50.0, rel=1e-9)


def test_near_singular_ignores_failed_factorisations():
    # a member whose Cholesky failed (info >= 0) has no valid G: the
    # indefinite test of factor_keff handles it, not this one
    grp = group()
    G = np.zeros((2, 2 * N_NODES, 2 * N_NODES))
    G[:, 0, 0] = 1e9
    got = POLICY.nearly_singular(grp, G, np.arange(2), np.ones(2), np.array([3, -1]))
    assert got.tolist() == [False, True]
