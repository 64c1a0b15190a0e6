"""Bulk modulus of a recorded compaction and the paper's compaction model.

The model is REFERENCE.md §A ("Compaction model", the seed's Eqs. Pgsd,
Pglobal and Kglobal with their typos corrected):

    c(n_s)  = (n_s / 2) sin(2 pi / n_s)                 (disk: pi)
    P_sd/E  = phi ln(phi / phi_0) / c
    A       = (phi_max - phi_0) / (4 phi_0)
    P/E     = -(A / c) [Z_0 + xi (phi - phi_0)^a] phi ln((phi_max - phi) / (phi_max - phi_0))
    K/E     ~  (A / c) [Z_0 + xi (phi - phi_0)^a] phi^2 / (phi_max - phi)

phi_max is the only parameter fitted to P(phi); Z_0 and phi_0 come from the
jammed state, a = 0.5, and xi from Z(phi): the paper defines it from the end
points, xi = (Z_max - Z_0)/(phi_max - phi_0)^a (:func:`xi_end_points`); a
least-squares fit of Z(phi) over every sample (:func:`fit_coordination`) is
ours; :func:`xi_estimates` gives both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def shape_factor(n_sides: int) -> float:
    """c(n_s) = (n_s / 2) sin(2 pi / n_s); pentagon 2.377641, disk (n_s = 0) pi.

    The particle area is V_p = c d^2 / 4 for a circumdiameter d.
    """
    if n_sides == 0:
        return float(np.pi)
    if n_sides < 3:
        raise ValueError(f"a polygon needs at least 3 sides, got {n_sides}")
    return float(0.5 * n_sides * np.sin(2.0 * np.pi / n_sides))


def bulk_modulus(phi, pressure, window: int = 7, order: int = 2):
    """K = phi dP/dphi = dP/d(ln phi) from a recorded (phi, P) series.

    Robust finite differences: the series is sorted by phi, samples with
    equal phi (a stalled compaction) are merged into their mean P, and at
    each sample a polynomial of degree ``order`` in x = ln(phi) is fitted by
    least squares to the ``window`` nearest samples (a Savitzky-Golay filter
    on a non-uniform grid; one-sided at the ends). K is its slope at that
    sample. Exact for P = a + b ln(phi) (K = b) at any order >= 1, and
    insensitive to noise at the scale of the window. Being a local fit, it
    smooths the divergence at phi_max over the window.

    Parameters
    ----------
    phi : ndarray(shape=[n])       packing fractions (dimensionless)
    pressure : ndarray(shape=[n])  pressures (Pa, or P/E to get K/E)
    window : int                   samples per local fit (>= order + 1)
    order : int                    polynomial degree of the local fit (>= 1)

    Returns
    -------
    phi : ndarray(shape=[m])  sorted distinct packing fractions
    P : ndarray(shape=[m])    pressure at each (mean over merged samples)
    K : ndarray(shape=[m])    bulk modulus, units of P (NaN when m < order + 1)
    """
    phi = np.asarray(phi, dtype=np.float64).ravel()
    p = np.asarray(pressure, dtype=np.float64).ravel()
    if phi.shape != p.shape:
        raise ValueError(f"phi and P must have the same length, got {phi.size} and {p.size}")
    if order < 1:
        raise ValueError(f"the local fit needs order >= 1, got {order}")
    window = max(int(window), order + 1)
    keep = np.isfinite(phi) & np.isfinite(p) & (phi > 0)
    phi, p = phi[keep], p[keep]
    phi_u, inverse = np.unique(phi, return_inverse=True)
    p_u = np.bincount(inverse, weights=p) / np.bincount(inverse)
    m = phi_u.size
    k = np.full(m, np.nan)
    if m < order + 1:
        return phi_u, p_u, k
    x = np.log(phi_u)
    w = min(window, m)
    for s in range(m):
        lo = min(max(s - w // 2, 0), m - w)
        xs = x[lo:lo + w] - x[s]
        scale = np.abs(xs).max() or 1.0
        coeffs = np.polynomial.polynomial.polyfit(xs / scale, p_u[lo:lo + w], order)
        k[s] = coeffs[1] / scale
    return phi_u, p_u, k


def pressure_small_deformation(phi, phi_jam: float, n_sides: int):
    """Small-deformation limit P_sd / E = phi ln(phi / phi_0) / c(n_s).

    ``phi`` may be an array; zero at phi_0.
    """
    phi = np.asarray(phi, dtype=np.float64)
    return phi * np.log(phi / phi_jam) / shape_factor(n_sides)


def _coordination_factor(phi, phi_jam, z_jam, xi, exponent):
    dphi = np.maximum(np.asarray(phi, dtype=np.float64) - phi_jam, 0.0)
    return z_jam + xi * dphi ** exponent


def pressure_model(phi, phi_jam: float, phi_max: float, n_sides: int,
                   z_jam: float = 4.0, xi: float = 5.1, exponent: float = 0.5):
    """Compaction model P / E (dimensionless), corrected Eq. Pglobal.

    P/E = -(A / c) [Z_0 + xi (phi - phi_0)^a] phi ln((phi_max - phi)/(phi_max - phi_0)),
    A = (phi_max - phi_0) / (4 phi_0). Defined for phi_0 <= phi < phi_max;
    (phi - phi_0) is clipped at 0 below jamming.
    """
    phi = np.asarray(phi, dtype=np.float64)
    a = (phi_max - phi_jam) / (4.0 * phi_jam)
    z = _coordination_factor(phi, phi_jam, z_jam, xi, exponent)
    with np.errstate(invalid="ignore", divide="ignore"):
        return -(a / shape_factor(n_sides)) * z * phi * np.log(
            (phi_max - phi) / (phi_max - phi_jam))


def model_phi_at_pressure(p_over_e: float, phi_jam: float, phi_max: float, n_sides: int,
                          z_jam: float = 4.0, xi: float = 5.1, exponent: float = 0.5) -> float:
    """The packing fraction at which :func:`pressure_model` reaches ``p_over_e``.

    The model rises monotonically from 0 at phi_0 to infinity at phi_max
    (each of its factors grows with phi), so the root in (phi_0, phi_max)
    is unique (Brent's method, to round-off). NaN for a P/E that is not
    finite and positive, or a phi_max not above phi_0.
    """
    from scipy import optimize    # deferred: keeps `import deckrun.analysis` light

    if not (math.isfinite(p_over_e) and p_over_e > 0 and phi_max > phi_jam):
        return math.nan

    def excess(phi):
        return float(pressure_model(phi, phi_jam, phi_max, n_sides, z_jam, xi, exponent)) - p_over_e

    # the model is finite up to phi_max less round-off; this side is above any P/E of a run
    top = phi_max - 1e-12 * (phi_max - phi_jam)
    if excess(top) <= 0.0:
        return math.nan
    return float(optimize.brentq(excess, phi_jam, top, xtol=1e-14, rtol=1e-14))


def bulk_modulus_model(phi, phi_jam: float, phi_max: float, n_sides: int,
                       z_jam: float = 4.0, xi: float = 5.1, exponent: float = 0.5):
    """Compaction model K / E (dimensionless), corrected Eq. Kglobal.

    K/E ~ (A / c) [Z_0 + xi (phi - phi_0)^a] phi^2 / (phi_max - phi); the
    paper's approximation of phi d(P/E)/dphi (terms in phi ln phi dropped).
    """
    phi = np.asarray(phi, dtype=np.float64)
    a = (phi_max - phi_jam) / (4.0 * phi_jam)
    z = _coordination_factor(phi, phi_jam, z_jam, xi, exponent)
    return (a / shape_factor(n_sides)) * z * phi ** 2 / (phi_max - phi)


@dataclass(frozen=True)
class CoordinationFit:
    """Z - Z_0 = xi (phi - phi_0)^a fitted to a (phi, Z) series.

    Attributes: xi, exponent (a), z_jam (Z_0), phi_jam (phi_0), rms (residual of Z).
    """

    xi: float
    exponent: float
    z_jam: float
    phi_jam: float
    rms: float


def fit_coordination(phi, z, phi_jam: float, z_jam: float | None = None,
                     exponent: float | None = 0.5) -> CoordinationFit:
    """Fit Z - Z_0 = xi (phi - phi_0)^a (the paper: a = 0.5, xi ~ 5.1).

    Parameters
    ----------
    phi, z : ndarray(shape=[n])  recorded packing fractions and coordination
    phi_jam : float              phi_0
    z_jam : float or None        Z_0; None fits it too
    exponent : float or None     a; None fits it too (scipy.optimize.curve_fit)

    With a fixed, (xi, Z_0) are linear least squares; with a free the fit is
    nonlinear, started from a = 0.5. Samples below phi_0 are ignored.
    """
    from scipy import optimize    # deferred: keeps `import deckrun.analysis` light

    phi = np.asarray(phi, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    keep = np.isfinite(phi) & np.isfinite(z) & (phi >= phi_jam)
    phi, z = phi[keep], z[keep]
    dphi = phi - phi_jam

    if exponent is not None:
        basis = dphi ** exponent
        if z_jam is None:
            (xi, z0), *_ = np.linalg.lstsq(np.column_stack([basis, np.ones_like(basis)]),
                                           z, rcond=None)
        else:
            z0 = z_jam
            xi = float(basis @ (z - z0) / (basis @ basis))
        a = exponent
    else:
        if z_jam is None:
            def model(d, xi_, a_, z0_):
                return z0_ + xi_ * d ** a_
            p0 = (5.0, 0.5, float(z.min()))
            (xi, a, z0), _ = optimize.curve_fit(model, dphi, z, p0=p0, maxfev=20000)
        else:
            z0 = z_jam

            def model(d, xi_, a_):
                return z0 + xi_ * d ** a_
            (xi, a), _ = optimize.curve_fit(model, dphi, z, p0=(5.0, 0.5), maxfev=20000)
    resid = z - (z0 + xi * dphi ** a)
    rms = float(np.sqrt(np.mean(resid ** 2))) if resid.size else float("nan")
    return CoordinationFit(float(xi), float(a), float(z0), float(phi_jam), rms)


def xi_end_points(phi_end: float, z_end: float, phi_jam: float, z_jam: float,
                  exponent: float = 0.5) -> float:
    """The paper's structural parameter xi = (Z_max - Z_0) / (phi_max - phi_0)^a.

    The paper takes Z_max, phi_max as P/E -> infinity; a run gives its end
    state (``phi_end``, ``z_end``). NaN unless phi_end > phi_0.
    """
    if not (phi_end > phi_jam):
        return float("nan")
    return float((z_end - z_jam) / (phi_end - phi_jam) ** exponent)


@dataclass(frozen=True)
class XiEstimates:
    """xi of Z - Z_0 = xi (phi - phi_0)^a by the paper's definition and by ours.

    Attributes: end (the paper's, :func:`xi_end_points` of the last sample),
    fit (ours, the least-squares xi of :func:`fit_coordination` over every
    sample with Z_0 and a fixed), phi_end and z_end (the last sample),
    phi_jam, z_jam, exponent. NaN where no sample lies above phi_0.
    """

    end: float
    fit: float
    phi_end: float
    z_end: float
    phi_jam: float
    z_jam: float
    exponent: float


def xi_estimates(phi, z, phi_jam: float, z_jam: float,
                 exponent: float = 0.5) -> XiEstimates:
    """Both estimates of xi from a recorded (phi, Z) series in step order.

    phi, z : ndarray(shape=[n]); samples with a NaN or below phi_0 are left
    out; the end state is the last sample left.
    """
    phi = np.asarray(phi, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    keep = np.isfinite(phi) & np.isfinite(z) & (phi >= phi_jam)
    phi, z = phi[keep], z[keep]
    nan = float("nan")
    if not np.any(phi > phi_jam):
        return XiEstimates(nan, nan, float(phi[-1]) if phi.size else nan,
                           float(z[-1]) if z.size else nan, float(phi_jam), float(z_jam),
                           float(exponent))
    fit = fit_coordination(phi, z, phi_jam, z_jam, exponent).xi
    return XiEstimates(xi_end_points(phi[-1], z[-1], phi_jam, z_jam, exponent), float(fit),
                       float(phi[-1]), float(z[-1]), float(phi_jam), float(z_jam),
                       float(exponent))


#: a fitted phi_max this close to an end of its interval (in units of the
#: interval's width) counts as at the bound: the geometric scan starts 1e-9
#: above max(phi), so an optimum inside the interval lies farther than that
BOUND_TOLERANCE = 1e-9
#: the largest packing fraction a fitted phi_max may have and describe a packing
PHI_MAX_PHYSICAL = 1.0


@dataclass(frozen=True)
class CompactionFit:
    """phi_max fitted to a (phi, P/E) series with the model of :func:`pressure_model`.

    Attributes: phi_max, phi_jam, n_sides, z_jam, xi, exponent, rms (residual of P/E);
    phi_max_lower, phi_max_upper: the interval searched; at_bound: None when phi_max
    lies inside it, else "upper" or "lower" -- the least-squares optimum was not
    found, the data show no asymptote the model can follow (a plot must not
    draw such a fit as if it described the run). A fit inside the interval
    whose phi_max exceeds :data:`PHI_MAX_PHYSICAL` (1: the bodies would fill
    more than the box) is ``unphysical`` and failed as well.
    """

    phi_max: float
    phi_jam: float
    n_sides: int
    z_jam: float
    xi: float
    exponent: float
    rms: float
    phi_max_lower: float = float("nan")
    phi_max_upper: float = float("nan")
    at_bound: str | None = None

    @property
    def unphysical(self) -> bool:
        """True when the optimum lies inside the search but above phi = 1."""
        return self.at_bound is None and self.phi_max > PHI_MAX_PHYSICAL

    @property
    def failed(self) -> bool:
        """True when phi_max ended at a bound of its search interval or is
        unphysical: the model does not describe the run."""
        return self.at_bound is not None or self.unphysical


def fit_phi_max(phi, p_over_e, phi_jam: float, n_sides: int, z_jam: float = 4.0,
                xi: float = 5.1, exponent: float = 0.5,
                phi_max_upper: float = 1.5) -> CompactionFit:
    """Fit phi_max, the only free parameter of the compaction model.

    Least squares on P/E over phi_max in (max(phi), ``phi_max_upper``]:
    a scan on a geometric grid of phi_max - max(phi) locates the basin, then
    a bounded trust-region least-squares solve (scipy.optimize.least_squares)
    refines it to round-off. Samples below phi_0 are ignored.

    A phi_max within 1e-9 of the interval's width from either end is
    reported in ``at_bound`` ("upper": the data rise too slowly for any
    asymptote below the bound, e.g. P/E below (Z_0/4) P_sd; "lower": the
    model diverges at the last sample); the fit then failed.
    """
    from scipy import optimize    # deferred: keeps `import deckrun.analysis` light

    phi = np.asarray(phi, dtype=np.float64)
    target = np.asarray(p_over_e, dtype=np.float64)
    keep = np.isfinite(phi) & np.isfinite(target) & (phi >= phi_jam)
    phi, target = phi[keep], target[keep]
    if phi.size == 0:
        raise ValueError("fit_phi_max needs samples at or above phi_0")
    top = float(phi.max())
    span = phi_max_upper - top
    if span <= 0:
        raise ValueError(f"phi_max_upper = {phi_max_upper} must exceed max(phi) = {top}")

    def residual(phi_max):
        return pressure_model(phi, phi_jam, float(np.atleast_1d(phi_max)[0]), n_sides,
                              z_jam, xi, exponent) - target

    def cost(phi_max):
        r = residual(phi_max)
        return float(np.mean(r * r))

    grid = top + span * np.geomspace(1e-9, 1.0, 200)
    costs = np.array([cost(g) for g in grid])
    k = int(np.nanargmin(costs))
    lower = top + 1e-12 * span
    res = optimize.least_squares(residual, x0=[grid[k]], bounds=([lower], [phi_max_upper]),
                                 xtol=1e-15, ftol=1e-15, gtol=1e-15)
    best = float(res.x[0]) if cost(res.x[0]) <= costs[k] else float(grid[k])
    tol = BOUND_TOLERANCE * span
    at_bound = "upper" if best >= phi_max_upper - tol else "lower" if best <= top + tol else None
    return CompactionFit(best, float(phi_jam), int(n_sides), float(z_jam), float(xi),
                         float(exponent), float(np.sqrt(cost(best))), top,
                         float(phi_max_upper), at_bound)


def phi_max_from_modulus(phi, p_over_e, fraction: float = 1.0 / 3.0, window: int = 7):
    """The packing fraction at which the recorded bulk modulus diverges.

    K/E ~ C phi^2 / (phi_max - phi) near phi_max (Eq. Kglobal, any slowly
    varying C), so phi^2 / (K/E) falls linearly to zero there: a straight
    line fitted by least squares to phi^2 / (K/E) over the top ``fraction``
    of the recorded phi range (K from :func:`bulk_modulus` with ``window``)
    crosses zero at the phi_max the data imply, without the model's other
    assumptions (Z_0, xi, the prefactor). NaN when fewer than three samples
    lie in that range or the line does not fall (no divergence in sight).

    phi, p_over_e : ndarray(shape=[n]), dimensionless.
    """
    phi_u, _, k = bulk_modulus(phi, p_over_e, window=window)
    keep = np.isfinite(k) & (k > 0)
    phi_u, k = phi_u[keep], k[keep]
    if phi_u.size < 3:
        return float("nan")
    top = phi_u >= phi_u.max() - fraction * (phi_u.max() - phi_u.min())
    if np.count_nonzero(top) < 3:
        return float("nan")
    slope, intercept = np.polyfit(phi_u[top], phi_u[top] ** 2 / k[top], 1)
    if not slope < 0:
        return float("nan")
    return float(-intercept / slope)
