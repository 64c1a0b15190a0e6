"""Graded against uniform meshes on the contact problem of one particle.

A soft particle (neo-Hookean, nu 0.495, T3-ANP) squeezed quasi-statically
between two frictionless walls -- a disk, and a pentagon with a face on the
bottom wall and a corner under the top one -- to wall strains of 2, 5 and
10 % of its height. The top wall's force at each strain is compared with a
fine uniform mesh (1600 triangles; the 400-triangle row shows how far a
finer mesh still moves), and the cost is given as the median wall time per
load step (one body: the dense factorisation grows as nodes^3, the contact
problem with the boundary nodes) beside the node counts.

    python benchmarks/graded_mesh.py                 # disk and pentagon
    python benchmarks/graded_mesh.py --shape disk --steps 60
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from deckrun.fem.material import Material
from deckrun.mesh.cache import reference_mesh
from deckrun.solver.engine import Engine

E = 1.0e6
STRAINS = (0.02, 0.05, 0.10)
#: (label, triangles, boundary nodes or None); the last is the reference
MESHES = {
    "disk": [("uniform 92", 92, None), ("graded 92/40", 92, 40), ("uniform 200", 200, None),
             ("graded 200/60", 200, 60), ("uniform 400", 400, None), ("uniform 1600", 1600, None)],
    "pentagon": [("uniform 92", 92, None), ("graded 92/40", 92, 40),
                 ("uniform 200", 200, None), ("graded 200/60", 200, 60),
                 ("uniform 400", 400, None), ("uniform 1600", 1600, None)],
}


def squeeze(shape, triangles, boundary, steps):
    """Wall forces (N/m) at STRAINS, seconds per step, nodes, boundary nodes."""
    d = 1.0e-3
    kind, sides = ("disk", 0) if shape == "disk" else ("polygon", 5)
    mesh = reference_mesh(kind, sides, triangles, "T3", boundary_nodes=boundary)
    eng = Engine(integrator="quasistatic", tol=1e-6, newton_tol=1e-6, max_sweeps=20000)
    # the reference pentagon has a corner at +y: a corner under the top
    # wall, a face on the bottom one
    eng.add_soft_group(mesh, Material("neohookean", E, 0.495, 1000.0), "T3-ANP", [(0.0, 0.0)], d,
                       angles=[0.0])
    x = eng.soft_positions(0)
    lo, hi = float(x[:, 1].min()), float(x[:, 1].max())
    height = hi - lo
    eng.add_wall((-d, lo), (d, lo), (0, 1))
    top = eng.add_wall((d, hi), (-d, hi), (0, -1))
    eng.set_friction(particle_particle=0.0, particle_wall=0.0)
    speed = 1.0e-3
    eng.set_wall_velocity(top, (0.0, -speed))
    forces, times = [], []
    for strain in STRAINS:
        t_end = strain * height / speed
        h = (STRAINS[-1] * height / speed) / steps
        while eng.time < t_end * (1 - 1e-12):
            t0 = time.perf_counter()
            eng.step(min(h, t_end - eng.time))
            times.append(time.perf_counter() - t0)
        forces.append(float(eng.wall_normal_forces()[top]))
    return forces, statistics.median(times), mesh.nodes.shape[0], mesh.boundary.size


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shape", action="append", choices=sorted(MESHES))
    ap.add_argument("--steps", type=int, default=100, help="load steps to the last strain")
    args = ap.parse_args()
    for shape in args.shape or sorted(MESHES):
        rows = [(label, *squeeze(shape, m, nb, args.steps)) for label, m, nb in MESHES[shape]]
        ref = rows[-1][1]
        print(f"\n{shape}: top-wall force error against {rows[-1][0]} (T3-ANP, nu 0.495, "
              f"{args.steps} load steps to {STRAINS[-1]:.0%})")
        print("| mesh | nodes | boundary nodes | " + " | ".join(f"F err at {s:.0%}" for s in STRAINS)
              + " | s / step |")
        print("|---|---|---|" + "---|" * len(STRAINS) + "---|")
        for label, forces, t_step, n, nb in rows:
            errs = " | ".join(f"{f / r - 1:+.2%}" for f, r in zip(forces, ref))
            print(f"| {label} | {n} | {nb} | {errs} | {t_step * 1e3:.1f} ms |")
        print("reference forces (N/m): " + ", ".join(f"{f:.4g}" for f in ref))


if __name__ == "__main__":
    main()
