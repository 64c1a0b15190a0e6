"""Particle shape and motion statistics: circularity, rearrangement, local strain.

Areas and perimeters come with the snapshot (computed by
:func:`deckrun.geometry.polygon.polygon_geometry`, the one polygon routine).
"""

from __future__ import annotations

import numpy as np

from deckrun.analysis.network import ForceNetwork
from deckrun.analysis.snapshot import Snapshot
from deckrun.geometry.shapes import regular_polygon_circularity  # noqa: F401  (re-exported)


def circularities(snapshot: Snapshot) -> np.ndarray:
    """Per-particle circularity 4 pi V_i / a_i^2, ndarray(shape=[N]) (dimensionless).

    V_i current area, a_i current perimeter (NaN where the perimeter is unknown).
    """
    return 4.0 * np.pi * snapshot.area / snapshot.perimeter ** 2


def circularity(snapshot: Snapshot) -> float:
    """Mean circularity R = < 4 pi V_i / a_i^2 >_i over all particles."""
    return float(circularities(snapshot).mean()) if snapshot.n_particles else float("nan")


def assembly_centre(snapshot: Snapshot, centre: str = "box") -> np.ndarray:
    """Geometric centre x_c of the assembly, ndarray(shape=[2]) (m).

    ``"box"`` (default): the centre of the box. The four walls move inward at
    the same speed, so the affine reference motion v(x) = -rate (x - x_c) has
    its fixed point there; ``"mean"``: the mean of the particle centroids,
    which wanders by O(L / sqrt N) from that fixed point.
    """
    if centre == "box":
        return snapshot.box_centre
    if centre == "mean":
        return snapshot.centre.mean(axis=0)
    raise ValueError(f"assembly centre must be 'box' or 'mean', got {centre!r}")


def rearrangement(snapshot: Snapshot, centre: str = "box"):
    """Rearrangement parameter theta_i = |angle(v_i, x_c - x_i)| / pi.

    0 for a particle moving straight toward the centre (affine compaction),
    1 for moving straight away; uniformly random directions give a mean of
    0.5. Particles with zero velocity or sitting on x_c have no angle and
    are excluded (NaN in the per-particle array, left out of the mean).

    Returns
    -------
    theta : ndarray(shape=[N])  per particle, in [0, 1], NaN where undefined
    mean : float                mean over defined particles (NaN if none)
    """
    to_centre = assembly_centre(snapshot, centre)[None, :] - snapshot.centre
    v = snapshot.velocity
    cross = v[:, 0] * to_centre[:, 1] - v[:, 1] * to_centre[:, 0]
    dot = np.einsum("ij,ij->i", v, to_centre)
    theta = np.abs(np.arctan2(cross, dot)) / np.pi
    undefined = (np.abs(v).sum(axis=1) == 0) | (np.abs(to_centre).sum(axis=1) == 0)
    theta = np.where(undefined, np.nan, theta)
    defined = theta[~undefined]
    return theta, float(defined.mean()) if defined.size else float("nan")


def jamming_branch_lengths(snapshot: Snapshot, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Branch length l0 of particle pairs (i, j) at jamming (m), ndarray(shape=[n]).

    Pairs listed in ``snapshot.jam_pairs`` take ``jam_branch_length``; every
    other pair (including pairs that came into contact after jamming) takes
    the distance of the same two centroids at jamming, |x_i^jam - x_j^jam|:
    a pure function of the snapshot, and the same quantity for pairs that
    were in contact then.
    """
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    l0 = np.linalg.norm(snapshot.centre_jam[i] - snapshot.centre_jam[j], axis=1)
    if snapshot.jam_pairs.shape[0]:
        n = snapshot.n_particles
        lo = np.minimum(snapshot.jam_pairs[:, 0], snapshot.jam_pairs[:, 1])
        hi = np.maximum(snapshot.jam_pairs[:, 0], snapshot.jam_pairs[:, 1])
        given = dict(zip((lo * n + hi).tolist(), snapshot.jam_branch_length.tolist()))
        keys = (np.minimum(i, j) * n + np.maximum(i, j)).tolist()
        l0 = np.array([given.get(k, l) for k, l in zip(keys, l0)], dtype=np.float64)
    return l0


def local_strain(snapshot: Snapshot, network: ForceNetwork):
    """Local strain eps_l = < ln(l^c / l^c_0) >_c (dimensionless).

    The mean runs over force-bearing particle-particle pairs; l^c is the
    current centroid distance, l^c_0 from :func:`jamming_branch_lengths`.
    Negative in compaction.

    Returns
    -------
    eps_l : float (NaN with no pair), n_pairs : int
    """
    pairs = network.pairs
    select = network.bearing & ~pairs.is_wall
    i, j = pairs.first[select], pairs.second[select]
    if i.size == 0:
        return float("nan"), 0
    length = np.linalg.norm(snapshot.centre[i] - snapshot.centre[j], axis=1)
    l0 = jamming_branch_lengths(snapshot, i, j)
    return float(np.mean(np.log(length / l0))), int(i.size)
