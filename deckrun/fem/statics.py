"""One deformable body without contacts: loads and static equilibrium by Newton.

``solve_static`` (load increments, line search) is the static solver of the
FEM verification tests (patch, Lamé, self-weight, convergence); the loads
(``pressure_load``, ``body_force_load``, ``applied_force``) and
``internal_force`` are shared with the single-body theta step of
``deckrun.testing.theta_step``.

Units: SI, per unit thickness (forces N/m, masses kg/m, pressures Pa).
State arrays: X, u, q, v are (n, 2); dof vectors are node-major (2n,).
``q`` denotes displacements from the reference configuration X (the
current positions are X + q).

Failures raise :class:`deckrun.errors.NumericalFailure` (never NaN): the
message names the body (``body`` argument, for the caller's numbering),
the load increment, the element when one inverts, and what to change;
the exception's ``state`` attribute holds the last good state (``u``
(n, 2)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import NumericalFailure
from .assembly import ElementInversion, internal_force_and_tangent
from .elements import formulation_data, quadrature, shape_functions
from .material import Material

# ---------------------------------------------------------------- loads

_GAUSS3 = (np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)]), np.array([5 / 9, 8 / 9, 5 / 9]))


def _edge_shape(nodes_per_edge: int, s: np.ndarray):
    """1D shapes on [-1, 1]; node order (a, b) or (a, mid, b)."""
    if nodes_per_edge == 2:
        return np.stack([(1 - s) / 2, (1 + s) / 2], 1), np.stack([-0.5 + 0 * s, 0.5 + 0 * s], 1)
    return (np.stack([s * (s - 1) / 2, 1 - s * s, s * (s + 1) / 2], 1),
            np.stack([s - 0.5, -2 * s, s + 0.5], 1))


def pressure_load(element_type: str, x: np.ndarray, polyline, p: float):
    """Follower pressure on a boundary polyline, its nodal forces and load stiffness.

    Parameters
    ----------
    element_type : "T3" (2-node segments) or "T6" (3-node segments: the
        polyline alternates corner, mid-side, corner, ...)
    x : (n, 2) current positions, m
    polyline : (k,) node indices, traversed with the body on the left (the
        ccw boundary, or a hole traversed clockwise)
    p : pressure, Pa; positive pushes into the body (against the outward normal)

    Returns
    -------
    f : (2n,) applied nodal force, N/m;  K : (2n, 2n) d f / d x (constant in x,
    conservative on closed loops), N/m^2.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    poly = np.asarray(polyline, dtype=np.int64)
    npe = 2 if element_type == "T3" else 3
    stride = npe - 1
    if (poly.size - 1) % stride != 0 or poly.size < npe:
        raise ValueError(f"a {element_type} pressure polyline needs 1 + {stride}k nodes, got {poly.size}")
    s, w = _GAUSS3
    N, dN = _edge_shape(npe, s)
    # f_I = -p sum_g w_g N_I R t_g, t = dx/ds, R t = (t_y, -t_x) (outward normal * ds)
    R = np.array([[0.0, 1.0], [-1.0, 0.0]])
    Kloc = -p * np.einsum("g,gI,gK,ik->IiKk", w, N, dN, R).reshape(2 * npe, 2 * npe)
    f = np.zeros(2 * n)
    K = np.zeros((2 * n, 2 * n))
    for j in range(0, poly.size - 1, stride):
        seg = poly[j:j + npe]
        dofs = (2 * seg[:, None] + np.arange(2)).ravel()
        f[dofs] += Kloc @ x[seg].ravel()
        K[np.ix_(dofs, dofs)] += Kloc
    return f, K


