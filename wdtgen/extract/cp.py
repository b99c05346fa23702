"""Batched complex CP (PARAFAC) decomposition of many small 3-way tensors.

For each link's tensor X (I x J x K), rank R:

1. Compress (CANDELINC, sequentially truncated HOSVD): U_n = orthonormal basis of the R-dim
   dominant subspace of the mode-n Gram matrix (three subspace iterations from a fixed random
   start), core G = X x1 U_1^H x2 U_2^H x3 U_3^H of shape (R1, R2, R3), R_n = min(dim_n, R).
2. Initialise by GEVD: two fixed random combinations of G's mode-2 slices, P and Q (R1 x R3);
   the eigenvectors of P Q^+ are the mode-1 factors; every column of A^+ G_(1) is then a rank-1
   (R2 x R3) matrix whose leading singular pair gives the mode-2 and mode-3 factors.
3. Refine by ALS on the core: numba, ridge-regularised normal equations, stopping when the
   relative fit changes by less than ``tol``. Single-threaded on purpose (no OpenMP pool), so
   callers may fork worker processes; parallelism comes from the pipeline's processes.
4. Expand the factors back (U_n A_n), optionally run ``n_full_iter`` ALS sweeps on the full
   tensor, normalise: weights (L, R) >= 0, unit-norm factor columns.

:func:`cp_reference` runs tensorly's ``parafac`` link by link: the reference the tests compare to.
"""

from __future__ import annotations

import numba
import numpy as np

_RNG = np.random.default_rng(20240607)
_MIX = _RNG.standard_normal((2, 64, 2)) @ np.array([1.0, 1j])
_START = _RNG.standard_normal((256, 64, 2)) @ np.array([1.0, 1j])


def _orthonormalise(q: np.ndarray) -> np.ndarray:
    """Batched modified Gram-Schmidt (twice) on the columns of q (L, n, r)."""
    q = q.copy()
    for _ in range(2):
        for col in range(q.shape[2]):
            v = q[:, :, col]
            for prev in range(col):
                u = q[:, :, prev]
                v -= u * np.sum(u.conj() * v, axis=1, keepdims=True)
            v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)
    return q


def _leading_subspace(xn: np.ndarray, r: int, n_power: int = 3) -> np.ndarray:
    """(L, n, r) orthonormal basis of the dominant r-dim column space of xn (L, n, m).

    Subspace iteration on the Gram matrix xn xn^H from a fixed random start (batched LAPACK
    eigh costs ~150 us per 24 x 24 matrix here; this costs a few us).
    """
    n = xn.shape[1]
    if r >= n:
        return np.broadcast_to(np.eye(n, dtype=np.complex128), (xn.shape[0], n, n)).copy()
    g = np.matmul(xn, xn.conj().transpose(0, 2, 1)).astype(np.complex128)
    q = np.matmul(g, _START[:n, :r])
    for _ in range(n_power):
        q = np.matmul(g, _orthonormalise(q))
    return _orthonormalise(q)


def compress(x: np.ndarray, rank: int):
    """x (L, I, J, K) -> core (L, R1, R2, R3) complex128 and bases U1, U2, U3 (L, dim_n, R_n).

    Sequentially truncated HOSVD: mode 1 first, then modes 2 and 3 of the shrunken tensor.
    """
    n, i, j, k = x.shape
    r1, r2, r3 = min(i, rank), min(j, rank), min(k, rank)
    u1 = _leading_subspace(x.reshape(n, i, j * k), r1)
    u1h = np.ascontiguousarray(u1.conj().transpose(0, 2, 1), dtype=x.dtype)
    y = np.matmul(u1h, x.reshape(n, i, j * k))
    y = y.astype(np.complex128).reshape(n, r1, j, k)
    u2 = _leading_subspace(y.transpose(0, 2, 1, 3).reshape(n, j, r1 * k), r2)
    y = np.matmul(u2.conj().transpose(0, 2, 1)[:, None], y)  # (L, R1, R2, K)
    u3 = _leading_subspace(y.transpose(0, 3, 1, 2).reshape(n, k, r1 * r2), r3)
    core = np.matmul(y, u3.conj()[:, None])  # (L, R1, R2, R3)
    return core, u1, u2, u3


