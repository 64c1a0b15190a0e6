"""Contact detection speed: broad phase (cell grid) + narrow phase (node-to-segment).

Scenes: N pentagon-like closed polylines with 25 boundary nodes each (5 per
side; a 92-triangle pentagon mesh has ~24-30 boundary nodes), randomly
oriented on a jittered triangular lattice at near contact (spacing 0.95 d;
1.0 d for the disks),
in a 4-wall box, alert = 0.05 d. Also 500 "soft disks" (24-node circles
as polylines), the case of the LMGC90 reference figure.

Prints, per scene, medians over repeated runs after a warm-up: broad-phase
time, narrow-phase time, contacts found, contacts per second; the first
call's time (numba compilation or cache load) separately; the brute-force
numpy broad phase (all pairs, O(N^2)); and the numpy reference of the whole
detection once (N <= 500), as the unoptimised baseline.

Reference: LMGC90 on 500 soft disks spends 1.52 s per step in contact
detection (brute force; measured by the project, DESIGN.md section 3).

Usage: python benchmarks/contact_detection.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from deckrun.contact import (broad_phase, broad_phase_reference, narrow_phase,  # noqa: E402
                             narrow_phase_reference)
from deckrun.testing.scenes import lattice_scene  # noqa: E402

LMGC90_500_SOFT_DISKS_S = 1.52


def median_time(fn, repeats):
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as cache:
        code = ("import time; from deckrun.contact import broad_phase, narrow_phase; "
                "from deckrun.testing.scenes import lattice_scene; "
                "s = lattice_scene(20, seed=0); t = time.perf_counter(); "
                "narrow_phase(s, broad_phase(s)); print(time.perf_counter() - t)")
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = float(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                    capture_output=True, text=True).stdout)
    t0 = time.perf_counter()
    warm = lattice_scene(20, spacing=0.95, seed=0)
    narrow_phase(warm, broad_phase(warm))
    first_call = time.perf_counter() - t0
    print(f"numba compilation of the kernels (empty cache, excluded below): {cold:.2f} s; "
          f"first call with the on-disk cache: {first_call:.2f} s")
    print(f"{'scene':34s} {'nodes':>7s} {'pairs':>7s} {'broad ms':>9s} {'narrow ms':>10s} "
          f"{'total ms':>9s} {'contacts':>9s} {'contacts/s':>11s} {'brute broad ms':>15s} "
          f"{'numpy ref ms':>13s}")

    scenes = [
        ("50 pentagons (25 nodes)", dict(nbody=50, nodes_per_side=5, spacing=0.95)),
        ("500 pentagons (25 nodes)", dict(nbody=500, nodes_per_side=5, spacing=0.95)),
        ("2000 pentagons (25 nodes)", dict(nbody=2000, nodes_per_side=5, spacing=0.95)),
        ("500 soft disks (24-node polylines)", dict(nbody=500, n_sides=24, nodes_per_side=1,
                                                    spacing=1.0)),
    ]
    totals = {}
    for name, kw in scenes:
        snap = lattice_scene(jitter=0.02, wobble=0.002, seed=1, **kw)
        repeats = 5 if args.quick else max(5, int(20000 / kw["nbody"]))
        broad_phase(snap)
        cand = broad_phase(snap)
        narrow_phase(snap, cand)
        t_broad, cand = median_time(lambda: broad_phase(snap), repeats)
        t_narrow, contacts = median_time(lambda: narrow_phase(snap, cand), repeats)
        t_brute, brute = median_time(lambda: broad_phase_reference(snap), 3)
        assert np.array_equal(brute.pairs, cand.pairs)
        ref_ms = ""
        if kw["nbody"] <= 500:
            t_ref, ref = median_time(lambda: narrow_phase_reference(snap, broad_phase_reference(snap)), 1)
            assert ref.nc == contacts.nc
            ref_ms = f"{1e3 * t_ref:.0f}"
        total = t_broad + t_narrow
        totals[name] = total
        print(f"{name:34s} {snap.boundary_xy.shape[0]:7d} {cand.pairs.shape[0]:7d} "
              f"{1e3 * t_broad:9.3f} {1e3 * t_narrow:10.3f} {1e3 * total:9.3f} {contacts.nc:9d} "
              f"{contacts.nc / total:11.3g} {1e3 * t_brute:15.1f} {ref_ms:>13s}")
    t500 = totals["500 soft disks (24-node polylines)"]
    print(f"\n500 soft disks: {1e3 * t500:.2f} ms per detection here vs "
          f"{LMGC90_500_SOFT_DISKS_S:.2f} s in LMGC90 (brute force) -> {LMGC90_500_SOFT_DISKS_S / t500:.0f}x; "
          f"one core, serial kernels; machine shared, medians of repeated runs.")


if __name__ == "__main__":
    main()
