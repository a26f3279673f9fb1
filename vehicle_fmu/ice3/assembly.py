"""Assembly of one car's suspension (energy principle, package doc "Assembly"): the axial
spring–damper elements, the yaw dampers' elongation rows, mass/stiffness/damping matrices and
the gravity load. Shapes per car: rows (NDOF,), matrices (NDOF, NDOF), NDOF = 31.
"""

from __future__ import annotations

import numpy as np

from vehicle_fmu.ice3.params import BODY, BOGIE0, BOGIE1, NDOF, WS0, CarParams
from vehicle_fmu.trains import G


def _point_row(block: int, p, e, wheelset: bool) -> np.ndarray:
    """Row r (NDOF,) with e·u(p) = r·q for the body whose DOFs start at ``block``."""
    r = np.zeros(NDOF)
    px, py, pz = p
    ex, ey, ez = e
    # u = (φ pz - ψ py, y - θ pz + ψ px, z + θ py - φ px)
    r[block + 0] = ey
    r[block + 1] = ez
    r[block + 2] = -ey * pz + ez * py
    if wheelset:  # y, z, θ, ψ
        r[block + 3] = -ex * py + ey * px
    else:  # y, z, θ, φ, ψ
        r[block + 3] = ex * pz - ez * px
        r[block + 4] = -ex * py + ey * px
    return r


def springs(p: CarParams):
    """Axial elements of one car: list of (row B (NDOF,), k, c, name)."""
    out = []
    ex, ey, ez = (1.0, 0, 0), (0, 1.0, 0), (0, 0, 1.0)
    for j, (blk, xj) in enumerate(((BOGIE0, p.Lc), (BOGIE1, -p.Lc))):
        for s in (1.0, -1.0):
            for e, b, k, c, nm in ((ex, p.b3, p.k2x, p.c2x, "2x"), (ey, p.b1, p.k2y, p.c2y, "2y"),
                                   (ez, p.b1, p.k2z, p.c2z, "2z")):
                B = (_point_row(BODY, (xj, s * b, -p.h1), e, False)
                     - _point_row(blk, (0.0, s * b, p.h2), e, False))
                out.append((B, k, c, f"k{nm} bogie{j} side{s:+.0f}"))
        for i, xw in enumerate((p.Lt, -p.Lt)):
            w = 2 * j + i
            wblk = WS0 + 4 * w
            for s in (1.0, -1.0):
                for e, b, k, c, nm in ((ex, p.b4, p.k1x, p.c1x, "1x"),
                                       (ey, p.b2, p.k1y, p.c1y, "1y"),
                                       (ez, p.b2, p.k1z, p.c1z, "1z")):
                    B = (_point_row(blk, (xw, s * b, -p.h3), e, False)
                         - _point_row(wblk, (0.0, s * b, 0.0), e, True))
                    out.append((B, k, c, f"k{nm} wheelset{w} side{s:+.0f}"))
    return out


def yaw_dampers(p: CarParams) -> np.ndarray:
    """Elongation rows Bd (4, NDOF) of the yaw dampers (bogie 0 left/right, bogie 1 left/right).

    Longitudinal elements from the body at (±Lc, s b_yd, -h1) to the bogie at (0, s b_yd, h2);
    each is a Maxwell element (``c_yd`` in series with ``k_yd``), kept out of K and C (its force
    is a state, package doc). Empty (0, NDOF) when ``c_yd == 0`` (pure Table 4).
    """
    if p.c_yd == 0:
        return np.zeros((0, NDOF))
    ex = (1.0, 0.0, 0.0)
    return np.array([_point_row(BODY, (xj, s * p.b_yd, -p.h1), ex, False)
                     - _point_row(blk, (0.0, s * p.b_yd, p.h2), ex, False)
                     for blk, xj in ((BOGIE0, p.Lc), (BOGIE1, -p.Lc)) for s in (1.0, -1.0)])


def maxwell_impedance(c: float, k: float, omega: float) -> tuple[float, float]:
    """Equivalent parallel stiffness and damping (N/m, N·s/m) of a Maxwell element at ω (rad/s).

    Dynamic stiffness k iωc/(k + iωc) = K_e + iω C_e: K_e = k (ωc)²/(k² + (ωc)²),
    C_e = c k²/(k² + (ωc)²).
    """
    wc2 = (omega * c) ** 2
    return k * wc2 / (k * k + wc2), c * k * k / (k * k + wc2)


def car_matrices(p: CarParams):
    """Mass, stiffness, damping (NDOF×NDOF) and gravity load (NDOF,) of one car (suspension only)."""
    K = np.zeros((NDOF, NDOF))
    C = np.zeros((NDOF, NDOF))
    for B, k, c, _ in springs(p):
        K += k * np.outer(B, B)
        C += c * np.outer(B, B)
    m = np.zeros(NDOF)
    m[BODY:BODY + 5] = (p.m_c, p.m_c, p.J_cx, p.J_cy, p.J_cz)
    for blk in (BOGIE0, BOGIE1):
        m[blk:blk + 5] = (p.m_t, p.m_t, p.J_tx, p.J_ty, p.J_tz)
    for w in range(4):
        m[WS0 + 4 * w: WS0 + 4 * w + 4] = (p.m_w, p.m_w, p.J_wx, p.J_wz)
    fg = np.zeros(NDOF)
    for blk in (BODY, BOGIE0, BOGIE1):
        fg[blk + 1] = -m[blk] * G
    for w in range(4):
        fg[WS0 + 4 * w + 1] = -p.m_w * G
    return np.diag(m), K, C, fg


__all__ = ["springs", "yaw_dampers", "maxwell_impedance", "car_matrices"]
