"""Per-body dense condensation: K_eff = L L^T and the boundary compliance.

Dofs are *permuted* so that a body's boundary dofs come last (interior
nodes first, then the boundary nodes in their ccw order, x then y).  With
``K_eff = L L^T`` in that order the boundary block of the inverse is

    (K_eff^-1)_bb = L_bb^-T L_bb^-1

(L_bb the trailing lower-triangular block), so G_b costs one small
triangular inverse instead of 2 nb full solves.  Kernels run in parallel
over the B bodies of a group and allocate nothing.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


def boundary_last_permutation(n, boundary):
    """Dof permutation ``perm (2n,)``: permuted dof i is original dof perm[i];
    interior nodes first, then ``boundary`` nodes in order (x, y each)."""
    inside = np.ones(n, bool)
    inside[boundary] = False
    nodes = np.concatenate([np.flatnonzero(inside), np.asarray(boundary, np.int64)])
    perm = np.empty(2 * n, np.int64)
    perm[0::2] = 2 * nodes
    perm[1::2] = 2 * nodes + 1
    return perm


# Reassociation lets LLVM vectorise the dot products and row updates (8x
# measured on the Cholesky of 500 bodies x 118 dofs); no-NaN/Inf flags are
# left off so the positive-definiteness test keeps its meaning.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, fastmath=FASTMATH)
def _cholesky_lower(A):
    """In-place lower Cholesky of the symmetric matrix A (dot-product form;
    only the lower triangle is read; the upper part is left untouched).
    Returns -1 on success, else the failing row."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not (s > 0.0):
            return j
        d = np.sqrt(s)
        A[j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s * inv
    return -1


def _build_keff_kernel(K, mass, c2, perm, out):
    """out[b] = P^T (diag(M_b) + c2 K[b]) P (permuted, boundary last; lower
    triangle only).

    K (B, 2n, 2n) N/m tangent, mass (B, n) kg/m, c2 = (theta h)^2 s^2,
    perm (2n,), out (B, 2n, 2n) kg/m."""
    B = K.shape[0]
    N = K.shape[1]
    for b in prange(B):
        for i in range(N):
            pi = perm[i]
            for j in range(i + 1):
                out[b, i, j] = c2 * K[b, pi, perm[j]]
            out[b, i, i] += mass[b, pi // 2]


def _factor_boundary_compliance_kernel(A, nbd, G, T, info):
    """Factor each A[b] = L L^T in place (lower) and write
    G[b] = (A[b]^-1)_bb = L_bb^-T L_bb^-1, the trailing ``nbd x nbd`` block
    of the inverse.

    A (B, N, N) permuted K_eff (lower triangle read), G (B, nbd, nbd) out
    (1/(kg/m)), T (B, nbd, nbd) work space, info (B,) int64 out: -1 ok,
    else the row where the factorisation failed (not positive definite)."""
    B = A.shape[0]
    N = A.shape[1]
    s0 = N - nbd
    for b in prange(B):
        info[b] = _cholesky_lower(A[b])
        if info[b] >= 0:
            continue
        _boundary_inverse(A[b], s0, nbd, G[b], T[b])


@njit(cache=True, fastmath=FASTMATH)
def _boundary_inverse(L, s0, nbd, g, t):
    """g = T^T T with T = L_bb^-1 (row-oriented, contiguous updates)."""
    for i in range(nbd):
        for j in range(nbd):
            t[i, j] = 0.0
            g[i, j] = 0.0
    for i in range(nbd):
        # row i of T: (e_i - sum_{k<i} L_ik T_k) / L_ii
        t[i, i] = 1.0
        for k in range(i):
            c = L[s0 + i, s0 + k]
            for j in range(k + 1):
                t[i, j] -= c * t[k, j]
        inv = 1.0 / L[s0 + i, s0 + i]
        for j in range(i + 1):
            t[i, j] *= inv
    # G = sum_k outer(T_k, T_k) over rows k (T_k nonzero in 0..k)
    for k in range(nbd):
        for i in range(k + 1):
            c = t[k, i]
            for j in range(k + 1):
                g[i, j] += c * t[k, j]


def _cholesky_solve_kernel(L, rhs):
    """Solve (L L^T) x = rhs in place for each body: L (B, N, N) lower,
    rhs (B, N)."""
    B = L.shape[0]
    N = L.shape[1]
    for b in prange(B):
        x = rhs[b]
        Lb = L[b]
        for i in range(N):
            s = x[i]
            for k in range(i):
                s -= Lb[i, k] * x[k]
            x[i] = s / Lb[i, i]
        # L^T x = y by rows of L (contiguous): once x_i is known, take its
        # share L_ik x_i out of every x_k, k < i -- the column-wise form
        # read L[k, i] down a column, one cache line per element
        for i in range(N - 1, -1, -1):
            xi = x[i] / Lb[i, i]
            x[i] = xi
            for k in range(i):
                x[k] -= Lb[i, k] * xi


def boundary_compliance_reference(keff_perm, nbd):
    """Numpy reference: G = (K^-1)_bb for one permuted K_eff (N, N)."""
    inv = np.linalg.inv(keff_perm)
    return inv[-nbd:, -nbd:]


def factor_boundary_compliance(A, nbd, G, info, lapack_above=300, work=None):
    """Same contract as :func:`factor_boundary_compliance_kernel` (``work``
    an optional (B, nbd, nbd) scratch array, allocated when None); bodies
    with more than ``lapack_above`` dofs (verification meshes) go through
    LAPACK (scipy), whose blocked Cholesky is much faster there."""
    N = A.shape[1]
    if N <= lapack_above:
        T = np.empty_like(G) if work is None else work
        if A.shape[0] >= PARALLEL_MIN_BODIES:
            factor_boundary_compliance_kernel(A, nbd, G, T, info)
        else:
            factor_boundary_compliance_serial(A, nbd, G, T, info)
        return
    from scipy.linalg import cholesky, solve_triangular
    for b in range(A.shape[0]):
        try:
            L = cholesky(A[b], lower=True, overwrite_a=False, check_finite=False)
        except np.linalg.LinAlgError:
            info[b] = 0
            continue
        A[b] = L
        T = solve_triangular(L[N - nbd:, N - nbd:], np.eye(nbd), lower=True, check_finite=False)
        G[b] = T.T @ T
        info[b] = -1


build_keff_kernel = njit(parallel=True, cache=True)(_build_keff_kernel)
build_keff_serial = njit(cache=True)(_build_keff_kernel)


factor_boundary_compliance_kernel = njit(parallel=True, cache=True)(_factor_boundary_compliance_kernel)
factor_boundary_compliance_serial = njit(cache=True)(_factor_boundary_compliance_kernel)


cholesky_solve_kernel = njit(parallel=True, cache=True, fastmath=FASTMATH)(_cholesky_solve_kernel)
cholesky_solve_serial = njit(cache=True, fastmath=FASTMATH)(_cholesky_solve_kernel)

# Launching a numba parallel region costs microseconds on an idle machine
# but milliseconds when the cores are shared (measured 4 ms with OpenMP on
# a loaded 2-core box), so small batches run the serial twin.
PARALLEL_MIN_BODIES = 32


def build_keff(K, mass, c2, perm, out):
    """Dispatch :func:`build_keff_kernel` (parallel for large batches)."""
    (build_keff_kernel if K.shape[0] >= PARALLEL_MIN_BODIES else build_keff_serial)(
        K, mass, c2, perm, out)


def cholesky_solve(L, rhs):
    """Dispatch :func:`cholesky_solve_kernel` (parallel for large batches)."""
    (cholesky_solve_kernel if L.shape[0] >= PARALLEL_MIN_BODIES else cholesky_solve_serial)(L, rhs)
