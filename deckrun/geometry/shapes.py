"""Particle shapes: disks and regular n-gons described by their circumdiameter.

Every shape here is sized by its circumdiameter ``d`` (the diameter of the
circumscribed circle), the convention of the paper: a pentagon of "diameter"
d fits in a disk of diameter d. Lengths are in the caller's unit (SI metres
in a run); areas in that unit squared; angles in radians.

A regular n-gon at angle 0 has its first vertex at polar angle pi/2 (it
stands on a flat side when n is odd); vertices run counter-clockwise.
"""

from __future__ import annotations

import math

import numpy as np

from .polygon import polygon_geometry

SHAPES = ("disk", "polygon")


def check_shape(shape: str, n_sides: int) -> tuple[str, int]:
    """Validate a (shape, n_sides) pair and return it normalised.

    ``shape`` is ``"disk"`` (n_sides ignored, returned as 0) or
    ``"polygon"`` with an integer ``n_sides >= 3``. Raises ``ValueError``
    naming the bad value otherwise.
    """
    if shape not in SHAPES:
        raise ValueError(f"unknown shape {shape!r}: expected one of {', '.join(SHAPES)}")
    if shape == "disk":
        return "disk", 0
    if int(n_sides) != n_sides or n_sides < 3:
        raise ValueError(f"a polygon needs an integer n_sides >= 3, got {n_sides!r}")
    return "polygon", int(n_sides)


def regular_polygon_vertices(n_sides: int, diameter: float = 1.0,
                             angle: float = 0.0,
                             centre=(0.0, 0.0)) -> np.ndarray:
    """Vertices of a regular n-gon, counter-clockwise.

    Parameters
    ----------
    n_sides : int >= 3
    diameter : circumdiameter (length)
    angle : rotation (rad); at 0 the first vertex is straight above the centre
    centre : (2,) centre (length)

    Returns
    -------
    ndarray(shape=[n_sides, 2]) of vertex coordinates (length).
    """
    check_shape("polygon", n_sides)
    theta = angle + 0.5 * math.pi + 2.0 * math.pi * np.arange(n_sides) / n_sides
    pts = 0.5 * diameter * np.column_stack((np.cos(theta), np.sin(theta)))
    return pts + np.asarray(centre, dtype=float)


def disk_boundary(n_points: int, diameter: float = 1.0, angle: float = 0.0,
                  centre=(0.0, 0.0)) -> np.ndarray:
    """``n_points`` equally spaced points on a circle, counter-clockwise,
    starting at polar angle ``angle`` (rad). Returns ndarray(shape=[n_points, 2])."""
    if n_points < 3:
        raise ValueError(f"a polygonised disk needs n_points >= 3, got {n_points}")
    theta = angle + 2.0 * math.pi * np.arange(n_points) / n_points
    pts = 0.5 * diameter * np.column_stack((np.cos(theta), np.sin(theta)))
    return pts + np.asarray(centre, dtype=float)


def shape_area(shape: str, n_sides: int = 0, diameter=1.0):
    """Exact area of a disk or regular n-gon of circumdiameter ``diameter``.

    ``diameter`` may be a scalar or an array (any shape); the result has
    its shape (length^2). Regular n-gon: V = (n d^2 / 8) sin(2 pi / n).
    """
    shape, n_sides = check_shape(shape, n_sides)
    d = np.asarray(diameter, dtype=float)
    if shape == "disk":
        area = 0.25 * math.pi * d * d
    else:
        area = (n_sides * d * d / 8.0) * math.sin(2.0 * math.pi / n_sides)
    return float(area) if area.ndim == 0 else area


def shape_perimeter(shape: str, n_sides: int = 0, diameter=1.0):
    """Exact perimeter (length) of a disk or regular n-gon of circumdiameter
    ``diameter`` (scalar or array): n-gon a = n d sin(pi / n)."""
    shape, n_sides = check_shape(shape, n_sides)
    d = np.asarray(diameter, dtype=float)
    if shape == "disk":
        per = math.pi * d
    else:
        per = n_sides * d * math.sin(math.pi / n_sides)
    return float(per) if per.ndim == 0 else per


def shape_factor(n_sides: int) -> float:
    """c(n_s) = (n_s / 2) sin(2 pi / n_s), dimensionless, so that the area of
    a regular n-gon is c d^2 / 4; pentagon 2.377641. ``n_sides = 0`` means a
    disk, whose limit is pi."""
    if n_sides == 0:
        return math.pi
    check_shape("polygon", n_sides)
    return 0.5 * n_sides * math.sin(2.0 * math.pi / n_sides)


def regular_polygon_circularity(n_sides: int) -> float:
    """Circularity 4 pi A / a^2 of a regular n-gon: pi / (n tan(pi / n)).

    Pentagon 0.864806; this is also the circularity of a disk whose boundary
    is polygonised with n equal edges. ``n_sides = 0`` (true disk) gives 1.
    """
    if n_sides == 0:
        return 1.0
    check_shape("polygon", n_sides)
    return math.pi / (n_sides * math.tan(math.pi / n_sides))


def shape_circularity(shape: str, n_sides: int = 0) -> float:
    """Circularity 4 pi A / a^2 of the exact shape (disk 1, n-gon
    pi / (n tan(pi/n)))."""
    shape, n_sides = check_shape(shape, n_sides)
    return regular_polygon_circularity(n_sides)


def circularity(points) -> float:
    """Circularity 4 pi A / a^2 of a closed polyline (dimensionless).

    ``points``: ndarray(shape=[k, 2]), the boundary of a particle (for
    example its deformed boundary nodes in loop order). A is the absolute
    enclosed area, a the perimeter. 1 for a circle.
    """
    g = polygon_geometry(points)
    return float(4.0 * math.pi * abs(g.area) / (g.perimeter * g.perimeter))


def rotation_matrix(angle: float) -> np.ndarray:
    """2x2 counter-clockwise rotation by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])
