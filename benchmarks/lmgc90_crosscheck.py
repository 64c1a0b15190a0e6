"""Why deckrun with plain T3 reaches P/E = 0.01 at a lower packing fraction
than LMGC90: the scene of the LMGC90 cross-check, run with
our disk mesh and with a mesh of LMGC90's pattern, with plain T3 and with
T3-ANP, and with two-way or one-way node-to-segment contact.

Scene (the cross-check's): 40 soft neo-Hookean disks, d = 1 mm, spread
0.8-1.2, E = 1 MPa, nu = 0.495, rho = 1000, placed loose (phi = 0.5) in a
box whose walls move in at 0.0375 m/s, mu = 0.4 between particles and 0 at
the walls, NLGS tol 1e-4, Moreau-Jean at the default step, until
P/E = 0.04. Variants:

* ``--mesh ours``: deckrun's disk mesh (92 triangles, 62 nodes, 30
  boundary edges); ``--mesh lmgc``: LMGC90's pattern (92 triangles, 57
  nodes, 20 boundary edges), made here with gmsh and read with ``mesh read``;
* ``--formulation T3 | T3-ANP``;
* ``--contact two-way`` (deckrun's) or ``one-way`` (a node of the
  lower-index body is dropped where both ends of the other body's segment
  are contacts themselves: the redundancy a one-pass node-to-segment code
  such as LMGC90's never builds; measured, not offered as a setting, see
  docs/speed_accuracy.md).

Prints phi where P/E first reaches 1e-3, 5e-3, 1e-2, 2e-2, 4e-2 (linear in
between thermo rows, every 10 steps) and the wall time.

    python benchmarks/lmgc90_crosscheck.py --mesh ours --formulation T3 --seed 1
    python benchmarks/lmgc90_crosscheck.py --mesh lmgc --formulation T3 --seed 1
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

DECK = """units      si
seed       {seed}
material   gel neohookean E 1.0e6 nu 0.495 density 1000
mesh       triangles 92 formulation {formulation}
{mesh_read}
particles  create 40 shape {shape} diameter 1.0e-3 spread 0.8 1.2 material gel phi_init 0.5
walls      box
friction   particle-particle 0.4 particle-wall 0.0
solver     nlgs tol 1e-4
compress   isotropic velocity 0.0375
thermo     10 step time phi PE Z
run        until PE >= 0.04
"""
MARKS = (1e-3, 5e-3, 1e-2, 2e-2, 4e-2)


def lmgc_pattern_mesh(path: Path) -> Path:
    """A unit-circumdiameter disk with 20 boundary edges, 57 nodes and 92
    triangles (LMGC90's disk mesh), the best-shaped of a gmsh size scan."""
    import meshio

    from deckrun.mesh.gmsh_mesher import _GmshSession, _orient_ccw, _trial_mesh
    from deckrun.mesh.quality import triangle_angles

    best = None
    with _GmshSession() as gmsh:
        for size in np.linspace(0.08, 0.2, 61):
            nodes, elements = _trial_mesh(gmsh, "disk", 0, 20, size, 1)
            if len(elements) == 92 and len(nodes) == 57:
                angle = float(triangle_angles(nodes, elements).min())
                if best is None or angle > best[0]:
                    best = (angle, nodes, elements)
    if best is None:
        raise SystemExit("gmsh gave no 57-node, 92-triangle disk mesh in the size scan")
    _, nodes, elements = best
    elements = _orient_ccw(nodes, elements)
    meshio.write(path, meshio.Mesh(np.c_[nodes, np.zeros(len(nodes))], [("triangle", elements)]))
    return path


def install_one_way_contact():
    """Replace the detection by one that drops the redundant direction (see
    the module doc); for this measurement only."""
    import deckrun.contact.detection as detection

    two_way = detection.detect_contacts

    def one_way(snapshot, *args, **kw):
        c = two_way(snapshot, *args, **kw)
        poly = (c.node_a >= 0) & (c.seg_b >= 0) & (c.body_b >= 0)
        if not poly.any():
            return c
        npts = np.diff(snapshot.boundary_offsets)
        nbody, width = npts.shape[0], int(npts.max()) + 1
        keys = np.sort((c.body_a[poly] * nbody + c.body_b[poly]) * width + c.node_a[poly])
        idx = np.flatnonzero(poly & (c.body_a < c.body_b) & (c.xi_b > 0.0) & (c.xi_b < 1.0))
        a, b, s = c.body_a[idx], c.body_b[idx], c.seg_b[idx]
        base = (b * nbody + a) * width

        def has(k):
            pos = np.minimum(np.searchsorted(keys, k), keys.size - 1)
            return keys[pos] == k

        redundant = np.zeros(c.nc, bool)
        redundant[idx] = has(base + s) & has(base + (s + 1) % npts[b])
        return c.select(~redundant) if redundant.any() else c

    detection.detect_contacts = one_way


def phi_at_marks(thermo: Path):
    rows = list(csv.DictReader(thermo.open()))
    phi = np.array([float(r["phi"]) for r in rows])
    pe = np.array([float(r["PE"]) if r["PE"] != "" else np.nan for r in rows])
    out = {}
    for mark in MARKS:
        k = int(np.argmax(pe >= mark))
        out[mark] = float(np.interp(mark, [pe[k - 1], pe[k]], [phi[k - 1], phi[k]])) if k else np.nan
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", choices=("ours", "lmgc"), default="ours")
    ap.add_argument("--formulation", choices=("T3", "T3-ANP"), default="T3")
    ap.add_argument("--contact", choices=("two-way", "one-way"), default="two-way")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    if args.contact == "one-way":
        install_one_way_contact()
    from deckrun.interpreter import Interpreter

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        mesh_read, shape = "", "disk"
        if args.mesh == "lmgc":
            mesh_read = f"mesh       read {lmgc_pattern_mesh(folder / 'disk20.vtu')} name disk20"
            shape = "mesh disk20"
        text = DECK.format(seed=args.seed, formulation=args.formulation, mesh_read=mesh_read,
                           shape=shape)
        t0 = time.perf_counter()
        interp = Interpreter(output_dir=folder, stdout=io.StringIO())
        interp.run_text(text, folder=folder)
        interp.close()
        wall = time.perf_counter() - t0
        marks = phi_at_marks(folder / "thermo.csv")
    cells = ", ".join(f"P/E {m:g}: {p:.4f}" for m, p in marks.items())
    print(f"mesh {args.mesh}, {args.formulation}, {args.contact}, seed {args.seed}: phi at {cells} "
          f"({wall:.0f} s)")


if __name__ == "__main__":
    main()
