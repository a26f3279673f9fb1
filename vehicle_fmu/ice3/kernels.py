"""numba kernels of :meth:`vehicle_fmu.ice3.dynamics.Ice3Train3D.step` (issue 23).

The numpy step makes about 150 numpy calls of a few µs each on arrays of 64 wheels or 8 cars;
that per-call overhead, not arithmetic, was 80 % of the vehicle's time in a paper crossing.
These kernels do the same operations in compiled loops. They are written to give the numpy
path's numbers BIT FOR BIT: every elementwise expression keeps the numpy code's operation
order (``vehicle_fmu.contact``, ``vehicle_fmu.wheelrail_geometry``, ``dynamics``), the
batched matrix-vector and the small matrix products go through ``np.dot`` (the same BLAS
gemv/gemm calls numpy's ``matmul`` makes), and ``np.maximum``/``np.minimum`` are mirrored
with their NaN propagation. One exception, outside our code: on a CPU with AVX-512 numpy
computes cbrt, sin, cos and hypot with its own SIMD routines, numba with the C library's, a
few ulp apart, so there the two paths agree to round-off (≤ 4e-11 of each quantity's scale
after 120 steps with a contact loss, 2026-12-25, AMD EPYC with AVX-512) instead of bit for
bit. ``tests/test_vehicle_kernels.py`` checks both.

Scope (the rest stays on the numpy path): the equivalent (conical) geometry or a profile
geometry with one contact per wheel (its ``evaluate_hot`` tables), Shen–Hedrick–Elkins or
Kalker-linear creep. Polach and two-point contact are not here.

This module imports nothing but numpy, numba and math: :mod:`vehicle_fmu.jit` loads it from a
copy at a path that does not change between FMU extractions, so numba's on-disk cache
(``cache=True``) is found again by the next crossing.

Array shapes: nc cars, nw = 8 nc wheels, nd = 31 DOFs per car. Layout of the wheel constants
``wc`` (5, nw): side (±1), s b0 / v (s/m·m), s b0 (m), s / r0 (1/m), N_ref (N). Scalars ``cs``
(:data:`CS_FIELDS`). Geometry ``gk``: :data:`GEOM_CONE` (``cs`` holds the cone's rates) or
:data:`GEOM_TABLE` (``coef`` (4, 9, 2 n_grid) the HotTables cubics, left wheel then right).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

GEOM_CONE, GEOM_TABLE = 0, 1
CREEP_SHE, CREEP_LINEAR = 0, 1
# scalar constants: 1/v (s/m), 1/r0 (1/m), r0 (m), 1/G (N^(2/3)/m), μ, Kalker f11, f22, f23, f33
# (N, N, N·m, N·m²), the cone's dr, delta, dz rates per s·dy and its contact angle (rad), the
# table origin y0 (m), 1/step (1/m), the largest cell coordinate (n_grid − 1.000001), n_grid
CS_FIELDS = ("inv_v", "inv_r0", "r0", "inv_G", "mu", "f11", "f22", "f23", "f33",
             "rate_dr", "rate_delta", "rate_dz", "delta0", "y0", "inv_h", "u_max", "ng")
(_INV_V, _INV_R0, _R0, _INV_G, _MU, _F11, _F22, _F23, _F33, _RDR, _RDL, _RDZ, _DL0, _Y0,
 _INVH, _UMAX, _NG) = range(len(CS_FIELDS))
_W = 2 * 31 + 4          # start of [q_w | v_w | r] in the work row X (dynamics._W)
_RL = _W + 32            # start of the rail block r
_NQ = 31


@njit(cache=True, inline="always")
def _max(a, b):
    """np.maximum: a if a >= b or a is NaN, else b (NaN propagates from either side)."""
    return a if (a >= b or a != a) else b


@njit(cache=True, inline="always")
def _min(a, b):
    """np.minimum, NaN propagating as np.maximum."""
    return a if (a <= b or a != a) else b


@njit(cache=True)
def _geometry(gk, cs, coef, dy, s, out):
    """dr, cos δ, sin δ, dz (m, 1, 1, m) into out[0:4] and (tables) G, k11, k22, k23, k33 into
    out[4:9] of one wheel at lateral displacement dy (m) relative to its rail, side s."""
    if gk == GEOM_CONE:
        sdy = s * dy
        delta = cs[_RDL] * sdy + cs[_DL0]
        out[0] = cs[_RDR] * sdy
        out[1] = math.cos(delta)
        out[2] = math.sin(delta)
        out[3] = cs[_RDZ] * sdy
        return
    u = (dy - cs[_Y0]) * cs[_INVH]
    u = _min(_max(u, 0.0), cs[_UMAX])
    i = int(u)
    t = u - i
    if s <= 0.0:
        i += int(cs[_NG])
    # HotTables rows: dr, dz, G, cos_delta, sin_delta, k11, k22, k23, k33
    for q, slot in ((0, 0), (1, 3), (2, 4), (3, 1), (4, 2), (5, 5), (6, 6), (7, 7), (8, 8)):
        out[slot] = ((coef[3, q, i] * t + coef[2, q, i]) * t + coef[1, q, i]) * t + coef[0, q, i]


@njit(cache=True)
def _creep_forces(gk, i, g, N, c, X, T):
    """Creep forces T[:, i] = [Tx, Ty, Mz] (N, N, N·m) of wheel i (tables: per-wheel Kalker
    coefficients g[5:9], contact._profile_contact) from its creepages X[:, i], normal force N
    (N) and c = N^(1/3); the cone (c = (N/N_ref)^(1/3)) only scales X[:, i] by c², c², c³ here,
    as contact_forces does before its one Kalker product F X (:func:`contact`)."""
    if gk == GEOM_CONE:
        c2 = c * c
        X[0, i] *= c2
        X[1, i] *= c2
        X[2, i] *= c2 * c
        return
    c2 = c * c
    f23 = g[7] * N
    T[0, i] = g[5] * c2 * X[0, i]
    T[1, i] = -(g[6] * c2 * X[1, i] + f23 * X[2, i])
    T[2, i] = f23 * X[1, i] - N * c * g[8] * X[2, i]


@njit(cache=True)
def _she(T, i, N, mu):
    """Shen–Hedrick–Elkins saturation of T[:, i] (contact._she_factor)."""
    x = math.hypot(T[0, i], T[1, i]) / _max(mu * N, 1e-300)
    eps = _min(x, 3.0)
    eps = (eps * (1.0 / 27.0) - 1.0 / 3.0) * eps + 1.0
    eps *= 3.0 / _max(x, 3.0)
    T[0, i] *= eps
    T[1, i] *= eps
    T[2, i] *= eps


@njit(cache=True)
def _wheel(gk, cs, coef, wc, rail, i, y, z, th, psi, yd, thd, psid, geo, Xc):
    """Normal force (N, >= 0) and lost flag of wheel i; its creepages into Xc[:, i] and its
    geometry into ``geo`` (contact.contact_forces / _profile_contact, one wheel)."""
    s = wc[0, i]
    _geometry(gk, cs, coef, y - rail[0, i], s, geo)
    dr, cd, sd = geo[0], geo[1], geo[2]
    comp = rail[1, i] - z - wc[2, i] * th - geo[3]
    lost = comp <= 0.0
    N = _max(comp, 0.0)
    N = N * cs[_INV_G] if gk == GEOM_CONE else N / geo[4]
    N *= math.sqrt(N)
    inv_v = cs[_INV_V]
    Xc[0, i] = wc[1, i] * psid + dr * cs[_INV_R0]
    Xc[1, i] = ((thd * cs[_R0] + yd - rail[2, i]) * inv_v - psi) / cd
    Xc[2, i] = psid * inv_v * cd - wc[3, i] * sd
    return N, lost


@njit(cache=True)
def contact(gk, ck, cs, coef, F, wc, qw, rail, Rn, N_out, Fy, Fz, lost_out, geo, Xc, T, G4):
    """Contact forces of every wheel at the wheelset state ``qw`` (nc, 32) = [q_w | v_w]
    (m, rad; per s) on ``rail`` (4, nw) (m, m/s): generalized wheelset forces into Rn (nc, 16)
    (N, N, N·m, N·m; dynamics._gen's layout), per wheel N, Fy, Fz (N, by wheel on rail) and the
    lost flags. ``geo`` (9, nw), ``Xc``, ``T`` (3, nw), ``G4`` (4, nw) work arrays."""
    nc = qw.shape[0]
    cvec = np.empty(rail.shape[1])
    for cc in range(nc):
        for w in range(4):
            b = 4 * w
            y, z, th, psi = qw[cc, b], qw[cc, b + 1], qw[cc, b + 2], qw[cc, b + 3]
            yd, thd, psid = qw[cc, 16 + b], qw[cc, 18 + b], qw[cc, 19 + b]
            for sd_ in range(2):
                i = 8 * cc + 2 * w + sd_
                N, lost = _wheel(gk, cs, coef, wc, rail, i, y, z, th, psi, yd, thd, psid,
                                 geo[:, i], Xc)
                N_out[i] = N
                lost_out[i] = lost
                cvec[i] = np.cbrt(N / wc[4, i]) if gk == GEOM_CONE else np.cbrt(N)
                _creep_forces(gk, i, geo[:, i], N, cvec[i], Xc, T)
    if gk == GEOM_CONE:
        T[:, :] = np.dot(F, Xc)
        for i in range(T.shape[1]):
            T[2, i] *= cvec[i]
    _global_forces(ck, cs, wc, geo, N_out, T, Rn, Fy, Fz, G4)


@njit(cache=True)
def _global_forces(ck, cs, wc, geo, N, T, Rn, Fy, Fz, G4):
    """Saturation, then the wheel forces in global axes and their sum per wheelset
    (contact._contact_forces_global and _result)."""
    nw = N.shape[0]
    r0 = cs[_R0]
    for i in range(nw):
        if ck == CREEP_SHE:
            _she(T, i, N[i], cs[_MU])
        s, sb0 = wc[0, i], wc[2, i]
        dr, cd, sd = geo[0, i], geo[1, i], geo[2, i]
        Tx, Ty, Mz = T[0, i], T[1, i], T[2, i]
        G4[0, i] = Ty * cd - (s * N[i]) * sd
        G4[1, i] = N[i] * cd + (s * Ty) * sd
        G4[2, i] = sb0 * G4[1, i] + (r0 + dr) * G4[0, i]
        G4[3, i] = Mz * cd - sb0 * Tx
        Fy[i] = -G4[0, i]
        Fz[i] = -G4[1, i]
    for a in range(nw // 2):
        cc, w = a // 4, a % 4
        for d in range(4):
            Rn[cc, 4 * w + d] = G4[d, 2 * a] + G4[d, 2 * a + 1]


@njit(cache=True)
def remainder(gk, ck, cs, coef, F, wc, bw, R, rail, X, Gm, J, Rn, N, Fy, Fz, lost, work):
    """Contact remainder Rn (nc, 16) (N) at the wheelset state bw + G R written into the work
    row X[:, _W:_RL] (dynamics._remainder); the wheel outputs of the contact there."""
    nc = X.shape[0]
    for cc in range(nc):
        gr = np.dot(Gm[cc], R[cc])
        for k in range(32):
            X[cc, _W + k] = bw[cc, k] + gr[k]
    geo, Xc, T, G4 = work
    contact(gk, ck, cs, coef, F, wc, X[:, _W:_RL], rail, Rn, N, Fy, Fz, lost, geo, Xc, T, G4)
    for cc in range(nc):
        jx = np.dot(J[cc], X[cc, _W:])
        for k in range(16):
            Rn[cc, k] -= jx[k]


@njit(cache=True)
def predict(h, bq, gv, q, v, a, Fd, e_yd, yd_r, yd_ke, rail, X, E, e0, base):
    """Newmark predictor into the work row X (q_p, v_p, yaw-damper history F_h, the rail per
    car) and base = E X + e0 (nc, 63): [a0 | q_w0 | v_w0] (dynamics._predict)."""
    nc, nd = q.shape
    for cc in range(nc):
        for k in range(nd):
            X[cc, k] = a[cc, k] * bq + h * v[cc, k] + q[cc, k]
            X[cc, nd + k] = a[cc, k] * gv + v[cc, k]
        for k in range(4):
            X[cc, 2 * nd + k] = Fd[cc, k] * yd_r[cc] - yd_ke[cc] * e_yd[cc, k]
        for w in range(4):
            for r in range(4):
                for s in range(2):
                    X[cc, _RL + 8 * w + 2 * r + s] = rail[r, 8 * cc + 2 * w + s]
        base[cc] = np.dot(E[cc], X[cc])
        for k in range(base.shape[1]):
            base[cc, k] += e0[cc, k]


@njit(cache=True)
def max_abs_change(Rn, R):
    """max |Rn − R| with numpy's NaN propagation (np.abs(Rn - R).max())."""
    m = -np.inf
    for cc in range(R.shape[0]):
        for k in range(R.shape[1]):
            d = abs(Rn[cc, k] - R[cc, k])
            if d > m or d != d:
                m = d
                if d != d:
                    return d
    return m


@njit(cache=True)
def iterate_plain(gk, ck, cs, coef, F, wc, bw, R0, rail, X, Gm, J, tol, max_iter,
                  N, Fy, Fz, lost, work, Rbuf):
    """Plain fixed-point iterations on the remainder from R0 (dynamics._iterate_plain);
    returns (index of the Rbuf (2, nc, 16) slot holding R, iterations, last change (N)).
    N, Fy, Fz, lost: the wheels' contact at that R."""
    R = R0
    cur = last = 0
    dR = np.inf
    it = 0
    for it in range(1, max_iter + 1):
        Rn = Rbuf[cur]
        remainder(gk, ck, cs, coef, F, wc, bw, R, rail, X, Gm, J, Rn, N, Fy, Fz, lost, work)
        dR = max_abs_change(Rn, R)
        R = Rn
        last = cur
        if dR < tol:
            break
        cur = 1 - cur
    return last, it, dR


@njit(cache=True)
def correct(bq, gv, a0, R, X, Si_w, Bd, yd_ke, a, q, v, e_yd, Fd, R_state, R_prev):
    """Newmark corrector (dynamics._correct): a = a0 + S⁻¹[:, w] R, q, v, the yaw-damper
    elongations and forces; R kept as the next step's start (R_prev the one before)."""
    nc, nd = a.shape
    for cc in range(nc):
        sr = np.dot(Si_w[cc], R[cc])
        for k in range(nd):
            an = sr[k] + a0[cc, k]
            a[cc, k] = an
            q[cc, k] = an * bq + X[cc, k]
            v[cc, k] = an * gv + X[cc, nd + k]
        ey = np.dot(Bd[cc], q[cc])
        for k in range(4):
            e_yd[cc, k] = ey[k]
            Fd[cc, k] = yd_ke[cc] * ey[k] + X[cc, 2 * nd + k]
        for k in range(16):
            R_prev[cc, k] = R_state[cc, k]
            R_state[cc, k] = R[cc, k]


@njit(cache=True)
def outputs(N, Fy, Fz, lost, N_m, Fy_m, Fz_m, Q, Yf, lost_m, QP, dPP, neg_invP0, H, a,
            P_car, car_acc):
    """The model's outputs from the last contact evaluation (dynamics._outputs); returns the
    number of wheels without contact."""
    nlost = 0
    for i in range(N.shape[0]):
        N_m[i] = N[i]
        Fy_m[i] = Fy[i]
        Fz_m[i] = Fz[i]
        Q[i] = -Fz[i]
        Yf[i] = abs(Fy[i])
        lost_m[i] = lost[i]
        nlost += lost[i]
        QP[i] = Yf[i] / _max(Q[i], 1e-300)
        dPP[i] = Q[i] * neg_invP0[i] + 1.0
    for j in range(H.shape[0]):
        H[j] = Fy[2 * j] + Fy[2 * j + 1]
    car_acc[:, :] = np.dot(np.ascontiguousarray(a[:, :5]), P_car)
    return nlost


@njit(cache=True)
def step_plain(gk, ck, cs, coef, F, wc, h, bq, gv, tol, max_iter, q, v, a, Fd, e_yd, R, R_prev,
               yd_r, yd_ke, E, e0, Gm, J, Si_w, Bd, rail, X, base, Rbuf, work, wheel, out,
               neg_invP0, H, P_car, car_acc):
    """One step with plain iterations (dynamics: _predict, _iterate_plain, _correct,
    _outputs) in one call; returns (iterations, last change of R (N), wheels without contact).

    ``wheel`` = (N, Fy, Fz, lost) work arrays of the contact; ``out`` = the model's
    (N, Fy, Fz, Q, Yf, contact_lost, QP, dPP) arrays (nw,)."""
    nd = q.shape[1]
    predict(h, bq, gv, q, v, a, Fd, e_yd, yd_r, yd_ke, rail, X, E, e0, base)
    N, Fy, Fz, lost = wheel
    last, it, dR = iterate_plain(gk, ck, cs, coef, F, wc, base[:, nd:], R, rail, X, Gm, J, tol,
                                 max_iter, N, Fy, Fz, lost, work, Rbuf)
    correct(bq, gv, base[:, :nd], Rbuf[last], X, Si_w, Bd, yd_ke, a, q, v, e_yd, Fd, R, R_prev)
    N_m, Fy_m, Fz_m, Q, Yf, lost_m, QP, dPP = out
    nlost = outputs(N, Fy, Fz, lost, N_m, Fy_m, Fz_m, Q, Yf, lost_m, QP, dPP, neg_invP0, H, a,
                    P_car, car_acc)
    return it, dR, nlost
