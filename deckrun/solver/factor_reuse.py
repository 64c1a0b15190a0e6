"""Keeping a soft body's K_eff factorisation from one quasi-static step to the next.

Why (measured, ``docs/speed_accuracy.md``, "Kept factorisations across
steps"): at load-increment steps a loaded body's ``K_eff = M + h^2 K_t``
changes little from one step to the next, yet every step factorised every
body again: the Cholesky and the boundary compliance were half the
condensation of the N = 500 soft stage. A body whose K_eff is close to the
one its factorisation holds (:func:`stale`) keeps that factorisation for
the step's first Newton iteration: a modified Newton step for it. The
residual is exact, so the converged state is the same to newton_tol; a
body that has not converged after that iteration gets its own new tangent
and factorisation, as it always did (per-body Newton,
``moreau_jean.residuals``).

What a kept factorisation was built from is held per body in a
:class:`FactorRecord`: the displacement at which its tangent was
assembled, the rotation correction added to that tangent
(:mod:`deckrun.solver.rotation_stabilisation`), ``c2 = (theta h)^2``, the
inertia factor, and the two summaries :func:`stale` compares. That is what
a restart stores (1-2 MB at N = 500, instead of the 55 MB of factors):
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
    (dof order, :func:`keff_diagonal`); rot (B,) kg m^2/m: that K_eff along
    the body's rigid rotation (``FollowerRotation.rotation_stiffness``);
    backoff (B,) int: steps for which the body is factorised afresh
    (:meth:`note_missed`).
    """

    u: np.ndarray
    kappa: np.ndarray
    w: np.ndarray
    c2: np.ndarray
    scale: np.ndarray
    diag: np.ndarray
    rot: np.ndarray
    backoff: np.ndarray

    #: every field, as a restart stores them
    STATE_FIELDS = ("u", "kappa", "w", "c2", "scale", "diag", "rot", "backoff")

    @classmethod
    def empty(cls, B, n):
        return cls(u=np.zeros((B, n, 2)), kappa=np.zeros(B), w=np.zeros((B, 2 * n)),
                   c2=np.zeros(B), scale=np.ones(B), diag=np.zeros((B, 2 * n)),
                   rot=np.zeros(B), backoff=np.zeros(B, np.int64))

    def note(self, which, u, follow, c2, scale, diag):
        """Record that the members ``which`` (int array) now factor a K_eff
        of diagonal ``diag`` (len(which), 2n), built from tangents at ``u``
        (len(which), n, 2) with the rotation correction of ``follow`` (the
        group's FollowerRotation, updated from these very tangents), ``c2``
        and their inertia factors ``scale`` (len(which),)."""
        self.u[which] = u
        self.kappa[which] = follow.kappa[which]
        self.w[which] = follow.w[which]
        self.c2[which] = c2
        self.scale[which] = scale
        self.diag[which] = diag
        self.rot[which] = follow.rotation_stiffness(c2)[which]

    def note_missed(self, which, backoff: int):
        """The members ``which`` kept a factorisation in this step's first
        iteration and were not within newton_tol after it: the kept one
        cost them an iteration and saved nothing (they are factorised
        afresh now anyway), so they are not kept for ``backoff`` steps
        (``solver keep_backoff``).
        Measured (N = 500, 30 steps each): just after jamming 44 % of the
        kept bodies converged in that iteration (67 % of the refactorised
        ones), at P/E 0.2 97 %."""
        self.backoff[which] = backoff

    def tick(self):
        """One step's first iteration has passed: count the backoffs down."""
        np.subtract(self.backoff, 1, out=self.backoff, where=self.backoff > 0)

    def state(self) -> dict:
        """The record as plain arrays (restart files)."""
        return {k: getattr(self, k).copy() for k in self.STATE_FIELDS}


def keff_diagonal(K, mass, c2):
    """Diagonal (B, 2n) of ``K_eff = M + c2 K`` in dof order: K (B, 2n, 2n)
    N/m tangents (rotation correction included), mass (B, n) kg/m lumped
    nodal masses (inertia factor included), c2 s^2."""
    return np.repeat(mass, 2, axis=1) + c2 * np.diagonal(K, axis1=1, axis2=2)


def stale(record: FactorRecord, diag_new, rot_new, scale, reuse):
    """Members (int array) whose kept factorisation must be redone: the
    diagonal ``diag_new`` (B, 2n) of their new K_eff differs from the kept
    one's by more than ``reuse.tolerance`` (relative 2-norm), or their new
    K_eff along the rigid rotation ``rot_new`` (B,) from the kept one's by
    more than ``reuse.rotation_tol`` (relative; ``reuse`` a
    :class:`~deckrun.solver.step_policies.FactorReuse`), or their inertia factor ``scale`` (B,) is not
    the one the factorisation was built with (a raised inertia is decided
    step by step, from 1), or they are backed off (:meth:`FactorRecord.note_missed`).

    Why the diagonal: reading the whole K_eff of every body to compare it
    cost as much as factorising it again (measured, N = 100: the
    comparison took 2.5 s and its K_eff build 2.9 s against 1.1 s of
    factorisations kept). It sees what changes the stiff part of a
    tangent between steps (the strain at every node, the step through
    c2). Why the rotation too: a modified Newton step converges at the
    rate of its relative error along the softest mode, which the diagonal
    does not weigh -- a compressed body's rigid rotation, whose stiffness
    the rotation correction sets from the load and switches on once the
    load passes its trigger; at 25 % only that switch is caught (at 1e-2
    a quarter fewer factorisations were kept and condensation took
    longer). Neither predicts which bodies a kept factorisation misses:
    just after jamming the diagonal alone kept every body and the steps
    took 5 Newton iterations against 3, with the rotation test still 5;
    the backoff brought it to 4. The choice only decides how soon a
    factorisation is redone: a body the kept one does not bring to
    newton_tol in the first iteration gets a new tangent and
    factorisation in the second."""
    num = np.sqrt(((diag_new - record.diag) ** 2).sum(1))
    den = np.sqrt((record.diag ** 2).sum(1))
    with np.errstate(divide="ignore", invalid="ignore"):
        change = np.where(den > 0.0, num / den, np.inf)
        turn = np.abs(rot_new - record.rot) / np.abs(record.rot)
    return np.flatnonzero((change > reuse.tolerance) | ~(turn <= reuse.rotation_tol)
                          | (record.scale != scale)
                          | (record.backoff > 0))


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
    record = FactorRecord(**{k: np.array(state[k], np.int64 if k == "backoff" else float)
                             for k in FactorRecord.STATE_FIELDS})
    K = tangents(record.u)
    idx = np.flatnonzero(record.kappa > 0)
    if idx.size:
        _add_rank_one(K, idx, record.kappa, record.w)
    mass = grp.mass * record.scale[:, None]
    A = np.zeros((B, 2 * grp.n, 2 * grp.n))
    for c2 in np.unique(record.c2):
        sel = np.flatnonzero(record.c2 == c2)
        keff = np.zeros((sel.size, 2 * grp.n, 2 * grp.n))
        CK.build_keff(np.ascontiguousarray(K[sel]), np.ascontiguousarray(mass[sel]), float(c2),
                      perm, keff)
        A[sel] = keff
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