def gevd_init(core: np.ndarray, rank: int):
    """Initial factors (L, R1, R), (L, R2, R), (L, R3, R) of cores with R1 = R3 = rank."""
    n, r1, r2, r3 = core.shape
    w = _MIX[:, :r2]
    p = np.einsum("labc,b->lac", core, w[0])
    q = np.einsum("labc,b->lac", core, w[1])
    _, a = np.linalg.eig(np.matmul(p, np.linalg.pinv(q)))  # (L, R1, R)
    rest = np.matmul(np.linalg.pinv(a), core.reshape(n, r1, r2 * r3)).reshape(n, rank, r2, r3)
    u, s, vh = np.linalg.svd(rest)
    b = (u[:, :, :, 0] * s[:, :, None, 0]).transpose(0, 2, 1)
    c = vh[:, :, 0, :].transpose(0, 2, 1)
    return np.ascontiguousarray(a), np.ascontiguousarray(b), np.ascontiguousarray(c)


@numba.njit(cache=True, inline="always")
def _chol_solve(v, rhs):
    """Solve v x = rhs for Hermitian positive definite v (r x r), rhs (r, m); returns x."""
    r = v.shape[0]
    lo = np.zeros_like(v)
    for i in range(r):
        for j in range(i + 1):
            s = v[i, j]
            for k in range(j):
                s -= lo[i, k] * np.conj(lo[j, k])
            if i == j:
                lo[i, i] = np.sqrt(max(s.real, 1e-300))
            else:
                lo[i, j] = s / lo[j, j]
    y = rhs.copy()
    for col in range(y.shape[1]):
        for i in range(r):
            s = y[i, col]
            for k in range(i):
                s -= lo[i, k] * y[k, col]
            y[i, col] = s / lo[i, i]
        for i in range(r - 1, -1, -1):
            s = y[i, col]
            for k in range(i + 1, r):
                s -= np.conj(lo[k, i]) * y[k, col]
            y[i, col] = s / lo[i, i].real
    return y


@numba.njit(cache=True)
def _update(g, f1, f2, ridge):
    """LS update of the mode-0 factor of g (n0, n1, n2) given f1 (n1, R), f2 (n2, R).

    Returns the new factor (n0, R) and the MTTKRP (R, n0) it was solved from.
    """
    n0, n1, n2 = g.shape
    r = f1.shape[1]
    kr = np.empty((n1, n2, r), dtype=np.complex128)
    for j in range(n1):
        for k in range(n2):
            for q in range(r):
                kr[j, k, q] = np.conj(f1[j, q] * f2[k, q])
    m = np.zeros((r, n0), dtype=np.complex128)  # MTTKRP, transposed
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                gv = g[i, j, k]
                for q in range(r):
                    m[q, i] += gv * kr[j, k, q]
    v = _gram(f1) * _gram(f2)
    tr = 0.0
    for a in range(r):
        tr += v[a, a].real
    # normal equations: out V = M^T  <=>  V^T out^T = M;  V^T = conj(V) (Hermitian)
    vt = np.conj(v)
    for a in range(r):
        vt[a, a] += ridge * tr / r + 1e-300
    return _chol_solve(vt, m).T.copy(), m


@numba.njit(cache=True, inline="always")
def _gram(f):
    """(R, R) f^T conj(f)."""
    n, r = f.shape
    out = np.zeros((r, r), dtype=np.complex128)
    for a in range(r):
        for b in range(r):
            s = 0j
            for j in range(n):
                s += f[j, a] * np.conj(f[j, b])
            out[a, b] = s
    return out


@numba.njit(cache=True)
def als_core(core, a, b, c, n_iter, tol, ridge):
    """In-place ALS on cores (L, R1, R2, R3) with factors (L, R_n, R); returns iterations (L,).

    The fit ``|G - [[A, B, C]]|^2 = |G|^2 - 2 Re <G, model> + |model|^2`` is evaluated from the
    last MTTKRP and the factor Gram matrices, without rebuilding the model.
    """
    n = core.shape[0]
    iters = np.zeros(n, dtype=np.int64)
    for li in range(n):
        g = core[li]
        g1 = np.ascontiguousarray(g.transpose(1, 0, 2))
        g2 = np.ascontiguousarray(g.transpose(2, 0, 1))
        norm = 0.0
        for v in g.ravel():
            norm += v.real * v.real + v.imag * v.imag
        prev = np.inf
        for it in range(n_iter):
            a[li], _ = _update(g, b[li], c[li], ridge)
            b[li], _ = _update(g1, a[li], c[li], ridge)
            c[li], m3 = _update(g2, a[li], b[li], ridge)
            inner = 0.0
            ck = c[li]
            for q in range(ck.shape[1]):
                for k in range(ck.shape[0]):
                    inner += (np.conj(ck[k, q]) * m3[q, k]).real
            model = (_gram(a[li]) * _gram(b[li]) * _gram(ck)).sum().real
            err = max(norm - 2 * inner + model, 0.0) / max(norm, 1e-300)
            iters[li] = it + 1
            if abs(prev - err) <= tol * max(err, 1e-12):
                break
            prev = err
    return iters


