"""Karhunen–Loève expansion: normalisation, paper's Fig. 7 check, analytic vs sample
covariance, captured variance, short-wave extension, composite profile."""
import math

import numpy as np
import pytest
import scipy.linalg as sla

from master.excitation.kle import (
    _centrosymmetric_eigh, _leading_eigh, band_report, composite, irregularity_field,
    kle_from_samples, kle_from_spectrum,
)
from master.excitation.profiles import GridProfile
from master.excitation.random_track import PAPER_BAND, Band, generate_samples
from master.excitation.spectra import get_spectrum

GERMAN_V = get_spectrum("german_low", "vertical")
GERMAN_A = get_spectrum("german_low", "alignment")


@pytest.mark.parametrize("n", [40, 41])
def test_centrosymmetric_split_equals_full_eigh(n):
    t = sla.toeplitz(np.exp(-np.arange(n) / 7.0) * np.cos(np.arange(n) / 3.0))
    w1, v1 = _centrosymmetric_eigh(t, 12)
    w2, v2 = _leading_eigh(t, 12)
    np.testing.assert_allclose(w1, w2, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(np.abs(v1.T @ v2), np.eye(12), atol=1e-10)


def test_eigenvectors_normalised_for_dx_and_reconstruct_covariance():
    k = kle_from_spectrum(GERMAN_V, length=100.0, dx=0.5, band=Band(2.5, 100.0), n_terms=60)
    gram = k.eigenvectors.T @ k.eigenvectors * k.dx          # Σ φ_i φ_j Δx = δ_ij
    np.testing.assert_allclose(gram, np.eye(60), atol=1e-10)
    assert np.all(np.diff(k.eigenvalues) <= 0)
    # projection (Eq. 24) inverts the expansion (Eq. 28)
    xi = np.random.default_rng(1).standard_normal(60)
    np.testing.assert_allclose(k.project(k.field(xi)), xi, atol=1e-9)
    # all terms: Σ λ φ φᵀ = Γ
    full = kle_from_spectrum(GERMAN_V, length=20.0, dx=0.5, band=Band(2.5, 100.0), n_terms=41)
    lags = 0.5 * np.arange(41)
    gamma = sla.toeplitz(GERMAN_V.covariance(lags, 2 * math.pi / 100, 2 * math.pi / 2.5))
    rec = (full.eigenvectors * full.eigenvalues) @ full.eigenvectors.T
    np.testing.assert_allclose(rec, gamma, atol=1e-12 * gamma[0, 0] * 41)
    assert full.captured_fraction() == pytest.approx(1.0, rel=1e-10)


def test_terms_by_variance_fraction():
    k = kle_from_spectrum(GERMAN_V, length=200.0, dx=0.5, band=Band(2.5, 200.0),
                          variance_fraction=0.95)
    assert k.captured_fraction() >= 0.95
    assert k.captured_fraction(k.n_terms - 1) < 0.95
    t = k.truncated(n_terms=5)
    assert t.n_terms == 5 and t.captured_fraction() == pytest.approx(k.captured_fraction(5))
    with pytest.raises(ValueError):
        kle_from_spectrum(GERMAN_V, length=50.0, n_terms=3, variance_fraction=0.9)


def test_analytic_and_sample_covariance_eigenvalues_agree_within_5_percent():
    # 10 000 series samples of a 200 m record at 0.4 m (501 points); the relative
    # standard error of a sample-covariance eigenvalue is about √(2/M) = 1.4 %, so 5 %
    # is 3.5 standard errors for each of the 8 leading terms.
    band, length, dx = Band(2 * math.pi / 3, 200.0), 200.0, 0.4
    _, r = generate_samples(GERMAN_V, np.random.default_rng(7), 10_000, length=length,
                            dx=dx, band=band)
    ks = kle_from_samples(r, dx, n_terms=8)
    ka = kle_from_spectrum(GERMAN_V, length=length, dx=dx, band=band, n_terms=8)
    rel = ks.eigenvalues / ka.eigenvalues - 1
    print("sample/analytic eigenvalue ratio − 1, leading 8:", np.array2string(rel, precision=4))
    assert np.max(np.abs(rel)) < 0.05, rel
    # the eigenvectors agree too (|cos| of the angle between them)
    cos = np.abs(np.sum(ks.eigenvectors * ka.eigenvectors, axis=0) * dx)
    assert np.all(cos[:4] > 0.95), cos


def _fig7_check(n_samples, length, dx, n_terms, seed):
    """Paper's Fig. 7: KLE built from series samples, new KLE samples vs the series."""
    rng = np.random.default_rng(seed)
    _, series = generate_samples(GERMAN_V, rng, n_samples, length=length, dx=dx,
                                 method="series" if n_samples * length / dx < 3e6 else "fft")
    kle = kle_from_samples(series, dx, n_terms=n_terms)
    new = kle.sample(rng, n_samples)
    m = n_samples
    se_mean = np.sqrt(series.var(axis=0) / m + new.var(axis=0) / m)
    z_mean = np.abs(new.mean(axis=0) - series.mean(axis=0)) / se_mean
    v_ser, v_kle = series.var(axis=0, ddof=1), new.var(axis=0, ddof=1)
    ratio = v_kle / v_ser
    # standard error of the track-averaged variance ratio from the spread of samples
    per_ser = (series - series.mean(0)) ** 2
    per_kle = (new - new.mean(0)) ** 2
    se_avg = math.sqrt(per_ser.mean(1).var(ddof=1) / m + per_kle.mean(1).var(ddof=1) / m) \
        / per_ser.mean()
    return kle, z_mean, ratio, se_avg


def test_fig7_reduced_kle_samples_match_series_samples():
    # 500 samples of 1000 points (200 m at 0.2 m), 130 terms.
    kle, z_mean, ratio, se_avg = _fig7_check(500, 199.8, 0.2, 130, seed=17)
    assert kle.captured_fraction() > 0.999
    print(f"reduced Fig. 7: max |Δmean|/SE {z_mean.max():.2f}; variance ratio along track "
          f"{ratio.min():.3f}..{ratio.max():.3f}, averaged {ratio.mean():.4f} ± {se_avg:.4f}")
    assert z_mean.max() < 5.0                      # pointwise, 1000 correlated points
    assert abs(ratio.mean() - 1) < 4 * se_avg + (1 - kle.captured_fraction())
    # pointwise: each variance has relative SE √(2/500) ≈ 6 %; ratio SE ≈ 9 %
    assert np.all(np.abs(ratio - 1) < 5 * math.sqrt(4 / 500))


@pytest.mark.slow
def test_fig7_full_size_5000_by_5000():
    kle, z_mean, ratio, se_avg = _fig7_check(5000, 999.8, 0.2, 130, seed=18)
    print(f"full Fig. 7: captured {kle.captured_fraction():.4f}; max |Δmean|/SE "
          f"{z_mean.max():.2f}; variance ratio {ratio.min():.3f}..{ratio.max():.3f}, "
          f"averaged {ratio.mean():.4f} ± {se_avg:.4f}")
    assert z_mean.max() < 5.0
    assert abs(ratio.mean() - 1) < 4 * se_avg + (1 - kle.captured_fraction())
    assert np.all(np.abs(ratio - 1) < 5 * math.sqrt(4 / 5000) + (1 - kle.captured_fraction()))


def test_130_terms_of_1000_m_capture_about_98_5_percent():
    # the paper's band Ω ∈ (0, 3] rad/m (Eq. 18), 1000 m at 0.2 m (5001 points)
    k0 = kle_from_spectrum(GERMAN_V, band=(0.0, 3.0), n_terms=130)
    f0 = k0.captured_fraction()
    print(f"130 terms, 1000 m at 0.2 m, Ω ∈ (0, 3]: captured {f0:.4f}")
    assert f0 == pytest.approx(0.985, abs=0.003)
    rep = band_report(k0, [(2.0, 10.0), (10.0, 15.0), (20.0, 50.0), (50.0, 100.0)],
                      GERMAN_V, (0.0, 3.0))
    for r in rep:
        print(f"  λ {r['lam_lo']:5.1f}–{r['lam_hi']:5.1f} m: captured {r['fraction']:.3f}")
    assert rep[0]["fraction"] < 0.01 and rep[1]["fraction"] < 0.05   # DESIGN.md §5
    assert all(abs(r["fraction"] - 1) < 0.05 for r in rep[2:])


@pytest.mark.slow
def test_130_terms_default_band():
    # our default band λ ∈ [2π/3, 1000] m: the waves longer than the record are left out
    k1 = kle_from_spectrum(GERMAN_V, band=PAPER_BAND, n_terms=130)
    f1 = k1.captured_fraction()
    print(f"130 terms, 1000 m at 0.2 m, λ ∈ [2.09, 1000] m: captured {f1:.4f}")
    assert 0.975 < f1 < 0.99


def test_short_wave_extension_keeps_the_short_waves():
    spectra = {"vertical": GERMAN_V, "alignment": GERMAN_A}
    length, band = 200.0, PAPER_BAND
    band = Band(band.lam_min, 200.0)
    f = irregularity_field(spectra, length=length, band=band, n_terms=30, lam_split=15.0)
    nk = f.n_kle
    assert nk == 60 and f.dim > nk
    assert [s[1] for s in f.layout] == ["kle", "kle", "short", "short"]   # KLE ξ first
    # variance budget: long KLE + short series ≈ full band
    for name, sp in spectra.items():
        long_var = f.kle[name].eigenvalues.sum() / f.kle[name].length
        short_var = f.short[name].variance
        full = sp.variance(band.omega_lo, band.omega_hi)
        assert short_var == pytest.approx(sp.variance(2 * math.pi / 15,
                                                       band.omega_hi), rel=1e-3)
        assert (long_var + short_var) / full > 0.97
    # ensemble check of the short part: sample variance of many ξ
    xi = np.random.default_rng(0).standard_normal((400, f.dim))
    comps = f.components(xi)
    short_only = f.short["vertical"].field(xi[:, f.layout[2][2]])
    est = (short_only ** 2).mean()
    assert est == pytest.approx(f.short["vertical"].variance, rel=0.05)
    assert comps["vertical"].shape == (400, 1001)
    p = f.irregularity(xi[0])
    assert isinstance(p, GridProfile) and p.n == 1001
    np.testing.assert_allclose(p.z_left, comps["vertical"][0])
    np.testing.assert_allclose(p.y_right, comps["alignment"][0])
    # without the split: only KLE variables
    g = irregularity_field({"vertical": GERMAN_V}, length=length, band=band, n_terms=30)
    assert g.dim == 30 and g.n_kle == 30


def test_seeded_kle_and_field_are_bit_identical():
    def run(seed):
        rng = np.random.default_rng(seed)
        _, r = generate_samples(GERMAN_V, rng, 200, length=100.0, dx=0.5)
        k = kle_from_samples(r, 0.5, n_terms=20)
        return k.eigenvalues, k.sample(rng, 3)

    a, b = run(9), run(9)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    f = irregularity_field({"vertical": GERMAN_V}, length=100.0, band=Band(2.5, 100.0),
                           n_terms=10, lam_split=10.0)
    xi = np.random.default_rng(2).standard_normal(f.dim)
    assert np.array_equal(f.irregularity(xi).z_left, f.irregularity(xi.copy()).z_left)


def test_composite_adds_creep_and_seismic_to_both_rails():
    n = 11
    base = GridProfile(0.0, 0.2, np.zeros(n), np.ones(n), np.zeros(n), 2 * np.ones(n))
    creep = np.linspace(0, 1e-3, n)
    seis = np.vstack([np.full(n, 1e-3), np.full(n, 2e-3)])
    c = composite(base, creep_z=creep, seismic_y=seis)
    np.testing.assert_allclose(c.z_left, 1 + creep)
    np.testing.assert_allclose(c.z_right, 2 + creep)
    np.testing.assert_allclose(c.y_left, 1e-3)
    np.testing.assert_allclose(c.y_right, 2e-3)
    assert np.array_equal(composite(base).z_left, base.z_left)
    with pytest.raises(ValueError):
        composite(base, creep_z=np.zeros(n + 1))
