"""Spatial power spectral densities (PSD) of random track irregularity.

Convention used everywhere in this module (and by ``random_track`` / ``kle``):

* Ω is the spatial angular frequency in rad/m (wavelength λ = 2π/Ω).
* S(Ω) is ONE-SIDED, in m²/(rad/m): the variance of the irregularity in a band is
  σ²[Ω1, Ω2] = ∫_{Ω1}^{Ω2} S(Ω) dΩ, and the covariance is the one-sided Wiener–Khinchin
  transform R(τ) = ∫_0^∞ S(Ω) cos(Ωτ) dΩ (so R(0) = σ²).
* Every irregularity is a length in m: vertical profile and alignment of the track
  centre line, cross-level as the height difference z_left − z_right and gauge as the
  gauge deviation y_left − y_right (see ``random_track`` for how the rails are built).
  Where a standard states a spectrum in other units (mm², cm², 1/m, an angle) the
  conversion is done once, explicitly, in the constructor below and stated there.

Spectra provided (``get_spectrum(name, component)``):

============== ==================================== ==========================
name           components                           source
============== ==================================== ==========================
german_low     vertical, alignment, cross_level,    ORE/ERRI B176 low
               gauge                                interference
german_high    same                                 ORE/ERRI B176 high
                                                    interference
china_hsr      vertical, alignment, cross_level,    TB/T 3352-2014
               gauge                                (ballastless, 300–350 km/h)
fra_1..fra_6   vertical, alignment, cross_level,    FRA classes 1–6
               gauge                                (Hamid et al. 1983 form)
============== ==================================== ==========================

Closed forms: the German and FRA spectra are rational in Ω² and are expanded in
partial fractions S = c·Σ_i r_i/(Ω² + a_i²) (+ r_0/Ω² for the FRA profile), which gives
the band variance in terms of arctan and, for the German ones, the covariance as a sum
of exponentials (DESIGN.md §7). The Chinese spectrum is a piecewise power law with a
closed-form band variance; its covariance, and any band-limited covariance, is computed
by numerical Wiener–Khinchin quadrature (``covariance(tau, omega_lo, omega_hi)``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Spectrum", "RationalSpectrum", "PiecewisePowerSpectrum",
    "german", "china_hsr", "fra", "get_spectrum", "available_spectra",
    "GERMAN_PARAMETERS", "CHINA_HSR_PARAMETERS", "FRA_PARAMETERS",
]

COMPONENTS = ("vertical", "alignment", "cross_level", "gauge")


# --------------------------------------------------------------------------- base
@dataclass(frozen=True)
class Spectrum:
    """A one-sided spatial PSD S(Ω) in m²/(rad/m), Ω in rad/m.

    Subclasses implement ``psd``; ``variance`` and ``covariance`` fall back to
    numerical quadrature and are overridden where a closed form exists.
    """

    name: str
    component: str
    source: str = field(repr=False, default="")

    # -- to implement
    def psd(self, omega):
        """S(Ω) in m²/(rad/m) for Ω (rad/m), any array shape."""
        raise NotImplementedError

    @property
    def support(self) -> tuple[float, float]:
        """(Ω_lo, Ω_hi) in rad/m outside which S = 0 (default (0, ∞))."""
        return (0.0, math.inf)

    # -- derived quantities
    def variance(self, omega_lo: float = 0.0, omega_hi: float = math.inf) -> float:
        """σ² = ∫ S dΩ over [omega_lo, omega_hi] (m²), by adaptive quadrature."""
        from scipy.integrate import quad

        lo, hi = self._clip(omega_lo, omega_hi)
        if hi <= lo:
            return 0.0
        # split at decades so quad sees the corner frequencies
        edges = _log_edges(lo, hi)
        return float(sum(quad(self.psd, a, b, limit=200, epsabs=0.0, epsrel=1e-11)[0]
                         for a, b in zip(edges[:-1], edges[1:])))

    def covariance(self, tau, omega_lo: float = 0.0, omega_hi: float = math.inf,
                   *, points_per_period: int = 16):
        """R(τ) = ∫_{omega_lo}^{omega_hi} S(Ω) cos(Ωτ) dΩ in m², τ in m (any shape).

        Numerical Wiener–Khinchin: composite 3-point Gauss–Legendre on a uniform grid
        fine enough to resolve cos(Ω·max|τ|) with ``points_per_period`` nodes per
        period (and at least 4000 panels). A band with ``omega_hi = inf`` is cut where
        the remaining tail variance is below 1e-10 of the band variance.
        """
        tau = np.asarray(tau, dtype=float)
        lo, hi = self._clip(omega_lo, omega_hi)
        if hi <= lo:
            return np.zeros_like(tau)
        if not math.isfinite(hi):
            hi = self._tail_cut(lo)
        return _wk_quadrature(self.psd, tau, lo, hi, points_per_period)

    # -- helpers
    def _clip(self, lo: float, hi: float) -> tuple[float, float]:
        if lo < 0 or hi < lo:
            raise ValueError(f"{self.name}/{self.component}: band must satisfy "
                             f"0 <= omega_lo <= omega_hi, got [{lo}, {hi}]")
        s_lo, s_hi = self.support
        return max(lo, s_lo), min(hi, s_hi)

    def _tail_cut(self, lo: float) -> float:
        total = self.variance(lo, math.inf)
        hi = max(10.0, 10 * lo)
        while self.variance(hi, math.inf) > 1e-10 * total:
            hi *= 2.0
        return hi


def _log_edges(lo: float, hi: float) -> list[float]:
    a = max(lo, 1e-6)
    edges = [lo] + [10.0 ** k for k in range(-5, 4) if a < 10.0 ** k < hi]
    if not math.isfinite(hi):
        edges.append(math.inf)
    else:
        edges.append(hi)
    return edges


def _wk_quadrature(psd, tau: np.ndarray, lo: float, hi: float, ppp: int) -> np.ndarray:
    tmax = float(np.max(np.abs(tau))) if tau.size else 0.0
    n_panels = 4000
    if tmax > 0:
        n_panels = max(n_panels, int(math.ceil((hi - lo) * tmax / (2 * math.pi) * ppp / 3)))
    g, w = np.polynomial.legendre.leggauss(3)
    h = (hi - lo) / n_panels
    centres = lo + h * (np.arange(n_panels) + 0.5)
    nodes = (centres[:, None] + 0.5 * h * g[None, :]).ravel()
    weights = np.tile(0.5 * h * w, n_panels) * psd(nodes)
    flat = tau.ravel()
    out = np.empty(flat.shape)
    chunk = max(1, int(2e7 // nodes.size))
    for i in range(0, flat.size, chunk):
        out[i:i + chunk] = np.cos(np.outer(flat[i:i + chunk], nodes)) @ weights
    return out.reshape(tau.shape)


# ------------------------------------------------------------------ rational (German, FRA)
@dataclass(frozen=True)
class RationalSpectrum(Spectrum):
    """S(Ω) = scale · (Ω²)^p / Π_i (Ω² + a_i²), p ∈ {0, 1}, distinct a_i ≥ 0.

    ``scale`` in SI so that S is in m²/(rad/m). With all a_i > 0 and p < len(a) the
    process has finite variance over (0, ∞) and the closed-form covariance
    R(τ) = Σ_i r_i·π·e^{−a_i|τ|}/(2 a_i), where S = Σ_i r_i/(Ω² + a_i²). A pole a_i = 0
    (FRA profile/alignment, S ~ 1/Ω² at low Ω) has infinite variance over (0, ∞):
    only band-limited variances exist then, and the covariance is numerical.
    """

    scale: float = 1.0
    p: int = 0
    poles: tuple[float, ...] = ()

    def __post_init__(self):
        a2 = [a * a for a in self.poles]
        if len(set(a2)) != len(a2):
            raise ValueError(f"{self.name}/{self.component}: poles must be distinct")
        if self.p >= len(self.poles):
            raise ValueError("RationalSpectrum needs p < number of poles")
        # residues of u^p / Π(u + a_i²) at u = −a_i²
        res = []
        for i, ai2 in enumerate(a2):
            num = (-ai2) ** self.p
            den = math.prod(aj2 - ai2 for j, aj2 in enumerate(a2) if j != i)
            res.append(self.scale * num / den)
        object.__setattr__(self, "_residues", tuple(res))

    def psd(self, omega):
        u = np.asarray(omega, dtype=float) ** 2
        den = np.ones_like(u)
        for a in self.poles:
            den = den * (u + a * a)
        with np.errstate(divide="ignore"):
            return self.scale * u ** self.p / den

    def _antiderivative(self, omega: float) -> float:
        """F(Ω) with F' = S; F(∞) finite."""
        total = 0.0
        for a, r in zip(self.poles, self._residues):
            if a == 0.0:
                total += -r / omega if omega > 0 else -math.inf * math.copysign(1, r)
            elif math.isinf(omega):
                total += r * (math.pi / 2) / a
            else:
                total += r * math.atan(omega / a) / a
        return total

    def variance(self, omega_lo: float = 0.0, omega_hi: float = math.inf) -> float:
        """Closed form Σ_i r_i [atan(Ω/a_i)/a_i] (and −r_0/Ω for a zero pole), m²."""
        lo, hi = self._clip(omega_lo, omega_hi)
        if hi <= lo:
            return 0.0
        if lo == 0.0 and 0.0 in self.poles:
            return math.inf
        return self._antiderivative(hi) - self._antiderivative(lo)

    def covariance(self, tau, omega_lo: float = 0.0, omega_hi: float = math.inf,
                   *, points_per_period: int = 16):
        """Closed form over (0, ∞) when all poles are > 0, else numerical WK (m²)."""
        tau = np.asarray(tau, dtype=float)
        if omega_lo == 0.0 and math.isinf(omega_hi) and 0.0 not in self.poles:
            t = np.abs(tau)
            out = np.zeros_like(t)
            for a, r in zip(self.poles, self._residues):
                out = out + r * (math.pi / 2) * np.exp(-a * t) / a
            return out
        if omega_lo == 0.0 and 0.0 in self.poles:
            raise ValueError(f"{self.name}/{self.component}: S ~ 1/Ω² at Ω → 0, the "
                             "covariance needs omega_lo > 0")
        if math.isinf(omega_hi) and 0.0 not in self.poles:
            # full closed form minus the low band [0, lo]: cheaper and exact in the tail
            return (self.covariance(tau) -
                    super().covariance(tau, 0.0, omega_lo, points_per_period=points_per_period))
        return super().covariance(tau, omega_lo, omega_hi, points_per_period=points_per_period)


