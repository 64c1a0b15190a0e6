"""The Moreau-Jean theta step (DESIGN.md §3, "One step, in order").

theta in [0.5, 1]:

1. detection at ``q_m = q_n + (1 - theta) h v_n`` (bodies and walls);
2. Newton on every soft body around the contact solve: at iterate v^k,
   ``R(v) = M (v - v_n) - h[(1 - theta)(F_ext - f_n) + theta (F_ext - f(q(v)))]``
   (f = dW/du the internal force), ``q(v) = q_n + h[(1 - theta) v_n + theta v]``,
   ``K_eff = M + (theta h)^2 K_t``, ``v_free = v^k - K_eff^-1 R(v^k)``,
   boundary compliance ``G_b = (K_eff^-1)_bb``; rigid bodies ``K_eff = M``,
   force-driven walls a 1-dof mass along their normal;
3.-4. NLGS on ``u = u_free + W r`` (see :mod:`deckrun.solver.nlgs`);
5. ``v^{k+1} = v_free + K_eff^-1 H^T r``; converged when the relative
   residual ``|R(v^{k+1}) - H^T r|_inf / |scale|_inf <= newton_tol``
   (scale: momentum M v, internal, external and contact impulses of the body);
   re-detect at ``q_m`` with a larger alert when ``theta h |v|`` exceeds
   the alert distance (a contact farther than alert could close).
   Then ``q_{n+1} = q_n + h[(1 - theta) v_n + theta v_{n+1}]``.

Compressed soft bodies get the load-stiffness correction of
:mod:`deckrun.solver.rotation_stabilisation` where their rotation would
otherwise lose more than half its inertia (``follower_trigger``).

:func:`attempt_step` is one try at a given h with a
:class:`~deckrun.solver.step_policies.StepPolicy`, and :func:`try_step` the
same with the state restored on a failure: the integrator styles of
:mod:`deckrun.solver.integrators` compose them (their step control, their
policies). Everything here reaches the engine through its public stepping
protocol (``save_state``/``restore_state``, ``detect``, ``build_problem``,
``warm_start``, ``group_work``, ``record_step``). Reactions are impulses over
the step (``r = force * h``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from deckrun.errors import NumericalFailure
from deckrun.solver import condensation_kernels as CK
from deckrun.solver import nlgs_kernels as NK
from deckrun.solver.factor_reuse import FactorRecord, keff_diagonal, rebuild, stale
from deckrun.solver.layout import DofLayout
from deckrun.solver.contact_solve import block_sweeps, resolve_method, solve_contacts
from deckrun.solver.nlgs import ContactProblem
from deckrun.solver.records import StepStats
from deckrun.solver.rotation_stabilisation import FollowerRotation
from deckrun.solver.step_policies import InertiaRaise, StepPolicy


class SweepCapHit(NumericalFailure):
    """An NLGS solve reached its sweep cap in a step that fails on it."""


@dataclass
class GroupWork:
    """Work arrays of one soft group (B bodies of n nodes, nb on the boundary).

    Kept by the engine between steps (``engine.group_work``, keyed by group and
    size); the per-iterate fields are overwritten every Newton iteration.
    perm (2n,) boundary-last dof permutation; K (B, 2n, 2n) tangent; A
    (B, 2n, 2n) Cholesky factor of K_eff (permuted); f (B, 2n) internal force
    buffer; info (B,) factorisation status; T (B, 2nb, 2nb) scratch;
    h_linear: (h, theta) of the factorisation of a linear group (reused while
    unchanged); K_linear: its constant stiffness; G (B, 2nb, 2nb) the boundary
    compliance of the current factorisation.
    """

    perm: np.ndarray
    K: np.ndarray
    A: np.ndarray
    f: np.ndarray
    info: np.ndarray
    T: np.ndarray
    h_linear: tuple | None = None
    K_linear: np.ndarray | None = None
    G: np.ndarray | None = None
    # per Newton iterate
    u_k: np.ndarray | None = None          # (B, n, 2) displacement of the iterate, m
    f_k: np.ndarray | None = None          # (B, 2n) internal force at u_k, N/m
    R: np.ndarray | None = None            # (B, 2n) residual, N s/m
    K_sub: np.ndarray | None = None        # tangents of the bodies in `which`
    which: np.ndarray | None = None        # bodies to refactor (None: all)
    needs_factor: bool = False
    needs_K: bool = False
    follow: FollowerRotation | None = None
    mass_scale: np.ndarray | None = None   # (B,) inertia factor of each body in this step
    # what A's factorisations were built from, while they may be kept
    # across steps (StepPolicy.factor_reuse); None: A holds this step's only
    kept: FactorRecord | None = None
    first: bool = False   # the step's first Newton iteration: the only one that keeps
    kept_now: np.ndarray | None = None   # (B,) bool: kept one in this step's first iteration

    @classmethod
    def new(cls, grp):
        B, n = len(grp), grp.n
        return cls(perm=CK.boundary_last_permutation(n, grp.boundary),
                   K=np.empty((B, 2 * n, 2 * n)), A=np.empty((B, 2 * n, 2 * n)),
                   f=np.empty((B, 2 * n)), info=np.empty(B, np.int64),
                   T=np.empty((B, 2 * grp.nb, 2 * grp.nb)))


@dataclass
class StepState:
    """The state of one attempt at a step.

    lay: the dof layout; contacts: the detected ContactSet; prob: its
    ContactProblem; work: GroupWork per group; v_k: velocities (B, n, 2)
    per group of the current iterate; P_full (B, 2n) per group: contact
    impulses on every dof; vfree_full (B, 2n) per group: free velocities;
    vc: contact-space velocities after the last NLGS solve (rigid bodies
    and force walls read theirs from it); rp_m, ra_m, soft_xm, wall_shift:
    the detection configuration (rigid positions (nr, 2) m and angles (nr,),
    soft node positions per group (B, n, 2) m, wall shifts (nw, 2) m, the
    periodic cell there or None), kept for a re-detection within the step.
    """

    h: float
    theta: float
    lay: DofLayout
    contacts: object
    prob: ContactProblem
    work: list
    fext: list
    v_k: list = field(default_factory=list)
    P_full: list = field(default_factory=list)
    vfree_full: list = field(default_factory=list)
    vc: np.ndarray | None = None
    rp_m: np.ndarray | None = None
    ra_m: np.ndarray | None = None
    soft_xm: list | None = None
    wall_shift: np.ndarray | None = None
    cell_m: object = None


# ---------------------------------------------------------------- one attempt
def cap_reason(engine, error, penetration, tol=None):
    """Why an NLGS solve ran to its sweep cap, for the failure message: the
    norm short of tol, or the norm met and the penetration test not (at
    N = 500, P/E 0.2, a third of the cap hits: a few loaded contacts
    ending the step 1.2-11e-6 m inside against 1e-6 m). ``tol``: the
    solve's (default the settings')."""
    tol = engine.settings.tol if tol is None else tol
    if error <= tol:
        return (f"error {error:.3g} <= tol {tol:g}, but a contact ends the step "
                f"{penetration:.3g} m inside, > penetration_tol {engine.penetration_tol():.3g} m")
    return f"error {error:.3g} > tol {tol:g}"


def try_step(engine, h, retries, params, attempt):
    """``attempt(engine, h, retries, params)`` with the state saved first: a
    failure -- or an NLGS sweep-cap hit when ``cap_is_failure`` -- restores
    the state of the last good step and raises NumericalFailure."""
    s = engine.settings
    saved = engine.save_state()
    try:
        st = attempt(engine, h, retries, params)
        if st.cap_hit and s.cap_is_failure:
            raise NumericalFailure(
                f"NLGS hit max_sweeps = {s.max_sweeps} "
                f"({cap_reason(engine, st.error, st.penetration)}) at step {engine.step_count}")
        return st
    except NumericalFailure:
        engine.restore_state(saved)
        raise


def attempt_step(engine, h, retries, params: StepPolicy) -> StepStats:
    """One try at a step of h seconds; raises NumericalFailure (the caller
    restores the state) when Newton, a factorisation or the state fails."""
    st = engine.store
    stats = StepStats(step=engine.step_count + 1, h=h, retries=retries)
    t_start = time.perf_counter()
    work = prepare_groups(engine, stats)
    ss = detect_and_pose(engine, h, params.theta, work, stats)
    r_warm = engine.warm_start(ss.contacts, h)
    soft = any(len(grp) for grp in st.groups)
    # Newton starts at v^0 = v_n (q^0 = q_n + h v_n); if that predicted
    # configuration cannot be factorised or inverts an element, or Newton
    # fails, it restarts once from q^0 = q_n (v^0 = -(1 - theta)/theta v_n).
    # With params.start_at_rest it starts at q_n, once.
    starts = 1 if params.start_at_rest or not soft else 2
    for attempt in range(starts):
        try:
            if params.start_at_rest or attempt:
                ss.v_k = [-(1 - ss.theta) / ss.theta * grp.v for grp in st.groups]
            else:
                ss.v_k = [grp.v.copy() for grp in st.groups]
            stats.newton_restarts += attempt        # the fallback, not a start at rest asked for
            r = r_warm.copy() if r_warm.shape[0] == ss.prob.nc else np.zeros((ss.prob.nc, 2))
            r = newton(engine, ss, r, params, stats)
            break
        except SweepCapHit:
            raise       # a smaller step, not a restart from q_n, is the cure
        except NumericalFailure:
            if attempt == starts - 1:
                raise
    if stats.newton_iterations == 0:
        stats.newton_iterations = 1
    update_state(engine, ss, r, stats)
    stats.t_total = time.perf_counter() - t_start
    engine.last_stats = stats
    return stats


def prepare_groups(engine, stats):
    """GroupWork of every soft group (cached on the engine), with the
    internal force at the step start computed where it is missing."""
    work = []
    for gi, grp in enumerate(engine.store.groups):
        key = (gi, len(grp))
        gw = engine.group_work.get(key)
        if gw is None:
            gw = GroupWork.new(grp)
            engine.group_work[key] = gw
        work.append(gw)
        pending = engine.take_pending_factorisation(key)
        if pending is not None and len(grp):
            t0 = time.perf_counter()
            gw.kept, gw.A[...], gw.G = rebuild(
                grp, pending, gw.perm, lambda u: tangent_subset(engine, grp, np.arange(len(grp)), u))
            stats.t_condensation += time.perf_counter() - t0
        if grp.f_int is None and len(grp):
            t0 = time.perf_counter()
            f, _ = internal_forces(engine, grp, grp.u, False, gw)
            grp.f_int = f.copy()
            stats.t_fem += time.perf_counter() - t0
    return work


def detect_and_pose(engine, h, th, work, stats) -> StepState:
    """Detection at q_m and the constant parts of the step: rigid bodies'
    and force walls' free velocities and compliances, external forces."""
    st = engine.store
    g = st.gravity
    t0 = time.perf_counter()
    rv = st.rigid.velocity
    rp_m = st.rigid.position + (1 - th) * h * rv[:, :2]
    ra_m = st.rigid.angle + (1 - th) * h * rv[:, 2]
    soft_xm = [grp.X + grp.u + (1 - th) * h * grp.v for grp in st.groups]
    nw = len(st.walls)
    wall_shift = np.array([(1 - th) * h * w.velocity for w in st.walls]).reshape(nw, 2)
    cell_m = None if st.cell is None else st.cell.at((1 - th) * h)
    contacts = engine.detect(engine.alert(), rp_m, ra_m, soft_xm, wall_shift, cell_m)
    stats.t_detection += time.perf_counter() - t0
    lay = DofLayout(st)
    # rigid bodies and force walls: K_eff = M, constant in the step
    nr = len(st.rigid)
    if nr:
        r0 = lay.rigid_sbody0
        dof = lay.dof_off[r0:r0 + nr]
        goff = lay.g_off[r0:r0 + nr]
        vfr = rv.copy()
        vfr[:, :2] += h * g
        for k in range(3):
            lay.vfree[dof + k] = vfr[:, k]
        lay.G[goff] = 1.0 / st.rigid.mass
        lay.G[goff + 4] = 1.0 / st.rigid.mass
        lay.G[goff + 8] = 1.0 / st.rigid.inertia
    for w, wall in enumerate(st.walls):
        sbw = lay.wall_sbody[w]
        if sbw >= 0:
            lay.vfree[lay.dof_off[sbw]] = wall.normal_speed + h * wall.force / wall.mass
            lay.G[lay.g_off[sbw]] = 1.0 / wall.mass
    if lay.cell_sbody >= 0:
        # a pressure-driven cell's strain rate, a 1-dof mass under its
        # pressure's generalised force (-2 S A isotropic, -S A on the height)
        cell = st.cell
        lay.vfree[lay.dof_off[lay.cell_sbody]] = cell.strain_rate + h * cell.pressure_force / cell.mass
        lay.G[lay.g_off[lay.cell_sbody]] = 1.0 / cell.mass
    fext = [np.repeat(grp.mass, 2, axis=1) * np.tile(g, grp.n)[None, :] for grp in st.groups]
    prob = engine.build_problem(lay, contacts, rp_m, h, engine.mu_pp, engine.mu_pw, theta=th)
    return StepState(h=h, theta=th, lay=lay, contacts=contacts, prob=prob, work=work, fext=fext,
                     rp_m=rp_m, ra_m=ra_m, soft_xm=soft_xm, wall_shift=wall_shift,
                     cell_m=cell_m)