def body_force_load(formulation: str, X: np.ndarray, elements: np.ndarray, b) -> np.ndarray:
    """Nodal forces (2n,), N/m, of a body force b per unit reference volume, N/m^3.

    b : (2,) constant, or a callable b(Xq (N, 2)) -> (N, 2) evaluated at
    reference points (integrated with a degree-5 rule).
    """
    fd = formulation_data(formulation)
    X = np.asarray(X, dtype=float)
    elements = np.asarray(elements, dtype=np.int64)
    pts, w = quadrature("7")
    N, dN = shape_functions(fd.element_type, pts)
    Xe = X[elements]
    jX = np.linalg.det(np.einsum("mki,qka->mqia", Xe, dN))
    Xq = np.einsum("qk,mki->mqi", N, Xe)
    if callable(b):
        bq = np.asarray(b(Xq.reshape(-1, 2)), dtype=float).reshape(Xq.shape)
    else:
        bq = np.broadcast_to(np.asarray(b, dtype=float), Xq.shape)
    fe = np.einsum("q,mq,qk,mqi->mki", w, jX, N, bq)
    f = np.zeros((X.shape[0], 2))
    np.add.at(f, elements, fe)
    return f.ravel()


# ---------------------------------------------------------------- helpers

def applied_force(element_type, X, u, pressure, f_const, follower=True):
    """Applied force (2n,) N/m and its stiffness (2n, 2n) N/m^2 or None at
    displacement ``u (n, 2)``: the pressures ``(polyline, p Pa)`` plus the
    constant nodal force ``f_const (2n,)`` (or None).

    follower=False applies the pressures on the reference configuration
    (a dead load, no load stiffness): the small-strain convention.
    """
    f = np.zeros(2 * X.shape[0]) if f_const is None else np.array(f_const, dtype=float)
    K = None
    for poly, p in pressure:
        fp, Kp = pressure_load(element_type, X + u if follower else X, poly, p)
        f += fp
        if follower:
            K = Kp if K is None else K + Kp
    return f, K


def internal_force(formulation, material, X, elements, u, need_tangent=True):
    """Internal force (2n,) N/m and tangent (2n, 2n) N/m^2 (None unless
    ``need_tangent``) of one body at displacement ``u (n, 2)``; a
    non-finite force raises NumericalFailure."""
    f, K = internal_force_and_tangent(formulation, material, X[None], elements, u[None],
                                      need_tangent=need_tangent)
    if not np.all(np.isfinite(f)):
        raise NumericalFailure("non-finite internal force: the displacement or the material constants are not finite; reduce the time step")
    return f[0], (K[0] if need_tangent else None)


def failure_with_state(message: str, state) -> NumericalFailure:
    """NumericalFailure carrying ``state``: the last good (finite) state, for
    the caller to write before stopping."""
    exc = NumericalFailure(message)
    exc.state = state
    return exc


def solve_or_none(A, r):
    """``A^-1 r`` (dense), or None when A is singular."""
    try:
        return np.linalg.solve(A, r)
    except np.linalg.LinAlgError:
        return None


@dataclass
class StaticResult:
    """u (n, 2) displacements, m; f_int (2n,) internal force, N/m;
    reaction (2n,) = f_int - f_ext (the support reactions at prescribed
    dofs, ~0 elsewhere); iterations: Newton iterations over all steps."""

    u: np.ndarray
    f_int: np.ndarray
    reaction: np.ndarray
    iterations: int