# German spectrum (ORE/ERRI B176), one-sided, Ω in rad/m, A in m²·rad/m.
# Values: ORE B176 RP1 (1989); Claus & Schiehlen, Vehicle System Dynamics 29 suppl. (1998);
# W. Zhai, Vehicle–Track Coupled Dynamics (Springer 2020) §2.4 table of German spectra.
# Low-interference Av, Aa, Ωc, Ωr are exactly the paper's Table 2. Cross-checked against
# independent public implementations (found with the code search tool) that use the same
# Ωc = 0.8246, Ωr = 0.0206, Ωs = 0.4380, b = 0.75 m and A values.
GERMAN_PARAMETERS = {
    "low": {"Av": 4.032e-7, "Aa": 2.119e-7, "Ag": 5.32e-8,
            "omega_c": 0.8246, "omega_r": 0.0206, "omega_s": 0.4380, "b": 0.75},
    "high": {"Av": 1.080e-6, "Aa": 6.125e-7, "Ag": 1.032e-7,
             "omega_c": 0.8246, "omega_r": 0.0206, "omega_s": 0.4380, "b": 0.75},
}


def german(level: str, component: str, *, cross_level_as: str = "height") -> RationalSpectrum:
    """German (ORE/ERRI B176) spectrum, one-sided, m²/(rad/m).

    vertical  S_v = Av·Ωc² / ((Ω²+Ωr²)(Ω²+Ωc²))
    alignment S_a = Aa·Ωc² / ((Ω²+Ωr²)(Ω²+Ωc²))
    gauge     S_g = Ag·Ωc²·Ω² / ((Ω²+Ωr²)(Ω²+Ωc²)(Ω²+Ωs²))   gauge deviation, m
    cross-level, standard form for the cross-level ANGLE θ (rad):
              S_θ = (Av/b²)·Ωc²·Ω² / ((Ω²+Ωr²)(Ω²+Ωc²)(Ω²+Ωs²))  in rad²/(rad/m),
              b = 0.75 m = half the distance between the rail running circles.
    With ``cross_level_as="height"`` (default) the spectrum returned is that of the
    height difference c = z_left − z_right = 2b·θ (small angle): S_c = (2b)²·S_θ
    = 4·Av·Ωc²·Ω²/(...) in m²/(rad/m). ``"angle"`` returns S_θ itself.
    """
    par = GERMAN_PARAMETERS[level]
    wc, wr, ws, b = par["omega_c"], par["omega_r"], par["omega_s"], par["b"]
    src = (f"German {level}-interference spectrum, ORE/ERRI B176 (1989); Claus & Schiehlen "
           "VSD 29 (1998); Zhai, Vehicle-Track Coupled Dynamics (2020). A in m²·rad/m, "
           "Ω in rad/m, one-sided.")
    name = f"german_{level}"
    if component == "vertical":
        return RationalSpectrum(name, component, src, par["Av"] * wc**2, 0, (wr, wc))
    if component == "alignment":
        return RationalSpectrum(name, component, src, par["Aa"] * wc**2, 0, (wr, wc))
    if component == "gauge":
        return RationalSpectrum(name, component, src, par["Ag"] * wc**2, 1, (wr, wc, ws))
    if component == "cross_level":
        scale = par["Av"] / b**2 * wc**2
        if cross_level_as == "height":
            scale *= (2 * b) ** 2
        elif cross_level_as != "angle":
            raise ValueError("cross_level_as must be 'height' or 'angle'")
        return RationalSpectrum(name, component, src + f" Cross-level as {cross_level_as}.",
                                scale, 1, (wr, wc, ws))
    raise ValueError(f"unknown component {component!r}; expected one of {COMPONENTS}")


