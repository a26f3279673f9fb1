"""Compiled kernels of the ``"flexibility"`` coupling Jacobian model (issue 23).

The wheelset Newton model (``algorithms.WheelsetNewton``, ``FixedPoint``'s neighbour
learning) works on a few hundred numbers per macro step, in some twenty numpy calls each: on
the 8-car paper case their per-call overhead was about 0.23 ms per step (1.5 CPU s per
crossing, 7 % of it). These loops do the same arithmetic in one call each. numba is a
dependency of ttbi; ``cache=True`` keeps the machine code next to this file (or in numba's
user cache, or ``$NUMBA_CACHE_DIR``), so the first use on a machine compiles them (7 CPU s
measured, 2026-12-25) and later processes load them (0.7 s).

Shapes: nw wheels (even: wheelsets are slots 2j, 2j + 1), rail state rows (y, z, vy, vz),
force rows (Fy, Fz); ``flex`` (16, nw) rows ``bridge_fmu.interface.FLEX_ROWS`` (own wheel,
then the other wheel of its wheelset; row 2i + j = d r_i / d F_j); ``K`` (nw, 2, 8): dF of a
wheel / d(own rail state, partner's rail state).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def bridge_response(flex, dF):
    """Rail-state change (4, nw) for force changes dF (2, nw): own wheel and partner."""
    nw = dF.shape[1]
    out = np.zeros((4, nw))
    for w in range(nw):
        p = min(w ^ 1, nw - 1)
        for i in range(4):
            s = 0.0
            for j in range(2):
                s += flex[2 * i + j, w] * dF[j, w] + flex[8 + 2 * i + j, w] * dF[j, p]
            out[i, w] = s
    return out


@njit(cache=True)
def _invert(A):
    """Inverse of a small non-singular matrix by Gauss–Jordan with partial pivoting (for the
    8 × 8 wheelset blocks numba's np.linalg.inv took 26 µs per 16 matrices against 15 µs for
    the whole ``wheelset_inverse`` with this, and 5.5 s more to compile; 2026-12-25)."""
    n = A.shape[0]
    M = A.copy()
    inv = np.eye(n)
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[p, c]):
                p = r
        if p != c:
            for k in range(n):
                M[c, k], M[p, k] = M[p, k], M[c, k]
                inv[c, k], inv[p, k] = inv[p, k], inv[c, k]
        d = 1.0 / M[c, c]
        for k in range(n):
            M[c, k] *= d
            inv[c, k] *= d
        for r in range(n):
            if r != c:
                f = M[r, c]
                if f != 0.0:
                    for k in range(n):
                        M[r, k] -= f * M[c, k]
                        inv[r, k] -= f * inv[c, k]
    return inv


@njit(cache=True)
def wheelset_inverse(flex, K):
    """D = (I − C K)⁻¹ per wheelset, (nw/2, 8, 8): rows and columns (r_left, r_right), C the
    wheelset's flexibility (8 × 4: rail rows × (F_left, F_right)), K its stiffness (4 × 8)."""
    nw = flex.shape[1]
    na = nw // 2
    D = np.empty((na, 8, 8))
    C = np.empty((8, 4))
    Kw = np.empty((4, 8))
    for a in range(na):
        le, ri = 2 * a, 2 * a + 1
        for i in range(4):
            for j in range(2):
                C[i, j] = flex[2 * i + j, le]             # d r_l / d F_l
                C[i, 2 + j] = flex[8 + 2 * i + j, le]     # d r_l / d F_r
                C[4 + i, j] = flex[8 + 2 * i + j, ri]     # d r_r / d F_l
                C[4 + i, 2 + j] = flex[2 * i + j, ri]     # d r_r / d F_r
        for j in range(2):
            for q in range(4):
                Kw[j, q] = K[le, j, q]                   # F_l / r_l
                Kw[j, 4 + q] = K[le, j, 4 + q]           # F_l / r_r
                Kw[2 + j, q] = K[ri, j, 4 + q]           # F_r / r_l
                Kw[2 + j, 4 + q] = K[ri, j, q]           # F_r / r_r
        A = np.eye(8) - C @ Kw
        D[a] = _invert(A)
    return D