def solve_static(formulation: str, material: Material, X, elements, *,
                 fixed_dofs=None, fixed_values=None, pressure=(), body_force=None,
                 u0=None, n_steps: int = 1, rtol: float = 1e-10, max_iter: int = 25,
                 follower: bool = True, max_cuts: int = 12, body: int = 0) -> StaticResult:
    """Static equilibrium f_int(u) = f_ext(u) by Newton with a line search
    and adaptive load increments.

    Parameters
    ----------
    formulation, material, X (n, 2), elements : the body
    fixed_dofs : (nd,) prescribed dof indices (node-major: 2*node + comp)
    fixed_values : (nd,) their final displacements, m (default 0)
    pressure : sequence of (polyline (k,), p Pa) follower pressures
        (see :func:`pressure_load`), scaled with the load factor
    follower : pressures follow the current boundary (True, with their load
        stiffness) or act on the reference boundary (False: small-strain
        problems such as the Lamé ring)
    body_force : (2,) N/m^3 or callable (see :func:`body_force_load`), scaled
    u0 : (n, 2) initial guess / starting displacement (default 0); the
        prescribed values ramp from u0 to fixed_values
    n_steps : initial number of equal load increments
    rtol : converged when |R_free|_inf <= rtol * max(|f_int|_inf, |f_ext|_inf),
        or when Newton stagnates at the round-off floor
    max_cuts : an increment whose Newton fails (no convergence in max_iter,
        or the prescribed increment inverts an element) is halved and
        retried from the last converged state, at most max_cuts times

    The first iteration of an increment applies the prescribed increment
    with the tangent prediction of the free dofs; every later correction
    is line-searched (halved until every element has J > 0 and the
    residual decreases).  Raises NumericalFailure (with ``.state``, the last
    converged displacement) when the increments cannot be cut further.
    """
    fd = formulation_data(formulation)
    X = np.asarray(X, dtype=float)
    elements = np.asarray(elements, dtype=np.int64)
    n = X.shape[0]
    ndof = 2 * n
    fixed = np.zeros(0, dtype=np.int64) if fixed_dofs is None else np.asarray(fixed_dofs, dtype=np.int64)
    vals = np.zeros(fixed.size) if fixed_values is None else np.broadcast_to(
        np.asarray(fixed_values, dtype=float), fixed.shape).copy()
    free = np.setdiff1d(np.arange(ndof), fixed)
    u = np.zeros(ndof) if u0 is None else np.array(u0, dtype=float).ravel()
    start = u[fixed].copy()
    f_body = None if body_force is None else body_force_load(formulation, X, elements, body_force)
    f_int, K = internal_force(formulation, material, X, elements, u.reshape(n, 2))
    ctx = dict(formulation=formulation, material=material, X=X, elements=elements,
               element_type=fd.element_type, fixed=fixed, free=free, pressure=pressure,
               follower=follower, f_body=f_body, rtol=rtol, max_iter=max_iter, body=body)
    total_iter = 0
    t_done, dt, cuts = 0.0, 1.0 / n_steps, 0
    while t_done < 1.0 - 1e-12:
        t = min(1.0, t_done + dt)
        target = start + t * (vals - start)
        ok, u_new, f_new, K_new, its, why = _newton_increment(ctx, t, target, u, f_int, K)
        total_iter += its
        if ok:
            u, f_int, K, t_done = u_new, f_new, K_new, t
            continue
        cuts += 1
        if cuts > max_cuts:
            raise failure_with_state(
                f"body {body}: static Newton failed at load factor {t:.4g} after {max_cuts} "
                f"increment cuts (last converged {t_done:.4g}): {why}; use more load steps, a "
                "finer mesh, or T3-ANP/T6 at nu -> 0.5", u.reshape(n, 2).copy())
        dt *= 0.5
    f_ext, _ = applied_force(fd.element_type, X, u.reshape(n, 2), list(pressure), f_body, follower)
    return StaticResult(u.reshape(n, 2), f_int, f_int - f_ext, total_iter)


