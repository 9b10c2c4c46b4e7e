"""The static solve's linear algebra without BLAS or LAPACK, in Python floats.

Why: numpy's pseudo-inverse (LAPACK ``dgesdd``) and matrix products go through OpenBLAS, which
picks its kernels for the CPU when it loads, so the last bits of F_A differed between machines
(docs/model.md, "Where the last bits come from"). Here every operation is a scalar IEEE double
operation (``+ - * /``, ``sqrt``, ``abs``, ``copysign``: each correctly rounded) in an order
written out below, so the result is the same on every machine, and the compiled static solve
(``_static_native.c``) repeats exactly these operations in exactly this order and gets the same
bits. Change one only together with the other: tests/test_native_static.py checks that they agree.

The matrices are small (the 7 x 4 finite-difference Jacobian of the static solve), so plain
loops over Python lists are the fastest way to do this in Python.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

# One-sided (Hestenes) Jacobi: a pair of columns is rotated while their cosine exceeds
# JACOBI_TOL_ULPS x the number of rows x machine epsilon (LAPACK's dgesvj uses sqrt(m) eps; m eps
# ends the sweeps a little earlier with no measurable effect on the singular values), for at most
# JACOBI_MAX_SWEEPS sweeps (a 7 x 4 Jacobian needs 3 to 6; the cap only stops a pathological one).
JACOBI_TOL_ULPS = 1.0
JACOBI_MAX_SWEEPS = 30
EPS = 2.220446049250313e-16  # 2**-52


def pinv_rows(a: Sequence[Sequence[float]], rcond: float) -> list[list[float]]:
    """The pseudo-inverse (n x m, as rows) of the m x n matrix ``a`` (rows), with numpy's rule:
    singular values at or below ``rcond`` x the largest are dropped (the minimum-norm
    least-squares solution), by a one-sided Jacobi SVD.

    Jacobi on ``a`` itself, not an eigen-decomposition of a^T a, because the rule drops singular
    values near 1e-10 of the largest, whose squares (1e-20) a^T a cannot resolve."""
    m = len(a)
    n = len(a[0]) if m else 0
    cols = [[float(a[i][j]) for i in range(m)] for j in range(n)]  # columns, rotated in place
    v = [[1.0 if i == j else 0.0 for i in range(n)] for j in range(n)]  # v[j]: column j of V
    tol = JACOBI_TOL_ULPS * m * EPS
    for _ in range(JACOBI_MAX_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                ap = cols[p]
                aq = cols[q]
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for i in range(m):
                    x = ap[i]
                    y = aq[i]
                    alpha += x * x
                    beta += y * y
                    gamma += x * y
                # written so that a NaN skips the rotation (and cannot keep the sweeps going)
                if not (abs(gamma) > tol * (math.sqrt(alpha) * math.sqrt(beta))):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for i in range(m):
                    x = ap[i]
                    y = aq[i]
                    ap[i] = c * x - s * y
                    aq[i] = s * x + c * y
                vp = v[p]
                vq = v[q]
                for i in range(n):
                    x = vp[i]
                    y = vq[i]
                    vp[i] = c * x - s * y
                    vq[i] = s * x + c * y
        if not rotated:
            break
    sigma = []
    for j in range(n):
        ss = 0.0
        for x in cols[j]:
            ss += x * x
        sigma.append(math.sqrt(ss))
    smax = 0.0
    for s_j in sigma:
        if s_j > smax:
            smax = s_j
    cutoff = rcond * smax
    out = [[0.0] * m for _ in range(n)]
    for j in range(n):  # out += v_j (a_j / sigma_j^2)^T over the kept j, in increasing j
        s_j = sigma[j]
        if not (s_j > cutoff):
            continue
        inv = 1.0 / s_j
        w = [(x * inv) * inv for x in cols[j]]
        vj = v[j]
        for k in range(n):
            vkj = vj[k]
            row = out[k]
            for r in range(m):
                row[r] += vkj * w[r]
    return out


def matmul_rows(a: Sequence[Sequence[float]], b: Sequence[Sequence[float]]) -> list[list[float]]:
    """a @ b (rows): each entry a sum from 0.0 in increasing inner index."""
    n_in = len(b)
    n_out = len(b[0]) if n_in else 0
    out = []
    for ai in a:
        row = [0.0] * n_out
        for k in range(n_in):
            aik = ai[k]
            bk = b[k]
            for r in range(n_out):
                row[r] += aik * bk[r]
        out.append(row)
    return out


def neg_matvec(a: Sequence[Sequence[float]], x: Sequence[float]) -> list[float]:
    """-(a @ x): each entry the negated sum from 0.0 in increasing column index."""
    out = []
    for ai in a:
        s = 0.0
        for aij, xj in zip(ai, x):
            s += aij * xj
        out.append(-s)
    return out
