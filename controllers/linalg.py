"""Small dense linear algebra as compiled kernels (vectors and matrices of a few entries).

The controllers work on vectors of 1-100 entries and matrices of 1x1 to 3x3, where a
call into numpy or LAPACK costs far more than the arithmetic. These kernels (see
:mod:`controllers.jit`) do the arithmetic directly:

* :func:`pairwise_sum`: ``sum(a)`` with numpy's pairwise summation order, so a kernel
  summing an array gives the same rounding as ``np.sum`` on the same array;
* :func:`dot`: ``a . b`` accumulated left to right;
* :func:`solve`: ``A x = b`` by Gaussian elimination with partial pivoting;
* :func:`max_abs`: the largest magnitude in a matrix, NaN if any entry is NaN;
* :func:`sym_min_eig`: the smallest eigenvalue of a symmetric matrix (closed form for
  1x1 and 2x2, LAPACK beyond).
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel

__all__ = ["dot", "max_abs", "normal_solve", "pairwise_sum", "solve", "solve2", "sym_min_eig"]


@kernel
def _pairwise_block(a: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise sum of ``a[lo:lo + n]``, ``n <= 128`` (eight partial sums)."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    end = n - (n % 8)
    while i < end:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@kernel
def _pairwise(a: np.ndarray, lo: int, n: int) -> float:
    """numpy's pairwise sum of ``a[lo:lo + n]``: halves (multiples of 8) down to blocks of <= 128.

    The recursion ``sum(L) + sum(R)`` is evaluated with an explicit stack (depth
    ``log2(n / 128) + 1``), which compiles without recursive calls.
    """
    if n <= 128:
        return _pairwise_block(a, lo, n)
    f_lo = np.empty(64, dtype=np.int64)
    f_n = np.empty(64, dtype=np.int64)
    f_state = np.zeros(64, dtype=np.int64)
    vals = np.empty(64)
    sp = 0
    vp = 0
    f_lo[0] = lo
    f_n[0] = n
    while sp >= 0:
        fl, fm = f_lo[sp], f_n[sp]
        if fm <= 128:
            vals[vp] = _pairwise_block(a, fl, fm)
            vp += 1
            sp -= 1
            continue
        n2 = fm // 2
        n2 -= n2 % 8
        state = f_state[sp]
        if state == 0:
            f_state[sp] = 1
            sp += 1
            f_lo[sp], f_n[sp], f_state[sp] = fl, n2, 0
        elif state == 1:
            f_state[sp] = 2
            sp += 1
            f_lo[sp], f_n[sp], f_state[sp] = fl + n2, fm - n2, 0
        else:
            vp -= 2
            vals[vp] = vals[vp] + vals[vp + 1]
            vp += 1
            sp -= 1
    return vals[0]


@kernel
def pairwise_sum(a: np.ndarray) -> float:
    """``sum(a)`` in numpy's pairwise order (equal to ``np.sum(a)`` bit for bit).

    Parameters
    ----------
    a : ndarray, shape (n,)
        Contiguous vector.

    Returns
    -------
    float
    """
    return _pairwise(a, 0, a.shape[0])


@kernel
def dot(a: np.ndarray, b: np.ndarray) -> float:
    """``sum_i a_i b_i``, accumulated left to right.

    Parameters
    ----------
    a, b : ndarray, shape (n,)

    Returns
    -------
    float
    """
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


@kernel
def solve2(a00: float, a01: float, a10: float, a11: float, b0: float, b1: float) -> tuple[float, float]:
    """Solve the 2x2 system ``[[a00, a01], [a10, a11]] x = [b0, b1]`` (partial pivoting).

    The arithmetic of :func:`solve` for ``m = 2``, on scalars.
    """
    if abs(a10) > abs(a00):
        a00, a01, a10, a11 = a10, a11, a00, a01
        b0, b1 = b1, b0
    f = a10 / a00
    a11 = a11 - f * a01
    b1 = b1 - f * b0
    x1 = b1 / a11
    x0 = (b0 - a01 * x1) / a00
    return x0, x1


@kernel
def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``A x = b`` by Gaussian elimination with partial pivoting.

    Parameters
    ----------
    A : ndarray, shape (m, m)
        Non-singular matrix (not modified).
    b : ndarray, shape (m,)

    Returns
    -------
    ndarray, shape (m,)
        ``x`` (infinite or NaN entries if ``A`` is singular).
    """
    m = b.shape[0]
    if m == 1:
        out = np.empty(1)
        out[0] = b[0] / A[0, 0]
        return out
    if m == 2:
        out = np.empty(2)
        out[0], out[1] = solve2(A[0, 0], A[0, 1], A[1, 0], A[1, 1], b[0], b[1])
        return out
    M = A.copy()
    x = b.copy()
    for k in range(m):
        p = k
        big = abs(M[k, k])
        for i in range(k + 1, m):
            if abs(M[i, k]) > big:
                big = abs(M[i, k])
                p = i
        if p != k:
            for j in range(m):
                M[k, j], M[p, j] = M[p, j], M[k, j]
            x[k], x[p] = x[p], x[k]
        for i in range(k + 1, m):
            f = M[i, k] / M[k, k]
            for j in range(k + 1, m):
                M[i, j] -= f * M[k, j]
            x[i] -= f * x[k]
    for k in range(m - 1, -1, -1):
        acc = x[k]
        for j in range(k + 1, m):
            acc -= M[k, j] * x[j]
        x[k] = acc / M[k, k]
    return x


@kernel
def normal_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve the normal equations ``(A^T A) y = b``.

    Parameters
    ----------
    A : ndarray, shape (m, n)
        Full column rank (not modified).
    b : ndarray, shape (n,)

    Returns
    -------
    ndarray, shape (n,)
        ``y = (A^T A)^-1 b``, e.g. the weights of the least-squares or minimum-norm parts
        ``A y`` (``(A^T)^+ = A (A^T A)^-1``).
    """
    n = A.shape[1]
    N = np.empty((n, n))
    for a in range(n):
        for c in range(n):
            acc = 0.0
            for i in range(A.shape[0]):
                acc += A[i, a] * A[i, c]
            N[a, c] = acc
    return solve(N, b)


@kernel
def sym_min_eig(S: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric matrix ``S``.

    ``m = 1``: ``S[0, 0]``; ``m = 2``: ``(a + d)/2 - hypot((a - d)/2, b)``; larger: LAPACK
    (``eigvalsh``).

    Parameters
    ----------
    S : ndarray, shape (m, m)
        Symmetric (only the upper triangle is read for m = 2).

    Returns
    -------
    float
    """
    m = S.shape[0]
    if m == 1:
        return S[0, 0]
    if m == 2:
        a, b, d = S[0, 0], S[0, 1], S[1, 1]
        return 0.5 * (a + d) - math.hypot(0.5 * (a - d), b)
    return np.linalg.eigvalsh(S)[0]


@kernel
def max_abs(a: np.ndarray) -> float:
    """``max |a_ij|`` of a matrix, shape (n, m); NaN if any entry is NaN (0 when empty)."""
    top = 0.0
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            v = abs(a[i, j])
            if not v <= top:
                if v != v:
                    return v
                top = v
    return top