def _newton_increment(ctx, t, target, u, f_int, K):
    """Newton on one load increment to load factor t.

    Returns (ok, u, f_int, K, iterations, reason-if-failed).
    """
    X, fixed, free = ctx["X"], ctx["fixed"], ctx["free"]
    n = X.shape[0]
    ndof = 2 * n
    body = ctx["body"]
    press = [(poly, t * p) for poly, p in ctx["pressure"]]
    fconst = None if ctx["f_body"] is None else t * ctx["f_body"]
    r_prev = np.inf
    rnorm = np.inf
    for it in range(ctx["max_iter"]):
        f_ext, K_ext = applied_force(ctx["element_type"], X, u.reshape(n, 2), press, fconst,
                                 ctx["follower"])
        R = f_int - f_ext
        Kt = K if K_ext is None else K - K_ext
        dc = target - u[fixed]
        moving = bool(np.any(dc))
        scale = max(np.abs(f_int).max(), np.abs(f_ext).max(), 1e-300)
        rnorm = np.abs(R[free]).max() if free.size else 0.0
        if not moving:
            if rnorm <= ctx["rtol"] * scale:
                return True, u, f_int, K, it, ""
            # stagnation at the round-off floor (nu -> 0.5, fine meshes):
            # Newton converges quadratically, so a small residual that stops
            # decreasing is as good as it gets
            if it > 1 and rnorm <= 1e-7 * scale and rnorm >= 0.25 * r_prev:
                return True, u, f_int, K, it, ""
            r_prev = rnorm
        du = np.zeros(ndof)
        du[fixed] = dc
        if free.size:
            sol = solve_or_none(Kt[np.ix_(free, free)], -(R[free] + Kt[np.ix_(free, fixed)] @ dc))
            if sol is None or not np.all(np.isfinite(sol)):
                raise failure_with_state(
                    f"body {body}: singular tangent at load factor {t:.4g} (rigid-body mode "
                    "not constrained, or a mechanism); fix enough dofs to remove rigid motions",
                    u.reshape(n, 2).copy())
            du[free] = sol
        if (not moving and it > 0
                and np.abs(du).max() <= 1e-12 * max(np.abs(u).max(), 1e-300)):
            return True, u, f_int, K, it, ""
        if moving:
            # the prescribed increment must be applicable as a whole
            try:
                f_int, K = internal_force(ctx["formulation"], ctx["material"], X, ctx["elements"],
                                     (u + du).reshape(n, 2))
            except ElementInversion as exc:
                return (False, u, f_int, K, it + 1,
                        f"the prescribed increment inverts element {exc.element} "
                        f"(det F = {exc.J:.3g})")
            u = u + du
            continue
        res = _line_search(ctx, u, du, R, press, fconst)
        if res is None:
            return False, u, f_int, K, it + 1, "every step length inverts an element"
        u, f_int, K, inv = res
    return (False, u, f_int, K, ctx["max_iter"],
            f"no convergence in {ctx['max_iter']} iterations (residual {rnorm:.3g})")


def _line_search(ctx, u, du, R, press, fconst):
    """Backtracking on the residual max-norm; keeps every J > 0.

    Returns (u, f_int, K, last ElementInversion or None), or None when every
    step length inverts an element.
    """
    X, free = ctx["X"], ctx["free"]
    n = X.shape[0]
    r0 = np.abs(R[free]).max() if free.size else 0.0
    alpha = 1.0
    best = None
    inverted = None
    for _ in range(40):
        ut = u + alpha * du
        try:
            f_t, K_t = internal_force(ctx["formulation"], ctx["material"], X, ctx["elements"],
                                 ut.reshape(n, 2))
        except ElementInversion as exc:
            inverted = exc
            alpha *= 0.5
            continue
        f_ext, _ = applied_force(ctx["element_type"], X, ut.reshape(n, 2), press, fconst,
                             ctx["follower"])
        r = np.abs((f_t - f_ext)[free]).max()
        if best is None or r < best[0]:
            best = (r, ut, f_t, K_t)
        if r <= (1.0 - 1e-4 * alpha) * r0 or alpha < 1.0 / 64:
            return best[1], best[2], best[3], inverted
        alpha *= 0.5
    if best is not None:
        return best[1], best[2], best[3], inverted
    return None


__all__ = ["StaticResult", "applied_force", "body_force_load", "failure_with_state",
           "internal_force", "pressure_load", "solve_or_none", "solve_static"]