# US FRA classes 1–6. Form of Hamid, Rasmussen, Baluja & Yang, "Analytical descriptions of
# track geometry variations", FRA report DOT/FRA/ORD-83/03 (1983), as tabulated (with the
# factor k = 0.25) in Garg & Dukkipati, Dynamics of Railway Vehicle Systems (1984) and
# Zhai, Vehicle–Track Coupled Dynamics (2020):
#   vertical  S_v = k·Av·Ωc² / (Ω²(Ω²+Ωc²))            cm²/(rad/m)
#   alignment S_a = k·Aa·Ωc² / (Ω²(Ω²+Ωc²))
#   cross-level and gauge  S_c = S_g = 4·k·Av·Ωc² / ((Ω²+Ωc²)(Ω²+Ωs²))
# Av, Aa in cm²·rad/m, Ωc, Ωs in rad/m. NOTE: these table values are quoted from the
# textbooks above; the search tool did not return a source to cross-check them.
FRA_PARAMETERS = {
    1: {"Av": 1.2107, "Aa": 3.3634, "omega_s": 0.6046, "omega_c": 0.8245},
    2: {"Av": 1.0181, "Aa": 1.2107, "omega_s": 0.9308, "omega_c": 0.8245},
    3: {"Av": 0.6816, "Aa": 0.4128, "omega_s": 0.8520, "omega_c": 0.8245},
    4: {"Av": 0.5376, "Aa": 0.3027, "omega_s": 1.1312, "omega_c": 0.8245},
    5: {"Av": 0.2095, "Aa": 0.0762, "omega_s": 0.8209, "omega_c": 0.8245},
    6: {"Av": 0.0339, "Aa": 0.0339, "omega_s": 0.4380, "omega_c": 0.8245},
}
FRA_K = 0.25
CM2 = 1e-4  # cm² → m²


