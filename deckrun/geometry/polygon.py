"""Area, perimeter, centroid and polar second moment of closed polygons.

The one polygon routine of the code: particle areas (phi), perimeters
(circularity), centroids (stress arms, dumps) and rigid-body masses and
inertias all come from :func:`polygon_geometry`.

Cancellation: the shoelace sum ``sum_i x_i y_(i+1) - x_(i+1) y_i`` in raw
coordinates adds terms of size |x|^2 to get an area of size d^2; a 1 mm
particle 2 cm from the origin loses ~3 digits, one at 1 m loses ~6. Every
polygon is therefore shifted by a reference point first, so the cross
products are of size d^2 and the result is translation invariant to
round-off. The reference point is the mean of the vertices (an estimate of
the centroid) snapped to a power-of-two grid of the polygon's extent d:
within d of the mean, so the shifted coordinates stay of size d, and
exactly 0 for a shape built around the origin (a rigid body's vertices in
its own frame), whose numbers are then those of the unshifted formula.

Shapes: a batch of polygons with the same vertex count ``points (..., k, 2)``
(the closing edge from the last vertex back to the first is implied), or
ragged polygons ``points (total, 2)`` with ``offsets (P + 1,)``: polygon p
is ``points[offsets[p]:offsets[p + 1]]``. Lengths in m (or any unit:
areas in its square, moments in its fourth power). Areas are signed,
positive for counter-clockwise vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class PolygonGeometry:
    """What :func:`polygon_geometry` returns; ``...`` is the batch shape
    (``(P,)`` for ragged input).

    Attributes
    ----------
    area : ndarray(shape=[...])           signed area (m^2), > 0 counter-clockwise
    perimeter : ndarray(shape=[...])      length of the closed boundary (m)
    centroid : ndarray(shape=[..., 2])    area centroid (m)
    polar_moment : ndarray(shape=[...])   polar second moment of area about the
                                          centroid, int |x - c|^2 dA (m^4), with the
                                          sign of ``area``
    """

    area: np.ndarray
    perimeter: np.ndarray
    centroid: np.ndarray
    polar_moment: np.ndarray


def polygon_geometry(points, offsets=None) -> PolygonGeometry:
    """Area, perimeter, centroid and polar moment of closed polygons.

    Parameters
    ----------
    points : ndarray(shape=[..., k, 2]), or (total, 2) with ``offsets``
        vertices in loop order (m); k >= 3 for a non-degenerate polygon.
    offsets : ndarray(shape=[P + 1], int) or None
        ragged polygons: polygon p is ``points[offsets[p]:offsets[p + 1]]``
        (each with at least one vertex).

    Returns
    -------
    PolygonGeometry (see its attributes). The centroid of a polygon of zero
    area is NaN.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.shape[-1:] != (2,) or p.ndim < 2:
        raise ValueError(f"polygon points must have shape (..., k, 2), got {p.shape}")
    if offsets is None:
        extent = (p.max(axis=-2) - p.min(axis=-2)).max(axis=-1)
        ref = _snap(p.mean(axis=-2), extent)[..., None, :]
        x = p - ref
        xn = np.roll(x, -1, axis=-2)
        return _assemble(x, xn, ref[..., 0, :], lambda v: v.sum(axis=-1))
    offsets = np.asarray(offsets, dtype=np.int64).reshape(-1)
    if p.ndim != 2:
        raise ValueError(f"ragged polygon points must have shape (total, 2), got {p.shape}")
    sizes = np.diff(offsets)
    if offsets.size < 1 or offsets[0] != 0 or offsets[-1] != p.shape[0] or np.any(sizes < 1):
        raise ValueError("offsets must run from 0 to len(points) with at least one vertex "
                         "per polygon")
    owner = np.repeat(np.arange(sizes.size), sizes)
    counts = sizes.astype(np.float64)
    mean = np.stack([np.bincount(owner, p[:, 0], sizes.size),
                     np.bincount(owner, p[:, 1], sizes.size)], axis=1) / counts[:, None]
    starts = offsets[:-1]
    if p.shape[0]:
        extent = (np.maximum.reduceat(p, starts) - np.minimum.reduceat(p, starts)).max(axis=1)
    else:
        extent = np.zeros(sizes.size)
    ref = _snap(mean, extent)
    x = p - ref[owner]
    nxt = np.arange(p.shape[0]) + 1
    nxt[offsets[1:] - 1] = offsets[:-1]
    xn = x[nxt]
    return _assemble(x, xn, ref, lambda v: np.add.reduceat(v, starts) if v.size else v)


def _snap(mean, extent):
    """``mean (..., 2)`` rounded to a multiple of the power of two just above
    ``extent (...)`` (1 where the extent is 0 or not finite)."""
    ok = np.isfinite(extent) & (extent > 0)
    with np.errstate(divide="ignore"):
        grid = np.where(ok, np.exp2(np.ceil(np.log2(np.where(ok, extent, 1.0)))), 1.0)
    return np.round(mean / grid[..., None]) * grid[..., None]


def _assemble(x, xn, ref, total) -> PolygonGeometry:
    """Sums over edges (x -> xn, shifted by ``ref``) reduced by ``total``."""
    cross = x[..., 0] * xn[..., 1] - xn[..., 0] * x[..., 1]
    area = 0.5 * total(cross)
    with np.errstate(divide="ignore", invalid="ignore"):
        cx = total((x[..., 0] + xn[..., 0]) * cross) / (6.0 * area)
        cy = total((x[..., 1] + xn[..., 1]) * cross) / (6.0 * area)
    # polar moment about the reference point, then moved to the centroid
    j_ref = total((x[..., 0] * x[..., 0] + x[..., 0] * xn[..., 0] + xn[..., 0] * xn[..., 0]
                   + x[..., 1] * x[..., 1] + x[..., 1] * xn[..., 1] + xn[..., 1] * xn[..., 1])
                  * cross) / 12.0
    polar = j_ref - area * (cx * cx + cy * cy)
    edge = xn - x
    perimeter = total(np.hypot(edge[..., 0], edge[..., 1]))
    centroid = ref + np.stack([cx, cy], axis=-1)
    return PolygonGeometry(area, perimeter, centroid, polar)


def polygon_area(points, offsets=None) -> np.ndarray:
    """Signed area (m^2) of closed polygons, shapes as :func:`polygon_geometry`
    (a float array of the batch shape; 0-d for one polygon)."""
    return polygon_geometry(points, offsets).area


def polygon_perimeter(points, offsets=None) -> np.ndarray:
    """Boundary length (m) of closed polygons, shapes as :func:`polygon_geometry`."""
    return polygon_geometry(points, offsets).perimeter


__all__ = ["PolygonGeometry", "polygon_geometry", "polygon_area", "polygon_perimeter"]
