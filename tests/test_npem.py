"""NPEM: Gauss–Hermite rules (DESIGN.md §5) and the dimension-reduction moments against
closed-form models."""
import math
from itertools import product

import numpy as np
import pytest

from master.uq.npem import (bivariate_design, design, envelope, gauss_hermite, gauss_hermite_physicists,
                         max_response, moments, univariate_design)


def normal_moment(k):
    return 0.0 if k % 2 else float(math.prod(range(1, k, 2)))


def tensor_moments(h, n, r=8):
    """Mean and variance of h by a full tensor Gauss–Hermite rule (exact for the
    polynomials used here, degree ≤ 15 per variable)."""
    z, p = gauss_hermite(r)
    vals, w = [], []
    for idx in product(range(r), repeat=n):
        vals.append(h(z[list(idx)]))
        w.append(np.prod(p[list(idx)]))
    vals, w = np.array(vals), np.array(w)
    mean = np.tensordot(w, vals, axes=1)
    return mean, np.tensordot(w, (vals - mean) ** 2, axes=1)


def eval_design(d, h):
    return np.array([h(x) for x in d.points])


def test_gauss_hermite_three_points_design_section5():
    z, p = gauss_hermite(3)
    np.testing.assert_allclose(z, [-math.sqrt(3), 0.0, math.sqrt(3)], rtol=0, atol=1e-15)
    np.testing.assert_allclose(p, [1 / 6, 2 / 3, 1 / 6], rtol=0, atol=1e-15)
    assert z[1] == 0.0
    x, w = gauss_hermite_physicists(3)
    # the paper's Table 3 misprints the centre weight as 0.29541
    np.testing.assert_allclose(x, [-1.22474, 0, 1.22474], atol=1e-5)
    np.testing.assert_allclose(w, [0.29541, 1.18164, 0.29541], atol=1e-5)
    np.testing.assert_allclose(math.sqrt(2) * x, z, atol=1e-14)
    np.testing.assert_allclose(w / math.sqrt(math.pi), p, atol=1e-15)


@pytest.mark.parametrize("r", [1, 2, 3, 4, 5, 7])
def test_gauss_hermite_degree_2r_minus_1(r):
    z, p = gauss_hermite(r)
    for k in range(2 * r):
        got = float(np.sum(p * z ** k))
        scale = max(1.0, float(np.sum(p * np.abs(z) ** k)))
        assert abs(got - normal_moment(k)) <= 1e-13 * scale, (r, k, got)
    k = 2 * r   # first degree not integrated: the rule must miss it
    assert abs(float(np.sum(p * z ** k)) - normal_moment(k)) > 1e-3, (r, k)


def test_run_counts():
    assert univariate_design(130, 3).n_runs == 261          # the paper's 130·2 + 1
    assert univariate_design(5, 4).n_runs == 1 + 5 * 4      # even r: centre extra
    assert bivariate_design(4, 3).n_runs == 1 + 4 * 2 + 6 * 4
    d = univariate_design(3, 3)
    assert np.all(d.points[0] == 0) and np.all(d.points[d.uni[:, 1]] == 0)


def test_univariate_exact_for_additive_polynomials():
    """Mean exact for components of degree ≤ 5 (r = 3), variance for degree ≤ 2;
    with r = 5 the variance is exact up to degree 4. Vector-valued (a history)."""
    rng = np.random.default_rng(7)
    n, m = 6, 11
    for r, deg_mean, deg_var in ((3, 5, 2), (5, 9, 4)):
        c = rng.normal(size=(n, deg_mean + 1, m))
        cv = c.copy()
        cv[:, deg_var + 1:] = 0.0
        h_mean = lambda x, c=c: sum(np.polynomial.polynomial.polyval(x[k], c[k]) for k in range(n))
        h_var = lambda x, c=cv: sum(np.polynomial.polynomial.polyval(x[k], c[k]) for k in range(n))
        d = univariate_design(n, r)
        mu, _ = moments(d, eval_design(d, h_mean))
        mu_true = sum(sum(c[k, j] * normal_moment(j) for j in range(deg_mean + 1)) for k in range(n))
        err = np.max(np.abs(mu - mu_true)) / np.max(np.abs(mu_true))
        assert err < 1e-13, f"r={r}: mean rel. error {err:.2e}"
        mu2, var = moments(d, eval_design(d, h_var))
        var_true = 0.0
        for k in range(n):   # Var of a univariate polynomial from the normal moments
            e1 = sum(cv[k, j] * normal_moment(j) for j in range(deg_var + 1))
            e2 = sum(cv[k, i] * cv[k, j] * normal_moment(i + j)
                     for i in range(deg_var + 1) for j in range(deg_var + 1))
            var_true = var_true + e2 - e1 ** 2
        err = np.max(np.abs(var - var_true)) / np.max(np.abs(var_true))
        assert err < 1e-12, f"r={r}: variance rel. error {err:.2e}"
    # a component of degree 3 is beyond r = 3 for the variance (degree 6): not exact
    d = univariate_design(1, 3)
    _, v = moments(d, eval_design(d, lambda x: x[0] ** 3))
    assert abs(v - 15.0) > 1.0, v


