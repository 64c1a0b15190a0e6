"""Keeping a soft body's K_eff factorisation from one quasi-static step to the next.

Why (measured, ``docs/speed_accuracy.md``, "Kept factorisations"): at
load-increment steps a loaded body's ``K_eff = M + h^2 K_t`` changes by
about 1e-3 (median, relative) from one step to the next, yet every step
factorised every body again: the Cholesky and the boundary compliance were
a quarter of the N = 500 soft stage. A body whose new K_eff differs from
the one its factorisation holds by at most ``StepParams.tangent_reuse``
(relative Frobenius norm) keeps that factorisation for the first Newton
iteration of the step: a modified Newton step for it. The residual is
exact, so the converged state is the same to newton_tol; a body that has
not converged after that iteration gets its own new tangent and
factorisation, as it always did (per-body Newton, ``moreau_jean.residuals``).

What a kept factorisation depends on is held per body in a
:class:`FactorRecord`: the displacement at which its tangent was assembled,
the rotation correction added to that tangent
(:mod:`deckrun.solver.rotation_stabilisation`), ``c2 = (theta h)^2`` and
the inertia factor. That is what a restart stores (a (B, n, 2) and a
(B, 2n) array per group, 1 MB at N = 500, instead of the 55 MB factors):
:func:`rebuild` assembles the same tangents and factorises them again, bit
for bit, so a resumed run takes the same path as one never interrupted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deckrun.errors import NumericalFailure
from deckrun.solver import condensation_kernels as CK
from deckrun.solver.rotation_stabilisation import _add_rank_one


@dataclass
class FactorRecord:
    """What the factorisations of one soft group (B bodies, n nodes) were built from.

    u (B, n, 2) m: displacement at which each body's tangent was assembled;
    kappa (B,) and w (B, 2n): its rotation correction ``kappa w w^T``
    (kappa 0: none); c2 (B,) s^2: ``(theta h)^2``; scale (B,): its inertia
    factor; diag (B, 2n) kg/m: the diagonal of the K_eff its factor holds
    (dof order), what :func:`stale` compares -- derived, so restarts leave
    it out and :func:`rebuild` makes it again.
    """

    u: np.ndarray
    kappa: np.ndarray
    w: np.ndarray
    c2: np.ndarray
    scale: np.ndarray
    diag: np.ndarray

    #: the fields a restart stores
    STATE_FIELDS = ("u", "kappa", "w", "c2", "scale")

    @classmethod
    def empty(cls, B, n):
        return cls(u=np.zeros((B, n, 2)), kappa=np.zeros(B), w=np.zeros((B, 2 * n)),
                   c2=np.zeros(B), scale=np.ones(B), diag=np.zeros((B, 2 * n)))

    def note(self, which, u, follow, c2, scale, diag):
        """Record that the members ``which`` (int array) now factor a K_eff
        of diagonal ``diag`` (len(which), 2n; :func:`keff_diagonal`), built
        from tangents at ``u`` (len(which), n, 2) with the rotation
        correction of ``follow`` (a FollowerRotation of the whole group, or
        None), ``c2`` and their inertia factors ``scale`` (len(which),)."""
        self.u[which] = u
        if follow is None:
            self.kappa[which] = 0.0
        else:
            self.kappa[which] = follow.kappa[which]
            self.w[which] = follow.w[which]
        self.c2[which] = c2
        self.scale[which] = scale
        self.diag[which] = diag

    def state(self) -> dict:
        """The record as plain arrays (restart files), without ``diag``."""
        return {k: getattr(self, k).copy() for k in self.STATE_FIELDS}


def keff_diagonal(K, mass, c2):
    """Diagonal (B, 2n) of ``K_eff = M + c2 K`` in dof order: K (B, 2n, 2n)
    N/m tangents (rotation correction included), mass (B, n) kg/m lumped
    nodal masses (inertia factor included), c2 s^2."""
    return np.repeat(mass, 2, axis=1) + c2 * np.diagonal(K, axis1=1, axis2=2)


def stale(record: FactorRecord, diag_new, scale, tol):
    """Members (int array) whose kept factorisation must be redone: the
    diagonal ``diag_new`` (B, 2n) of their new K_eff differs from the
    kept one's by more than ``tol`` (relative 2-norm), or their inertia
    factor ``scale`` (B,) is not the one it was built with (a raised
    inertia is decided step by step, from 1).

    Why the diagonal: reading the whole K_eff of every body to compare it
    cost as much as factorising it again (measured, N = 100: the
    comparison took 2.5 s and its K_eff build 2.9 s against 1.1 s of
    factorisations kept). The diagonal sees what changes a tangent
    between steps -- the strain (the stiffness of every node), a rigid
    rotation (the nodal 2 x 2 blocks turn), the step (c2), the rotation
    correction -- and the choice only decides how soon a factorisation is
    redone: a body that the kept one does not bring to newton_tol in the
    step's first iteration gets a new tangent and factorisation then."""
    num = np.sqrt(((diag_new - record.diag) ** 2).sum(1))
    den = np.sqrt((record.diag ** 2).sum(1))
    with np.errstate(divide="ignore", invalid="ignore"):
        change = np.where(den > 0.0, num / den, np.inf)
    return np.flatnonzero((change > tol) | (record.scale != scale))


def rebuild(grp, state: dict, perm, tangents):
    """The factorisations of a group from its restart ``state`` (the
    :meth:`FactorRecord.state` of the run that wrote it).

    grp: the soft group; perm (2n,) its boundary-last permutation;
    ``tangents(u)`` the group's tangents (B, 2n, 2n) at displacements u
    (B, n, 2), assembled as the run assembles them. Returns
    (record, A (B, 2n, 2n) factors, G (B, 2nb, 2nb) boundary compliances);
    each bit for bit what the writing run held, since every kernel here
    works body by body."""
    B = len(grp)
    record = FactorRecord(diag=np.zeros((B, 2 * grp.n)),
                          **{k: np.array(state[k], float) for k in FactorRecord.STATE_FIELDS})
    K = tangents(record.u)
    idx = np.flatnonzero(record.kappa > 0)
    if idx.size:
        _add_rank_one(K, idx, record.kappa, record.w)
    mass = grp.mass * record.scale[:, None]
    A = np.zeros((B, 2 * grp.n, 2 * grp.n))
    for c2 in np.unique(record.c2):
        sel = np.flatnonzero(record.c2 == c2)
        keff = np.zeros((sel.size, 2 * grp.n, 2 * grp.n))
        K_sel = np.ascontiguousarray(K[sel])
        CK.build_keff(K_sel, np.ascontiguousarray(mass[sel]), float(c2), perm, keff)
        A[sel] = keff
        record.diag[sel] = keff_diagonal(K_sel, mass[sel], float(c2))
    G = np.empty((B, 2 * grp.nb, 2 * grp.nb))
    info = np.empty(B, np.int64)
    CK.factor_boundary_compliance(A, 2 * grp.nb, G, info)
    if np.any(info >= 0):
        # the writing run factorised these very matrices: a restart that
        # does not is not this build's (or its arrays were changed)
        raise NumericalFailure("the restart's kept K_eff factorisation of body "
                               f"{int(grp.ids[np.flatnonzero(info >= 0)[0]])} does not rebuild "
                               "(a file changed since it was written?)")
    return record, A, G
