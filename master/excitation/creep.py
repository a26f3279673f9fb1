"""Creep camber of the prestressed box girder after track laying (issue 7, paper §2.5).

The paper takes its creep rail deformation (Fig. 5) from another study; here it is computed from
documented models, or given directly as a mid-span amplitude.

Creep coefficient φ(t, t0) (t, t0 concrete ages in days; RH in %; h0 notional size in mm;
f_cm mean cylinder strength at 28 d in MPa):

* CEB-FIP Model Code 1990 (CEB Bulletin 213/214, 1993, §2.1.6.4.3, eqs. 2.1-64 … 2.1-71):
  φ = φ0·βc(t − t0), φ0 = φRH·β(fcm)·β(t0),
  φRH = 1 + (1 − RH/100)/(0.46·(h0/100)^(1/3)), β(fcm) = 5.3/√(fcm/10),
  β(t0) = 1/(0.1 + t0^0.2), βc = [(t − t0)/(βH + t − t0)]^0.3,
  βH = 150·[1 + (1.2·RH/100)^18]·h0/100 + 250 ≤ 1500;
  cement type by the adjusted age t0 = t0,T·[9/(2 + t0,T^1.2) + 1]^α ≥ 0.5 d (eq. 2.1-73),
  α = −1 slowly hardening (S), 0 normal (N), 1 rapid hardening (R).
* fib Model Code 2010 (fib Bulletin 65/66, 2012, §5.1.9.4.3, eqs. 5.1-63 … 5.1-76):
  φ = φbc + φdc; φbc = βbc(fcm)·βbc(t, t0), βbc(fcm) = 1.8/fcm^0.7,
  βbc(t, t0) = ln[(30/t0,adj + 0.035)²·(t − t0) + 1];
  φdc = βdc(fcm)·β(RH)·βdc(t0)·βdc(t, t0), βdc(fcm) = 412/fcm^1.4,
  β(RH) = (1 − RH/100)/(0.1·h0/100)^(1/3), βdc(t0) = 1/(0.1 + t0,adj^0.2),
  βdc(t, t0) = [(t − t0)/(βh + t − t0)]^γ(t0), γ(t0) = 1/(2.3 + 3.5/√t0,adj),
  βh = 1.5·h0 + 250·αfcm ≤ 1500·αfcm, αfcm = (35/fcm)^0.5;
  t0,adj as above with α = −1 (32.5 N), 0 (32.5 R, 42.5 N), 1 (42.5 R, 52.5 N/R). In both codes
  the time t − t0 enters the duration functions; t0 itself in βbc and βdc(t0) is the adjusted age
  (MC2010 5.1-73), and in MC1990 the adjusted t0 enters β(t0) only (the duration uses real ages).

Girder camber (Table 5 girder, one simply supported span of length L, EI of the gross section):

* prestress P = (σ_control − σ_loss)·A_p = (1220 − 120) MPa × 0.043 m² = 47.3 MN, straight tendon
  at eccentricity e = 1.32 m below the axis: constant moment P·e, upward elastic camber at mid-span
  δp = P·e·L²/(8EI), shape exactly parabolic;
* self-weight q = ρ·g·A: downward δg = 5qL⁴/(384EI) (quartic shape);
* net elastic camber δ0 = δp − δg; creep camber after track laying
  Δδ = δ0·[φ(t, t0) − φ(t_track, t0)], optionally minus the creep of the superimposed dead load
  (track, added at track laying): 5·q2·L⁴/(384EI)·φ(t, t_track).
  Simplifications: effective-modulus method with E at 28 d (no ageing coefficient, no relaxation,
  prestress held constant at its value after losses, no shrinkage curvature, gross uncracked
  section, no reinforcement restraint). Shape along each span: parabolic (exact for the prestress
  part; the quartic self-weight part differs from the parabola by < 3 % of its amplitude).

Section data (Table 5 A = 8.705 m²) with the perimeter of the standard 32 m double-track box girder
of Chinese HSR (drawing 通桥(2016)2322A: 12.0 m top, 5.5 m bottom, 3.05 m deep, one cell):
outer perimeter ≈ 28.7 m (deck 12.0 + cantilever soffits 5.4 + inclined webs 5.3 + bottom 5.5 +
cantilever tips 0.5) and inner cell perimeter ≈ 14.0 m (about 4.8 m × 2.4 m with haunches);
the inner perimeter counts half (JTG 3362-2018 §6.2.7 note / common practice for closed cells
with little air exchange): u = 28.7 + 0.5·14.0 = 35.7 m, h0 = 2A/u = 0.488 m. These
dimensions are estimates from the standard drawing's outline (assumed, to be checked).

Strength: Table 5 gives the 28-day cube strength 52.5 MPa (DESIGN.md §5). Cylinder/cube ratio 0.8
(EN 206 / EN 1992-1-1 Table 3.1: C40/50 and C45/55 have ratios 0.80 and 0.82), f_ck = 0.8 × 52.5
= 42.0 MPa, f_cm = f_ck + 8 MPa = 50.0 MPa (EN 1992-1-1 Table 3.1, MC2010 eq. 5.1-1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G = 9.81                              # m/s²
CEMENT_ALPHA = {"S": -1, "N": 0, "R": 1}
MODELS = ("mc1990", "mc2010")


def cylinder_mean_strength(f_cube: float = 52.5, ratio: float = 0.8, delta_f: float = 8.0) -> float:
    """f_cm (MPa) from the characteristic cube strength (MPa): f_ck = ratio·f_cube, + Δf."""
    return ratio * f_cube + delta_f


def adjusted_age(t0: float, cement: str = "N") -> float:
    """Age at loading adjusted for the cement type (days), MC1990 2.1-73 = MC2010 5.1-73."""
    if cement not in CEMENT_ALPHA:
        raise ValueError(f"cement class {cement!r}: expected one of S, N, R")
    a = CEMENT_ALPHA[cement]
    return max(0.5, t0 * (9.0 / (2.0 + t0 ** 1.2) + 1.0) ** a)


def phi_mc1990(t, t0: float, *, rh: float = 55.0, h0: float = 488.0, fcm: float = 50.0,
               cement: str = "N", t0_adjusted: float | None = None):
    """CEB-FIP MC1990 creep coefficient φ(t, t0) (−); t, t0 in days (t array-like), rh in %,
    h0 in mm, fcm in MPa. φ = 0 for t ≤ t0. ``t0_adjusted`` (d) replaces the cement-adjusted
    age (e.g. a temperature-adjusted one, MC1990 2.1-72)."""
    t = np.asarray(t, dtype=float)
    phi_rh = 1.0 + (1.0 - rh / 100.0) / (0.46 * (h0 / 100.0) ** (1.0 / 3.0))
    beta_fcm = 5.3 / math.sqrt(fcm / 10.0)
    t0a = adjusted_age(t0, cement) if t0_adjusted is None else t0_adjusted
    beta_t0 = 1.0 / (0.1 + t0a ** 0.2)
    beta_h = min(150.0 * (1.0 + (1.2 * rh / 100.0) ** 18) * h0 / 100.0 + 250.0, 1500.0)
    d = np.maximum(t - t0, 0.0)
    return phi_rh * beta_fcm * beta_t0 * (d / (beta_h + d)) ** 0.3


def phi_mc2010(t, t0: float, *, rh: float = 55.0, h0: float = 488.0, fcm: float = 50.0,
               cement: str = "N", t0_adjusted: float | None = None):
    """fib MC2010 creep coefficient φ(t, t0) = φbc + φdc (−); units as ``phi_mc1990``.
    ``cement``: S (32.5 N), N (32.5 R, 42.5 N) or R (42.5 R, 52.5 N/R)."""
    t = np.asarray(t, dtype=float)
    t0a = adjusted_age(t0, cement) if t0_adjusted is None else t0_adjusted
    d = np.maximum(t - t0, 0.0)
    phi_bc = 1.8 / fcm ** 0.7 * np.log((30.0 / t0a + 0.035) ** 2 * d + 1.0)
    a_fcm = math.sqrt(35.0 / fcm)
    beta_h = min(1.5 * h0 + 250.0 * a_fcm, 1500.0 * a_fcm)
    gamma = 1.0 / (2.3 + 3.5 / math.sqrt(t0a))
    beta_rh = (1.0 - rh / 100.0) / (0.1 * h0 / 100.0) ** (1.0 / 3.0)
    phi_dc = (412.0 / fcm ** 1.4 * beta_rh / (0.1 + t0a ** 0.2)
              * (d / (beta_h + d)) ** gamma)
    return phi_bc + phi_dc


def creep_coefficient(model: str, t, t0: float, **kw):
    """φ(t, t0) by ``model`` ("mc1990" | "mc2010"); keywords as ``phi_mc1990``."""
    if model == "mc1990":
        return phi_mc1990(t, t0, **kw)
    if model == "mc2010":
        return phi_mc2010(t, t0, **kw)
    raise ValueError(f"creep model {model!r}: expected one of {', '.join(MODELS)}")


@dataclass(frozen=True)
class GirderCreep:
    """Inputs of the creep camber (SI unless stated). Defaults: Table 5 and the module notes."""
    span: float = 32.5                 # m, paper §3
    E: float = 3.45e10                 # Pa, Table 5
    I: float = 10.811                  # m⁴, Table 5 (vertical bending)
    A: float = 8.705                   # m², Table 5
    rho: float = 2650.0                # kg/m³, Table 5
    sigma_control: float = 1220e6      # Pa, Table 5
    sigma_loss: float = 120e6          # Pa, Table 5
    A_p: float = 0.043                 # m², Table 5
    e: float = 1.32                    # m, Table 5
    perimeter_outer: float = 28.7      # m, standard 32 m box (module notes; assumed)
    perimeter_inner: float = 14.0      # m, inner cell (module notes; assumed)
    inner_factor: float = 0.5          # share of the inner perimeter exposed to drying
    f_cube: float = 52.5               # MPa, Table 5
    rh: float = 55.0                   # %, Table 5
    cement: str = "N"                  # S | N | R
    age_prestress: float = 10.0        # d: final tensioning at ≥ 10 d (TB 10752-2018, assumed)
    age_track: float = 70.0            # d: track laid ≥ 60 d after tensioning (TB 10752-2018)
    age_service: float = 70.0 + 30 * 365.0   # d: 30 years of service after track laying
    superimposed_load: float = 0.0     # N/m, dead load added at track laying (0 = ignored)

    @property
    def prestress_force(self) -> float:
        """P (N) after losses."""
        return (self.sigma_control - self.sigma_loss) * self.A_p

    @property
    def h0_mm(self) -> float:
        """Notional size 2A/u (mm)."""
        u = self.perimeter_outer + self.inner_factor * self.perimeter_inner
        return 2.0 * self.A / u * 1e3

    @property
    def fcm(self) -> float:
        return cylinder_mean_strength(self.f_cube)

    def prestress_camber(self) -> float:
        """Elastic upward mid-span camber of the straight tendon, P·e·L²/(8EI) (m)."""
        return self.prestress_force * self.e * self.span ** 2 / (8.0 * self.E * self.I)

    def self_weight_deflection(self) -> float:
        """Elastic downward mid-span deflection under self-weight, 5qL⁴/(384EI) (m)."""
        q = self.rho * G * self.A
        return 5.0 * q * self.span ** 4 / (384.0 * self.E * self.I)

    def elastic_camber(self) -> float:
        """Net elastic mid-span camber at prestressing (m, + up)."""
        return self.prestress_camber() - self.self_weight_deflection()

    def phi(self, model: str, t, t0: float | None = None):
        t0 = self.age_prestress if t0 is None else t0
        return creep_coefficient(model, t, t0, rh=self.rh, h0=self.h0_mm, fcm=self.fcm,
                                 cement=self.cement)

    def creep_camber(self, model: str, age=None):
        """Mid-span creep camber after track laying (m, + up) at concrete age ``age`` (d,
        default ``age_service``): δ0·[φ(t, t0) − φ(t_track, t0)] − δ2·φ(t, t_track)."""
        t = self.age_service if age is None else age
        dphi = self.phi(model, t) - self.phi(model, self.age_track)
        out = self.elastic_camber() * dphi
        if self.superimposed_load:
            d2 = 5.0 * self.superimposed_load * self.span ** 4 / (384.0 * self.E * self.I)
            out = out - d2 * self.phi(model, t, self.age_track)
        return out


def curvature_camber(curvature, span: float, n: int = 2001) -> tuple[np.ndarray, np.ndarray]:
    """Deflection w(x) (m, + up) of a simply supported span from a curvature law κ(x) (1/m,
    + hogging = camber up), by double trapezoidal integration with w(0) = w(L) = 0.

    ``curvature``: callable x → κ. Returns (x, w), shapes (n,). Used to check the closed forms.
    """
    x = np.linspace(0.0, span, n)
    k = np.asarray(curvature(x), dtype=float) * np.ones_like(x)
    dx = x[1] - x[0]
    slope = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * dx)])
    w = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * dx)])
    # w'' = −κ for an upward camber under hogging curvature; fix the linear part by w(L) = 0
    w = -w
    w -= x / span * w[-1]
    return x, w


__all__ = ["CEMENT_ALPHA", "GirderCreep", "MODELS", "adjusted_age", "creep_coefficient",
           "curvature_camber", "cylinder_mean_strength", "phi_mc1990", "phi_mc2010"]
