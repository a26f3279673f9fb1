"""Monte Carlo: seeded samples, Welford streaming moments, 1/√N convergence, peak
statistics and the Gaussianity check."""
import numpy as np

from master.uq.mcs import Welford, mcs_points, peak_statistics

MU, VAR = 1.5, 4.5   # h = 1 + 2 x1 + 0.5 x2²: E = 1.5, Var = 4 + 0.5²·2


def model(x):
    return 1.0 + 2.0 * x[..., 0] + 0.5 * x[..., 1] ** 2


def test_points_seeded_and_prefix_stable():
    a = mcs_points(5, 100, seed=11)
    b = mcs_points(5, 1000, seed=11)
    assert a.shape == (100, 5) and np.array_equal(a, b[:100])
    assert not np.array_equal(a, mcs_points(5, 100, seed=12))


def test_welford_single_and_batch_match_numpy():
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 2.0, size=(257, 4, 3))
    w1, w2 = Welford(), Welford()
    for row in x:
        w1.update(row)
    for chunk in np.array_split(x, 7):
        w2.update_batch(chunk)
    for w in (w1, w2):
        assert w.count == 257
        np.testing.assert_allclose(w.mean, x.mean(axis=0), rtol=1e-13)
        np.testing.assert_allclose(w.var, x.var(axis=0, ddof=1), rtol=1e-12)
        np.testing.assert_allclose(w.sem, x.std(axis=0, ddof=1) / np.sqrt(257), rtol=1e-12)


def test_moments_converge_at_one_over_sqrt_n():
    """RMS error of the mean and variance over 400 seeded replications: slope −1/2 in
    log–log, and the mean's RMS error equals σ/√N within the replication scatter."""
    Ns = np.array([64, 256, 1024, 4096])
    reps = 400
    rms_m, rms_v = [], []
    for N in Ns:
        x = np.random.default_rng(int(N)).standard_normal((reps, N, 2))
        h = model(x)
        rms_m.append(np.sqrt(np.mean((h.mean(axis=1) - MU) ** 2)))
        rms_v.append(np.sqrt(np.mean((h.var(axis=1, ddof=1) - VAR) ** 2)))
    sm = np.polyfit(np.log(Ns), np.log(rms_m), 1)[0]
    sv = np.polyfit(np.log(Ns), np.log(rms_v), 1)[0]
    assert abs(sm + 0.5) < 0.06, f"mean error slope {sm:.3f}"
    assert abs(sv + 0.5) < 0.08, f"variance error slope {sv:.3f}"
    ratio = np.array(rms_m) / np.sqrt(VAR / Ns)
    assert np.all(np.abs(ratio - 1) < 4 / np.sqrt(2 * reps)), f"RMS / (σ/√N) = {ratio}"
    # one streamed study: within 4 standard errors, the tolerance shrinking with N
    for N in (500, 8000):
        w = Welford()
        w.update_batch(model(mcs_points(2, N, seed=5)))
        assert abs(w.mean - MU) < 4 * np.sqrt(VAR / N), (N, w.mean)
        assert abs(w.var - VAR) < 4 * np.sqrt((np.mean((model(mcs_points(2, N, 5)) - MU) ** 4) - VAR ** 2) / N)


def test_peak_statistics_and_gaussianity():
    rng = np.random.default_rng(1)
    g = rng.normal(2.0, 0.5, size=(4000, 2))
    s = peak_statistics(g)
    assert np.all(np.abs(s["mean"] - 2.0) < 4 * s["se_mean"]), s["mean"]
    np.testing.assert_allclose(s["se_std"], 0.5 / np.sqrt(2 * 4000), rtol=0.1)
    assert np.all(np.abs(s["skewness"]) < 0.15) and np.all(np.abs(s["excess_kurtosis"]) < 0.3)
    assert np.all(s["shapiro_p"] > 0.01), s["shapiro_p"]
    assert np.all(np.abs(s["outside_3sigma"] - 0.0027) < 0.0025)
    np.testing.assert_allclose(s["quantiles"][2], np.median(g, axis=0))
    e = peak_statistics(rng.exponential(1.0, size=(4000,)))
    assert e["skewness"] > 1.5 and e["shapiro_p"] < 1e-6 and e["outside_3sigma"] > 0.01, e


