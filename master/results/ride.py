"""Ride comfort and car-body limits from recorded car-body accelerations.

Sperling's ride index (Sperling 1941; frequency weighting as in the Chinese standard
GB 5599-85 and in Garg & Dukkipati, *Dynamics of Railway Vehicle Systems*, 1984, §9):
for an acceleration with spectral components of amplitude A_j (cm/s²) at f_j (Hz),

    W = 0.896 · (Σ_j A_j³ · F(f_j) / f_j)^(1/10),

with the weighting F(f): vertical 0.325 f² (0.5–5.9 Hz), 400/f² (5.9–20 Hz), 1 above;
lateral 0.8 f² (0.5–5.4 Hz), 650/f² (5.4–26 Hz), 1 above. Components below 0.5 Hz or
above 40 Hz are left out. The amplitudes come from the FFT of the record with a Hann
window (amplitude-corrected), so a record should hold several periods of 0.5 Hz.
"""
from __future__ import annotations

import numpy as np

CAR_BODY_LIMIT = 1.3  # m/s², car-body acceleration limit used by the paper (§3.2)


def sperling_weight(f: np.ndarray, direction: str) -> np.ndarray:
    """Sperling frequency weighting F(f) (dimensionless); f in Hz."""
    f = np.asarray(f, dtype=float)
    if direction == "vertical":
        return np.where(f < 5.9, 0.325 * f ** 2, np.where(f < 20.0, 400.0 / f ** 2, 1.0))
    if direction == "lateral":
        return np.where(f < 5.4, 0.8 * f ** 2, np.where(f < 26.0, 650.0 / f ** 2, 1.0))
    raise ValueError(f"direction must be 'vertical' or 'lateral', got {direction!r}")


def sperling_index(acc: np.ndarray, dt: float, direction: str = "vertical",
                   band=(0.5, 40.0)) -> float:
    """Sperling ride index W of an acceleration record ``acc`` (m/s², shape (nt,)) sampled
    at ``dt`` (s)."""
    a = np.asarray(acc, dtype=float) - np.mean(acc)
    n = a.size
    if n < 8:
        return float("nan")
    win = np.hanning(n)
    spec = np.fft.rfft(a * win)
    amp = 2.0 * np.abs(spec) / win.sum() * 100.0          # cm/s², amplitude-corrected
    f = np.fft.rfftfreq(n, dt)
    keep = (f >= band[0]) & (f <= band[1])
    # a Hann window spreads a bin-centred tone over three bins of relative amplitude
    # 1/2, 1, 1/2: their cubes sum to 1.25 times the line's, hence the divisor. A tone
    # between bins loses up to 15 % of its cubed amplitude (scalloping), 1.6 % of W.
    s = np.sum(amp[keep] ** 3 * sperling_weight(f[keep], direction) / f[keep]) / 1.25
    return float(0.896 * s ** 0.1) if s > 0 else 0.0
