"""Samples of random track irregularity from a spectrum (paper §2.6.1, Eq. 17).

Trigonometric series (paper Eq. 17) with MID-POINT frequencies over an explicit
wavelength band (DESIGN.md §5: Eq. 18 starts at Ω1 = 0, which adds a random constant
offset to every sample):

    r(x) = Σ_k a_k cos(Ω_k x + φ_k),   a_k = √(2 S(Ω_k) ΔΩ),
    Ω_k = Ω_lo + (k − ½) ΔΩ,  k = 1..N,  ΔΩ = (Ω_hi − Ω_lo)/N,
    Ω_lo = 2π/λ_max,  Ω_hi = 2π/λ_min,  φ_k ~ U(0, 2π) independent.

Its ensemble variance is Σ a_k²/2 = Σ S(Ω_k)ΔΩ (mid-point rule for ∫_band S dΩ) at every
x, and its covariance Σ S(Ω_k)ΔΩ cos(Ω_k τ) matches the band-limited covariance for
|τ| ≪ 2π/ΔΩ. ``FrequencyGrid.for_record`` picks ΔΩ = 2π/(oversample·L) so that the
spurious period 2π/ΔΩ is ``oversample`` (default 8) record lengths.

Two evaluators, identical statistics and (for the same generator state) the same
samples to round-off:

* ``series_samples``: the series itself as two matrix products (cos/sin tables).
* ``fft_samples``: the same sum by a chirp-z transform (Bluestein FFT with
  ``scipy.fft``), O((N + n) log(N + n)) per sample, exact for any ΔΩ·Δx.

Random numbers: phases are drawn as ``rng.uniform(0, 2π, size=(n_samples, N))`` in
sample order (chunked draws consume the stream identically), so a seed gives
bit-identical samples on a given platform.

Rails (DESIGN.md §3, y positive to the left, z up). From the components vertical
profile zv, alignment ya, cross-level c (height difference left − right) and gauge
deviation g (y_left − y_right, positive = gauge wider than nominal):

    z_left = zv + c/2,  z_right = zv − c/2,  y_left = ya + g/2,  y_right = ya − g/2.

Disabled components are zero; the paper's case (vertical and alignment only) has both
rails sharing zv and ya.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from master.excitation.profiles import GridProfile
from master.excitation.spectra import Spectrum

__all__ = [
    "Band", "PAPER_BAND", "FrequencyGrid", "track_grid", "amplitudes",
    "draw_phases", "series_samples", "fft_samples", "spectral_sum", "generate_samples",
    "rails_from_components", "random_profile", "welch_psd",
]

COMPONENT_ORDER = ("vertical", "alignment", "cross_level", "gauge")


@dataclass(frozen=True)
class Band:
    """Wavelength band [lam_min, lam_max] in m ↔ Ω ∈ [2π/lam_max, 2π/lam_min] rad/m."""

    lam_min: float
    lam_max: float

    def __post_init__(self):
        if not (0 < self.lam_min < self.lam_max):
            raise ValueError(f"Band: need 0 < lam_min < lam_max, got "
                             f"({self.lam_min}, {self.lam_max})")

    @property
    def omega_lo(self) -> float:
        return 2 * math.pi / self.lam_max if math.isfinite(self.lam_max) else 0.0

    @property
    def omega_hi(self) -> float:
        return 2 * math.pi / self.lam_min


#: The paper's band: Ω up to 3 rad/m (λ_min = 2π/3 ≈ 2.09 m, Eq. 18) and, replacing
#: its Ω1 = 0, λ_max = 1000 m = the paper's record length.
PAPER_BAND = Band(2 * math.pi / 3.0, 1000.0)


@dataclass(frozen=True)
class FrequencyGrid:
    """Mid-point grid of ``n`` frequencies on [omega_lo, omega_hi] (rad/m)."""

    omega_lo: float
    omega_hi: float
    n: int

    def __post_init__(self):
        if not (0 <= self.omega_lo < self.omega_hi) or self.n < 1:
            raise ValueError(f"FrequencyGrid: bad grid {self}")

    @property
    def d_omega(self) -> float:
        return (self.omega_hi - self.omega_lo) / self.n

    @property
    def omega(self) -> np.ndarray:
        """Mid-points Ω_k (rad/m), shape (n,)."""
        return self.omega_lo + self.d_omega * (np.arange(self.n) + 0.5)

    @classmethod
    def for_record(cls, band: Band, length: float, oversample: float = 8.0) -> "FrequencyGrid":
        """ΔΩ ≤ 2π/(oversample·length): the series does not repeat within the record."""
        lo, hi = band.omega_lo, band.omega_hi
        n = int(math.ceil((hi - lo) * oversample * length / (2 * math.pi)))
        return cls(lo, hi, max(n, 1))


def track_grid(length: float = 1000.0, dx: float = 0.2, x0: float = 0.0) -> np.ndarray:
    """Grid x (m), shape (n,), n = round(length/dx) + 1 (paper: L/dx + 1 points)."""
    n = int(round(length / dx)) + 1
    return x0 + dx * np.arange(n)


def amplitudes(spectrum: Spectrum, grid: FrequencyGrid) -> np.ndarray:
    """a_k = √(2 S(Ω_k) ΔΩ) in m, shape (N,) (paper Eq. 17)."""
    return np.sqrt(2.0 * spectrum.psd(grid.omega) * grid.d_omega)


def draw_phases(rng: np.random.Generator, n_samples: int, n_freq: int) -> np.ndarray:
    """φ ~ U(0, 2π), shape (n_samples, n_freq)."""
    return rng.uniform(0.0, 2 * math.pi, size=(n_samples, n_freq))


def _chunks(n: int, size: int):
    for i in range(0, n, size):
        yield i, min(n, i + size)


def series_samples(spectrum: Spectrum, grid: FrequencyGrid, x: np.ndarray,
                   rng: np.random.Generator, n_samples: int = 1,
                   *, chunk: int = 256) -> np.ndarray:
    """Trigonometric series samples, shape (n_samples, len(x)) in m.

    cos(Ωx + φ) = cos Ωx cos φ − sin Ωx sin φ, so a block of samples is two matrix
    products with (N, n) cos/sin tables.
    """
    x = np.asarray(x, dtype=float)
    a = amplitudes(spectrum, grid)
    wx = np.outer(grid.omega, x)
    c, s = np.cos(wx), np.sin(wx)
    del wx
    out = np.empty((n_samples, x.size))
    for i, j in _chunks(n_samples, chunk):
        phi = draw_phases(rng, j - i, grid.n)
        out[i:j] = (a * np.cos(phi)) @ c - (a * np.sin(phi)) @ s
    return out


class _ChirpZ:
    """y_j = Re Σ_k c_k e^{iΩ_k x_j}, x_j = x0 + j·dx, by Bluestein's algorithm.

    With Ω_k = Ω_0 + kΔΩ and θ = ΔΩ·dx: jk = (j² + k² − (j − k)²)/2, so
    Σ_k c_k e^{iΩ_k x_j} = e^{iΩ_0 x_j} e^{iθj²/2} Σ_k [c_k e^{iΔΩ x0 k} e^{iθk²/2}] e^{−iθ(j−k)²/2},
    a linear convolution done with one forward and one inverse FFT of length ≥ N + n − 1
    (the chirp's FFT is computed once). Exact for any ΔΩ·dx.
    """

    def __init__(self, grid: FrequencyGrid, n_points: int, dx: float, x0: float = 0.0):
        import scipy.fft as sfft

        self._fft = sfft
        nf, m = grid.n, n_points
        theta = grid.d_omega * dx
        self.nf, self.m = nf, m
        self.size = sfft.next_fast_len(nf + m - 1)
        k = np.arange(nf)
        j = np.arange(m)
        kf, jf = k.astype(float), j.astype(float)
        # phases up to ~θ·max(N, n)²/2 ≈ 1e4 rad: float64 keeps them to ~1e-12 rad
        self.pre = np.exp(1j * (grid.d_omega * x0 * kf + 0.5 * theta * kf * kf))
        self.post = np.exp(1j * (grid.omega[0] * (x0 + dx * jf) + 0.5 * theta * jf * jf))
        # b[d] = e^{−iθ d²/2} for d = j − k ∈ [−(nf−1), m−1], stored circularly
        d = np.concatenate([np.arange(m), np.arange(-(nf - 1), 0)])
        b = np.zeros(self.size, complex)
        b[:m] = np.exp(-0.5j * theta * d[:m].astype(float) ** 2)
        b[self.size - (nf - 1):] = np.exp(-0.5j * theta * d[m:].astype(float) ** 2)
        self.b_hat = sfft.fft(b)

    def __call__(self, coef: np.ndarray) -> np.ndarray:
        f = self._fft
        a = f.fft(coef * self.pre, n=self.size, axis=-1, workers=-1)
        a *= self.b_hat
        y = f.ifft(a, axis=-1, workers=-1, overwrite_x=True)[..., :self.m]
        return (y * self.post).real


def spectral_sum(coef: np.ndarray, grid: FrequencyGrid, n_points: int, dx: float,
                 x0: float = 0.0) -> np.ndarray:
    """Re Σ_k coef[..., k] e^{iΩ_k x_j} on x_j = x0 + j·dx, shape (..., n_points).

    Chirp-z transform (Bluestein FFT, ``_ChirpZ``): exact for any ΔΩ·dx (no snapping of
    the frequency grid to FFT bins).
    """
    return _ChirpZ(grid, n_points, dx, x0)(np.asarray(coef))


def fft_samples(spectrum: Spectrum, grid: FrequencyGrid, n_points: int, dx: float,
                rng: np.random.Generator, n_samples: int = 1, *, x0: float = 0.0,
                chunk: int | None = None) -> np.ndarray:
    """Spectral-representation samples by chirp-z FFT, shape (n_samples, n_points) in m.

    Same sum as ``series_samples`` on x_j = x0 + j·dx (``spectral_sum`` of the
    coefficients a_k e^{iφ_k}); same phase draws, so the same samples to round-off.
    """
    a = amplitudes(spectrum, grid)
    czt = _ChirpZ(grid, n_points, dx, x0)
    if chunk is None:  # keep the complex work arrays near 64 MB
        chunk = max(1, int(4e6 // czt.size))
    out = np.empty((n_samples, n_points))
    for i, j in _chunks(n_samples, chunk):
        phi = draw_phases(rng, j - i, grid.n)
        out[i:j] = czt(a * np.exp(1j * phi))
    return out


def generate_samples(spectrum: Spectrum, rng: np.random.Generator, n_samples: int = 1, *,
                     length: float = 1000.0, dx: float = 0.2, band: Band = PAPER_BAND,
                     method: str = "fft", oversample: float = 8.0, x0: float = 0.0,
                     grid: FrequencyGrid | None = None):
    """Samples of one component: returns (x (n,), samples (n_samples, n)) in m.

    Defaults are the paper's record (1000 m at 0.2 m → 5001 points) and band.
    ``method`` is "fft" (fast) or "series" (paper's Eq. 17 literally).
    """
    x = track_grid(length, dx, x0)
    if grid is None:
        grid = FrequencyGrid.for_record(band, length, oversample)
    if method == "fft":
        return x, fft_samples(spectrum, grid, x.size, dx, rng, n_samples, x0=x0)
    if method == "series":
        return x, series_samples(spectrum, grid, x, rng, n_samples)
    raise ValueError(f"method must be 'fft' or 'series', got {method!r}")


def rails_from_components(x0: float, dx: float, vertical=None, alignment=None,
                          cross_level=None, gauge=None) -> GridProfile:
    """GridProfile from component arrays (m, shape (n,)); None = component off.

    z_left = zv + c/2, z_right = zv − c/2, y_left = ya + g/2, y_right = ya − g/2.
    """
    arrs = [a for a in (vertical, alignment, cross_level, gauge) if a is not None]
    if not arrs:
        raise ValueError("rails_from_components: at least one component is needed")
    n = np.asarray(arrs[0]).shape[0]
    z = np.zeros(n)

    def get(a):
        return z if a is None else np.asarray(a, dtype=float)

    zv, ya, c, g = get(vertical), get(alignment), get(cross_level), get(gauge)
    return GridProfile(x0, dx, ya + g / 2, zv + c / 2, ya - g / 2, zv - c / 2)


def random_profile(spectra: dict, rng: np.random.Generator, *, length: float = 1000.0,
                   dx: float = 0.2, band: Band = PAPER_BAND, method: str = "fft",
                   oversample: float = 8.0, x0: float = 0.0) -> GridProfile:
    """One random track (both rails) as a GridProfile.

    ``spectra`` maps component names ("vertical", "alignment", "cross_level", "gauge")
    to Spectrum objects; missing components are off. Components are independent and
    drawn in the fixed order above, one sample each, from ``rng``.
    """
    unknown = set(spectra) - set(COMPONENT_ORDER)
    if unknown:
        raise ValueError(f"random_profile: unknown components {sorted(unknown)}")
    comps = {}
    for name in COMPONENT_ORDER:
        if name in spectra and spectra[name] is not None:
            _, r = generate_samples(spectra[name], rng, 1, length=length, dx=dx, band=band,
                                    method=method, oversample=oversample, x0=x0)
            comps[name] = r[0]
    return rails_from_components(x0, dx, **comps)


def welch_psd(samples: np.ndarray, dx: float, nperseg: int = 1024):
    """One-sided PSD of samples (n_samples, n) in m²/(rad/m), averaged over samples.

    Welch with a Hann window and 50 % overlap (scipy.signal.welch, density scaling,
    one-sided in 1/m, converted: S_Ω = S_f/(2π), Ω = 2πf). Returns (Ω (rad/m), S).
    """
    from scipy.signal import welch

    f, p = welch(np.atleast_2d(samples), fs=1.0 / dx, nperseg=nperseg, axis=-1,
                 detrend=False)
    return 2 * math.pi * f, p.mean(axis=0) / (2 * math.pi)