@njit(cache=True)
def apply_wheelset(D, x):
    """y = D x per wheelset for x (4, nw) (columns 2a, 2a + 1 stacked as r_l, r_r)."""
    nw = x.shape[1]
    y = np.empty((4, nw))
    for a in range(D.shape[0]):
        for i in range(8):
            s = 0.0
            for k in range(8):
                s += D[a, i, k] * x[k % 4, 2 * a + k // 4]
            y[i % 4, 2 * a + i // 4] = s
    return y


@njit(cache=True)
def secant_update(K, r, F, w2, floor):
    """Broyden rank-1 updates of K (nw, 2, 8) in place from successive vehicle steps: rail
    states r (k, 4, nw) and forces F (k, 2, nw); a wheel updates where its rail displacement
    moved more than ``floor`` (m); ``w2`` (8,) squared column weights (0: dead columns)."""
    nw = K.shape[0]
    s = np.empty(8)
    for k in range(r.shape[0] - 1):
        for w in range(nw):
            p = min(w ^ 1, nw - 1)
            if max(abs(r[k + 1, 0, w] - r[k, 0, w]), abs(r[k + 1, 1, w] - r[k, 1, w])) <= floor:
                continue
            for q in range(4):
                s[q] = r[k + 1, q, w] - r[k, q, w]
                s[4 + q] = r[k + 1, q, p] - r[k, q, p]
            den = 0.0
            for q in range(8):
                den += w2[q] * s[q] * s[q]
            for i in range(2):
                e = F[k + 1, i, w] - F[k, i, w]
                for q in range(8):
                    e -= K[w, i, q] * s[q]
                for q in range(8):
                    K[w, i, q] += e * w2[q] * s[q] / den


@njit(cache=True)
def _accumulate(out, a, b, forget, first):
    """out[w] = forget · out[w] + Σ_k a[k, :, w] b[k, :, w]ᵀ (or the sum alone if ``first``)."""
    for w in range(out.shape[0]):
        for i in range(out.shape[1]):
            for j in range(out.shape[2]):
                acc = 0.0
                for k in range(a.shape[0]):
                    acc += a[k, i, w] * b[k, j, w]
                out[w, i, j] = acc if first else forget * out[w, i, j] + acc


@njit(cache=True)
def cross_accumulate(sxy, sxx, e, g, forget, first):
    """Exponentially weighted sums of the neighbour-compliance least squares, in place:
    sxy (nw, 4, 2) += e gᵀ, sxx (nw, 2, 2) += g gᵀ over the k samples of e (k, 4, nw), g
    (k, 2, nw), after multiplying the old sums by ``forget`` (or starting from zero)."""
    _accumulate(sxy, e, g, forget, first)
    _accumulate(sxx, g, g, forget, first)


@njit(cache=True)
def cross_fit(sxy, sxx, nb, ridge):
    """Least-squares neighbour compliance per wheel, sxy (sxx + λ I)⁻¹ (nw, 4, 2), λ = ridge ×
    the larger diagonal of sxx (+1e-30); zero for wheels without a neighbour (nb < 0)."""
    nw = sxy.shape[0]
    cx = np.zeros((nw, 4, 2))
    for w in range(nw):
        if nb[w] < 0:
            continue
        lam = ridge * max(sxx[w, 0, 0], sxx[w, 1, 1]) + 1e-30
        a, b, c = sxx[w, 0, 0] + lam, sxx[w, 0, 1], sxx[w, 1, 1] + lam
        det = a * c - b * b
        for i in range(4):
            cx[w, i, 0] = (sxy[w, i, 0] * c - sxy[w, i, 1] * b) / det
            cx[w, i, 1] = (sxy[w, i, 1] * a - sxy[w, i, 0] * b) / det
    return cx