def _kr(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched Khatri-Rao: (L, n, R), (L, m, R) -> (L, n m, R), u's index slow."""
    n, nu, r = u.shape
    return (u[:, :, None, :] * v[:, None, :, :]).reshape(n, nu * v.shape[1], r)


def als_full(x: np.ndarray, a, b, c, n_iter: int, ridge: float):
    """``n_iter`` ALS sweeps on the full tensors x (L, I, J, K), batched with BLAS."""
    n, i, j, k = x.shape
    x1 = x.reshape(n, i, j * k)
    x2 = x.transpose(0, 2, 1, 3).reshape(n, j, i * k)
    x3 = x.transpose(0, 3, 1, 2).reshape(n, k, i * j)
    eye = np.eye(a.shape[2])

    def solve(xn, f1, f2):
        m = np.matmul(xn, _kr(f1, f2).conj().astype(xn.dtype)).astype(np.complex128)
        v = np.matmul(f1.transpose(0, 2, 1), f1.conj()) * np.matmul(
            f2.transpose(0, 2, 1), f2.conj()
        )
        tr = np.trace(v, axis1=1, axis2=2).real[:, None, None] / v.shape[1]
        v = v + ridge * tr * eye + 1e-300 * eye
        return np.linalg.solve(v.transpose(0, 2, 1), m.transpose(0, 2, 1)).transpose(0, 2, 1)

    for _ in range(n_iter):
        a = solve(x1, b, c)
        b = solve(x2, a, c)
        c = solve(x3, a, b)
    return a, b, c


def normalise(a, b, c):
    """Unit-norm columns; weights (L, R) >= 0 real; the phase goes into the first factor."""
    na, nb, nc = (np.linalg.norm(f, axis=1) for f in (a, b, c))
    w = na * nb * nc
    safe = [np.where(x > 0, x, 1.0)[:, None, :] for x in (na, nb, nc)]
    return w, a / safe[0], b / safe[1], c / safe[2]


def cp_batched(
    x: np.ndarray,
    rank: int,
    n_iter: int = 100,
    tol: float = 1e-8,
    ridge: float = 1e-9,
    n_full_iter: int = 0,
):
    """Rank-``rank`` CP of every tensor in x (L, I, J, K) complex.

    Returns weights (L, R) float64 and factors (L, I, R), (L, J, R), (L, K, R) complex128 with
    unit-norm columns, in no particular component order.
    """
    if rank > min(x.shape[1], x.shape[3]):
        raise ValueError("rank must not exceed the first and third tensor dimensions")
    core, u1, u2, u3 = compress(x, rank)
    a, b, c = gevd_init(core, rank)
    als_core(core, a, b, c, n_iter, tol, ridge)
    a, b, c = np.matmul(u1, a), np.matmul(u2, b), np.matmul(u3, c)
    if n_full_iter:
        a, b, c = als_full(x, a, b, c, n_full_iter, ridge)
    return normalise(a, b, c)


def cp_reference(x: np.ndarray, rank: int, n_iter: int = 500, tol: float = 1e-10):
    """Per-link tensorly ``parafac`` (numpy backend, complex128, SVD init): same outputs as
    :func:`cp_batched`. Slow; for tests and quality comparisons."""
    import tensorly as tl
    from tensorly.decomposition import parafac

    tl.set_backend("numpy")
    n = x.shape[0]
    out_w = np.zeros((n, rank))
    outs = [np.zeros((n, d, rank), np.complex128) for d in x.shape[1:]]
    for li in range(n):
        cp = parafac(
            x[li].astype(np.complex128),
            rank,
            n_iter_max=n_iter,
            init="svd",
            tol=tol,
            normalize_factors=False,
        )
        w, fa, fb, fc = normalise(*(f[None] * 1.0 for f in cp.factors))
        w = w * np.asarray(cp.weights)[None]
        out_w[li] = np.abs(w[0])
        for o, f in zip(outs, (fa, fb, fc), strict=True):
            o[li] = f[0]
    return out_w, *outs
