"""The scenario side of the nonlinear seismic residual (issue 20): the default model, the keys
that reach the analysis (wave_speed, pier_hysteresis, seismic_params_file, n_motions) and the
median member of an ensemble. The analysis itself is replaced by a stand-in whose residual is
known per motion (the real one is tested in test_seismic_nonlinear.py / test_seismic_3d.py)."""
from __future__ import annotations

import numpy as np
import pytest

import master.excitation.residual as residual
from master.errors import ScenarioError
from master.excitation.track_deformation import rail_deformation_for
from master.scenario.load import scenario_from_dict
from master.scenario.resolve import seismic_params_of


def _scn(tmp_path, **deformation):
    return scenario_from_dict({"bridge": {"n_spans": 2, "track": "slab", "bridge_start": 200.2},
                               "deformation": {"pga_g": 0.2} | deformation}, tmp_path / "s.toml")


@pytest.fixture
def stand_in(monkeypatch):
    """nodal_residual replaced: the residual of a motion is a uniform rail offset equal to its
    first nonzero acceleration sample × 1e-4 s² (distinct per motion); every call recorded."""
    calls = []

    def fake(params, gm, pga_g, sp=None, wave_speed=0.0):
        calls.append({"gm": gm, "sp": sp, "wave_speed": wave_speed})
        a = np.asarray(gm.acc)
        y = 1e-4 * float(a[np.flatnonzero(a)[0]])
        x = np.linspace(params.x_track[0], params.x_track[1], 5)
        z = np.zeros(x.size)
        return {"x": x, "y_left": y + z, "th_left": z, "y_right": y + z, "th_right": z}, {}

    monkeypatch.setattr(residual, "nodal_residual", fake)
    return calls


def test_the_nonlinear_model_is_the_default_and_gets_the_scenario_keys(tmp_path, stand_in):
    f = tmp_path / "seismic.toml"
    f.write_text("[bearing]\nmu = 0.03\n")
    scn = _scn(tmp_path, wave_speed=-800.0, pier_hysteresis="takeda", seismic_params_file=str(f))
    assert scn.deformation.seismic_model == "nonlinear"
    r = rail_deformation_for(scn, np.array([210.0, 230.0]))
    (call,) = stand_in
    assert call["wave_speed"] == -800.0
    assert call["sp"].pier_hysteresis == "takeda" and call["sp"].bearing_mu == 0.03
    assert r["y_left"] == pytest.approx(np.full(2, r["y_left"][0])) and r["y_left"][0] != 0.0
    # the pier oscillator stays an option (and ignores the nonlinear model's keys' absence)
    rail_deformation_for(_scn(tmp_path, seismic_model="pier_oscillator"), np.array([210.0]))
    assert len(stand_in) == 1


def test_an_ensemble_gives_its_median_member(tmp_path, stand_in):
    scn = _scn(tmp_path, record="synthetic", n_motions=5, seed=3)
    r = rail_deformation_for(scn, np.array([210.0]))
    assert len(stand_in) == 5
    peaks = [abs(1e-4 * float(c["gm"].acc[np.flatnonzero(c["gm"].acc)[0]])) for c in stand_in]
    summary = r["seismic_summary"]["ensemble"]
    assert summary["n_motions"] == 5 and summary["max_abs_y"] == pytest.approx(peaks)
    assert abs(r["y_left"][0]) == pytest.approx(np.median(peaks))
    assert abs(r["y_left"][0]) == pytest.approx(peaks[summary["member"]])
    # member 0 of the ensemble is the single motion of n_motions = 1
    np.testing.assert_array_equal(stand_in[0]["gm"].acc,
                                  residual.ground_motion("synthetic", 0.2, 3).acc)
    assert len({c["gm"].acc.tobytes() for c in stand_in}) == 5


@pytest.mark.parametrize("deformation, match", [
    ({"n_motions": 3}, "needs record = 'synthetic'"),
    ({"wave_speed": 10.0}, "wave_speed = 10.0"),
    ({"wave_speed": 800.0, "seismic_model": "pier_oscillator"}, "wave_speed needs"),
    ({"seismic_params_file": "missing.toml"}, "file not found"),
    ({"pier_hysteresis": "elastic"}, 'pier_hysteresis = .elastic.: expected one of "", bilinear, takeda'),
])
def test_bad_seismic_keys_are_named(tmp_path, deformation, match):
    with pytest.raises(ScenarioError, match=match):
        _scn(tmp_path, **deformation)


def test_a_bad_seismic_parameter_file_is_named(tmp_path):
    f = tmp_path / "seismic.toml"
    f.write_text("[bearing]\nfriction = 0.03\n")
    with pytest.raises(ScenarioError, match="bearing_friction"):
        _scn(tmp_path, seismic_params_file=str(f))
    f.write_text("[bearing]\nmu = 'low'\n")
    with pytest.raises(ScenarioError, match="bearing_mu = 'low'"):
        _scn(tmp_path, seismic_params_file=str(f))
    assert seismic_params_of(_scn(tmp_path).deformation).pier_hysteresis == "bilinear"


def test_seismic_scale_multiplies_the_residual(tmp_path, stand_in):
    x = np.array([210.0, 230.0])
    one = rail_deformation_for(_scn(tmp_path), x)["y_left"]
    three = rail_deformation_for(_scn(tmp_path, seismic_scale=3.0), x)["y_left"]
    np.testing.assert_allclose(three, 3.0 * one, rtol=1e-12)
    assert np.all(one != 0.0)
    with pytest.raises(ScenarioError, match="seismic_scale"):
        _scn(tmp_path, seismic_scale=-1.0)
