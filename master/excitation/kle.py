"""Karhunen–Loève expansion (KLE) of random track irregularity (paper §2.6.2, §2.7).

Discretisation (paper Eqs. 26–28). On the grid x_j = x0 + j·Δx, j = 0..n−1, with the
covariance matrix Γ (n×n, m²), solve (Γ·Δx) φ_i = λ_i φ_i with the eigenvectors
normalised so that Σ_j φ_i(x_j)² Δx = 1 (the discrete form of Eq. 21). Then
Γ ≈ Σ_i λ_i φ_i φ_iᵀ and

    r(x) = r̄(x) + Σ_{i=1}^{M} √λ_i ξ_i φ_i(x),   ξ_i ~ N(0, 1) independent   (Eq. 28)

Units: λ_i in m²·m (= m³), φ_i in m^−1/2, ξ dimensionless. The point variance averaged
along the record is Σ_i λ_i / L with L = n·Δx, so the captured variance fraction of M
terms is Σ_{i≤M} λ_i / (trace(Γ)·Δx).

Two sources of Γ:

* ``kle_from_samples``: the sample covariance of M samples of n points, exactly as the
  paper (Eq. 26), with the sample mean as r̄.
* ``kle_from_spectrum``: the analytic (band-limited) covariance R(|x_i − x_j|) of a
  spectrum, Wiener–Khinchin (``Spectrum.covariance``), as a Toeplitz matrix — a Nyström
  discretisation of Eq. 20 with the rectangle rule of weight Δx, the same as Eq. 27 —
  with the leading eigenpairs from ``scipy.linalg.eigh(subset_by_index=...)``. Because
  a symmetric Toeplitz matrix is centrosymmetric, its eigenvectors are even or odd about
  the record centre: the problem is split into two half-size problems (≈ 4× faster).

The number of terms is given by count (``n_terms``) or by the captured variance fraction
(``variance_fraction``); with the latter the number of leading eigenpairs computed is
doubled from 64 until the fraction is reached (each pass repeats the tridiagonalisation,
still much cheaper than all eigenvalues of a 5000×5000 matrix).

Short waves (DESIGN.md §5): 130 terms of a 1000 m record keep almost nothing below about
15 m. ``irregularity_field(..., lam_split=λs)`` therefore builds the KLE for the long
waves [λs, λ_max] only and adds, for the short-wave band [λ_min, λs], a Gaussian
trigonometric series with its own standard normal variables
(``GaussianSeries``: r_s(x) = Σ_k √(S(Ω_k)ΔΩ)(ξ_c,k cos Ω_k x + ξ_s,k sin Ω_k x)),
which is exactly Gaussian with covariance Σ_k S(Ω_k)ΔΩ cos(Ω_k τ). The two bands do not
overlap, so the parts are independent and their covariances add to the full band's.

Variance per wavelength band (``band_report``): each eigenvector's energy is spread over
wavelength by its Hann-tapered, zero-padded DFT (|Φ_i(Ω)|², normalised to 1); the variance
the first M terms carry in a band B is Σ_{i≤M} λ_i·E_i(B)/L, where E_i(B) is the fraction
of φ_i's energy with 2π/Ω ∈ B. It is compared with the band's target variance ∫_B S dΩ.
The taper keeps the leakage of the finite record small (a band's edges are blurred by
about ±4π/L in Ω); the longest waves (λ ≳ L) partly show as an offset of the record and
appear in no band.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from master.excitation.profiles import GridProfile
from master.excitation.random_track import (
    COMPONENT_ORDER, PAPER_BAND, Band, FrequencyGrid, rails_from_components, spectral_sum,
)
from master.excitation.spectra import Spectrum

__all__ = [
    "KLE", "kle_from_samples", "kle_from_covariance", "kle_from_spectrum",
    "band_report", "GaussianSeries", "IrregularityField", "irregularity_field",
    "composite",
]


# ------------------------------------------------------------------------------- KLE
@dataclass(frozen=True, eq=False)
class KLE:
    """Truncated KLE on a uniform grid.

    ``eigenvalues`` (M,) in m³, descending; ``eigenvectors`` (n, M) in m^−1/2 with
    Σ φ² Δx = 1; ``mean`` (n,) in m; ``total`` = trace(Γ)·Δx in m³ (sum of ALL
    eigenvalues); ``source`` says where Γ came from.
    """

    x0: float
    dx: float
    mean: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    total: float
    source: str = ""

    @property
    def n_points(self) -> int:
        return self.eigenvectors.shape[0]

    @property
    def n_terms(self) -> int:
        return self.eigenvalues.shape[0]

    @property
    def dim(self) -> int:
        return self.n_terms

    @property
    def x(self) -> np.ndarray:
        return self.x0 + self.dx * np.arange(self.n_points)

    @property
    def length(self) -> float:
        """L = n·Δx (m), the length each grid weight Δx sums to."""
        return self.n_points * self.dx

    def captured_fraction(self, n_terms: int | None = None) -> float:
        """Σ_{i≤M} λ_i / trace(Γ)Δx."""
        m = self.n_terms if n_terms is None else n_terms
        return float(self.eigenvalues[:m].sum() / self.total)

    def cumulative_fraction(self) -> np.ndarray:
        """Captured fraction against number of terms, shape (M,)."""
        return np.cumsum(self.eigenvalues) / self.total

    def truncated(self, n_terms: int | None = None,
                  variance_fraction: float | None = None) -> "KLE":
        m = _count(self.eigenvalues, self.total, n_terms, variance_fraction)
        if m > self.n_terms:
            raise ValueError(f"KLE has only {self.n_terms} terms, {m} requested")
        return KLE(self.x0, self.dx, self.mean, self.eigenvalues[:m].copy(),
                   self.eigenvectors[:, :m].copy(), self.total, self.source)

    def field(self, xi) -> np.ndarray:
        """r = r̄ + Σ √λ_i ξ_i φ_i (Eq. 28). ``xi`` (..., M) → (..., n) in m."""
        xi = np.asarray(xi, dtype=float)
        if xi.shape[-1] != self.n_terms:
            raise ValueError(f"KLE.field: xi has {xi.shape[-1]} entries, expected "
                             f"{self.n_terms}")
        return self.mean + (xi * np.sqrt(self.eigenvalues)) @ self.eigenvectors.T

    def sample(self, rng: np.random.Generator, n_samples: int = 1) -> np.ndarray:
        """KLE samples with ξ ~ N(0, 1) drawn from ``rng``, shape (n_samples, n)."""
        return self.field(rng.standard_normal((n_samples, self.n_terms)))

    def project(self, r) -> np.ndarray:
        """ξ_i = (1/√λ_i) Σ_j (r − r̄)_j φ_i(x_j) Δx (Eq. 24). (..., n) → (..., M)."""
        r = np.asarray(r, dtype=float) - self.mean
        return (r @ self.eigenvectors) * self.dx / np.sqrt(self.eigenvalues)


def _count(eigenvalues, total, n_terms, variance_fraction) -> int:
    if (n_terms is None) == (variance_fraction is None):
        raise ValueError("give exactly one of n_terms or variance_fraction")
    if n_terms is not None:
        if n_terms < 1:
            raise ValueError("n_terms must be >= 1")
        return int(n_terms)
    if not (0 < variance_fraction <= 1):
        raise ValueError("variance_fraction must be in (0, 1]")
    cum = np.cumsum(eigenvalues) / total
    m = int(np.searchsorted(cum, variance_fraction - 1e-12) + 1)
    if m > len(eigenvalues):
        raise ValueError(f"variance fraction {variance_fraction} not reached "
                         f"(max {cum[-1]:.6f})")
    return m


def _leading_eigh(a: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """k largest eigenpairs of symmetric a, descending; vectors unit-norm columns."""
    n = a.shape[0]
    k = min(k, n)
    w, v = sla.eigh(a, subset_by_index=[n - k, n - 1], driver="evr",
                    overwrite_a=False, check_finite=False)
    return w[::-1], v[:, ::-1]


def _finish(gdx: np.ndarray, dx: float, mean: np.ndarray, x0: float, n_terms,
            variance_fraction, source: str, eig=_leading_eigh) -> KLE:
    total = float(np.trace(gdx))
    if (n_terms is None) == (variance_fraction is None):
        raise ValueError("give exactly one of n_terms or variance_fraction")
    n = gdx.shape[0]
    if variance_fraction is not None:
        _count(np.ones(1), 1.0, None, variance_fraction)      # validates the fraction
        k = 64
        while True:  # leading pairs only, doubling until the fraction is reached
            w, v = eig(gdx, min(k, n))
            if w.sum() >= (variance_fraction - 1e-12) * total or k >= n:
                break
            k *= 2
        n_terms = _count(w, total, None, variance_fraction)
        w, v = w[:n_terms], v[:, :n_terms]
    else:
        n_terms = _count(None, total, n_terms, None)
        w, v = eig(gdx, n_terms)
    # (ΓΔx) v = λ v with |v| = 1  →  φ = v/√Δx has Σ φ² Δx = 1. Signs are fixed (the
    # largest-magnitude entry of each φ positive) so results do not depend on LAPACK.
    phi = v / math.sqrt(dx)
    sgn = np.sign(phi[np.argmax(np.abs(phi), axis=0), np.arange(phi.shape[1])])
    phi *= np.where(sgn == 0, 1.0, sgn)
    return KLE(x0, dx, mean, np.maximum(w, 0.0), phi, total, source)


def kle_from_samples(samples: np.ndarray, dx: float, *, n_terms: int | None = None,
                     variance_fraction: float | None = None, x0: float = 0.0,
                     zero_mean: bool = False) -> KLE:
    """KLE from the sample covariance of ``samples`` (M, n) in m (paper Eqs. 26–28).

    Γ = (R − r̄)ᵀ(R − r̄)/(M − 1) with the sample mean r̄ (``zero_mean=True``: r̄ = 0
    and Γ = RᵀR/M, the paper's Eq. 29 assumption).
    """
    r = np.asarray(samples, dtype=float)
    m, n = r.shape
    if zero_mean:
        mean = np.zeros(n)
        gdx = (r.T @ r) * (dx / m)
    else:
        mean = r.mean(axis=0)
        rc = r - mean
        gdx = (rc.T @ rc) * (dx / (m - 1))
    return _finish(gdx, dx, mean, x0, n_terms, variance_fraction,
                   f"sample covariance of {m} samples")


def kle_from_covariance(r_lags: np.ndarray, dx: float, *, n_terms: int | None = None,
                        variance_fraction: float | None = None, x0: float = 0.0,
                        source: str = "stationary covariance") -> KLE:
    """KLE of a stationary zero-mean process from R(kΔx), k = 0..n−1 (m²), shape (n,).

    Nyström with rectangle weights Δx on the Toeplitz matrix Γ_ij = R(|i−j|Δx); the
    centrosymmetric split gives two half-size eigenproblems.
    """
    r_lags = np.asarray(r_lags, dtype=float)
    n = r_lags.size
    gdx = sla.toeplitz(r_lags) * dx
    return _finish(gdx, dx, np.zeros(n), x0, n_terms, variance_fraction, source,
                   eig=_centrosymmetric_eigh)


def _centrosymmetric_eigh(a: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Leading eigenpairs of a symmetric centrosymmetric matrix (J a J = a).

    With n = 2m (+1), a = [[A, C J],[J Cᵀ..]]: even vectors [u; J u] solve
    (A + C_J) u = λu, odd vectors [u; −J u] solve (A − C_J) u = λu, where
    C_J = a[:m, n−m:] J. The middle row/column of odd n belongs to the even problem.
    """
    n = a.shape[0]
    m = n // 2
    k = min(k, n)
    top = a[:m, :m]
    cross = a[:m, n - m:][:, ::-1]          # a[i, n−1−j]
    s2 = math.sqrt(2.0)
    if n % 2 == 0:
        even = top + cross
        odd = top - cross
        we, ve = _leading_eigh(even, min(k, m))
        wo, vo = _leading_eigh(odd, min(k, m))
        vecs_e = np.vstack([ve, ve[::-1]]) / s2
        vecs_o = np.vstack([vo, -vo[::-1]]) / s2
    else:
        mid = a[m, m]
        col = a[:m, m]
        even = np.empty((m + 1, m + 1))
        even[:m, :m] = top + cross
        even[:m, m] = s2 * col
        even[m, :m] = s2 * col
        even[m, m] = mid
        odd = top - cross
        we, ve = _leading_eigh(even, min(k, m + 1))
        wo, vo = _leading_eigh(odd, min(k, m)) if m > 0 else (np.zeros(0), np.zeros((0, 0)))
        u, c = ve[:m], ve[m:m + 1]
        vecs_e = np.vstack([u / s2, c, u[::-1] / s2])
        vecs_o = np.vstack([vo / s2, np.zeros((1, vo.shape[1])), -vo[::-1] / s2])
    w = np.concatenate([we, wo])
    v = np.hstack([vecs_e, vecs_o])
    order = np.argsort(w)[::-1][:k]
    return w[order], v[:, order]


def kle_from_spectrum(spectrum: Spectrum, *, length: float = 1000.0, dx: float = 0.2,
                      band: Band | tuple[float, float] = PAPER_BAND,
                      n_terms: int | None = None, variance_fraction: float | None = None,
                      x0: float = 0.0) -> KLE:
    """KLE from the analytic band-limited covariance of ``spectrum``.

    ``band`` is a wavelength Band or (omega_lo, omega_hi) in rad/m; the grid has
    round(length/dx)+1 points. R(τ) = ∫_band S(Ω) cos(Ωτ) dΩ (Wiener–Khinchin).
    """
    lo, hi = (band.omega_lo, band.omega_hi) if isinstance(band, Band) else band
    n = int(round(length / dx)) + 1
    r = spectrum.covariance(dx * np.arange(n), lo, hi)
    return kle_from_covariance(r, dx, n_terms=n_terms, variance_fraction=variance_fraction,
                               x0=x0, source=f"{spectrum.name}/{spectrum.component} "
                               f"covariance over Ω∈[{lo:.5g}, {hi:.5g}] rad/m")


# ------------------------------------------------------------------------ band report
def band_report(kle: KLE, bands, spectrum: Spectrum | None = None,
                omega_band: tuple[float, float] | None = None, *, oversample: int = 8,
                window: str = "hann"):
    """Variance carried by the KLE's terms in each wavelength band.

    ``bands``: sequence of (lam_lo, lam_hi) in m. ``spectrum``/``omega_band``: the
    target spectrum and the Ω band the KLE was built for, to compare with ∫_B S dΩ.
    Returns a list of dicts: lam_lo, lam_hi, captured (m², point variance carried by
    the KLE in B), target (m², or nan), fraction (captured/target).
    """
    n, mterms = kle.eigenvectors.shape
    nfft = 1 << int(math.ceil(math.log2(oversample * n)))
    omega = 2 * math.pi * np.fft.rfftfreq(nfft, kle.dx)
    with np.errstate(divide="ignore"):
        lam = np.where(omega > 0, 2 * math.pi / np.where(omega > 0, omega, 1), np.inf)
    # one-sided energy density per rfft bin (double the interior bins)
    wts = np.full(omega.size, 2.0)
    wts[0] = 1.0
    if nfft % 2 == 0:
        wts[-1] = 1.0
    # Hann taper: the eigenvectors do not vanish at the record ends, and the rectangular
    # window's 1/Ω² side lobes would move long-wave energy into the short-wave bands.
    taper = np.hanning(n)[:, None] if window == "hann" else np.ones((n, 1))
    energy = np.zeros((len(bands), mterms))
    for i in range(0, mterms, 64):
        spec = np.abs(np.fft.rfft(taper * kle.eigenvectors[:, i:i + 64], n=nfft, axis=0)) ** 2
        spec *= wts[:, None]
        spec /= spec.sum(axis=0, keepdims=True)
        for b, (l1, l2) in enumerate(bands):
            m = (lam >= l1) & (lam < l2)
            energy[b, i:i + 64] = spec[m].sum(axis=0)
    captured = energy @ kle.eigenvalues / kle.length
    out = []
    for b, (l1, l2) in enumerate(bands):
        target = math.nan
        if spectrum is not None:
            lo, hi = omega_band if omega_band is not None else (0.0, math.inf)
            w_lo = max(lo, 2 * math.pi / l2 if math.isfinite(l2) else 0.0)
            w_hi = min(hi, 2 * math.pi / l1)
            target = spectrum.variance(w_lo, w_hi) if w_hi > w_lo else 0.0
        frac = captured[b] / target if target and target > 0 else math.nan
        out.append({"lam_lo": l1, "lam_hi": l2, "captured": float(captured[b]),
                    "target": target, "fraction": frac})
    return out


# ------------------------------------------------------------------- short-wave series
@dataclass(frozen=True, eq=False)
class GaussianSeries:
    """Gaussian trigonometric series on a grid, a field of 2N standard normals.

    r(x) = Σ_k b_k (ξ_{2k} cos Ω_k x + ξ_{2k+1} sin Ω_k x), b_k = √(S(Ω_k) ΔΩ) (m),
    Ω_k the mid-points of ``grid``. Covariance Σ_k b_k² cos(Ω_k τ).
    """

    grid: FrequencyGrid
    b: np.ndarray
    x0: float
    dx: float
    n_points: int

    @classmethod
    def from_spectrum(cls, spectrum: Spectrum, grid: FrequencyGrid, *, n_points: int,
                      dx: float, x0: float = 0.0) -> "GaussianSeries":
        return cls(grid, np.sqrt(spectrum.psd(grid.omega) * grid.d_omega), x0, dx, n_points)

    @property
    def dim(self) -> int:
        return 2 * self.grid.n

    @property
    def variance(self) -> float:
        return float(np.sum(self.b ** 2))

    def field(self, xi) -> np.ndarray:
        """(..., 2N) standard normals → (..., n) in m (chirp-z FFT evaluation)."""
        xi = np.asarray(xi, dtype=float)
        if xi.shape[-1] != self.dim:
            raise ValueError(f"GaussianSeries.field: xi has {xi.shape[-1]} entries, "
                             f"expected {self.dim}")
        coef = self.b * (xi[..., 0::2] - 1j * xi[..., 1::2])
        return spectral_sum(coef, self.grid, self.n_points, self.dx, self.x0)


# ------------------------------------------------------------------ the random field
@dataclass(frozen=True, eq=False)
class IrregularityField:
    """Track irregularity as a function of a standard normal vector ξ.

    ``kle`` and ``short`` map component names to a KLE and (optionally) a
    GaussianSeries. Layout of ξ (``layout``): first the KLE variables of every component
    (in the order vertical, alignment, cross_level, gauge), then the short-wave
    variables of every component in the same order. ``dim`` = total length.
    """

    x0: float
    dx: float
    n_points: int
    kle: dict
    short: dict = field(default_factory=dict)

    def __post_init__(self):
        layout, pos = [], 0
        for part, parts in (("kle", self.kle), ("short", self.short)):
            for name in COMPONENT_ORDER:
                if name in parts:
                    d = parts[name].dim
                    layout.append((name, part, slice(pos, pos + d)))
                    pos += d
        object.__setattr__(self, "layout", tuple(layout))
        object.__setattr__(self, "dim", pos)

    @property
    def n_kle(self) -> int:
        """Number of KLE variables (they come first in ξ)."""
        return sum(k.dim for k in self.kle.values())

    def components(self, xi) -> dict:
        """ξ (..., dim) → {component: (..., n) in m}."""
        xi = np.asarray(xi, dtype=float)
        if xi.shape[-1] != self.dim:
            raise ValueError(f"IrregularityField: xi has {xi.shape[-1]} entries, "
                             f"expected {self.dim}")
        out = {}
        for name, part, sl in self.layout:
            f = (self.kle if part == "kle" else self.short)[name].field(xi[..., sl])
            out[name] = out[name] + f if name in out else f
        return out

    def irregularity(self, xi) -> GridProfile:
        """One standard normal vector ξ (dim,) → GridProfile of both rails."""
        xi = np.asarray(xi, dtype=float)
        if xi.ndim != 1:
            raise ValueError("irregularity(xi) takes one vector; use components() for many")
        return rails_from_components(self.x0, self.dx, **self.components(xi))

    def __call__(self, xi) -> GridProfile:
        return self.irregularity(xi)


def irregularity_field(spectra: dict, *, length: float = 1000.0, dx: float = 0.2,
                       band: Band = PAPER_BAND, n_terms: int | None = 130,
                       variance_fraction: float | None = None,
                       lam_split: float | None = None, short_oversample: float = 2.0,
                       x0: float = 0.0) -> IrregularityField:
    """Random field ξ → GridProfile from spectra, by analytic-covariance KLE.

    ``spectra``: {component: Spectrum}. Without ``lam_split`` the KLE covers the whole
    band (the paper's model, ``n_terms`` = 130 by default). With ``lam_split`` (m) the
    KLE covers [lam_split, band.lam_max] and a GaussianSeries with ΔΩ = 2π/(
    short_oversample·length) covers [band.lam_min, lam_split] (its own 2N variables).
    """
    if variance_fraction is not None:
        n_terms = None
    n = int(round(length / dx)) + 1
    kles, shorts = {}, {}
    for name in COMPONENT_ORDER:
        sp = spectra.get(name)
        if sp is None:
            continue
        if lam_split is None:
            long_band = (band.omega_lo, band.omega_hi)
        else:
            if not (band.lam_min < lam_split < band.lam_max):
                raise ValueError(f"lam_split {lam_split} must lie inside the band "
                                 f"({band.lam_min}, {band.lam_max})")
            long_band = (band.omega_lo, 2 * math.pi / lam_split)
            sgrid = FrequencyGrid.for_record(Band(band.lam_min, lam_split), length,
                                             short_oversample)
            shorts[name] = GaussianSeries.from_spectrum(sp, sgrid, n_points=n, dx=dx, x0=x0)
        kles[name] = kle_from_spectrum(sp, length=length, dx=dx, band=long_band,
                                       n_terms=n_terms, variance_fraction=variance_fraction,
                                       x0=x0)
    if not kles:
        raise ValueError("irregularity_field: no spectra given")
    return IrregularityField(x0, dx, n, kles, shorts)


def composite(kle_part: GridProfile, creep_z=None, seismic_y=None) -> GridProfile:
    """Composite irregularity of Eq. 29: random part + creep (z) + seismic residual (y).

    ``creep_z`` / ``seismic_y``: deterministic rail deformations (m) on the same grid as
    ``kle_part``, either shape (n,) (same for both rails) or (2, n) = (left, right).
    Positive = rail raised / shifted to +y (DESIGN.md §3).
    """
    n = kle_part.n

    def rails(a, what):
        if a is None:
            return np.zeros(n), np.zeros(n)
        a = np.asarray(a, dtype=float)
        if a.shape == (n,):
            return a, a
        if a.shape == (2, n):
            return a[0], a[1]
        raise ValueError(f"composite: {what} has shape {a.shape}, expected ({n},) or (2, {n})")

    zl, zr = rails(creep_z, "creep_z")
    yl, yr = rails(seismic_y, "seismic_y")
    return GridProfile(kle_part.x0, kle_part.dx, kle_part.y_left + yl, kle_part.z_left + zl,
                       kle_part.y_right + yr, kle_part.z_right + zr)
