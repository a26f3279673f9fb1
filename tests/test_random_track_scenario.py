"""A random track from scenario keys: seeded, on the documented extent, reported."""
import numpy as np
import pytest

from master.errors import ScenarioError
from master.studies.irregularity_report import irregularity_report
from master.excitation.irregularity import random_track_profile
from master.scenario.load import scenario_from_dict
from master.excitation.spectra import get_spectrum


def _scn(tmp_path, **irr):
    table = {"type": "random", "seed": 7, "dx": 0.25}
    table.update(irr)
    return scenario_from_dict({"bridge": {"n_spans": 2}, "irregularity": table}, tmp_path / "s.toml")


def test_seeded_profile_covers_the_bridge_with_margins(tmp_path):
    scn = _scn(tmp_path)
    a, b = random_track_profile(scn), random_track_profile(scn)
    assert np.array_equal(a.z_left, b.z_left) and np.array_equal(a.y_right, b.y_right)
    assert a.x0 == pytest.approx(-500.0) and a.x[-1] == pytest.approx(65.0 + 500.0)
    # the paper's case: both rails share vertical profile and alignment
    assert np.array_equal(a.z_left, a.z_right) and np.array_equal(a.y_left, a.y_right)
    other = random_track_profile(_scn(tmp_path, seed=8))
    assert not np.array_equal(a.z_left, other.z_left)


def test_profile_variance_matches_the_spectrum_over_the_band(tmp_path):
    """One long record: its variance estimates the band variance of the spectrum; the
    record holds about length/λ_max independent long waves, hence the loose bound."""
    scn = _scn(tmp_path, lambda_max=50.0, margin=5000.0, components=["vertical"])
    p = random_track_profile(scn)
    band = (2 * np.pi / 50.0, 2 * np.pi / scn.irregularity.lambda_min)
    target = get_spectrum("german_low", "vertical").variance(*band)
    assert np.var(p.z_left) == pytest.approx(target, rel=0.1), (np.var(p.z_left), target)
    assert np.all(p.y_left == 0.0)


def test_bad_random_keys_are_all_reported(tmp_path):
    with pytest.raises(ScenarioError) as ei:
        _scn(tmp_path, spectrum="swiss", components=["twist"], lambda_min=5.0, lambda_max=1.0,
             method="magic", dx=3.0)
    text = "\n".join(ei.value.problems)
    for needle in ("spectrum = 'swiss'", "components", "lambda_min", "method", "dx"):
        assert needle in text, text


def test_irregularity_report_writes_plots_and_band_table(tmp_path):
    scn = _scn(tmp_path, components=["vertical"])
    files = irregularity_report(scn, tmp_path / "out", n_samples=20, n_terms=40)
    assert [f.name for f in files] == ["irregularity_sample.png", "irregularity_psd_kle.png",
                                       "kle_band_report.csv"]
    rows = files[-1].read_text().splitlines()
    assert rows[0].startswith("component,band_m") and len(rows) == 7
