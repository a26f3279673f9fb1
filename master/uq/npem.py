"""New point estimate method (NPEM): dimension-reduction integration with Gauss–Hermite
points, for a response h(ξ) of independent standard normal variables ξ (n,).

Paper §2.9 with the corrections of DESIGN.md §5:

* Gauss–Hermite rules in probabilists' form: nodes z and probability weights p with
  Σ p f(z) = E[f(Z)], Z ~ N(0, 1), exact for polynomials of degree ≤ 2r − 1. For r = 3:
  z = 0, ±√3, p = 2/3, 1/6, 1/6 (the paper's Table 3 misprints the centre weight; its
  physicists' nodes x map by z = √2·x, p = w/√π).
* Univariate dimension reduction (default; 2n + 1 runs for r = 3, the centre shared):
  h(ξ) ≈ ĥ₁(ξ) = Σ_k h(ξ_k e_k) − (n − 1)·h(0), so
  μ = Σ_k E[h_k] − (n − 1)·h(0) and σ² = Var ĥ₁ = Σ_k Var[h_k]
  (h_k(z) = h(z e_k): only variable k random, the others at their mean 0).
* Bivariate (the paper's Eq. 31, with 1 + n(r−1) + n(n−1)/2·(r−1)² runs):
  ĥ₂ = Σ_{l<m} h_lm − (n − 2) Σ_k h_k + (n − 1)(n − 2)/2 · h(0); the mean is Eq. 31, the
  variance that of ĥ₂, computed exactly on the tensor rule through its ANOVA terms
  (first-order and pairwise, each integrated with the double sum p_i·p_j, DESIGN.md §5 on
  Eq. 34).

* Linear (one at a time, n + 1 runs): h(0) and h(δ e_k), δ = 1 (one standard deviation);
  the surrogate h(0) + Σ_k a_k ξ_k with secant slopes a_k = (h(δ e_k) − h(0))/δ has mean h(0)
  and variance Σ_k a_k² (a first-order second-moment estimate). Half the runs of r = 3 and
  exact for responses linear in ξ; chiefly the cheap control variate of the sweeps' ``cv``
  statistic (``master.studies.sweep``), whose Monte Carlo estimate needs only a well-correlated g.

The variance is that of the surrogate ĥ: exact (to round-off) whenever h itself is
additive (univariate) or has at most pairwise interactions (bivariate) and the squared
components are within the rule's degree (r = 3: components of degree ≤ 2 for the
variance, ≤ 5 for the mean). ``variance="paper"`` gives instead the paper's Eq. 32–33
form with "^2", Σ_k E[(h_k − μ)²] − (n − 1)(h(0) − μ)², which equals the surrogate
variance minus Σ_{k≠j} e_k e_j (e_k = E[h_k] − h(0)): it differs as soon as the
components have nonzero mean shifts (e.g. h = ξ₁² + ξ₂²: 2 instead of 4).

Results are arrays of any shape (a time history (m,), (m, spans), a peak (spans,), …):
``moments`` takes the responses at the design's points as an array (N, ...) or as a
function i → array, so a study can stream them from disk.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Callable

import numpy as np

ENVELOPE_K = 3.0  # the paper's [μ − 3σ, μ + 3σ] (§3)


def gauss_hermite(r: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Probabilists' Gauss–Hermite rule with r points: nodes z (r,) ascending and
    probability weights p (r,) summing to 1; Σ p·f(z) = E[f(Z)] for Z ~ N(0, 1) exactly
    for polynomials f of degree ≤ 2r − 1. A centre node is exactly 0 (odd r)."""
    if int(r) != r or r < 1:
        raise ValueError(f"Gauss-Hermite order r = {r!r}: expected an integer >= 1")
    z, w = np.polynomial.hermite_e.hermegauss(int(r))
    p = w / np.sqrt(2.0 * np.pi)
    z = 0.5 * (z - z[::-1])          # exact symmetry (and an exact 0 for odd r)
    p = 0.5 * (p + p[::-1])
    return z, p / p.sum()