def test_bivariate_recovers_pairwise_interaction():
    a, b = np.array([0.7, -1.2, 0.4, 2.0]), 1.5
    h = lambda x: float(a @ x + b * x[0] * x[1])
    var_true = float(a @ a) + b ** 2
    du, db = univariate_design(4), bivariate_design(4)
    mu_u, var_u = moments(du, eval_design(du, h))
    mu_b, var_b = moments(db, eval_design(db, h))
    assert abs(var_u - a @ a) < 1e-12, f"univariate {var_u}: misses b² exactly"
    assert abs(var_b - var_true) < 1e-12, f"bivariate {var_b} vs {var_true}"
    assert abs(mu_u) < 1e-14 and abs(mu_b) < 1e-14


def test_bivariate_exact_for_pairwise_polynomials():
    rng = np.random.default_rng(3)
    c = rng.normal(size=8)
    h = lambda x: np.array([c[0] * x[0] + c[1] * x[1] ** 2 + c[2] * x[0] * x[1] + c[3] * x[1] ** 2 * x[2]
                            + c[4] * x[2] * x[3] ** 2 + c[5] * x[3] ** 2 + c[6] + c[7] * x[0] ** 2 * x[3],
                            x[0] * x[2]])
    d = bivariate_design(4, 3)
    mu, var = moments(d, eval_design(d, h))
    mu_t, var_t = tensor_moments(h, 4)
    np.testing.assert_allclose(mu, mu_t, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(var, var_t, rtol=1e-12, atol=1e-12)
    # and the callable form gives the same numbers
    vals = eval_design(d, h)
    mu2, var2 = moments(d, lambda i: vals[i])
    assert np.array_equal(mu, mu2) and np.array_equal(var, var2)


def test_paper_variance_form_differs_for_mean_shifts():
    """Eq. 32 with "^2" is the surrogate variance minus Σ_{k≠j} e_k e_j."""
    d = univariate_design(2)
    vals = eval_design(d, lambda x: x[0] ** 2 + x[1] ** 2)
    _, v_sur = moments(d, vals)
    _, v_pap = moments(d, vals, variance="paper")
    assert abs(v_sur - 4.0) < 1e-12 and abs(v_pap - 2.0) < 1e-12, (v_sur, v_pap)
    lin = eval_design(d, lambda x: 3 * x[0] - x[1])
    assert abs(moments(d, lin, variance="paper")[1] - 10.0) < 1e-12


def test_envelope_and_max_response():
    mean = np.array([0.0, -1.0, 0.5])
    std = np.array([0.1, 0.2, 0.0])
    lo, hi = envelope(mean, std)
    np.testing.assert_allclose(lo, [-0.3, -1.6, 0.5])
    np.testing.assert_allclose(hi, [0.3, -0.4, 0.5])
    assert max_response(mean, std) == pytest.approx(1.6)
    assert max_response(2.0, 0.5, axis=None) == pytest.approx(3.5)
    with pytest.raises(ValueError):
        design(3, 3, "trivariate")


def test_linear_design_is_exact_for_linear_responses_and_first_order_otherwise():
    """The n + 1-run linear design: mean h(0) and variance Σ a_k² of the secant slopes over one
    standard deviation — exact for h linear in ξ; for h = ξ² + ξ it is first order (secant
    slope 2 at δ = 1: variance 4 instead of 3, mean 0 instead of 1)."""
    from master.uq.npem import linear_design
    d = linear_design(4)
    assert d.points.shape == (5, 4) and np.array_equal(d.points[1:], np.eye(4))
    a = np.array([0.5, -2.0, 0.0, 3.0])
    lin = 1.0 + d.points @ a
    mean, var = moments(d, lin)
    assert mean == pytest.approx(1.0, abs=1e-15) and var == pytest.approx(np.sum(a ** 2), rel=1e-14)
    h = d.points[:, 0] ** 2 + d.points[:, 0]
    mean, var = moments(d, h)
    assert mean == 0.0 and var == pytest.approx(4.0, rel=1e-14)
    with pytest.raises(ValueError, match="expected 'univariate', 'bivariate' or 'linear'"):
        design(3, 3, "cubic")
