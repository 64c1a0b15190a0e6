"""Speed of the FEM kernels and of the per-body condensation.

Measures, for 500 bodies sharing one reference mesh (the gmsh pentagon of
``deckrun.mesh.reference_mesh("polygon", 5, 92, ...)`` when available, else
the 96-triangle structured disk of ``deckrun.testing.meshes``), neo-Hookean
nu = 0.495, a deformed state (~1 % strain):
  1. internal force alone and force + dense tangent, per element (ns),
     for T3, T3-ANP and T6 (P2/P0; same vertex count);
  2. K_eff = M + (theta h)^2 K, its dense Cholesky (scipy cho_factor) and
     the boundary compliance G_b = (K_eff^-1)_bb (cho_solve on the boundary
     unit vectors) for all 500 bodies, one thread (OPENBLAS_NUM_THREADS=1).
Reported against DESIGN.md §3: "500 bodies x 122 dofs factorised + G_b in
~0.13 s".  Medians of several runs; numba threads as configured.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/fem_kernels.py
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ.setdefault("MKL_NUM_THREADS", "1")

import time  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402
from scipy.linalg import cho_factor, cho_solve  # noqa: E402

from deckrun.fem import Material, internal_force_and_tangent, lumped_mass  # noqa: E402

B = 500
REPEAT = 7


def meshes():
    """(label, {"T3": (nodes, elements, boundary), "T6": (...)})"""
    try:
        from deckrun.mesh import reference_mesh
        out = {}
        for et in ("T3", "T6"):
            m = reference_mesh("polygon", 5, 92, et)
            out[et] = (np.asarray(m.nodes, float), np.asarray(m.elements, np.int64),
                       np.asarray(m.boundary, np.int64))
        return "gmsh pentagon (deckrun.mesh, target 92 triangles)", out
    except Exception as exc:  # mesher not available: structured disk
        from deckrun.testing.meshes import structured_disk
        print(f"(deckrun.mesh unavailable: {exc}; using the structured disk)")
        out = {}
        for et in ("T3", "T6"):
            m = structured_disk(4, 0.5, et)
            out[et] = (m.nodes, m.elements, m.sides["boundary"])
        return "structured disk (61 vertices, 96 triangles)", out


def median_time(fn, repeat=REPEAT, with_min=False):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    if with_min:
        return float(np.median(times)), float(np.min(times))
    return float(np.median(times))


def bodies(nodes, rng):
    """B placed copies: diameters 0.8..1.2, random angles and centres."""
    d = rng.uniform(0.8, 1.2, B)
    a = rng.uniform(0, 2 * np.pi, B)
    R = np.stack([np.stack([np.cos(a), -np.sin(a)], -1), np.stack([np.sin(a), np.cos(a)], -1)], -2)
    X = d[:, None, None] * np.einsum("bij,nj->bni", R, nodes) + rng.uniform(0, 20, (B, 1, 2))
    return np.ascontiguousarray(X), d


def main():
    rng = np.random.default_rng(0)
    label, ms = meshes()
    mat = Material("neohookean", 1.0, 0.495, 1.0)
    theta, h = 0.5, 1e-2
    print(f"mesh: {label}; B = {B} bodies; numba threads = {numba.get_num_threads()}; "
          f"OPENBLAS_NUM_THREADS = {os.environ['OPENBLAS_NUM_THREADS']}; median (min) of {REPEAT}; "
          f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print()
    print("| formulation | elements | nodes | dofs | force only, ns/element | force + tangent, "
          "ns/element | force + tangent, 500 bodies (ms) | of which zeroing K (ms) |")
    print("|---|---|---|---|---|---|---|---|")
    results = {}
    for form, et in (("T3", "T3"), ("T3-ANP", "T3"), ("T6", "T6")):
        nodes, el, bnd = ms[et]
        n, m = nodes.shape[0], el.shape[0]
        X, d = bodies(nodes, rng)
        u = 0.01 * d[:, None, None] * rng.standard_normal((B, n, 2)) * 0.3 \
            + np.einsum("ij,bnj->bni", np.array([[-0.01, 0.003], [0.002, 0.008]]), X - X.mean(1, keepdims=True))
        f = np.empty((B, 2 * n))
        K = np.empty((B, 2 * n, 2 * n))
        internal_force_and_tangent(form, mat, X, el, u, out_f=f, out_K=K)  # compile / warm
        t_f, t_f0 = median_time(lambda: internal_force_and_tangent(
            form, mat, X, el, u, need_tangent=False, out_f=f), with_min=True)
        t_fk, t_fk0 = median_time(lambda: internal_force_and_tangent(
            form, mat, X, el, u, out_f=f, out_K=K), with_min=True)
        t_zero = median_time(lambda: K.fill(0.0))
        results[form] = (X, el, bnd, K, n, d)
        print(f"| {form} | {m} | {n} | {2 * n} | {1e9 * t_f / (B * m):.0f} ({1e9 * t_f0 / (B * m):.0f}) | "
              f"{1e9 * t_fk / (B * m):.0f} ({1e9 * t_fk0 / (B * m):.0f}) | {1e3 * t_fk:.1f} | "
              f"{1e3 * t_zero:.1f} (one thread) |")
    print()
    print("Condensation per step: K_eff = M + (theta h)^2 K (lumped M), Cholesky, "
          "G_b = (K_eff^-1)_bb, 500 bodies, one BLAS thread:")
    print("  A = scipy cho_factor + cho_solve on the boundary unit vectors;")
    print("  B = scipy cholesky with the boundary dofs permuted last, G_b = L_bb^-T L_bb^-1;")
    print("  C = deckrun.solver.condensation_kernels.factor_boundary_compliance (numba, "
          "same algebra as B, if present)")
    print()
    print("| formulation | dofs | boundary dofs | form K_eff (ms) | A: factor + G_b (s) | "
          "B: factor + G_b (s) | C: factor + G_b (s) |")
    print("|---|---|---|---|---|---|---|")
    from scipy.linalg import cholesky, solve_triangular
    try:
        from deckrun.solver.condensation_kernels import factor_boundary_compliance
    except Exception:  # the solver's kernels are optional here
        factor_boundary_compliance = None
    for form in ("T3-ANP", "T6"):
        X, el, bnd, K, n, d = results[form]
        M = np.stack([np.repeat(lumped_mass(form, X[b], el, mat.density), 2) for b in range(B)])
        bd = np.concatenate([np.stack([2 * bnd, 2 * bnd + 1], 1).ravel()])
        nbd = bd.size
        E = np.zeros((2 * n, nbd))
        E[bd, np.arange(nbd)] = 1.0
        Keff = np.empty_like(K)
        c = (theta * h) ** 2
        idx = np.arange(2 * n)

        def form_keff():
            np.multiply(K, c, out=Keff)
            Keff[:, idx, idx] += M

        form_keff()
        t_form = median_time(form_keff, 5)
        Gb = np.empty((B, nbd, nbd))

        def method_a():
            for b in range(B):
                fac = cho_factor(Keff[b], lower=True, overwrite_a=False, check_finite=False)
                Gb[b] = cho_solve(fac, E, check_finite=False)[bd]

        inside = np.setdiff1d(np.arange(n), bnd)
        perm = np.concatenate([np.stack([2 * inside, 2 * inside + 1], 1).ravel(), bd])
        Kp = np.ascontiguousarray(Keff[:, perm][:, :, perm])
        Gp = np.empty((B, nbd, nbd))
        eye = np.eye(nbd)
        N = 2 * n

        def method_b():
            for b in range(B):
                L = cholesky(Kp[b], lower=True, overwrite_a=False, check_finite=False)
                T = solve_triangular(L[N - nbd:, N - nbd:], eye, lower=True, check_finite=False)
                Gp[b] = T.T @ T

        t_a = median_time(method_a, 5)
        t_b = median_time(method_b, 5)
        ref = np.linalg.inv(Keff[0])[np.ix_(bd, bd)]
        for G in (Gb[0], Gp[0]):       # both agree with a direct inverse
            assert np.abs(G - ref).max() < 1e-10 * np.abs(ref).max()
        t_c = "n/a"
        if factor_boundary_compliance is not None:
            try:
                A = np.empty_like(Kp)
                Gc = np.empty((B, nbd, nbd))
                info = np.empty(B, dtype=np.int64)

                def method_c():
                    A[...] = Kp
                    factor_boundary_compliance(A, nbd, Gc, info)

                method_c()
                assert np.abs(Gc[0] - ref).max() < 1e-10 * np.abs(ref).max()
                tc = median_time(method_c, 5) - median_time(lambda: A.__setitem__(Ellipsis, Kp), 5)
                t_c = f"{tc:.3f}"
            except Exception as exc:  # report, do not fail the benchmark
                t_c = f"failed ({type(exc).__name__})"
        print(f"| {form} | {N} | {nbd} | {1e3 * t_form:.1f} | {t_a:.3f} | {t_b:.3f} | {t_c} |")
    print()
    print("DESIGN.md §3 reference: 500 bodies x 122 dofs factorised + G_b in ~0.13 s.")


if __name__ == "__main__":
    main()