def newton(engine, ss: StepState, r, params: StepPolicy, stats):
    """Newton iterations around the contact solve; returns the reactions r
    (nc, 2) and leaves ss.v_k at the converged velocities."""
    s = engine.settings
    st = engine.store
    ss.P_full = [np.zeros((len(grp), 2 * grp.n)) for grp in st.groups]
    ss.vfree_full = [None] * len(st.groups)
    alert = engine.alert()
    newton_ok = False
    res_err = 0.0
    history = []
    stalled = False
    # with params.defer_penetration the first solve stops on its norm alone
    # (the deepest penetration it leaves is still measured); Newton may only
    # stop once the last solve's answer meets the penetration test. Without
    # soft bodies the first solve is the step's only one, and is checked.
    soft = any(len(gr) for gr in st.groups)
    defer = params.defer_penetration and soft
    pen_tol = engine.penetration_tol() if defer else None
    pen_met = True
    # inexact Newton (StepPolicy.first_solve_tol, solve_forcing) once the
    # last step needed more than inexact_after iterations: a solve whose
    # answer the next linearisation moves needs no more accuracy than the
    # residual it leaves; Newton may only stop after a solve to tol (a step
    # that converges in 1-2 iterations would pay an extra one for it)
    last = engine.last_stats
    inexact = soft and last is not None and last.newton_iterations > params.inexact_after
    frictionless = engine.frictionless()
    method = resolve_method(s.contact_solve, soft=soft, frictionless=frictionless,
                            quasistatic=params.quasistatic)
    base_tol = s.block_tol if block_sweeps(method, frictionless) else s.tol
    tol_met = True
    for k in range(s.newton_max + 1):
        res_err = residuals(engine, ss, k, params, stats)
        if k > 0 and res_err <= s.newton_tol and pen_met and tol_met:
            newton_ok = True
            break
        history.append(res_err)
        if params.newton_stall is not None and params.newton_stall.stalled(history, k):
            stalled = True
            break
        if k == s.newton_max:
            break
        reassemble_tangents(engine, ss, stats)
        condense(engine, ss, params, stats)
        check = not (defer and k == 0)
        tol_k = solve_tolerance(base_tol, params, k, res_err) if inexact else base_tol
        r, move = contact_solve(engine, ss, r, stats, params.max_sweeps, params.penetration_grace,
                                check_penetration=check, tol=tol_k, method=method)
        if move > alert and stats.redetections < 3:
            alert = 2.0 * move
            r = redetect(engine, ss, r, alert, stats, params.max_sweeps, params.penetration_grace,
                         check_penetration=check, tol=tol_k, method=method)
        pen_met = check or pen_tol is None or ss.prob.nc == 0 or stats.penetration <= pen_tol
        tol_met = tol_k <= base_tol
        if not soft:
            newton_ok = True
            stats.newton_iterations = k + 1
            break
        stats.newton_iterations = k + 1
    stats.newton_error = res_err
    if stalled:
        raise NumericalFailure(
            f"Newton stalled at step {stats.step} (t = {engine.time:.6g} s, h = {ss.h:.3g} s): "
            f"relative residual {res_err:.3g} after {k} iterations, not below "
            f"{params.newton_stall.ratio:g} x its value three iterations earlier "
            f"({history[k - 3]:.3g}); newton_tol = {s.newton_tol:g}")
    if not newton_ok:
        raise NumericalFailure(
            f"Newton did not converge in newton_max = {s.newton_max} iterations at step "
            f"{stats.step} (t = {engine.time:.6g} s, h = {ss.h:.3g} s): relative residual "
            f"{res_err:.3g} > newton_tol = {s.newton_tol:g}; reduce h (or enable adaptive), "
            "or raise newton_max")
    return r