def fra(track_class: int, component: str, *, convention: str = "one_sided") -> RationalSpectrum:
    """US FRA class 1–6 spectrum converted to one-sided m²/(rad/m).

    The tabulated form (see FRA_PARAMETERS) is used as a ONE-SIDED PSD in
    cm²/(rad/m), which is how Garg & Dukkipati and Zhai apply it (amplitudes
    √(2·S·ΔΩ) in the trigonometric series). If your reference defines it as a
    TWO-SIDED PSD over −∞ < Ω < ∞ (same variance split over ±Ω), pass
    ``convention="two_sided"``: the one-sided PSD is then 2× the tabulated value.
    The conversion cm² → m² (×1e-4) is applied here.
    """
    par = FRA_PARAMETERS[int(track_class)]
    if convention not in ("one_sided", "two_sided"):
        raise ValueError("convention must be 'one_sided' or 'two_sided'")
    fac = CM2 * (2.0 if convention == "two_sided" else 1.0)
    wc, ws = par["omega_c"], par["omega_s"]
    src = (f"FRA class {track_class}: Hamid et al., DOT/FRA/ORD-83/03 (1983); Garg & "
           "Dukkipati (1984); Zhai (2020). k = 0.25, tabulated PSD taken as "
           f"{convention} in cm²/(rad/m), converted to one-sided m²/(rad/m).")
    name = f"fra_{track_class}"
    if component == "vertical":
        return RationalSpectrum(name, component, src, fac * FRA_K * par["Av"] * wc**2, 0,
                                (0.0, wc))
    if component == "alignment":
        return RationalSpectrum(name, component, src, fac * FRA_K * par["Aa"] * wc**2, 0,
                                (0.0, wc))
    if component in ("cross_level", "gauge"):
        return RationalSpectrum(name, component, src, fac * 4 * FRA_K * par["Av"] * wc**2, 0,
                                (wc, ws))
    raise ValueError(f"unknown component {component!r}; expected one of {COMPONENTS}")


