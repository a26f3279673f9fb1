"""Spectra (closed forms, units, conventions) and the statistics of generated samples."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from master.excitation.profiles import GridProfile
from master.excitation.random_track import (
    PAPER_BAND, Band, FrequencyGrid, fft_samples, generate_samples, rails_from_components,
    random_profile, series_samples, track_grid, welch_psd,
)
from master.excitation.spectra import (
    CHINA_HSR_PARAMETERS, Spectrum, available_spectra, fra, german, get_spectrum,
)

COMPONENTS = ("vertical", "alignment", "cross_level", "gauge")


# ----------------------------------------------------------------------- closed forms
def test_german_low_is_paper_table2_and_closed_form_variance():
    s = get_spectrum("german_low", "vertical")
    a, wc, wr = 4.032e-7, 0.8246, 0.0206  # paper Table 2
    assert s.psd(0.0) == pytest.approx(a / wr**2)
    expected = math.pi * a * wc / (2 * wr * (wr + wc))  # DESIGN.md §7
    assert s.variance() == pytest.approx(expected, rel=1e-12)
    al = get_spectrum("german_low", "alignment")
    assert al.variance() == pytest.approx(math.pi * 2.119e-7 * wc / (2 * wr * (wr + wc)), rel=1e-12)


@pytest.mark.parametrize("name", available_spectra())
@pytest.mark.parametrize("component", COMPONENTS)
def test_band_variance_closed_form_matches_quadrature(name, component):
    s = get_spectrum(name, component)
    lo, hi = 2 * math.pi / 200, 2 * math.pi / 2
    closed = s.variance(lo, hi)
    numeric = Spectrum.variance(s, lo, hi)  # generic adaptive quadrature
    assert closed > 0
    assert closed == pytest.approx(numeric, rel=1e-8), (name, component, closed, numeric)


def test_german_covariance_closed_form_against_wiener_khinchin():
    for comp in COMPONENTS:
        s = get_spectrum("german_low", comp)
        tau = np.array([0.0, 0.5, 3.0, 20.0, 150.0])
        closed = s.covariance(tau)
        numeric = Spectrum.covariance(s, tau, 0.0, 400.0)
        assert closed[0] == pytest.approx(s.variance(), rel=1e-12)
        err = np.max(np.abs(closed - numeric)) / closed[0]
        assert err < 2e-3, (comp, err)
    # DESIGN.md §7 formula for the vertical profile
    a, wc, wr = 4.032e-7, 0.8246, 0.0206
    t = np.array([0.0, 7.0, 60.0])
    ref = math.pi * a * wc**2 / (2 * (wc**2 - wr**2)) * (np.exp(-wr * t) / wr - np.exp(-wc * t) / wc)
    np.testing.assert_allclose(get_spectrum("german_low", "vertical").covariance(t), ref, rtol=1e-12)


def test_band_limited_covariance_at_zero_lag_is_band_variance():
    for name in ("german_low", "china_hsr", "fra_5"):
        s = get_spectrum(name, "vertical")
        lo, hi = PAPER_BAND.omega_lo, PAPER_BAND.omega_hi
        r0 = s.covariance(np.array([0.0]), lo, hi)[0]
        assert r0 == pytest.approx(s.variance(lo, hi), rel=1e-6), name


def test_german_cross_level_height_is_2b_squared_times_angle():
    h = german("low", "cross_level")
    ang = german("low", "cross_level", cross_level_as="angle")
    w = np.array([0.05, 0.3, 2.0])
    np.testing.assert_allclose(h.psd(w), (2 * 0.75) ** 2 * ang.psd(w), rtol=1e-14)
    # standard form: (Av/b²) Ωc² Ω² / ((Ω²+Ωr²)(Ω²+Ωc²)(Ω²+Ωs²))
    wc, wr, ws = 0.8246, 0.0206, 0.4380
    ref = 4.032e-7 / 0.75**2 * wc**2 * w**2 / ((w**2 + wr**2) * (w**2 + wc**2) * (w**2 + ws**2))
    np.testing.assert_allclose(ang.psd(w), ref, rtol=1e-12)


def test_china_unit_conversion_from_mm2_per_inverse_metre():
    s = get_spectrum("china_hsr", "vertical")
    p = CHINA_HSR_PARAMETERS["vertical"]
    for f, seg in ((0.01, 0), (0.03, 1), (0.1, 2), (0.3, 3)):
        native = p["A"][seg] / f ** p["k"][seg]           # mm²/(1/m)
        assert s.psd(2 * math.pi * f) * 2 * math.pi * 1e6 == pytest.approx(native, rel=1e-12)
    assert s.psd(2 * math.pi * 0.001) == 0.0 and s.psd(2 * math.pi * 0.6) == 0.0
    # variance in f and in Ω agree: ∫ S_f df (mm²) = ∫ S_Ω dΩ (m²) · 1e6
    var_f = quad(s.psd_f, 0.005, 0.5, points=p["breaks"], limit=200)[0]
    assert s.variance() * 1e6 == pytest.approx(var_f, rel=1e-8)


def test_fra_conventions_and_units():
    one = fra(6, "vertical")
    two = fra(6, "vertical", convention="two_sided")
    w = np.array([0.05, 0.5])
    np.testing.assert_allclose(two.psd(w), 2 * one.psd(w))
    # k·Av·Ωc²/(Ω²(Ω²+Ωc²)) with Av = 0.0339 cm²·rad/m → m²: × 1e-4
    ref = 0.25 * 0.0339 * 0.8245**2 / (w**2 * (w**2 + 0.8245**2)) * 1e-4
    np.testing.assert_allclose(one.psd(w), ref, rtol=1e-12)
    assert math.isinf(one.variance(0.0, 1.0))  # S ~ 1/Ω²: only band variances exist
    with pytest.raises(ValueError):
        one.covariance(np.array([0.0]))


def test_registry_rejects_unknown_names():
    with pytest.raises(ValueError):
        get_spectrum("german_medium", "vertical")
    with pytest.raises(ValueError):
        get_spectrum("german_low", "twist")
    with pytest.raises(ValueError):
        get_spectrum("fra_7", "vertical")
    for name in available_spectra():
        assert get_spectrum(name, "vertical").source


# ------------------------------------------------------------------------ samples
def test_fft_and_series_give_the_same_samples():
    s = get_spectrum("german_low", "vertical")
    grid = FrequencyGrid.for_record(Band(2.5, 300.0), 300.0)
    x = track_grid(300.0, 0.2, x0=12.0)
    a = series_samples(s, grid, x, np.random.default_rng(5), 7)
    b = fft_samples(s, grid, x.size, 0.2, np.random.default_rng(5), 7, x0=12.0, chunk=3)
    assert np.max(np.abs(a - b)) < 1e-8 * a.std(), np.max(np.abs(a - b)) / a.std()


def test_mid_point_grid_has_no_zero_frequency():
    g = FrequencyGrid.for_record(PAPER_BAND, 1000.0)
    assert g.omega[0] == pytest.approx(2 * math.pi / 1000 + g.d_omega / 2)
    assert g.omega[-1] == pytest.approx(3.0 - g.d_omega / 2)
    assert g.d_omega <= 2 * math.pi / (8 * 1000.0) + 1e-15


@pytest.mark.parametrize("name,component", [("german_low", "vertical"),
                                            ("german_high", "alignment"),
                                            ("china_hsr", "vertical"),
                                            ("fra_6", "cross_level")])
def test_sample_variance_matches_closed_form_within_2_percent(name, component):
    # 5000 samples of 1000 m at 1 m (Nyquist π > 3 rad/m). The standard error of the sample-averaged mean
    # square is estimated from the spread of the per-sample means and must be < 0.5 %
    # (i.e. the 2 % tolerance is > 4 standard errors).
    s = get_spectrum(name, component)
    band = PAPER_BAND
    x, r = generate_samples(s, np.random.default_rng(11), 5000, length=1000.0, dx=1.0, band=band,
                           oversample=2.0)
    per_sample = (r ** 2).mean(axis=1)
    est = per_sample.mean()
    se = per_sample.std(ddof=1) / math.sqrt(per_sample.size)
    target = s.variance(band.omega_lo, band.omega_hi)
    assert se / target < 0.005, f"standard error {se / target:.4f} too large"
    print(f"{name}/{component}: variance {est:.5e} vs closed form {target:.5e} "
          f"(error {est / target - 1:+.4f}, standard error {se / target:.4f})")
    assert abs(est / target - 1) < 0.02, f"{name}/{component}: {est:.4e} vs {target:.4e}"


def test_welch_psd_matches_target_within_10_percent():
    # 400 samples of the paper's record (1000 m at 0.2 m); Welch with 2048-point
    # (409.6 m) Hann segments, averaged over samples and then over ~log-spaced groups of >= 3 bins.
    # Compared on Ω ∈ [0.05, 2.7] rad/m: the lower margin keeps > 3 Welch bins
    # (ΔΩ = 0.0153 rad/m) above the band edge 2π/1000, the upper one 10 % below 3 rad/m.
    s = get_spectrum("german_low", "vertical")
    _, r = generate_samples(s, np.random.default_rng(3), 400)
    w, p = welch_psd(r, 0.2, nperseg=2048)
    dw = w[1] - w[0]
    edges = [0.05]
    while edges[-1] < 2.7:  # ~log-spaced, at least 3 Welch bins per group
        edges.append(min(2.7, max(edges[-1] * 1.15, edges[-1] + 3 * dw)))
    worst = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        m = (w >= a) & (w < b)
        assert m.sum() >= 2
        ratio = p[m].mean() / s.psd(w[m]).mean()
        worst = max(worst, abs(ratio - 1))
    print(f"worst Welch/target deviation over {len(edges) - 1} groups: {worst:.4f}")
    assert worst < 0.10, f"worst Welch/target deviation {worst:.3f}"


def test_seeded_samples_are_bit_identical():
    s = get_spectrum("german_low", "vertical")
    for method in ("fft", "series"):
        _, a = generate_samples(s, np.random.default_rng(42), 3, length=200.0, method=method)
        _, b = generate_samples(s, np.random.default_rng(42), 3, length=200.0, method=method)
        assert np.array_equal(a, b)
    _, c = generate_samples(s, np.random.default_rng(43), 3, length=200.0)
    assert not np.array_equal(a, c)


def test_rails_convention_and_paper_case():
    n = 5
    zv, ya = np.arange(n) * 1.0, np.arange(n) * 2.0
    c, g = np.full(n, 0.4), np.full(n, 0.2)
    p = rails_from_components(0.0, 0.2, zv, ya, c, g)
    assert isinstance(p, GridProfile)
    np.testing.assert_allclose(p.z_left - p.z_right, c)     # c = z_left − z_right
    np.testing.assert_allclose(p.y_left - p.y_right, g)     # g = y_left − y_right
    np.testing.assert_allclose((p.z_left + p.z_right) / 2, zv)
    np.testing.assert_allclose((p.y_left + p.y_right) / 2, ya)
    spectra = {"vertical": get_spectrum("german_low", "vertical"),
               "alignment": get_spectrum("german_low", "alignment")}
    q = random_profile(spectra, np.random.default_rng(0), length=100.0)
    assert q.n == 501 and q.dx == 0.2
    np.testing.assert_array_equal(q.z_left, q.z_right)       # both rails share zv, ya
    np.testing.assert_array_equal(q.y_left, q.y_right)
    assert q.z_left.std() > 0 and q.y_left.std() > 0


def test_linear_interpolation_at_default_spacing_is_below_1_percent_of_rms():
    # The series is a continuous function of x: evaluate it on the 0.2 m grid and halfway
    # between grid points (worst case for linear interpolation) with the same phases.
    s = get_spectrum("german_low", "vertical")
    grid = FrequencyGrid.for_record(PAPER_BAND, 200.0)
    x = track_grid(200.0, 0.2)
    xm = x[:-1] + 0.1
    on = series_samples(s, grid, x, np.random.default_rng(4), 50)
    mid = series_samples(s, grid, xm, np.random.default_rng(4), 50)
    err = np.sqrt(np.mean((0.5 * (on[:, 1:] + on[:, :-1]) - mid) ** 2)) / on.std()
    print(f"linear interpolation error at mid-points, 0.2 m grid: {err:.2e} of the RMS")
    assert err < 0.01