def solve_tolerance(tol, params: StepPolicy, k, res_err) -> float:
    """The NLGS tolerance of Newton iteration k's contact solve:
    ``first_solve_tol`` x tol at k = 0 (the warm start is the last step's
    answer: the first solve's answer is moved by the next linearisation
    anyway), then ``max(tol, solve_forcing x res_err)`` -- the residual the
    iterate left, within [tol, first_solve_tol x tol] -- so that the solves
    tighten as Newton converges (an inexact Newton's forcing term)."""
    loose = tol * params.first_solve_tol
    if k == 0:
        return loose
    if params.solve_forcing > 0.0:
        return min(max(tol, params.solve_forcing * res_err), loose)
    return tol


def residuals(engine, ss: StepState, k, params, stats):
    """Residual R(v^k) of every soft group (and at k = 0 the tangent);
    returns the largest relative residual (k > 0) and marks which bodies
    need a new tangent."""
    s = engine.settings
    h, th = ss.h, ss.theta
    res_err = 0.0
    for gi, grp in enumerate(engine.store.groups):
        if len(grp) == 0:
            continue
        c = ss.work[gi]
        u_k = grp.u + h * ((1 - th) * grp.v + th * ss.v_k[gi])
        linear = grp.material.model == "linear"
        need_K = (not linear) or c.h_linear != (h, th)
        # at k > 0 the force alone decides convergence; the tangent is
        # assembled below only if another iteration is needed
        with_K = need_K and k == 0
        t0 = time.perf_counter()
        u_k = u_k.reshape(len(grp), grp.n, 2)
        f_k, K_k = internal_forces(engine, grp, u_k, with_K, c)
        stats.t_fem += time.perf_counter() - t0
        c.u_k = u_k
        if k == 0:
            c.follow = None if linear else FollowerRotation(
                K_k, grp.X + u_k, grp.mass, (th * h) ** 2, trigger=params.follower_trigger,
                margin=params.margin_of(gi, s.rotation_margin))
            c.mass_scale = np.ones(len(grp))
        M1 = np.repeat(grp.mass, 2, axis=1)
        M2 = M1 * c.mass_scale[:, None]
        # the raised part of the inertia (mass_scale > 1) has no memory of
        # the last step's velocity: a viscous regulariser, not a mass that
        # would carry an unstable mode's velocity from step to step
        v_k = ss.v_k[gi].reshape(len(grp), -1)
        v_n = grp.v.reshape(len(grp), -1)
        R = M1 * (v_k - v_n) + (M2 - M1) * v_k \
            - h * ((1 - th) * (ss.fext[gi] - grp.f_int) + th * (ss.fext[gi] - f_k))
        if c.follow:
            R += h * th * c.follow.force((u_k - grp.u).reshape(len(grp), -1))
        c.R = R
        c.f_k = f_k
        if k > 0:
            resid = R - ss.P_full[gi]
            scale = (np.abs(M2 * ss.v_k[gi].reshape(len(grp), -1)).max(1)
                     + h * np.abs(f_k).max(1) + h * np.abs(grp.f_int).max(1)
                     + h * np.abs(ss.fext[gi]).max(1) + np.abs(ss.P_full[gi]).max(1)
                     + h * residual_floor(grp, s.newton_floor))
            e = np.abs(resid).max(1) / scale
            res_err = max(res_err, float(e.max()))
            # per-body Newton: only bodies not yet converged get a new
            # tangent; the others keep their factorisation (a
            # modified Newton step for them)
            c.which = np.flatnonzero(e > s.newton_tol) if need_K else None
            if k == 1 and c.kept_now is not None and c.kept is not None \
                    and params.factor_reuse is not None:
                c.kept.note_missed(c.which[c.kept_now[c.which]], params.factor_reuse.backoff)
            c.kept_now = None
        else:
            c.which = None
            c.kept_now = None
        c.needs_factor = need_K
        c.needs_K = need_K and k > 0
        c.first = k == 0
    return res_err