def test_peak_bootstrap_sees_the_bias_of_the_maximum_over_a_flat_std_history():
    """N crossings of a stationary response (iid N(0, 1) at 200 independent times): the true
    std is 1 at every time, so the peak over time of the estimated std history is biased
    upward (the maximum of 200 estimates with SE 1/√(2N) = 0.071: about +2.7 SE). The
    bootstrap sees a positive bias; the comparisons that avoid the maximum (at the reference's
    peak time, and the window RMS) are unbiased within their own standard errors."""
    from master.uq.mcs import peak_bootstrap
    rng = np.random.default_rng(5)
    n, t = 100, 200
    x = rng.standard_normal((n, t))
    b = peak_bootstrap(x, reference_std=np.ones(t), replicates=200, seed=1)
    se1 = 1 / np.sqrt(2 * (n - 1))
    assert b["peak_std"] > 1 + 1.5 * se1                  # the maximum's bias (about +2.7 SE)
    assert b["peak_std_bias"] > 0 and b["peak_std_corrected"] < b["peak_std"]
    assert abs(b["std_at_ref_peak"] - 1) < 3 * b["std_at_ref_peak_se"]
    assert abs(b["window_rms"] - 1) < 3 * b["window_rms_se"] and b["window_steps"] == t
    # the window RMS pools 200 independent times: its SE is far below one time's
    assert b["window_rms_se"] < 0.2 * se1
    assert abs(b["std_at_ref_peak_se"] / se1 - 1) < 0.3    # bootstrap SE ≈ 1/√(2N), Gaussian
    # one dominant peak of the mean: bootstrap SE of its peak ≈ σ/√N
    y = 5.0 * np.exp(-((np.arange(t) - 100) / 10.0) ** 2) + 0.5 * x
    by = peak_bootstrap(y, replicates=200, seed=2)
    assert abs(by["peak_mean_se"] / (0.5 / np.sqrt(n)) - 1) < 0.3
    assert "window_rms" not in by


def test_control_variate_moments_gain_with_correlation_and_cost_nothing_without():
    """cv_moments with a control g of known mean and variance: y = 2 + 1.5 g + small noise
    (ρ ≈ 0.995) gives mean and variance within 4 SE of the exact (2, 1.5² + 0.15²) with SEs
    a tenth of plain MCS; an independent g leaves the estimates at plain MCS quality."""
    from master.uq.mcs import cv_moments
    rng = np.random.default_rng(7)
    n, t = 400, 3
    g = rng.standard_normal((n, t))                 # exact mean 0, variance 1
    y = 2.0 + 1.5 * g + 0.15 * rng.standard_normal((n, t))
    c = cv_moments(y, g, np.zeros(t), np.ones(t))
    var_true = 1.5 ** 2 + 0.15 ** 2
    assert np.all(np.abs(c["mean"] - 2.0) < 4 * c["mean_se"])
    assert np.all(np.abs(c["var"] - var_true) < 4 * c["var_se"])
    assert np.all(c["mean_se"] < 0.15 * c["mean_se_plain"]) and np.all(c["var_se"] < 0.25 * c["var_se_plain"])
    assert np.all(c["rho"] > 0.99) and np.allclose(c["beta_mean"], 1.5, atol=0.05)
    ind = cv_moments(y, rng.standard_normal((n, t)), np.zeros(t), np.ones(t))
    assert np.all(np.abs(ind["beta_mean"]) < 4 / np.sqrt(n) * 1.5)
    np.testing.assert_allclose(ind["mean_se"], ind["mean_se_plain"], rtol=0.05)
    np.testing.assert_allclose(ind["var_se"], ind["var_se_plain"], rtol=0.05)
    assert np.all(np.abs(ind["var"] - var_true) < 4 * ind["var_se"])
