"""The geometry contact detection reads: bodies and walls as flat arrays.

A :class:`GeometrySnapshot` is a frozen picture of the current
configuration (the detection configuration ``q_m`` of the time step). It
owns no physics: the engine fills it from its bodies every time it detects.

Body kinds
----------
``DISK`` (0)
    rigid disk, described by ``centre`` and ``radius`` only.
``POLYLINE`` (1)
    a closed counter-clockwise polyline: the vertices of a rigid polygon,
    or the current boundary nodes of a soft body (in the order of the
    reference mesh's ``boundary`` loop). Segment ``k`` joins local points
    ``k`` and ``k + 1 (mod nb)``; its outward normal is the edge vector
    turned clockwise, ``(e_y, -e_x) / |e|``.

Walls are segments ``[wall_a, wall_b]`` with a unit ``wall_normal`` pointing
to the side where the bodies are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DISK = 0
POLYLINE = 1


@dataclass(frozen=True)
class GeometrySnapshot:
    """Current geometry of every body and wall (SI units, metres).

    Attributes
    ----------
    kind : ndarray(shape=[nbody], dtype=int8)
        ``DISK`` (0) or ``POLYLINE`` (1) per body.
    boundary_offsets : ndarray(shape=[nbody + 1], dtype=int64)
        body ``i``'s boundary points are
        ``boundary_xy[boundary_offsets[i]:boundary_offsets[i + 1]]``
        (an empty range for a disk, at least 3 points for a polyline).
    boundary_xy : ndarray(shape=[total, 2], dtype=float64), m
        current boundary points, counter-clockwise per body.
    centre : ndarray(shape=[nbody, 2], dtype=float64), m
        disk centres; for polylines the centre of a bounding circle (filled
        in from the boundary points when ``radius`` is not positive).
    radius : ndarray(shape=[nbody], dtype=float64), m
        disk radii; for polylines a bounding-circle radius. It sets the
        size of a body in the deep-overlap limit (see ``narrow_phase``).
    wall_a, wall_b : ndarray(shape=[nw, 2], dtype=float64), m
        end points of the wall segments.
    wall_normal : ndarray(shape=[nw, 2], dtype=float64)
        unit normals, pointing to the side where the bodies are.
    alert : float, m
        a contact is reported when its gap is below ``alert``.
    """

    kind: np.ndarray
    boundary_offsets: np.ndarray
    boundary_xy: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    wall_a: np.ndarray
    wall_b: np.ndarray
    wall_normal: np.ndarray
    alert: float

    def __post_init__(self):
        kind = np.ascontiguousarray(self.kind, dtype=np.int8)
        nbody = kind.shape[0]
        offsets = np.ascontiguousarray(self.boundary_offsets, dtype=np.int64)
        xy = np.ascontiguousarray(self.boundary_xy, dtype=np.float64).reshape(-1, 2)
        centre = np.array(self.centre, dtype=np.float64).reshape(-1, 2)
        radius = np.array(self.radius, dtype=np.float64).reshape(-1)
        wall_a = np.ascontiguousarray(self.wall_a, dtype=np.float64).reshape(-1, 2)
        wall_b = np.ascontiguousarray(self.wall_b, dtype=np.float64).reshape(-1, 2)
        wall_normal = np.ascontiguousarray(self.wall_normal, dtype=np.float64).reshape(-1, 2)
        if offsets.shape != (nbody + 1,):
            raise ValueError(f"boundary_offsets has shape {offsets.shape}, expected ({nbody + 1},)")
        if offsets[0] != 0 or offsets[-1] != xy.shape[0] or np.any(np.diff(offsets) < 0):
            raise ValueError("boundary_offsets must rise from 0 to len(boundary_xy)")
        if centre.shape != (nbody, 2) or radius.shape != (nbody,):
            raise ValueError(f"centre {centre.shape} / radius {radius.shape} do not match nbody={nbody}")
        if not np.all((kind == DISK) | (kind == POLYLINE)):
            raise ValueError("kind must be 0 (disk) or 1 (polyline)")
        npts = np.diff(offsets)
        if np.any(npts[kind == POLYLINE] < 3):
            bad = np.flatnonzero((kind == POLYLINE) & (npts < 3))[0]
            raise ValueError(f"polyline body {bad} has {npts[bad]} boundary points, needs >= 3")
        if np.any(npts[kind == DISK] != 0):
            raise ValueError("disk bodies must have an empty boundary range")
        if np.any(radius[kind == DISK] <= 0.0):
            raise ValueError("disk radii must be positive")
        if not (wall_a.shape == wall_b.shape == wall_normal.shape):
            raise ValueError("wall_a, wall_b and wall_normal must have the same shape (nw, 2)")
        norms = np.linalg.norm(wall_normal, axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-9):
            raise ValueError("wall normals must be unit vectors")
        along = wall_b - wall_a
        if np.any(np.abs((along * wall_normal).sum(axis=1)) > 1e-9 * np.linalg.norm(along, axis=1)):
            raise ValueError("wall normals must be perpendicular to their wall segments")
        if not (float(self.alert) >= 0.0):
            raise ValueError(f"alert distance must be >= 0, got {self.alert}")
        # Bounding circle of a polyline whose radius was not given: centre of
        # its points' box, radius to the farthest point.
        missing = (kind == POLYLINE) & ~(radius > 0.0)
        if np.any(missing):
            poly = kind == POLYLINE
            starts = offsets[:-1][poly]          # disks' ranges are empty: polylines tile xy
            box_centre = 0.5 * (np.minimum.reduceat(xy, starts, axis=0)
                                + np.maximum.reduceat(xy, starts, axis=0))
            owner = np.repeat(np.arange(starts.shape[0]), npts[poly])
            far = np.maximum.reduceat(((xy - box_centre[owner]) ** 2).sum(axis=1), starts)
            fill = missing[poly]
            centre[np.flatnonzero(poly)[fill]] = box_centre[fill]
            radius[np.flatnonzero(poly)[fill]] = np.sqrt(far[fill])
        for name, value in (("kind", kind), ("boundary_offsets", offsets), ("boundary_xy", xy),
                            ("centre", centre), ("radius", radius), ("wall_a", wall_a),
                            ("wall_b", wall_b), ("wall_normal", wall_normal)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "alert", float(self.alert))

    @property
    def nbody(self) -> int:
        return int(self.kind.shape[0])

    @property
    def nwall(self) -> int:
        return int(self.wall_a.shape[0])

    def boundary(self, body: int) -> np.ndarray:
        """Boundary points of one body, ndarray(shape=[nb, 2]) in m (a view)."""
        return self.boundary_xy[self.boundary_offsets[body]:self.boundary_offsets[body + 1]]

    @classmethod
    def from_bodies(cls, disks=(), polylines=(), walls=None, alert=0.0) -> "GeometrySnapshot":
        """Build a snapshot from Python lists (tests, examples, small scenes).

        Parameters
        ----------
        disks : sequence of ``(centre_xy, radius)``, m
            numbered first, 0 .. len(disks) - 1.
        polylines : sequence of ndarray(shape=[nb, 2]), m
            ccw boundary points, numbered after the disks.
        walls : tuple ``(wall_a, wall_b, wall_normal)`` of (nw, 2) arrays, or None.
        alert : float, m
        """
        nd, npl = len(disks), len(polylines)
        kind = np.array([DISK] * nd + [POLYLINE] * npl, dtype=np.int8)
        sizes = [0] * nd + [len(p) for p in polylines]
        offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        xy = (np.concatenate([np.asarray(p, float) for p in polylines])
              if npl else np.zeros((0, 2)))
        centre = np.zeros((nd + npl, 2))
        radius = np.zeros(nd + npl)
        for i, (c, r) in enumerate(disks):
            centre[i] = c
            radius[i] = r
        if walls is None:
            walls = (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
        return cls(kind, offsets, xy, centre, radius, walls[0], walls[1], walls[2], alert)


#: The order of the four walls of a box, everywhere: wall ``w`` of a box is
#: ``BOX_WALLS[w]`` (contact body ``-1 - w`` when the box walls are the
#: only walls), matching the box tuple ``(xmin, xmax, ymin, ymax)``.
BOX_WALLS = ("left", "right", "bottom", "top")


def box_walls(xmin: float, ymin: float, xmax: float, ymax: float, overhang: float = 0.0):
    """The four walls of a rectangular box, normals pointing inside.

    Returns ``(wall_a, wall_b, wall_normal)``, each ndarray(shape=[4, 2]) in
    m, in the order of :data:`BOX_WALLS` (left, right, bottom, top); each
    segment runs with the box on its left. ``overhang`` (m) lengthens each
    segment at both ends so corner nodes stay within a wall's extent.
    """
    o = overhang
    wall_a = np.array([[xmin, ymax + o], [xmax, ymin - o], [xmin - o, ymin], [xmax + o, ymax]], float)
    wall_b = np.array([[xmin, ymin - o], [xmax, ymax + o], [xmax + o, ymin], [xmin - o, ymax]], float)
    wall_normal = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    return wall_a, wall_b, wall_normal