def residual_floor(grp, strain: float) -> np.ndarray:
    """(B,) N/m: the force below which a body's residual counts as zero,
    ``strain`` (lambda + 2 mu) d (``solver newton_floor``, 1e-11). A body
    with (almost) no load and no velocity -- a rattler -- has a momentum
    scale at the roundoff of
    its internal force (~1e-16 (lambda + 2 mu) d: the sums of a T6's
    quadrature points do not cancel exactly), and a relative residual
    against that scale is roundoff divided by roundoff: it wandered at
    1e-3-1e-2 and, without the floor, fails the first soft step of T6
    packings (tests/unit/test_newton_residual_floor.py).
    The floor is 1e5 above that roundoff; for a loaded body it is
    negligible: at nu = 0.495 (lambda + 2 mu = 34 E) it is 3.4e-5 of the
    force P d of the smallest pressure the compactions report (P/E =
    1e-5), below newton_tol itself."""
    mat = grp.material
    return strain * (mat.lam + 2.0 * mat.mu) * grp.diameter


def reassemble_tangents(engine, ss: StepState, stats):
    """New tangents for the bodies that have not converged (k > 0)."""
    for gi, grp in enumerate(engine.store.groups):
        c = ss.work[gi]
        if len(grp) and c.needs_K:
            t0 = time.perf_counter()
            w = c.which
            c2 = (ss.theta * ss.h) ** 2
            if w.size == len(grp):
                f_k, _ = internal_forces(engine, grp, c.u_k, True, c)
                c.f_k = f_k
                c.which = None
                if c.follow is not None:
                    c.follow.update(c.K, grp.X + c.u_k, grp.mass, c2)
            elif w.size:
                c.K_sub = tangent_subset(engine, grp, w, c.u_k[w])
                if c.follow is not None:
                    c.follow.update(c.K_sub, grp.X[w] + c.u_k[w], grp.mass[w], c2, which=w)
            stats.t_fem += time.perf_counter() - t0


