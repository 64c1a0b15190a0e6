"""Hand-built analysis snapshots with known statistics, for tests and documentation.

>>> from deckrun.analysis import stress
>>> from deckrun.testing import snapshots
>>> snap = snapshots.square_lattice(4, 4, diameter=1.0, force=2.0)
>>> round(stress.wall_pressure(snap), 12), round(stress.stress_pressure(
...     stress.granular_stress(snap)), 12)
(2.0, 2.0)
"""

from __future__ import annotations

import numpy as np

from deckrun.analysis.snapshot import Snapshot, wall_body


def square_lattice(nx: int = 4, ny: int = 4, diameter: float = 1.0, force: float = 1.0,
                   nodes_per_contact: int = 2, strain_rate: float = 0.0,
                   E: float = 1.0) -> Snapshot:
    """A square lattice of nx x ny equal disks squeezed between the 4 walls.

    Disk (k, l) (index l * nx + k) sits at ((k + 1/2) d, (l + 1/2) d) in the box
    [0, nx d] x [0, ny d]. Every neighbour pair and every disk-wall pair
    carries a normal force ``force`` (N/m), split over ``nodes_per_contact``
    nodal contacts placed symmetrically along the flat interface (so every
    disk is torque free); every other nodal contact of a particle pair is
    written with A and B swapped, to exercise pair aggregation.

    Known answers: P_wall = P_stress = force / d; sigma = (force / d) I;
    P_i = force / d for every disk; Z = 4 with wall pairs, Z_pp = 2 N_pp / N
    (3 for 4 x 4), no rattlers; Gamma = 1. Velocities are affine,
    v = -strain_rate (x - box centre), so theta = 0 where defined.
    """
    d = float(diameter)
    n = nx * ny
    kk, ll = np.meshgrid(np.arange(nx), np.arange(ny))
    centre = np.column_stack([(kk.ravel() + 0.5) * d, (ll.ravel() + 0.5) * d])
    box = np.array([0.0, nx * d, 0.0, ny * d])
    offsets = (np.arange(nodes_per_contact) - 0.5 * (nodes_per_contact - 1)) * (
        0.2 * d / max(nodes_per_contact, 1))
    fnode = force / nodes_per_contact

    a, b, pts, nrm, frc = [], [], [], [], []

    def add(body_a, body_b, point, normal, swap):
        normal = np.asarray(normal, dtype=np.float64)
        if swap:
            body_a, body_b, normal = body_b, body_a, -normal
        a.append(body_a)
        b.append(body_b)
        pts.append(point)
        nrm.append(normal)
        frc.append(fnode * normal)

    def idx(k, l):
        return l * nx + k

    for l in range(ny):
        for k in range(nx):
            x, y = centre[idx(k, l)]
            for m, s in enumerate(offsets):
                swap = m % 2 == 1
                if k + 1 < nx:   # right neighbour: normal from B = right into A = left
                    add(idx(k, l), idx(k + 1, l), (x + 0.5 * d, y + s), (-1.0, 0.0), swap)
                if l + 1 < ny:   # upper neighbour
                    add(idx(k, l), idx(k, l + 1), (x + s, y + 0.5 * d), (0.0, -1.0), swap)
                if k == 0:
                    add(idx(k, l), wall_body(0), (0.0, y + s), (1.0, 0.0), False)
                if k == nx - 1:
                    add(idx(k, l), wall_body(1), (nx * d, y + s), (-1.0, 0.0), False)
                if l == 0:
                    add(idx(k, l), wall_body(2), (x + s, 0.0), (0.0, 1.0), False)
                if l == ny - 1:
                    add(idx(k, l), wall_body(3), (x + s, ny * d), (0.0, -1.0), False)

    box_centre = np.array([0.5 * nx * d, 0.5 * ny * d])
    velocity = -strain_rate * (centre - box_centre)
    area = np.full(n, np.pi * d * d / 4)
    return Snapshot(
        centre=centre, area=area, box=box, velocity=velocity,
        perimeter=np.full(n, np.pi * d), diameter=np.full(n, d),
        contact_body_a=np.array(a), contact_body_b=np.array(b),
        contact_point=np.array(pts), contact_normal=np.array(nrm),
        contact_force=np.array(frc),
        contact_status=np.ones(len(a), dtype=np.int64),
        wall_force=np.array([ny, ny, nx, nx], dtype=np.float64) * force,
        phi_jam=float(area.sum() / (nx * ny * d * d)), E=E)


def pair_snapshot(n_particles: int, pairs, forces, centre=None, box=(0.0, 10.0, 0.0, 10.0)):
    """A snapshot of central forces on given pairs (one nodal contact each).

    Parameters
    ----------
    n_particles : int
    pairs : sequence of (i, j); j < 0 names a wall (-1 - w)
    forces : sequence of float   compressive normal force of each pair (N/m)
    centre : ndarray(shape=[N, 2]) or None (default: particles on a line, spacing 1)

    The contact point is the midpoint of the two centres (for a wall, the
    particle centre shifted by 1/2 toward the wall along x); the force on i
    points from j to i. Only topology and force magnitudes are meaningful.
    """
    if centre is None:
        centre = np.column_stack([np.arange(n_particles) + 1.0, np.full(n_particles, 5.0)])
    centre = np.asarray(centre, dtype=np.float64)
    a, b, pts, nrm, frc = [], [], [], [], []
    for (i, j), f in zip(pairs, forces):
        if j >= 0:
            branch = centre[i] - centre[j]
            normal = branch / np.linalg.norm(branch)
            point = 0.5 * (centre[i] + centre[j])
        else:
            normal = np.array([1.0, 0.0])
            point = centre[i] - 0.5 * normal
        a.append(i)
        b.append(j)
        pts.append(point)
        nrm.append(normal)
        frc.append(f * normal)
    nc = len(a)
    return Snapshot(
        centre=centre, area=np.full(n_particles, 0.5), box=np.asarray(box, dtype=np.float64),
        contact_body_a=np.array(a, dtype=np.int64), contact_body_b=np.array(b, dtype=np.int64),
        contact_point=np.array(pts).reshape(nc, 2), contact_normal=np.array(nrm).reshape(nc, 2),
        contact_force=np.array(frc).reshape(nc, 2))
