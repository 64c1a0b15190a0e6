"""The Moreau-Jean theta step of one deformable body without contacts.

A fixture for the checks that the product's step cannot host: a step toward
inversion (tests/verification/test_fem_extremes.py) and the follower
pressure's load stiffness (tests/verification/test_fem_dynamics.py), since
the Engine has no pressure loads. The product steps bodies, with or without
contacts, in ``deckrun.solver``; its energy, convergence-order and momentum
checks drive the Engine (tests/verification/test_fem_dynamics.py). Units SI, per unit thickness; state arrays (n, 2), dof
vectors node-major (2n,). Failures raise NumericalFailure whose ``state``
is ``(q_n, v_n)``, the state at the start of the step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deckrun.fem.assembly import ElementInversion
from deckrun.fem.elements import formulation_data
from deckrun.fem.material import Material
from deckrun.fem.statics import applied_force, failure_with_state, internal_force, solve_or_none


@dataclass
class ThetaStepResult:
    """q (n, 2) displacements and v (n, 2) velocities at the end of the
    step (m, m/s); iterations: Newton iterations; residual: final |R_free|_inf."""

    q: np.ndarray
    v: np.ndarray
    iterations: int
    residual: float


def theta_step(formulation: str, material: Material, X, elements, mass, q_n, v_n,
               h: float, theta: float, *, f_ext=None, pressure=(), fixed_dofs=None,
               fixed_velocities=None, rtol: float = 1e-10, max_iter: int = 30,
               body: int = 0, step: int | None = None) -> ThetaStepResult:
    """One Moreau–Jean theta step of one body without contacts.

    Solves R(v) = M (v - v_n) - h [(1 - theta) F_n + theta F(q(v))] = 0,
    q(v) = q_n + h [(1 - theta) v_n + theta v], F = f_ext - f_int, by Newton
    with K_eff = M + (theta h)^2 (K_t - K_load).

    Parameters
    ----------
    mass : (n,) lumped nodal masses (kg/m) or (2n, 2n) consistent mass
    q_n, v_n : (n, 2) displacement and velocity at the start of the step
    h : time step, s;  theta : in [0.5, 1]
    f_ext : (2n,) constant applied nodal force, N/m (e.g. body_force_load)
    pressure : sequence of (polyline, p) follower pressures (evaluated at
        q_n for F_n and at q(v) for the end of the step)
    fixed_dofs, fixed_velocities : dofs with prescribed velocity (m/s)

    Raises NumericalFailure if Newton fails (the message suggests a
    smaller h) or every step length inverts an element.
    """
    if not (0.5 <= theta <= 1.0):
        raise ValueError(f"theta must be in [0.5, 1] (got {theta})")
    if not (h > 0):
        raise ValueError(f"time step h must be > 0 (got {h})")
    fd = formulation_data(formulation)
    X = np.asarray(X, dtype=float)
    elements = np.asarray(elements, dtype=np.int64)
    n = X.shape[0]
    ndof = 2 * n
    mass = np.asarray(mass, dtype=float)
    M = np.diag(np.repeat(mass, 2)) if mass.ndim == 1 else mass
    q_n = np.asarray(q_n, dtype=float).ravel()
    v_n = np.asarray(v_n, dtype=float).ravel()
    fixed = np.zeros(0, dtype=np.int64) if fixed_dofs is None else np.asarray(fixed_dofs, dtype=np.int64)
    free = np.setdiff1d(np.arange(ndof), fixed)
    where = f"step {step}" if step is not None else "theta step"
    start_state = (q_n.reshape(n, 2).copy(), v_n.reshape(n, 2).copy())

    f_int_n, _ = internal_force(formulation, material, X, elements, q_n.reshape(n, 2), need_tangent=False)
    fe_n, _ = applied_force(fd.element_type, X, q_n.reshape(n, 2), pressure, f_ext)
    F_n = fe_n - f_int_n

    v = v_n.copy()
    if fixed.size:
        v[fixed] = 0.0 if fixed_velocities is None else fixed_velocities
    q_of = lambda vv: q_n + h * ((1 - theta) * v_n + theta * vv)  # noqa: E731
    try:
        f_int, K = internal_force(formulation, material, X, elements, q_of(v).reshape(n, 2))
    except ElementInversion:
        # the predictor v = v_n inverts an element: start instead from the
        # velocity that keeps q(v) = q_n, which is admissible
        v = -(1 - theta) / theta * v_n
        if fixed.size:
            v[fixed] = 0.0 if fixed_velocities is None else fixed_velocities
        try:
            f_int, K = internal_force(formulation, material, X, elements, q_of(v).reshape(n, 2))
        except ElementInversion as exc:
            raise failure_with_state(
                f"body {body}, {where}: element {exc.element} is inverted (det F = "
                f"{exc.J:.3g}) even with the prescribed velocities; reduce the time step h",
                start_state) from exc
    c = (theta * h) ** 2
    rnorm = np.inf
    r_prev = np.inf
    for it in range(1, max_iter + 1):
        fe, Ke = applied_force(fd.element_type, X, q_of(v).reshape(n, 2), pressure, f_ext)
        R = M @ (v - v_n) - h * ((1 - theta) * F_n + theta * (fe - f_int))
        scale = max(np.abs(M @ v).max(), np.abs(M @ v_n).max(),
                    h * np.abs(f_int).max(), h * np.abs(fe).max(), 1e-300)
        rnorm = np.abs(R[free]).max() if free.size else 0.0
        # converged, or stagnating at the round-off floor (see solve_static)
        if rnorm <= rtol * scale or (it > 1 and rnorm <= 1e-7 * scale and rnorm >= 0.25 * r_prev):
            return ThetaStepResult(q_of(v).reshape(n, 2), v.reshape(n, 2), it - 1, rnorm)
        r_prev = rnorm
        Keff = M + c * (K if Ke is None else K - Ke)
        dv = np.zeros(ndof)
        sol = solve_or_none(Keff[np.ix_(free, free)], -R[free])
        if sol is None or not np.all(np.isfinite(sol)):
            raise failure_with_state(f"body {body}, {where}: singular K_eff = M + (theta h)^2 K; "
                           "check the mass (all nodes need mass) or reduce h", start_state)
        dv[free] = sol
        # correction at round-off level of the velocity: converged (the
        # residual floor can exceed rtol * scale at nu -> 0.5)
        if it > 1 and np.abs(dv).max() <= 1e-12 * max(np.abs(v).max(), np.abs(v_n).max(), 1e-300):
            return ThetaStepResult(q_of(v).reshape(n, 2), v.reshape(n, 2), it, rnorm)
        # line search on dv: keep J > 0, prefer a residual decrease
        alpha = 1.0
        accepted = None
        inverted = None
        for _ in range(40):
            vt = v + alpha * dv
            try:
                ft, Kt = internal_force(formulation, material, X, elements, q_of(vt).reshape(n, 2))
            except ElementInversion as exc:
                inverted = exc
                alpha *= 0.5
                continue
            fet, _ = applied_force(fd.element_type, X, q_of(vt).reshape(n, 2), pressure, f_ext)
            Rt = M @ (vt - v_n) - h * ((1 - theta) * F_n + theta * (fet - ft))
            rt = np.abs(Rt[free]).max()
            if accepted is None or rt < accepted[0]:
                accepted = (rt, vt, ft, Kt)
            if rt <= (1 - 1e-4 * alpha) * rnorm or alpha < 1.0 / 32:
                break
            alpha *= 0.5
        if accepted is None:
            raise failure_with_state(
                f"body {body}, {where}: every Newton step length inverts element "
                f"{inverted.element} (det F = {inverted.J:.3g}); reduce the time step h "
                "(e.g. by sqrt 2) or refine the mesh", start_state)
        _, v, f_int, K = accepted
    raise failure_with_state(
        f"body {body}, {where}: theta-method Newton did not converge in {max_iter} "
        f"iterations (residual {rnorm:.3g}); reduce the time step h (e.g. by sqrt 2)",
        start_state)


__all__ = ["ThetaStepResult", "theta_step"]
