"""Contact solver benchmark: jammed-like packings of soft pentagons.

N soft pentagons (the shared ~92-triangle T3-ANP reference mesh,
neo-Hookean E = 1 MPa, nu = 0.495, rho = 1000 kg/m^3, d = 1 mm, mu = 0.4)
start in the dense strip packing of pentagons (alternating up / down, flush
sides, phi ~ 0.92) dilated by 0.2 %, inside four frictionless walls, with
an affine inward velocity field that closes the gaps over ``warmup``
steps; the next ``measure`` steps (pentagons pressed into each other and
the walls, ~6 contacting neighbours each) are timed.

Printed (medians over the measured steps): detection time, FEM time
(internal forces + tangents), condensation time (K_eff, Cholesky, G_b,
free velocities), NLGS time per sweep, sweeps per step, contacts,
contact updates per second, and the whole step, against LMGC90 on the same
kind of 2-core machine: 500 soft disks (65,710 dofs) take 2.79 s per step
single-threaded, 1.52 s of it in detection.

Usage:  python benchmarks/contact_solver.py [N ...] [--warmup 15] [--measure 5] [--anderson 0 5]
Set OPENBLAS_NUM_THREADS=1 (done below) and NUMBA_NUM_THREADS as wanted.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

LMGC90_STEP_S = 2.79
LMGC90_DETECTION_S = 1.52


def pentagon_strips(n, d, gap):
    """Centres (n, 2), angles (n,) and box of the dense pentagon strip
    packing (alternating up / down pentagons with flush slanted sides;
    strips stacked vertex-to-flat), every distance scaled by (1 + gap)."""
    dx, dy, dz = 0.88168 * d, 0.90451 * d, 0.09549 * d
    mx = max(2, int(np.ceil(np.sqrt(n * dy / dx))))
    k = np.arange(n)
    i, j = k % mx, k // mx
    odd = (i % 2 == 1)
    centres = np.stack([i * dx, j * dy + np.where(odd, dz, 0.0)], 1) * (1 + gap)
    angles = np.where(odd, np.pi / 5, 0.0)
    lo = centres.min(0) - 0.5 * d
    hi = centres.max(0) + 0.5 * d
    return centres, angles, (lo[0], lo[1], hi[0], hi[1])


def build(n, gap=0.002, warmup=20, seed=0, anderson=5):
    from deckrun.fem.material import Material
    from deckrun.mesh.cache import reference_mesh
    from deckrun.solver.engine import Engine

    d = 1e-3
    E, rho = 1e6, 1000.0
    c = np.sqrt(E / rho)
    h = 0.05 * d / c
    mesh = reference_mesh("polygon", 5, 92, "T3")
    centres, angles, box = pentagon_strips(n, d, gap)
    rng = np.random.default_rng(seed)
    angles = angles + rng.uniform(-0.01, 0.01, n)
    # fixed step and sweep cap: the figure is the cost of one step as it comes
    eng = Engine(theta=0.5, tol=1e-4, max_sweeps=1000, check_every=10, alert=0.05 * d,
                 adaptive=False, anderson=anderson)
    eng.add_box(*box)
    eng.set_friction(0.4, 0.0)
    centre = 0.5 * (np.array(box[:2]) + np.array(box[2:]))
    # affine compression closing the lattice gaps over the warm-up
    rate = gap / (warmup * h)
    vel = -rate * (centres - centre)
    eng.add_soft_group(mesh, Material("neohookean", E, 0.495, rho), "T3-ANP", centres, d,
                       angles=angles, velocities=vel)
    return eng, h, mesh


def run(n, warmup, measure, anderson=5):
    eng, h, mesh = build(n, warmup=warmup, anderson=anderson)
    t0 = time.perf_counter()
    for _ in range(warmup):
        eng.step(h)
    t_warm = time.perf_counter() - t0
    rows = []
    for _ in range(measure):
        st = eng.step(h)
        rows.append(st)
    med = lambda f: float(np.median([f(s) for s in rows]))  # noqa: E731
    dofs = n * 2 * mesh.nodes.shape[0]
    sweeps = med(lambda s: s.sweeps)
    per_sweep = med(lambda s: s.t_nlgs / max(s.sweeps, 1))
    updates = med(lambda s: s.n_contacts * s.sweeps / max(s.t_nlgs, 1e-12))
    print(f"\nN = {n} soft pentagons ({mesh.elements.shape[0]} T3-ANP each, {dofs} dofs), "
          f"h = {h:.3g} s, NLGS anderson {anderson}, warm-up {warmup} steps in {t_warm:.1f} s")
    print(f"  contacts (nodal)        {med(lambda s: s.n_contacts):10.0f}   active "
          f"{med(lambda s: s.n_active):.0f}, per particle {med(lambda s: s.n_active) / n:.2f}")
    print(f"  detection               {med(lambda s: s.t_detection):10.4f} s")
    print(f"  FEM (f, K_t)            {med(lambda s: s.t_fem):10.4f} s")
    print(f"  condensation (G_b ...)  {med(lambda s: s.t_condensation):10.4f} s, "
          f"{med(lambda s: s.bodies_factored):.0f} K_eff factorisations/step")
    print(f"  NLGS                    {med(lambda s: s.t_nlgs):10.4f} s, {sweeps:.0f} sweeps/step "
          f"(Newton its {med(lambda s: s.newton_iterations):.0f}), {per_sweep * 1e3:.3f} ms/sweep")
    print(f"  contact updates / s     {updates:10.3g}  ({1e9 / updates:.0f} ns each)")
    print(f"  step total              {med(lambda s: s.t_total):10.4f} s   cap hits {eng.cap_hits}")
    if n == 500:
        print(f"  LMGC90 (500 soft disks, 65,710 dofs, 1 thread): {LMGC90_STEP_S} s/step, "
              f"{LMGC90_DETECTION_S} s detection -> speed-up "
              f"{LMGC90_STEP_S / med(lambda s: s.t_total):.1f}x per step, "
              f"{LMGC90_DETECTION_S / med(lambda s: s.t_detection):.0f}x detection")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n", nargs="*", type=int, default=[50, 500, 2000])
    ap.add_argument("--warmup", type=int, default=15)
    ap.add_argument("--measure", type=int, default=5)
    ap.add_argument("--anderson", type=int, nargs="+", default=None,
                    help="NLGS Anderson memories to run each N with (0: plain NLGS; "
                         "default: the engine's default)")
    args = ap.parse_args()
    if args.anderson is None:
        from deckrun.settings import EngineSettings
        args.anderson = [EngineSettings().anderson]
    import numba
    print(f"numba threads: {numba.config.NUMBA_NUM_THREADS}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    for n in args.n:
        for m in args.anderson:
            run(n, args.warmup, args.measure, m)


if __name__ == "__main__":
    main()
