"""Monte Carlo simulation over the random field's standard normal vector ξ.

* ``mcs_points(dim, n, seed)``: the seeded samples (n, dim); sample i does not depend
  on n (a study can be extended from 1000 to 5000 samples keeping the first 1000).
* ``Welford``: streaming mean and variance of arrays of any shape (time histories),
  one sample or a batch at a time (Chan's pairwise update), in O(shape) memory.
* ``peak_statistics``: from the stored peaks of every sample, mean, standard
  deviation, their standard errors, empirical quantiles and how far the Gaussian
  reading of μ ± 3σ holds (skewness, excess kurtosis, Shapiro–Wilk, the empirical
  probability outside μ ± 3σ against the Gaussian 0.27 %).
* ``running_peaks`` / ``convergence_figure``: the peak over time of the mean and of the
  standard deviation of one history as the samples accumulate (N = 2 … all finished), with
  their standard errors: how an MCS study converges, and against an NPEM reference
  (``ttbi study --status --plot``, the paper report).
* ``peak_bootstrap``: bootstrap standard error and bias of those peaks (the maximum over time
  of a noisy std history is biased upward), and comparisons with a deterministic (NPEM) std
  history that avoid the maximum: at its peak time and as an RMS over its main window.
* ``npem_control_variate``: the error of the NPEM mean and variance histories measured on the
  MCS samples with the NPEM's own surrogate as a control variate (far smaller standard errors
  than comparing the two moment estimates).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from master.errors import TtbiError
from master.uq.npem import design, moments
from master.uq.store import Sample, finished, sample_path

QUANTILES = (0.00135, 0.025, 0.5, 0.975, 0.99865)  # μ ± 3σ and ± 1.96σ of a Gaussian


def mcs_points(dim: int, n: int, seed: int) -> np.ndarray:
    """Standard normal samples (n, dim) from ``numpy.random.default_rng(seed)``; the
    generator fills row by row, so the first k rows are the same for every n ≥ k."""
    if dim < 1 or n < 0:
        raise ValueError(f"mcs_points: dim = {dim}, n = {n}: expected dim >= 1, n >= 0")
    return np.random.default_rng(seed).standard_normal((int(n), int(dim)))


class Welford:
    """Streaming mean and variance (Welford; Chan et al. for batches).

    ``update(x)`` adds one sample of any fixed shape; ``update_batch(xs)`` adds xs
    (k, *shape). ``mean``, ``var`` (ddof = 1), ``std``, ``sem`` (standard error of the
    mean, s/√N) have the sample's shape; ``count`` is N.
    """

    def __init__(self):
        self.count = 0
        self._mean = None
        self._m2 = None

    def update(self, x) -> None:
        x = np.asarray(x, dtype=float)
        if self._mean is None:
            self._mean = np.zeros_like(x)
            self._m2 = np.zeros_like(x)
        self.count += 1
        d = x - self._mean
        self._mean += d / self.count
        self._m2 += d * (x - self._mean)

    def update_batch(self, xs) -> None:
        xs = np.asarray(xs, dtype=float)
        k = len(xs)
        if k == 0:
            return
        mb = xs.mean(axis=0)
        m2b = np.sum((xs - mb) ** 2, axis=0)
        if self._mean is None:
            self.count, self._mean, self._m2 = k, mb, m2b
            return
        n = self.count + k
        d = mb - self._mean
        self._mean = self._mean + d * (k / n)
        self._m2 = self._m2 + m2b + d ** 2 * (self.count * k / n)
        self.count = n

    @property
    def mean(self) -> np.ndarray:
        return self._mean

    @property
    def var(self) -> np.ndarray:
        if self.count < 2:
            return np.full_like(self._mean, np.nan)
        return self._m2 / (self.count - 1)

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(self.var)

    @property
    def sem(self) -> np.ndarray:
        return self.std / np.sqrt(self.count)


def peak_statistics(peaks, quantiles=QUANTILES) -> dict:
    """Statistics of stored peaks (N, ...) over the sample axis 0.

    Returns arrays of the peak's shape: ``mean``, ``std`` (ddof 1), ``se_mean`` = s/√N,
    ``se_std`` = s/2·√((κ − 1)/N) (κ the sample kurtosis; s/√(2N) for a Gaussian),
    ``skewness``, ``excess_kurtosis``, ``shapiro_p`` (Shapiro–Wilk, N ≥ 3, at most the
    first 5000 samples), ``outside_3sigma`` (fraction of samples outside μ ± 3σ;
    Gaussian: 0.0027), and ``quantiles`` (len(q), ...) with ``q``.
    """
    from scipy import stats
    x = np.asarray(peaks, dtype=float)
    n = len(x)
    mean = x.mean(axis=0)
    std = x.std(axis=0, ddof=1) if n > 1 else np.full_like(mean, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        skew = stats.skew(x, axis=0, bias=False) if n > 2 else np.full_like(mean, np.nan)
        exk = stats.kurtosis(x, axis=0, bias=False) if n > 3 else np.full_like(mean, np.nan)
        kurt = np.where(np.isfinite(exk), exk + 3.0, 3.0)
        se_std = 0.5 * std * np.sqrt(np.maximum(kurt - 1.0, 0.0) / n)
        outside = np.mean(np.abs(x - mean) > 3.0 * std, axis=0)
    flat = x.reshape(n, -1)
    shap = np.full(flat.shape[1], np.nan)
    if n >= 3:
        for j in range(flat.shape[1]):
            col = flat[:5000, j]
            if np.ptp(col) > 0:
                shap[j] = stats.shapiro(col).pvalue
    return {"mean": mean, "std": std, "se_mean": std / np.sqrt(n), "se_std": se_std,
            "skewness": np.asarray(skew), "excess_kurtosis": np.asarray(exk),
            "shapiro_p": shap.reshape(mean.shape), "outside_3sigma": outside,
            "q": np.asarray(quantiles), "quantiles": np.quantile(x, quantiles, axis=0)}


def load_histories(folder, requests, n_max: int | None = None) -> dict:
    """Several history components from every finished sample of a stored MCS study, each
    sample file read once (a report needs four to six of them: reading the 1000 samples once
    per quantity took most of its time).

    folder : the study folder (``<out>/mcs``); requests : (quantity, component) pairs, the
    quantity a history name (``mid_z``, ``car_az``…), the component 1-based (span / car / wheel
    number); n_max : at most the first n_max finished samples (sample-index order). Returns
    {(quantity, component): {"x" (N, time) array, "time" (time,) s, "dim" (the component axis
    name), "indices" (N,) sample indices}}. Memory: N × time doubles per request (1000 × 4000 =
    32 MB).
    """
    import json

    folder = Path(folder)
    meta = json.loads((folder / "study.json").read_text())
    if meta["method"] != "mcs":
        raise TtbiError(f"{folder}: running estimates need a Monte Carlo study, not {meta['method']}")
    ok, _ = finished(folder, int(meta["n_points"]))
    idx = sorted(ok)[:n_max] if n_max else sorted(ok)
    if len(idx) < 2:
        raise TtbiError(f"{folder}: {len(idx)} finished samples, need at least 2")
    requests = list(dict.fromkeys((q, int(k)) for q, k in requests))
    rows = _component_rows(folder, idx, requests)
    return {r: {**rows[r], "indices": np.array(idx)} for r in requests}


def load_history(folder, quantity: str, component: int, n_max: int | None = None) -> dict:
    """One component of one history from every finished sample of a stored MCS study:
    :func:`load_histories` with one request, its dict {"x", "time", "dim", "indices"}."""
    return load_histories(folder, [(quantity, component)], n_max)[(quantity, int(component))]


def _component_rows(folder: Path, indices, requests) -> dict:
    """{(quantity, component): {"x" (len(indices), time), "dim", "time" (T,)}} of the stored
    samples, each file read once; clear errors for a missing history or component."""
    rows = {r: [] for r in requests}
    dims, t = {}, None
    for i in indices:
        smp = Sample.from_npz(sample_path(folder, i))
        for quantity, component in requests:
            if quantity not in smp.histories:
                raise TtbiError(f"{folder}: no history {quantity!r} (have {', '.join(sorted(smp.histories))})")
            h = smp.histories[quantity]
            if not 1 <= component <= h.shape[1]:
                raise TtbiError(f"{quantity}: component {component} outside 1..{h.shape[1]}")
            rows[(quantity, component)].append(h[:, component - 1])
            dims[quantity] = smp.dims[quantity]
        t = smp.time
    return {r: {"x": np.array(rows[r]), "dim": dims[r[0]], "time": np.asarray(t)} for r in requests}


def running_peaks(folder, quantity: str = "mid_z", component: int = 3, n_max: int | None = None,
                  history: dict | None = None) -> dict:
    """Peak over time of the running mean and standard deviation of one history of a stored
    MCS study, after each finished sample (in sample-index order; arguments as
    :func:`load_history`; ``history``, one of :func:`load_histories`' values, saves reading the
    samples again).

    Returns {"n" (N,) sample counts 1 … N, "peak_mean" (N,) max_t |mean(t)|, "peak_std" (N,)
    max_t std(t) (ddof 1; nan at n = 1), "se_mean" (N,) std(t*)/√n at the time t* of the
    peak of the mean, "se_std" (N,) std(t*)/2·√((κ − 1)/n) at the time of the peak of the std,
    κ the final samples' kurtosis there (Gaussian: κ = 3, s/√(2n)), "dim", "indices"}. At
    n = N the values equal the study's ``peak_of_mean_<q>`` / ``peak_of_std_<q>``. The SEs are
    those of the moments at one time; the max over time adds an upward bias to the peak of a
    noisy std history (:func:`peak_bootstrap`).
    """
    h = history if history is not None else load_history(folder, quantity, component, n_max)
    x = h["x"]                                 # (N, time)
    x0 = x[0].copy()                           # shift: running sums of small deviations
    d = x - x0
    n = np.arange(1, len(x) + 1, dtype=float)[:, None]
    s1, s2 = np.cumsum(d, axis=0), np.cumsum(d * d, axis=0)
    mean = x0 + s1 / n
    with np.errstate(invalid="ignore", divide="ignore"):
        var = np.maximum(s2 - s1 * s1 / n, 0.0) / (n - 1)
    std = np.sqrt(var)
    jm = np.argmax(np.abs(mean), axis=1)
    js = np.nanargmax(np.where(np.isfinite(std), std, -1.0), axis=1)
    r = np.arange(len(x))
    nn = n[:, 0]
    dev = x[:, js[-1]] - x[:, js[-1]].mean()
    kurt = float(np.mean(dev ** 4) / np.mean(dev ** 2) ** 2) if np.any(dev) else 3.0
    return {"n": nn.astype(int), "peak_mean": np.abs(mean[r, jm]), "peak_std": std[r, js],
            "se_mean": std[r, jm] / np.sqrt(nn),
            "se_std": 0.5 * std[r, js] * np.sqrt(max(kurt - 1.0, 0.0) / nn),
            "dim": h["dim"], "indices": h["indices"]}


def peak_bootstrap(x, reference_std=None, replicates: int = 200, seed: int = 0) -> dict:
    """Bootstrap (resampling the N crossings) of the peak-over-time statistics of one history.

    x : (N, time) samples. The peak over time of an estimated std history is biased upward:
    where the true std(t) is flat (a stationary response: car-body accelerations) the maximum
    picks the largest sampling error, of order 2–3 standard errors. The bootstrap estimates that
    bias as mean(θ*) − θ̂ and the statistic's own standard error, max included (Efron &
    Tibshirani, An Introduction to the Bootstrap, 1993, ch. 6 and 10; bias-corrected θ̂ − bias).

    reference_std : (time,) a deterministic std history (the NPEM's) for two comparisons free of
    that bias: the MCS std at the reference's peak time, and the RMS of the MCS std over the
    window where the reference exceeds half its maximum, with their bootstrap SEs.

    Returns {"peak_mean", "peak_mean_se", "peak_mean_bias", "peak_std", "peak_std_se",
    "peak_std_bias", "peak_std_corrected"} and with a reference {"std_at_ref_peak",
    "std_at_ref_peak_se", "ref_peak_time_index", "window_rms", "window_rms_se", "ref_window_rms",
    "window_steps"}; units those of x.
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    rng = np.random.default_rng(seed)

    def stats(xx):
        m, sd = xx.mean(axis=0), xx.std(axis=0, ddof=1)
        out = [np.max(np.abs(m)), np.max(sd)]
        if reference_std is not None:
            out += [sd[j_ref], np.sqrt(np.mean(sd[win] ** 2))]
        return np.array(out)

    if reference_std is not None:
        ref = np.asarray(reference_std, dtype=float)
        if ref.shape != x.shape[1:]:
            raise ValueError(f"reference_std shape {ref.shape}, samples have {x.shape[1:]}")
        j_ref = int(np.argmax(ref))
        win = ref > 0.5 * ref[j_ref]
    theta = stats(x)
    boot = np.array([stats(x[rng.integers(0, n, n)]) for _ in range(int(replicates))])
    se, bias = boot.std(axis=0, ddof=1), boot.mean(axis=0) - theta
    out = {"peak_mean": theta[0], "peak_mean_se": se[0], "peak_mean_bias": bias[0],
           "peak_std": theta[1], "peak_std_se": se[1], "peak_std_bias": bias[1],
           "peak_std_corrected": theta[1] - bias[1], "replicates": int(replicates), "n": n}
    if reference_std is not None:
        out.update({"std_at_ref_peak": theta[2], "std_at_ref_peak_se": se[2], "ref_peak_time_index": j_ref,
                    "window_rms": theta[3], "window_rms_se": se[3],
                    "ref_window_rms": float(np.sqrt(np.mean(ref[win] ** 2))), "window_steps": int(win.sum())})
    return out


class NpemSurrogate:
    """The univariate NPEM's surrogate of one history component, from a finished NPEM study:
    g(ξ) = h(0) + Σ_k [q_k(ξ_k) − h(0)], q_k the Lagrange interpolant of the runs on the r
    Gauss–Hermite nodes of axis k. The NPEM's mean and variance are exactly those of g (q_k²
    has degree 2r − 2, within the rule's 2r − 1); for the linear design (nodes 0 and δ) g is
    the linear surrogate, mean h(0), variance Σ a_k²: ``mean``, ``var`` (T,); ``time`` (T,) s;
    ``dim`` the component axis name; ``scenario`` the study's recorded scenario.
    ``g(xi)`` evaluates it at samples xi (N, n) → (N, T), a few flops per sample and time.
    """

    def __init__(self, npem_folder, quantity: str, component: int):
        import json

        folder = Path(npem_folder)
        if not (folder / "study.json").is_file():
            raise TtbiError(f"{folder}: no NPEM study there")
        meta = json.loads((folder / "study.json").read_text())
        if meta["method"] != "npem" or meta.get("dimension_reduction") not in ("univariate", "linear"):
            raise TtbiError(f"{folder}: the surrogate is built from a univariate or linear NPEM study, not "
                            f"{meta['method']} / {meta.get('dimension_reduction')!r}")
        d = design(int(meta["dim"]), int(meta["order"]), meta["dimension_reduction"])
        ok, _ = finished(folder, len(d.points))
        if len(ok) < len(d.points):
            raise TtbiError(f"{folder}: {len(d.points) - len(ok)} of {len(d.points)} NPEM runs missing")
        if not np.array_equal(np.load(folder / "points.npy"), d.points):
            raise TtbiError(f"{folder}/points.npy is not the {meta['dimension_reduction']} design of order "
                            f"{meta['order']}")
        rows = _component_rows(folder, range(len(d.points)), [(quantity, component)])[(quantity, component)]
        self.H, self.dim, self.time = rows["x"], rows["dim"], rows["time"]
        self.design = d
        self.mean, self.var = moments(d, self.H)
        self.scenario = meta["scenario"]
        self.folder = folder

    def g(self, xi) -> np.ndarray:
        d = self.design
        xi = np.atleast_2d(np.asarray(xi, dtype=float))
        if xi.shape[1] != d.n:
            raise ValueError(f"surrogate of {d.n} variables evaluated at samples of {xi.shape[1]}")
        L = np.ones(xi.shape + (d.r,))        # Lagrange basis of the r nodes: (N, n, r)
        for a in range(d.r):
            for b in range(d.r):
                if a != b:
                    L[..., a] *= (xi - d.z[b]) / (d.z[a] - d.z[b])
        dH = self.H[d.uni] - self.H[0]        # (n, r, T)
        return self.H[0] + np.einsum("nkr,krt->nt", L, dH, optimize=True)


def cv_moments(y, g, mean_g, var_g, beta="optimal") -> dict:
    """Monte Carlo mean and variance histories of y with the control variate g, whose exact
    mean ``mean_g`` and variance ``var_g`` (T,) are known (an NPEM surrogate, possibly of
    another sweep point): optimal coefficients per time,

        μ̂ = ȳ − β_m (ḡ − E g),          β_m = Cov(y, g) / Var(g)
        σ̂² = s²(y) − β_v (s²(g) − Var g),  β_v = Cov(z, w) / Var(w), z = (y − ȳ)², w = (g − ḡ)²

    so the estimates are never much worse than plain MCS and far better where y and g are
    correlated (variance factor 1 − ρ²; Glasserman 2004, §4.1; the β estimated from the same
    samples adds an O(1/N) bias). ``beta`` = a number fixes both coefficients instead: 1 is
    the difference estimator μ̂ = E g + mean(y − g), σ̂² = Var g + s²(y) − s²(g), unbiased for
    the mean and the better choice with few samples when g is the same response at a nearby
    point (a sweep's control point). y, g : (N, T). Returns (T,) arrays {"mean", "mean_se",
    "var", "var_se", "std", "std_se", "beta_mean", "beta_var", "rho" (correlation of y and g),
    "var_plain" (s²(y)), "var_shift" (σ̂² − Var g before clipping at 0; with β = 1 the
    estimated error of Var g), "mean_se_plain", "var_se_plain" (the plain MCS standard errors,
    for comparison)}.
    """
    y, g = np.asarray(y, dtype=float), np.asarray(g, dtype=float)
    n = len(y)
    yc, gc = y - y.mean(axis=0), g - g.mean(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        vg_s = np.sum(gc * gc, axis=0) / (n - 1)
        cov = np.sum(yc * gc, axis=0) / (n - 1)
        fixed = not (isinstance(beta, str) and beta == "optimal")
        if fixed:
            beta = float(beta)
        bm = np.full_like(cov, beta) if fixed else np.where(vg_s > 0, cov / vg_s, 0.0)
        mean = y.mean(axis=0) - bm * (g.mean(axis=0) - mean_g)
        mean_se = np.std(y - bm * g, axis=0, ddof=1) / np.sqrt(n)
        z, w = yc * yc * n / (n - 1), gc * gc * n / (n - 1)     # means: s²(y), s²(g)
        zc, wc = z - z.mean(axis=0), w - w.mean(axis=0)
        vw = np.sum(wc * wc, axis=0)
        bv = np.full_like(vw, beta) if fixed else np.where(vw > 0, np.sum(zc * wc, axis=0) / vw, 0.0)
        var_raw = z.mean(axis=0) - bv * (w.mean(axis=0) - var_g)
        var = np.maximum(var_raw, 0.0)
        var_se = np.std(z - bv * w, axis=0, ddof=1) / np.sqrt(n)
        std = np.sqrt(var)
        rho = cov / np.sqrt(vg_s * np.sum(yc * yc, axis=0) / (n - 1))
        return {"mean": mean, "mean_se": mean_se, "var": var, "var_se": var_se, "std": std,
                "var_shift": var_raw - var_g, "var_plain": z.mean(axis=0),
                "std_se": np.where(std > 0, var_se / (2 * std), np.nan), "beta_mean": bm, "beta_var": bv,
                "rho": rho, "mean_se_plain": np.std(y, axis=0, ddof=1) / np.sqrt(n),
                "var_se_plain": np.std(z, axis=0, ddof=1) / np.sqrt(n)}


def npem_control_variate(npem_folder, mcs_folder, quantity: str, component: int,
                         history: dict | None = None) -> dict:
    """How far the NPEM moments of one history are from the truth, measured on the Monte Carlo
    samples with the NPEM's own surrogate (:class:`NpemSurrogate`) as a control variate
    (coefficient 1: the difference itself is the target). With r = y − g:

        E[y] − E_NPEM = E[r]                     estimated by mean(r),           SE sd(r)/√N
        Var[y] − Var_NPEM = Var[r] + 2 Cov[g, r]  estimated by s²(y) − s²(g) = mean(u),  SE sd(u)/√N,
        u_n = N/(N − 1) [(r_n − r̄)² + 2 (g_n − ḡ)(r_n − r̄)]

    Where g follows y closely (a nearly additive response), r is small and these differences
    are known far better than the moments themselves (control variates: Glasserman, Monte
    Carlo Methods in Financial Engineering, 2004, §4.1). The corrected histories
    μ_cv = μ_NPEM + mean(r) and σ_cv = √(Var_NPEM + D) are the MCS estimates with that
    variance reduction: their peaks carry little of the upward bias of a noisy std history's
    maximum.

    npem_folder, mcs_folder : the two study folders (same scenario and track field, checked by
    their recorded scenarios); quantity, component : as :func:`load_history`; history : their
    :func:`load_histories` value if already read. Computed by :func:`cv_moments` with β = 1.
    Returns (time arrays (T,), units of the history) {"time", "mean_npem", "std_npem",
    "mean_diff", "mean_diff_se", "var_diff", "var_diff_se", "mean_cv", "std_cv", "std_cv_se",
    "std_mcs" (the plain MCS std s(y)), "corr" (correlation of y and g at the peak time of
    std_cv), "n" (MCS samples), "dim"}.
    """
    import json

    mcs_folder = Path(mcs_folder)
    sur = NpemSurrogate(npem_folder, quantity, component)
    meta_m = json.loads((mcs_folder / "study.json").read_text())
    if meta_m["method"] != "mcs":
        raise TtbiError(f"control variate: {mcs_folder} must hold an MCS study")
    if sur.scenario != meta_m["scenario"] or sur.design.n != meta_m["dim"]:
        raise TtbiError(f"{npem_folder} and {mcs_folder} were run from different scenarios")
    mc = history if history is not None else load_history(mcs_folder, quantity, component)
    y = mc["x"]
    if y.shape[1] != sur.H.shape[1]:
        raise TtbiError(f"{quantity}: NPEM and MCS histories have {sur.H.shape[1]} and {y.shape[1]} times")
    g = sur.g(np.load(mcs_folder / "points.npy")[mc["indices"]])
    c = cv_moments(y, g, sur.mean, sur.var, beta=1.0)
    j = int(np.argmax(c["std"]))
    return {"time": mc["time"], "mean_npem": sur.mean, "std_npem": np.sqrt(np.maximum(sur.var, 0.0)),
            "mean_diff": c["mean"] - sur.mean, "mean_diff_se": c["mean_se"],
            "var_diff": c["var_shift"], "var_diff_se": c["var_se"],
            "mean_cv": c["mean"], "std_cv": c["std"], "std_cv_se": c["std_se"],
            "std_mcs": np.sqrt(c["var_plain"]), "corr": float(c["rho"][j]), "n": len(y), "dim": mc["dim"]}


def convergence_figure(run: dict, path, label: str, scale: float = 1.0, unit: str = "",
                       reference: dict | None = None, targets=(0.005, 0.05)) -> Path:
    """Two panels (peak mean, peak std against N, log N axis) with ± 2 SE bands from
    :func:`running_peaks`; ``reference`` {"name", "peak_mean", "peak_std"} (e.g. the NPEM
    result) is drawn with the relative ``targets`` band around it (issue 8: 0.5 % for the
    mean, 5 % for the std)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = run["n"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, key, se, tgt, what in ((axes[0], "peak_mean", "se_mean", targets[0], "peak of the mean"),
                                   (axes[1], "peak_std", "se_std", targets[1], "peak of the std")):
        v, e = scale * run[key], scale * run[se]
        ax.plot(n, v, lw=1.0, color="C0", label=f"MCS, N = {n[-1]}")
        ax.fill_between(n, v - 2 * e, v + 2 * e, color="C0", alpha=0.2, lw=0, label="± 2 SE")
        if reference is not None:
            ref = scale * reference[key]
            ax.axhline(ref, color="C3", lw=1.0, label=reference.get("name", "reference"))
            ax.axhspan(ref * (1 - tgt), ref * (1 + tgt), color="C3", alpha=0.12, lw=0,
                       label=f"± {100 * tgt:g} %")
        ax.set_xscale("log")
        ax.set_xlabel("samples N")
        ax.set_ylabel(f"{what} {unit}".strip())
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
        ok = np.isfinite(v)
        if ok.sum() > 10:   # the first few samples swing widely: frame the settled part
            tail = v[ok][len(v[ok]) // 10:]
            lo, hi = tail.min(), tail.max()
            if reference is not None:
                lo, hi = min(lo, ref * (1 - 1.5 * tgt)), max(hi, ref * (1 + 1.5 * tgt))
            pad = 0.1 * (hi - lo)
            ax.set_ylim(lo - pad, hi + pad)
    fig.suptitle(f"Monte Carlo convergence: {label}", fontsize=9)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ["mcs_points", "Welford", "peak_statistics", "load_history", "load_histories", "running_peaks", "peak_bootstrap",
           "NpemSurrogate", "cv_moments", "npem_control_variate", "convergence_figure", "QUANTILES"]