def factor_keff(grp, K, which, scale, c2, perm, A, G, info, stats, inertia: InertiaRaise | None,
                work=None):
    """K_eff = M + c2 K of the group members ``which`` (K, A, G, info hold
    only them), Cholesky and boundary compliance. With an ``inertia`` policy a
    member whose K_eff is not positive definite (a mode its dead loads
    destabilise beyond the rotation, e.g. a sway at |sigma| ~ G), or is
    nearly singular (:meth:`InertiaRaise.nearly_singular`), has its
    inertia ``scale`` raised and is refactored: only the inertial forces of
    that body change (its residual uses the same scale, the raised part as
    a viscous term without the last step's velocity, see
    :func:`residuals`), which quasi-static loading leaves negligible. Else,
    or when that does not help, raises NumericalFailure naming the body."""
    CK.build_keff(K, grp.mass[which] * scale[which, None], c2, perm, A)
    CK.factor_boundary_compliance(A, 2 * grp.nb, G, info, work=work)
    for _ in range(inertia.max_raises if inertia is not None else 0):
        bad = np.flatnonzero((info >= 0) | inertia.nearly_singular(grp, G, which, scale, info))
        if not bad.size:
            break
        scale[which[bad]] *= inertia.factor
        A_bad = np.empty((bad.size,) + A.shape[1:])
        G_bad = np.empty((bad.size,) + G.shape[1:])
        info_bad = np.empty(bad.size, np.int64)
        CK.build_keff(np.ascontiguousarray(K[bad]), grp.mass[which[bad]] * scale[which[bad], None],
                      c2, perm, A_bad)
        CK.factor_boundary_compliance(A_bad, 2 * grp.nb, G_bad, info_bad)
        A[bad], G[bad], info[bad] = A_bad, G_bad, info_bad
        stats.inertia_raised += bad.size
    check_factor(grp, info, which, stats)


def refactor(grp, c: GroupWork, K_sub, which, c2, stats, inertia):
    """Factorise K_eff of the group members ``which`` (K_sub (len(which),
    2n, 2n) their tangents, rotation correction added) into c.A[which],
    c.G[which]; while their factorisations are kept across steps
    (``c.kept``), record what these are built from. c.A is only written
    once every factorisation succeeded."""
    A_sub = np.empty((which.size,) + c.A.shape[1:])
    G_sub = np.empty((which.size,) + c.G.shape[1:])
    info = np.empty(which.size, np.int64)
    factor_keff(grp, K_sub, which, c.mass_scale, c2, c.perm, A_sub, G_sub, info, stats,
                inertia)
    c.A[which] = A_sub
    c.G[which] = G_sub
    stats.bodies_factored += which.size
    if c.kept is not None:
        scale = c.mass_scale[which]
        c.kept.note(which, c.u_k[which], c.follow, c2, scale,
                    keff_diagonal(K_sub, grp.mass[which] * scale[:, None], c2))