def gauss_hermite_physicists(r: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """The paper's Table 3 form: nodes x and weights w of ∫ e^(−x²) f(x) dx (Σ w = √π);
    z = √2·x, p = w/√π give ``gauss_hermite``."""
    return np.polynomial.hermite.hermgauss(int(r))


@dataclass(frozen=True)
class Design:
    """The NPEM sample points and how the combination reads them.

    ``points`` (N, n): the ξ of every run; row 0 is the centre ξ = 0. ``uni`` (n, r):
    the row of h(z_i e_k) (the centre row where z_i = 0). ``pairs`` (bivariate only):
    {(l, m): (r, r) rows of h(z_i e_l + z_j e_m)}, l < m. ``z``, ``p``: the rule.
    """
    kind: str
    n: int
    r: int
    z: np.ndarray
    p: np.ndarray
    points: np.ndarray
    uni: np.ndarray
    pairs: dict

    @property
    def n_runs(self) -> int:
        return len(self.points)


def univariate_design(n: int, r: int = 3) -> Design:
    """1 + n·(r − 1) points for odd r (the centre node shared by all variables), 1 + n·r
    for even r (the centre ξ = 0 is still needed for h(0))."""
    return _design(n, r, bivariate=False)


def bivariate_design(n: int, r: int = 3) -> Design:
    """The univariate points plus, for every pair l < m, the tensor nodes with both
    z_i, z_j ≠ 0: 1 + n(r−1) + n(n−1)/2·(r−1)² points for odd r."""
    return _design(n, r, bivariate=True)


LINEAR_STEP = 1.0   # δ of the linear design: the secant over one standard deviation


def linear_design(n: int) -> Design:
    """1 + n points: the centre and δ e_k (``LINEAR_STEP``). ``uni`` (n, 2) holds the rows of
    the nodes z = (0, δ) on each axis, so the Lagrange surrogate through them is the linear one;
    ``p`` is not a quadrature rule here (``moments`` special-cases the kind)."""
    if int(n) != n or n < 1:
        raise ValueError(f"number of variables n = {n!r}: expected an integer >= 1")
    pts = np.vstack([np.zeros(n), LINEAR_STEP * np.eye(n)])
    uni = np.stack([np.zeros(n, dtype=np.int64), np.arange(1, n + 1)], axis=1)
    return Design("linear", int(n), 2, np.array([0.0, LINEAR_STEP]), np.array([np.nan, np.nan]),
                  pts, uni, {})


def design(n: int, r: int = 3, kind: str = "univariate") -> Design:
    if kind not in ("univariate", "bivariate", "linear"):
        raise ValueError(f"dimension reduction {kind!r}: expected 'univariate', 'bivariate' or 'linear'")
    if kind == "linear":
        return linear_design(n)
    return _design(n, r, bivariate=kind == "bivariate")


def _design(n: int, r: int, bivariate: bool) -> Design:
    if int(n) != n or n < 1:
        raise ValueError(f"number of variables n = {n!r}: expected an integer >= 1")
    z, p = gauss_hermite(r)
    nz = [i for i in range(r) if z[i] != 0.0]
    rows = [np.zeros(n)]
    uni = np.zeros((n, r), dtype=np.int64)
    for k in range(n):
        for i in nz:
            x = np.zeros(n)
            x[k] = z[i]
            uni[k, i] = len(rows)
            rows.append(x)
    pairs = {}
    if bivariate:
        for l, m in combinations(range(n), 2):
            g = np.zeros((r, r), dtype=np.int64)
            for i in range(r):
                for j in range(r):
                    if z[i] == 0.0:
                        g[i, j] = uni[m, j]
                    elif z[j] == 0.0:
                        g[i, j] = uni[l, i]
                    else:
                        x = np.zeros(n)
                        x[l], x[m] = z[i], z[j]
                        g[i, j] = len(rows)
                        rows.append(x)
            pairs[(l, m)] = g
    return Design("bivariate" if bivariate else "univariate", int(n), int(r), z, p,
                  np.array(rows), uni, pairs)


def _getter(values) -> Callable[[int], np.ndarray]:
    if callable(values):
        return lambda i: np.asarray(values(i), dtype=float)
    arr = np.asarray(values, dtype=float)
    return lambda i: arr[i]


def moments(d: Design, values, variance: str = "surrogate") -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance of the response from its values at ``d.points``.

    ``values``: array (N, ...) or a function i → array (...) (the row of ``d.points``).
    Returns (mean, var), each of the response's shape. ``variance``: ``"surrogate"``
    (the variance of the dimension-reduction surrogate; exact for additive resp.
    pairwise models) or ``"paper"`` (Eq. 32–33 corrected to "^2"; univariate only).
    """
    if variance not in ("surrogate", "paper"):
        raise ValueError(f"variance = {variance!r}: expected 'surrogate' or 'paper'")
    get = _getter(values)
    p, n = d.p, d.n
    hc = get(0)
    if d.kind == "linear":   # mean h(0), variance Σ a_k² of the secant slopes (streamed)
        var = np.zeros_like(hc, dtype=float)
        for k in range(n):
            var += ((get(int(d.uni[k, 1])) - hc) / d.z[1]) ** 2
        return np.array(hc, dtype=float), var
    if d.kind == "univariate" and variance == "surrogate":
        # streamed over the dimensions: one dimension's r responses in memory at a time
        # (the 261-run paper study held all of them: 1.9 GB for the combine step)
        pk = p.reshape((d.r,) + (1,) * hc.ndim)
        mean = np.zeros_like(hc, dtype=float)
        var = np.zeros_like(hc, dtype=float)
        for k in range(n):
            Hk = np.stack([get(int(d.uni[k, i])) for i in range(d.r)])
            Ek = np.sum(pk * Hk, axis=0)
            mean += Ek
            var += np.sum(pk * (Hk - Ek) ** 2, axis=0)
        mean -= (n - 1) * hc
        return mean, var
    # univariate components on the nodes: H[k] (r, ...)
    H = np.stack([np.stack([get(int(d.uni[k, i])) for i in range(d.r)]) for k in range(n)])
    pk = p.reshape((1, d.r) + (1,) * hc.ndim)
    Ek = np.sum(pk * H, axis=1)                                     # (n, ...)
    if d.kind == "univariate":
        mean = Ek.sum(axis=0) - (n - 1) * hc
        if variance == "paper":
            var = np.sum(pk * (H - mean) ** 2, axis=(0, 1)) - (n - 1) * (hc - mean) ** 2
        else:
            var = np.sum(pk * (H - Ek[:, None]) ** 2, axis=(0, 1))
        return mean, var
    if variance == "paper":
        raise ValueError("variance='paper' is defined for the univariate reduction only")
    # Bivariate: ĥ₂ = h_c + Σ_k f_k + Σ_{l<m} f_lm (cut-HDMR terms), f_k = h_k − h_c,
    # f_lm = h_lm − h_l − h_m + h_c. Its ANOVA (orthogonal) terms follow from conditional
    # expectations on the tensor rule: A_k = f_k − E f_k + Σ_m (E[f_km | x_k] − E f_km),
    # A_lm = f_lm − E[f_lm | x_l] − E[f_lm | x_m] + E f_lm; Var ĥ₂ = Σ E A_k² + Σ E A_lm².
    F = H - hc                                                       # f_k on the nodes
    mean = hc + np.sum(Ek - hc, axis=0)
    cond = np.zeros_like(F)                                          # Σ_m E[f_km | x_k = z_i]
    var = np.zeros_like(hc)
    pp = np.multiply.outer(p, p).reshape((d.r, d.r) + (1,) * hc.ndim)
    for (l, m), g in d.pairs.items():
        G = np.stack([np.stack([get(int(g[i, j])) for j in range(d.r)]) for i in range(d.r)])
        f = G - H[l][:, None] - H[m][None, :] + hc                    # (r, r, ...)
        cl = np.sum(p.reshape((1, d.r) + (1,) * hc.ndim) * f, axis=1)  # E[f | x_l]  (r, ...)
        cm = np.sum(p.reshape((d.r,) + (1,) * (hc.ndim + 1)) * f, axis=0)  # E[f | x_m]
        e = np.sum(pk[0] * cl, axis=0)                                  # E f_lm
        mean = mean + e
        cond[l] += cl - e
        cond[m] += cm - e
        var = var + np.sum(pp * (f - cl[:, None] - cm[None, :] + e) ** 2, axis=(0, 1))
    A = F - (Ek - hc)[:, None] + cond
    var = var + np.sum(pk * A ** 2, axis=(0, 1))
    return mean, var


def envelope(mean, std, k: float = ENVELOPE_K) -> tuple[np.ndarray, np.ndarray]:
    """The paper's response band [μ − kσ, μ + kσ] (k = 3), elementwise."""
    mean, std = np.asarray(mean), np.asarray(std)
    return mean - k * std, mean + k * std


def max_response(mean, std, axis=0, k: float = ENVELOPE_K) -> np.ndarray:
    """The paper's "maximum value of system response" (§3): the largest |·| of the
    envelope μ ± kσ, over ``axis`` (time for a history); ``axis=None``: elementwise
    (a peak value per span or car)."""
    lo, hi = envelope(mean, std, k)
    a = np.maximum(np.abs(lo), np.abs(hi))
    return a if axis is None else np.max(a, axis=axis)


__all__ = ["gauss_hermite", "gauss_hermite_physicists", "Design", "design", "univariate_design",
           "bivariate_design", "moments", "envelope", "max_response", "ENVELOPE_K"]
