"""Parameters of the 3D ICE-3 car (paper Table 4, yaw dampers) and its DOF layout.

DOF order in a car (package doc, :mod:`vehicle_fmu.ice3`): body 0–4 (y, z, roll θ, pitch φ,
yaw ψ), front bogie 5–9, rear bogie 10–14, wheelset w (front to rear) at 15 + 4w … 18 + 4w
(y, z, roll, yaw). Global arrays are (n_cars, :data:`NDOF`), car 0 in front.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from vehicle_fmu.trains import G, ICE3_LC, ICE3_LT

NDOF = 31
BODY, BOGIE0, BOGIE1 = 0, 5, 10
WS0 = 15
WS_DOFS = np.arange(WS0, NDOF)

# Paper Table 4 (tractor / trailer), converted to SI: kN/m -> N/m, kN·s/m -> N·s/m.
TABLE4 = {
    "tractor": dict(m_c=48000.0, J_cx=1.15e5, J_cy=2.7e6, J_cz=2.7e6, m_t=3200.0, J_tx=3200.0,
                    J_ty=6800.0, J_tz=7200.0, m_w=2400.0, J_wx=1200.0, J_wz=1200.0,
                    k1x=9000e3, k1y=1040e3, k1z=3000e3, k2x=240e3, k2y=400e3, k2z=480e3,
                    c1x=50e3, c1y=50e3, c1z=30e3, c2x=60e3, c2y=60e3, c2z=30e3, h3=-0.05),
    "trailer": dict(m_c=44000.0, J_cx=1.00e5, J_cy=2.7e6, J_cz=2.7e6, m_t=2400.0, J_tx=2400.0,
                    J_ty=6800.0, J_tz=7200.0, m_w=2400.0, J_wx=1200.0, J_wz=1200.0,
                    k1x=15000e3, k1y=700e3, k1z=5000e3, k2x=280e3, k2y=300e3, k2z=560e3,
                    c1x=0.0, c1y=50e3, c1z=30e3, c2x=120e3, c2y=60e3, c2z=25e3, h3=0.10),
}
# Yaw (anti-hunting) dampers: NOT in Table 4, a documented extension (package doc, "Yaw dampers").
# One longitudinal Maxwell element (damper c_yd in series with stiffness k_yd) per bogie side
# between car body and bogie frame, at y = ±b_yd, at the heights of the secondary suspension.
# c_yd = 300 kN·s/m (first-stage damping, below blow-off), k_yd = 10 MN/m (series stiffness),
# b_yd = 1.35 m: high-speed EMU data of Table 2 of "Numerical investigation into the critical
# speed and frequency of the hunting motion in railway vehicle system", Mathematical Problems in
# Engineering 2019, article 7163732 (its blow-off, 3 kN at 0.01 m/s, is not modelled: linear).
# Attachment heights: assumed (those of the secondary longitudinal springs; no source found).
YAW_DAMPER = dict(c_yd=300e3, k_yd=10e6, b_yd=1.35)
GEOMETRY = dict(Lc=ICE3_LC, Lt=ICE3_LT, b0=0.748, b1=1.0, b2=0.95, b3=1.0, b4=0.95, h1=0.8,
                h2=0.30, r0=0.46)  # paper Table 4 (m)


@dataclass(frozen=True)
class CarParams:
    """Parameters of one car type (SI); defaults: :data:`TABLE4` trailer and :data:`GEOMETRY`."""

    m_c: float; J_cx: float; J_cy: float; J_cz: float  # noqa: E702
    m_t: float; J_tx: float; J_ty: float; J_tz: float  # noqa: E702
    m_w: float; J_wx: float; J_wz: float  # noqa: E702
    k1x: float; k1y: float; k1z: float; k2x: float; k2y: float; k2z: float  # noqa: E702
    c1x: float; c1y: float; c1z: float; c2x: float; c2y: float; c2z: float  # noqa: E702
    h3: float
    c_yd: float = YAW_DAMPER["c_yd"]; k_yd: float = YAW_DAMPER["k_yd"]  # noqa: E702
    b_yd: float = YAW_DAMPER["b_yd"]
    Lc: float = GEOMETRY["Lc"]; Lt: float = GEOMETRY["Lt"]; b0: float = GEOMETRY["b0"]  # noqa: E702
    b1: float = GEOMETRY["b1"]; b2: float = GEOMETRY["b2"]; b3: float = GEOMETRY["b3"]  # noqa: E702
    b4: float = GEOMETRY["b4"]; h1: float = GEOMETRY["h1"]; h2: float = GEOMETRY["h2"]  # noqa: E702
    r0: float = GEOMETRY["r0"]

    @classmethod
    def of(cls, kind: str, **overrides) -> "CarParams":
        """Table 4 values of ``kind`` ("tractor"/"trailer") with the yaw dampers, plus overrides."""
        return cls(**{**TABLE4[kind], **overrides})

    @classmethod
    def table4(cls, kind: str, **overrides) -> "CarParams":
        """Pure paper Table 4 (no yaw dampers: ``c_yd = 0``), plus overrides."""
        return cls.of(kind, **{"c_yd": 0.0, **overrides})

    @property
    def wheel_load(self) -> float:
        """Static wheel load shared by geometry (symmetric car): (m_c/8 + m_t/4 + m_w/2) g (N)."""
        return (self.m_c / 8 + self.m_t / 4 + self.m_w / 2) * G


CAR_PARAM_NAMES = tuple(f.name for f in fields(CarParams))


__all__ = ["NDOF", "BODY", "BOGIE0", "BOGIE1", "WS0", "WS_DOFS", "TABLE4", "YAW_DAMPER", "GEOMETRY",
           "CarParams", "CAR_PARAM_NAMES"]