def condense(engine, ss: StepState, params: StepPolicy, stats):
    """Factorise K_eff where needed, fill the boundary compliances G_b and
    the free velocities of every soft group."""
    h, th = ss.h, ss.theta
    lay = ss.lay
    for gi, grp in enumerate(engine.store.groups):
        B = len(grp)
        if B == 0:
            continue
        c = ss.work[gi]
        t0 = time.perf_counter()
        w = c.which
        c2 = (th * h) ** 2
        keep = params.factor_reuse is not None and grp.material.model != "linear"
        if c.needs_factor and w is None:
            if c.follow:
                c.follow.add_tangent(c.K)
            redo = None
            # later iterations refactor the bodies not yet converged
            # (per-body Newton): a kept factorisation is for the first only
            if keep and c.first and c.kept is not None:
                diag = keff_diagonal(c.K, grp.mass * c.mass_scale[:, None], c2)
                redo = stale(c.kept, diag, c.follow.rotation_stiffness(c2), c.mass_scale,
                             params.factor_reuse)
                c.kept.tick()
                c.kept_now = np.ones(B, bool)
                c.kept_now[redo] = False
            if redo is None:
                # A is overwritten in place: until it is whole again it
                # factors nothing a later step could keep
                backoff = None if c.kept is None else c.kept.backoff
                c.kept = None
                G = lay.group_G(gi, grp)
                factor_keff(grp, c.K, np.arange(B), c.mass_scale, c2, c.perm, c.A, G,
                            c.info, stats, params.inertia, work=c.T)
                c.G = G.copy()
                stats.bodies_factored += B
                if keep:
                    c.kept = FactorRecord.empty(B, grp.n)
                    c.kept.note(np.arange(B), c.u_k, c.follow, c2, c.mass_scale,
                                keff_diagonal(c.K, grp.mass * c.mass_scale[:, None], c2))
                    if backoff is not None:
                        c.kept.backoff[...] = backoff
            else:
                if redo.size:
                    refactor(grp, c, np.ascontiguousarray(c.K[redo]), redo, c2, stats,
                             params.inertia)
                stats.bodies_kept += B - redo.size
                lay.group_G(gi, grp)[...] = c.G
            c.h_linear = (h, th) if grp.material.model == "linear" else None
        elif c.needs_factor and w.size:
            if c.follow:
                c.follow.add_tangent(c.K_sub, w)
            if not keep:
                c.kept = None
            refactor(grp, c, c.K_sub, w, c2, stats, params.inertia)
            lay.group_G(gi, grp)[...] = c.G
        else:
            lay.group_G(gi, grp)[...] = c.G
        c.needs_factor = False
        rhs = c.R[:, c.perm].copy()
        CK.cholesky_solve(c.A, rhs)
        corr = np.empty_like(rhs)
        corr[:, c.perm] = rhs
        vf = ss.v_k[gi].reshape(B, -1) - corr
        ss.vfree_full[gi] = vf
        vb = vf.reshape(B, grp.n, 2)[:, grp.boundary, :]
        lay.group_dofs(gi, grp, lay.vfree)[...] = vb.reshape(B, -1)
        stats.t_condensation += time.perf_counter() - t0


def contact_solve(engine, ss: StepState, r, stats, max_sweeps=None, grace=None,
                  check_penetration=True, tol=None, method="nlgs"):
    """NLGS on the current problem (at most ``max_sweeps``, default the
    settings' cap), then the soft bodies' velocities
    ``v = v_free + K_eff^-1 H^T r`` (ss.v_k, ss.P_full updated).
    Returns (r, largest theta h |v| over the bodies, m). With a
    ``max_sweeps`` of its own (the quasi-static integrator's), a cap hit
    under ``cap_is_failure`` raises SweepCapHit at once: the step will be
    refused anyway, and the remaining Newton iterations would be wasted.
    With ``grace`` (a :class:`PenetrationGrace`, or None) a capped solve whose
    norm is met and whose penetration is within grace x penetration_tol is
    kept: the next step's Signorini condition (its gap starts negative)
    pushes the contact out. ``check_penetration`` False: the solve stops on
    its norm alone (the deepest penetration is still reported in
    stats.penetration; see StepPolicy.defer_penetration). ``tol``: the
    solve's NLGS tolerance (default the settings' tol; see
    :func:`solve_tolerance`). ``method``: the contact solve, as
    :func:`~deckrun.solver.contact_solve.resolve_method` chose it for the
    step."""
    s = engine.settings
    tol = s.tol if tol is None else tol
    cap = s.max_sweeps if max_sweeps is None else min(max_sweeps, s.max_sweeps)
    st = engine.store
    lay, prob = ss.lay, ss.prob
    h, th = ss.h, ss.theta
    t0 = time.perf_counter()
    prob.G = lay.G
    prob.vfree = lay.vfree
    pen_tol = engine.penetration_tol()
    out, newton = solve_contacts(
        prob, r, method, s.newton_after, s.newton_set_max, tol=tol, norm=s.norm, max_sweeps=cap,
        check_every=s.check_every, relax=s.relax, scramble=s.scramble,
        anderson=s.anderson, rng_state=engine.rng_state,
        penetration_tol=pen_tol if check_penetration else None,
        vary_order=s.anderson_order == "varied")
    stats.t_nlgs += time.perf_counter() - t0
    stats.newton_solves += newton.solves
    stats.newton_set_iterations += newton.iterations
    stats.newton_fallbacks += newton.fallbacks
    r = out.r
    stats.sweeps += out.sweeps
    stats.sweeps_last = out.sweeps
    stats.error = out.error
    stats.penetration = out.penetration
    stats.converged = out.converged
    stats.tangential_updates += out.tangential_updates
    if not out.converged and grace is not None and grace.keeps(out.error, out.penetration, tol,
                                                                pen_tol):
        stats.penetration_graced += 1
    elif not out.converged:
        stats.cap_hit = True
        if max_sweeps is not None and s.cap_is_failure:
            raise SweepCapHit(f"NLGS hit max_sweeps = {cap} "
                              f"({cap_reason(engine, out.error, out.penetration, tol)}) at step "
                              f"{stats.step}")
    t0 = time.perf_counter()
    p = np.zeros_like(lay.vfree)
    if prob.nc:
        NK.contact_space_impulse_kernel(r, prob.sb, prob.ld, prob.cn, prob.ct, lay.dof_off, p,
                                        not np.all(prob.mu == 0.0))
    move = 0.0
    for gi, grp in enumerate(st.groups):
        B = len(grp)
        if B == 0:
            continue
        c = ss.work[gi]
        pb = lay.group_dofs(gi, grp, p)
        Pf = np.zeros((B, grp.n, 2))
        Pf[:, grp.boundary, :] = pb.reshape(B, grp.nb, 2)
        ss.P_full[gi] = Pf.reshape(B, -1)
        rhs = ss.P_full[gi][:, c.perm].copy()
        CK.cholesky_solve(c.A, rhs)
        corr = np.empty_like(rhs)
        corr[:, c.perm] = rhs
        ss.v_k[gi] = (ss.vfree_full[gi] + corr).reshape(B, grp.n, 2)
        move = max(move, th * h * float(np.abs(ss.v_k[gi]).max()))
    stats.t_condensation += time.perf_counter() - t0
    ss.vc = out.vc
    nr = len(st.rigid)
    if nr:
        dof = lay.dof_off[lay.rigid_sbody0:lay.rigid_sbody0 + nr]
        vrig = np.stack([out.vc[dof + j] for j in range(3)], 1)
        move = max(move, th * h * float(np.max(np.abs(vrig[:, :2]).max(1)
                                               + np.abs(vrig[:, 2]) * st.rigid.radius)))
    return r, move