# ----------------------------------------------------------------- Chinese TB/T 3352-2014
# TB/T 3352-2014 "PSD of ballastless track irregularities of high-speed railway"
# (300–350 km/h lines), fitted S(f) = A / f^k in mm²/(1/m), f spatial frequency in 1/m,
# valid for wavelengths 2–200 m (f ∈ [0.005, 0.5] 1/m). Breakpoints in 1/m.
# Values cross-checked against two independent public implementations found with the
# code search tool (a MATLAB function and a Python module) that agree digit for digit.
CHINA_HSR_PARAMETERS = {
    "vertical": {"breaks": (0.0187, 0.0474, 0.1533),
                 "A": (1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4),
                 "k": (3.3891, 1.9271, 1.3643, 3.4516)},
    "alignment": {"breaks": (0.0450, 0.1234),
                  "A": (3.9513e-3, 1.1047e-2, 7.5633e-4),
                  "k": (1.8670, 1.5354, 2.8171)},
    "cross_level": {"breaks": (0.0258, 0.1163),
                    "A": (3.6148e-3, 4.3685e-2, 4.5867e-3),
                    "k": (1.7278, 1.0461, 2.0939)},
    "gauge": {"breaks": (0.1090, 0.2938),
              "A": (5.4978e-2, 5.0701e-3, 1.8778e-4),
              "k": (0.8282, 1.9037, 4.5948)},
}
CHINA_F_RANGE = (0.005, 0.5)  # 1/m, i.e. wavelengths 200 m … 2 m


