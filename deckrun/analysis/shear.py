"""Biaxial shear statistics: the stress ratio, the strains, the contact
fabric and the residual (critical) state, as pure functions.

Sign conventions: stresses compression positive (as in
:mod:`deckrun.analysis.stress`); strains compression positive, the
engineering strains of the box measured from the box at the start of the
shear, ``box_shear = (xmin, xmax, ymin, ymax)`` m:

* axial strain ``eps_a = 1 - H / H0`` (H the box height, between the
  bottom and top walls: the axial, strain-driven walls);
* volumetric strain ``eps_v = 1 - A / A0`` (A the box area): positive while
  the assembly contracts, negative once it dilates.

The stresses are the wall stresses F_w / L_w: sigma_1 the axial one (mean
of bottom and top), sigma_3 the lateral one (mean of left and right); ``p
= (sigma_1 + sigma_3) / 2``, ``q = (sigma_1 - sigma_3) / 2``, so ``q / p``
is the sine of the mobilised friction angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from deckrun.analysis.snapshot import Snapshot
from deckrun.analysis.stress import wall_pressures


def principal_wall_stresses(snapshot: Snapshot) -> tuple[float, float]:
    """(sigma_1, sigma_3) in Pa: the axial wall stress (mean F/L of the
    bottom and top walls) and the lateral one (mean of left and right)."""
    s = wall_pressures(snapshot)
    return float(0.5 * (s[2] + s[3])), float(0.5 * (s[0] + s[1]))


def stress_ratio(sigma_1: float, sigma_3: float) -> float:
    """q / p = (sigma_1 - sigma_3) / (sigma_1 + sigma_3) (-); NaN when p <= 0."""
    p = sigma_1 + sigma_3
    return float((sigma_1 - sigma_3) / p) if p > 0 else float("nan")


def axial_strain(box, box_shear) -> float:
    """eps_a = 1 - H / H0 (-), H = ymax - ymin of ``box`` (4,) m, H0 of
    ``box_shear`` (4,) m; NaN when ``box_shear`` is NaN (no shear)."""
    return float(1.0 - (box[3] - box[2]) / (box_shear[3] - box_shear[2]))


def volumetric_strain_box(box, box_shear) -> float:
    """eps_v = 1 - A / A0 (-) of the box areas; positive in contraction."""
    area = (box[1] - box[0]) * (box[3] - box[2])
    area0 = (box_shear[1] - box_shear[0]) * (box_shear[3] - box_shear[2])
    return float(1.0 - area / area0)


def fabric_tensor(normals: np.ndarray) -> np.ndarray:
    """F = <n (x) n> (2, 2) over contact normals ``normals`` (k, 2) (unit
    vectors; the sign of each is irrelevant); NaN for k = 0. tr F = 1."""
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 2)
    if n.shape[0] == 0:
        return np.full((2, 2), np.nan)
    return np.einsum("ka,kb->ab", n, n) / n.shape[0]


def fabric_anisotropy(normals: np.ndarray) -> float:
    """a_c = 2 (F_1 - F_2) / (F_1 + F_2) (-) of the fabric tensor's
    eigenvalues F_1 >= F_2: the a of the normal distribution
    ``P(theta) = (1 + a cos 2(theta - theta_c)) / pi`` that has this fabric
    tensor. 0 for isotropic normals, 2 when all are parallel; NaN without
    contacts."""
    f = fabric_tensor(normals)
    if not np.all(np.isfinite(f)):
        return float("nan")
    f2, f1 = np.linalg.eigvalsh(f)
    return float(2.0 * (f1 - f2) / (f1 + f2))


@dataclass(frozen=True)
class SeriesPlateau:
    """One quantity over the residual window: its mean and standard
    deviation (population), and ``trend``, the change the least-squares
    line through the samples makes across the window (slope x window)."""

    mean: float
    std: float
    trend: float


@dataclass(frozen=True)
class ResidualState:
    """The verdict of :func:`residual_state`.

    reached : bool     both q/p and phi on a plateau over the window
    window : float     strain width of the window (-)
    eps_a_start, eps_a_end : float   the window's ends (-), in the shear's strain
    samples : int      samples inside it
    q_p, phi : SeriesPlateau   the stress ratio (q/p, or tau/p in a simple shear) and phi
    qp_tol, phi_tol : float  the tolerances the trends were held to
    reason : str       why not reached ("" when reached)
    strain, ratio : str   the names of the strain and the stress ratio ("eps_a", "q/p";
                       a simple shear: "gamma_s", "tau_p")
    """

    reached: bool
    window: float
    eps_a_start: float
    eps_a_end: float
    samples: int
    q_p: SeriesPlateau
    phi: SeriesPlateau
    qp_tol: float
    phi_tol: float
    reason: str = ""
    strain: str = "eps_a"
    ratio: str = "q/p"

    def as_dict(self) -> dict:
        """Plain values (run.json); ``strain`` and ``ratio`` name what the
        window and the q_p values measure."""
        return {"reached": self.reached, "window": self.window, "strain": self.strain,
                "ratio": self.ratio,
                "eps_a_start": self.eps_a_start, "eps_a_end": self.eps_a_end,
                "samples": self.samples, "qp_tol": self.qp_tol, "phi_tol": self.phi_tol,
                "q_p_mean": self.q_p.mean, "q_p_std": self.q_p.std, "q_p_trend": self.q_p.trend,
                "phi_mean": self.phi.mean, "phi_std": self.phi.std, "phi_trend": self.phi.trend,
                "reason": self.reason}


_NAN_PLATEAU = SeriesPlateau(math.nan, math.nan, math.nan)
#: fewest samples in the window for a verdict (a line through fewer says little)
MIN_SAMPLES = 10


def _plateau(x: np.ndarray, y: np.ndarray, window: float) -> SeriesPlateau:
    slope = np.polyfit(x, y, 1)[0] if np.ptp(x) > 0 else math.nan
    return SeriesPlateau(float(y.mean()), float(y.std()), float(slope * window))


def residual_state(eps_a, q_p, phi, window: float, qp_tol: float,
                   phi_tol: float, strain: str = "eps_a", ratio: str = "q/p") -> ResidualState:
    """Whether the shear reached a residual state, from its history.

    ``eps_a``, ``q_p``, ``phi``: ndarray(shape=[k]) samples of the axial
    strain (increasing), the stress ratio and the packing fraction. The
    window is the last ``window`` of axial strain (samples with eps_a >=
    eps_a[-1] - window). Residual when the shear has gone at least one
    window, the window holds at least :data:`MIN_SAMPLES` samples, and the
    least-squares trend of q/p across the window is within ``qp_tol`` and
    that of phi within ``phi_tol`` (absolute): the plateau's level moves by
    less than the tolerance over the window, whatever its fluctuations
    (reported as the standard deviations). ``strain``, ``ratio``: their
    names in the verdict (a simple shear: "gamma_s", the shear strain,
    and "tau_p").
    """
    eps_a = np.asarray(eps_a, dtype=np.float64)
    q_p = np.asarray(q_p, dtype=np.float64)
    phi = np.asarray(phi, dtype=np.float64)
    if not (eps_a.shape == q_p.shape == phi.shape and eps_a.ndim == 1):
        raise ValueError("residual_state: eps_a, q_p and phi must be 1D arrays of one length")
    good = np.isfinite(eps_a) & np.isfinite(q_p) & np.isfinite(phi)
    eps_a, q_p, phi = eps_a[good], q_p[good], phi[good]

    def verdict(reason, start=math.nan, end=math.nan, k=0, qs=_NAN_PLATEAU, ps=_NAN_PLATEAU):
        return ResidualState(not reason, float(window), float(start), float(end), int(k),
                             qs, ps, float(qp_tol), float(phi_tol), reason, strain, ratio)

    if eps_a.size == 0:
        return verdict("no samples")
    end = float(eps_a[-1])
    start = end - window
    if eps_a[0] > start:
        return verdict(f"sheared to {strain} = {end:.4g}, less than one window ({window:g}) "
                       f"past its first sample", start, end, eps_a.size)
    inside = eps_a >= start
    k = int(inside.sum())
    if k < MIN_SAMPLES:
        return verdict(f"{k} samples in the window (fewer than {MIN_SAMPLES})", start, end, k)
    qs = _plateau(eps_a[inside], q_p[inside], window)
    ps = _plateau(eps_a[inside], phi[inside], window)
    reasons = []
    if not abs(qs.trend) <= qp_tol:
        reasons.append(f"{ratio} trend {qs.trend:+.3g} over the window (tolerance {qp_tol:g})")
    if not abs(ps.trend) <= phi_tol:
        reasons.append(f"phi trend {ps.trend:+.3g} over the window (tolerance {phi_tol:g})")
    return verdict("; ".join(reasons), start, end, k, qs, ps)