def redetect(engine, ss: StepState, r, alert, stats, max_sweeps=None, grace=None,
             check_penetration=True, tol=None, method="nlgs"):
    """A pair farther than alert at q_m could close within the step: detect
    again at q_m with the larger ``alert``, carry the reactions of the
    contacts found again, and re-solve."""
    t0 = time.perf_counter()
    keys_old = engine.contact_keys(ss.contacts)
    contacts = engine.detect(alert, ss.rp_m, ss.ra_m, ss.soft_xm, ss.wall_shift, ss.cell_m)
    keys_new = engine.contact_keys(contacts)
    r_new = np.zeros((contacts.nc, 2))
    if keys_old.size and keys_new.size:
        o = np.argsort(keys_old)
        pos = np.minimum(np.searchsorted(keys_old[o], keys_new), keys_old.size - 1)
        hit = keys_old[o][pos] == keys_new
        r_new[hit] = r[o[pos[hit]]]
    ss.contacts = contacts
    ss.prob = engine.build_problem(ss.lay, contacts, ss.rp_m, ss.h, engine.mu_pp, engine.mu_pw,
                                    theta=ss.theta)
    stats.redetections += 1
    stats.t_detection += time.perf_counter() - t0
    r, _ = contact_solve(engine, ss, r_new, stats, max_sweeps, grace, check_penetration, tol,
                         method)
    return r


def update_state(engine, ss: StepState, r, stats):
    """``q_{n+1}``, ``v_{n+1}`` of every body and wall, and the contact
    state users read (forces, status, end-of-step gaps)."""
    st = engine.store
    lay, contacts, prob = ss.lay, ss.contacts, ss.prob
    h, th = ss.h, ss.theta
    vc = ss.vc if ss.vc is not None else lay.vfree
    if contacts.nc == 0:
        vc = lay.vfree
    nr = len(st.rigid)
    rv = st.rigid.velocity
    new_rv = None
    if nr:
        dof = lay.dof_off[lay.rigid_sbody0:lay.rigid_sbody0 + nr]
        new_rv = np.stack([vc[dof + j] for j in range(3)], 1)
    for gi, grp in enumerate(st.groups):
        if len(grp) == 0:
            continue
        if not np.all(np.isfinite(ss.v_k[gi])):
            bad = int(grp.ids[np.flatnonzero(~np.all(np.isfinite(ss.v_k[gi]), axis=(1, 2)))[0]])
            raise NumericalFailure(f"non-finite velocity of body {bad} at step {stats.step}; "
                                   "reduce h")
    if new_rv is not None and not np.all(np.isfinite(new_rv)):
        bad = int(st.rigid.ids[np.flatnonzero(~np.all(np.isfinite(new_rv), axis=1))[0]])
        raise NumericalFailure(f"non-finite velocity of rigid body {bad} at step {stats.step}")
    for gi, grp in enumerate(st.groups):
        if len(grp) == 0:
            continue
        grp.u = grp.u + h * ((1 - th) * grp.v + th * ss.v_k[gi])
        grp.v = ss.v_k[gi]
        grp.f_int = ss.work[gi].f_k.copy()
    if nr:
        st.rigid.position = st.rigid.position + h * ((1 - th) * rv[:, :2] + th * new_rv[:, :2])
        st.rigid.angle = st.rigid.angle + h * ((1 - th) * rv[:, 2] + th * new_rv[:, 2])
        st.rigid.velocity = new_rv
    for w, wall in enumerate(st.walls):
        sbw = lay.wall_sbody[w]
        if sbw >= 0:
            s_new = float(vc[lay.dof_off[sbw]])
            s_old = wall.normal_speed
            wall.translate(h * ((1 - th) * s_old + th * s_new) * wall.normal)
            wall.velocity = s_new * wall.normal
        else:
            wall.translate(h * wall.velocity)
    if st.cell is not None:
        if lay.cell_sbody >= 0:
            st.cell.advance_strain(h, th, float(vc[lay.dof_off[lay.cell_sbody]]))
        else:
            st.cell.advance(h)
    status, un = contact_status(st, ss, r, vc)
    p_last = np.zeros_like(lay.vfree)
    if contacts.nc:
        NK.contact_space_impulse_kernel(r, prob.sb, prob.ld, prob.cn, prob.ct, lay.dof_off, p_last,
                                        not np.all(prob.mu == 0.0))
    engine.record_step(lay, contacts, r, status, contacts.gap + th * h * un, h, p_last,
                       stats.cap_hit)
    stats.time = engine.time
    stats.n_contacts = contacts.nc
    stats.n_active = int(np.count_nonzero(status))
    stats.n_stick = int(np.count_nonzero(status == 1))
    stats.n_slip = int(np.count_nonzero(status == 2))