@dataclass(frozen=True)
class PiecewisePowerSpectrum(Spectrum):
    """S(f) = A_j / f^k_j (mm²/(1/m)) on segments of f (1/m), converted to SI rad/m.

    Conversion: Ω = 2πf and S_Ω(Ω)·dΩ = S_f(f)·df, so
    S_Ω(Ω) = S_f(Ω/2π)/(2π) · 1e-6  [m²/(rad/m)] (mm² → m²).
    Zero outside [f_min, f_max] (the standard's wavelength range); no extrapolation.
    """

    f_edges: tuple[float, ...] = ()
    A: tuple[float, ...] = ()
    k: tuple[float, ...] = ()

    @property
    def support(self) -> tuple[float, float]:
        return (2 * math.pi * self.f_edges[0], 2 * math.pi * self.f_edges[-1])

    def psd_f(self, f):
        """Native S(f) in mm²/(1/m), f in 1/m."""
        f = np.asarray(f, dtype=float)
        out = np.zeros_like(f)
        for j, (a, b) in enumerate(zip(self.f_edges[:-1], self.f_edges[1:])):
            last = j == len(self.A) - 1
            m = (f >= a) & ((f <= b) if last else (f < b))
            out[m] = self.A[j] / f[m] ** self.k[j]
        return out

    def psd(self, omega):
        return self.psd_f(np.asarray(omega, dtype=float) / (2 * math.pi)) * 1e-6 / (2 * math.pi)

    def variance(self, omega_lo: float = 0.0, omega_hi: float = math.inf) -> float:
        """Closed form Σ A_j (f2^{1−k} − f1^{1−k})/(1−k) · 1e-6 (m²)."""
        lo, hi = self._clip(omega_lo, omega_hi)
        flo, fhi = lo / (2 * math.pi), hi / (2 * math.pi)
        total = 0.0
        for j, (a, b) in enumerate(zip(self.f_edges[:-1], self.f_edges[1:])):
            a, b = max(a, flo), min(b, fhi)
            if b <= a:
                continue
            kj = self.k[j]
            if abs(kj - 1.0) < 1e-12:
                total += self.A[j] * math.log(b / a)
            else:
                total += self.A[j] * (b ** (1 - kj) - a ** (1 - kj)) / (1 - kj)
        return total * 1e-6

    def covariance(self, tau, omega_lo: float = 0.0, omega_hi: float = math.inf,
                   *, points_per_period: int = 16):
        lo, hi = self._clip(omega_lo, omega_hi)
        tau = np.asarray(tau, dtype=float)
        if hi <= lo:
            return np.zeros_like(tau)
        # integrate each power-law segment separately (S is discontinuous at the breaks)
        out = np.zeros_like(tau)
        for a, b in zip(self.f_edges[:-1], self.f_edges[1:]):
            a, b = max(2 * math.pi * a, lo), min(2 * math.pi * b, hi)
            if b > a:
                out = out + _wk_quadrature(self.psd, tau, a, b, points_per_period)
        return out


def china_hsr(component: str) -> PiecewisePowerSpectrum:
    """Chinese high-speed ballastless track spectrum TB/T 3352-2014, in SI rad/m."""
    par = CHINA_HSR_PARAMETERS[component]
    edges = (CHINA_F_RANGE[0],) + par["breaks"] + (CHINA_F_RANGE[1],)
    src = ("TB/T 3352-2014 (China, ballastless track, 300–350 km/h): S(f) = A/f^k "
           "mm²/(1/m), f ∈ [0.005, 0.5] 1/m; converted to one-sided m²/(rad/m).")
    return PiecewisePowerSpectrum("china_hsr", component, src, edges, par["A"], par["k"])


# ----------------------------------------------------------------------------- registry
def available_spectra() -> list[str]:
    return ["german_low", "german_high", "china_hsr"] + [f"fra_{i}" for i in range(1, 7)]


def get_spectrum(name: str, component: str = "vertical") -> Spectrum:
    """Spectrum by name (see ``available_spectra()``) and component.

    ``component`` ∈ {"vertical", "alignment", "cross_level", "gauge"}; every returned
    spectrum is one-sided in m²/(rad/m) for an irregularity in m (cross-level as the
    height difference z_left − z_right).
    """
    if component not in COMPONENTS:
        raise ValueError(f"unknown component {component!r}; expected one of {COMPONENTS}")
    if name == "german_low":
        return german("low", component)
    if name == "german_high":
        return german("high", component)
    if name == "china_hsr":
        return china_hsr(component)
    if name.startswith("fra_") and name[4:].isdigit() and int(name[4:]) in FRA_PARAMETERS:
        return fra(int(name[4:]), component)
    raise ValueError(f"unknown spectrum {name!r}; available: {available_spectra()}")