def contact_status(st, ss: StepState, r, vc):
    """Status (nc,) int8 of every contact -- open (no load); slip when on
    the Coulomb cone and sliding (|u_t| above 1e-9 of the largest
    contact-space speed + |g| h); else stick; frictionless contacts that
    carry load report slip -- and the end-of-step normal velocities (nc,)."""
    contacts, prob, lay = ss.contacts, ss.prob, ss.lay
    un = prob.ukn.copy()
    status = np.zeros(contacts.nc, np.int8)
    if not contacts.nc:
        return status, un
    used = prob.sb >= 0
    idx = np.where(used, lay.dof_off[np.maximum(prob.sb, 0)] + prob.ld, 0)
    un += np.sum(np.where(used, prob.cn * vc[idx], 0.0), axis=1)
    ut = prob.ukt.copy()
    ut += np.sum(np.where(used, prob.ct * vc[idx], 0.0), axis=1)
    vscale = 1e-9 * (np.abs(vc).max(initial=0.0) + np.abs(prob.ukt).max(initial=0.0)
                     + np.linalg.norm(st.gravity) * ss.h) + 1e-300
    on_cone = np.abs(r[:, 1]) >= prob.mu * r[:, 0] * (1 - 1e-9)
    sliding = (prob.mu == 0.0) | (on_cone & (np.abs(ut) > vscale))
    status[r[:, 0] > 0.0] = 1
    status[(r[:, 0] > 0.0) & sliding] = 2
    return status, un


# ---------------------------------------------------------------- FEM access
def check_factor(grp, info, which, stats):
    bad = np.flatnonzero(info >= 0)
    if bad.size:
        raise NumericalFailure(
            f"K_eff of body {int(grp.ids[which[bad[0]]])} is not positive definite at step "
            f"{stats.step} (Cholesky row {int(info[bad[0]])}); the tangent lost stability: "
            "reduce h or the loading rate")


def tangent_subset(engine, grp, which, u_sub):
    """Tangent (len(which), 2n, 2n) of the group members ``which``."""
    from deckrun.fem.assembly import internal_force_and_tangent
    try:
        _, K = internal_force_and_tangent(grp.formulation, grp.material,
                                          np.ascontiguousarray(grp.X[which]), grp.elements,
                                          np.ascontiguousarray(u_sub), need_tangent=True)
    except NumericalFailure as err:
        raise NumericalFailure(f"{err} (numbered within bodies {grp.ids[which].tolist()[:8]}.., "
                               f"step {engine.step_count + 1}); reduce h or the loading rate") from err
    return K


def internal_forces(engine, grp, u, need_K, c: GroupWork):
    """Internal force (B, 2n) and, if ``need_K``, tangent (B, 2n, 2n).

    Linear elasticity has f = K u with a constant K: it is assembled
    once and reused (a batched mat-vec instead of an assembly)."""
    from deckrun.fem.assembly import internal_force_and_tangent
    if grp.material.model == "linear":
        if c.K_linear is None:
            _, K = internal_force_and_tangent(grp.formulation, grp.material, grp.X, grp.elements,
                                              np.zeros_like(grp.X), need_tangent=True)
            c.K_linear = K.copy()
        c.K[...] = c.K_linear if need_K else c.K
        B = len(grp)
        np.matmul(c.K_linear, np.ascontiguousarray(u).reshape(B, -1, 1), out=c.f.reshape(B, -1, 1))
        return c.f, (c.K if need_K else None)
    try:
        f, K = internal_force_and_tangent(grp.formulation, grp.material, grp.X, grp.elements,
                                          np.ascontiguousarray(u), need_tangent=need_K,
                                          out_f=c.f, out_K=c.K if need_K else None)
    except NumericalFailure as err:
        raise NumericalFailure(f"{err} (group of body {int(grp.ids[0])}.., step "
                               f"{engine.step_count + 1}); reduce h or the loading rate") from err
    return f, K
