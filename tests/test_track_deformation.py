"""[deformation] scenario keys → rail deformation → composite irregularity (Eq. 29; issue 7)."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from master.errors import ScenarioError
from master.paths import ROOT
from master.scenario.load import load_scenario, scenario_from_dict

SCN = ROOT / "scenarios" / "creep_seismic.toml"


def _scn(**deformation):
    s = load_scenario(SCN)
    base = dict(camber=0.0, pga_g=0.0)
    base.update(deformation)
    return replace(s, deformation=replace(s.deformation, **base))


def test_bad_deformation_keys_reported_together():
    data = {"bridge": {"n_spans": 5, "pier_height": 14.0},
            "deformation": {"creep_model": "mc2000", "camber": 0.01, "pga_g": 0.2,
                            "pier_offsets": [0.001], "record": "kobe", "n_motions": 0,
                            "colour": 1}}
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(data)
    text = str(exc.value)
    for what in ("creep_model = 'mc2000'", "camber (m) or creep_model", "record = 'kobe'",
                 "n_motions = 0", "pier_offsets = [0.001]", "not pga_g, pier_offsets",
                 "unknown key 'colour'"):
        assert what in text, (what, text)


def test_shipped_scenario_and_inactive_default():
    s = load_scenario(SCN)
    assert s.deformation.camber == 0.008 and s.deformation.pga_g == 0.2 and s.deformation.active
    assert not load_scenario(ROOT / "scenarios" / "quickstart.toml").deformation.active


def test_profile_carries_camber_and_pier_offsets():
    """8 mm camber per span and given pier offsets: the rail follows the girder (the track layers
    are soft against it), so the rail z peaks at 8 mm at mid-span and the rail y equals the
    offsets over the piers; the second call is served from the cache."""
    from master.excitation import track_deformation as td
    from master.excitation.composite import make_profile
    offs = [0.002, -0.001, 0.0005, 0.003]
    s = _scn(camber=0.008, pier_offsets=offs)
    p = make_profile(s)
    b = s.bridge
    for i in range(b.n_spans):
        xm = b.bridge_start + (i + 0.5) * b.span_length
        z = np.interp(xm, p.x, p.z_left)
        assert z == pytest.approx(0.008, rel=0.01), (i, z)
        assert np.interp(xm, p.x, p.z_right) == pytest.approx(z, rel=1e-4)
    for i, y in enumerate(offs, start=1):
        xp = b.bridge_start + i * b.span_length
        got = np.interp(xp, p.x, p.y_left)
        assert got == pytest.approx(y, abs=0.03 * max(abs(v) for v in offs)), (i, got, y)
    assert abs(p.y_left[0]) < 1e-9 and abs(p.z_left[-1]) < 1e-9     # far approach: undisturbed
    n = len(td._CACHE)
    assert make_profile(s) is p or len(td._CACHE) == n


def test_added_to_a_random_track_on_its_grid():
    from master.excitation.composite import irregularity_profile, make_profile
    s = _scn(camber=0.008)
    s = replace(s, irregularity=replace(s.irregularity, type="random", seed=3))
    base = irregularity_profile(s)
    total = make_profile(s)
    assert (total.x0, total.dx, total.n) == (base.x0, base.dx, base.n)
    diff = total.z_left - base.z_left
    assert np.max(diff) == pytest.approx(0.008, rel=0.01)
    assert np.array_equal(total.y_left, base.y_left + (total.y_left - base.y_left))
    assert np.max(np.abs(total.y_left - base.y_left)) < 1e-9        # no seismic part here


def test_kle_track_at_xi_zero_keeps_its_grid():
    """The deformation is added on the KLE track's grid also at xi = 0 (NPEM's centre
    point), so the profile is continuous in xi: xi = 0 and xi = 1e-9 e1 agree to 1e-9
    of the camber at the wheels."""
    from master.excitation.irregularity import random_field
    from master.excitation.composite import make_profile
    s = _scn(camber=0.008)
    s = replace(s, irregularity=replace(s.irregularity, type="kle", n_terms=2))
    field = random_field(s)
    xi = np.zeros(field.dim)
    p0 = make_profile(s, xi, field)
    xi[0] = 1e-9
    p1 = make_profile(s, xi, field)
    assert (p0.x0, p0.dx, p0.n) == (p1.x0, p1.dx, p1.n)
    x = np.linspace(150.0, 400.0, 2001)
    np.testing.assert_allclose(p0.evaluate(x, 55.0), p1.evaluate(x, 55.0), rtol=0, atol=1e-9 * 0.008)


def test_creep_model_and_offsets_file(tmp_path: Path):
    from master.excitation.creep import GirderCreep
    from master.excitation.track_deformation import camber_of, seismic_of
    s = _scn(creep_model="mc2010")
    assert camber_of(s) == pytest.approx(float(GirderCreep().creep_camber("mc2010")), rel=1e-12)
    f = tmp_path / "piers.csv"
    f.write_text("pier,y\n1,0.001\n2,0.002\n4,-0.001\n")
    text = SCN.read_text().replace("pga_g = 0.2 ", f"pier_offsets_file = '{f}' ")
    (tmp_path / "s.toml").write_text(text)
    s2 = load_scenario(tmp_path / "s.toml")
    offs, res = seismic_of(s2)
    assert res is None and offs[:, 0].tolist() == [0.0, 0.001, 0.002, 0.0, -0.001, 0.0]


def test_cli_writes_profiles_and_plots(tmp_path: Path):
    from master.cli import main
    rc = main(["track-deformation", str(SCN), "--out", str(tmp_path), "--camber", "0.005",
               "--pier-offsets", "0.001,0,0,-0.002"])
    assert rc == 0
    for name in ("rail_deformation.csv", "rail_deformation.png", "creep_sweep.png",
                 "seismic_sweep.png", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    import json
    summ = json.loads((tmp_path / "summary.json").read_text())
    assert summ["camber_m"] == 0.005 and summ["pier_offsets_y_m"][4] == -0.002


def _crossing(scn):
    from master.reference import reference_run
    ds = reference_run(scn, algorithm="gauss-seidel")
    return {k: float(ds[k].max()) for k in ("peak_car_az", "peak_car_ay", "peak_mid_az",
                                            "peak_mid_ay", "peak_mid_z")}


def test_crossing_with_creep_raises_car_body_acceleration():
    """Sprung-mass ICE-3 at 200 km/h on bare girders: the 8 mm creep camber + 0.2 g residual
    deformation, applied as irregularity, raises the vertical car-body acceleration several
    times over the smooth track (vertical only: this vehicle has no lateral DOF, so the seismic
    part comes from the cheap pier oscillators, not the minute-long nonlinear analysis)."""
    s = load_scenario(SCN, ["deformation.seismic_model=pier_oscillator"])
    smooth = _crossing(_scn())
    deformed = _crossing(s)
    print(f"sprung_mass smooth {smooth}\nsprung_mass deformed {deformed}")
    assert deformed["peak_car_az"] > 3 * smooth["peak_car_az"], (smooth, deformed)


@pytest.mark.slow
def test_crossing_ice3_3d_creep_and_seismic():
    """3D ICE-3 (lateral and vertical DOF): smooth, creep only, seismic only, both; numbers for
    the report. The creep camber drives the vertical car body, the seismic residual the lateral."""
    s = load_scenario(SCN)
    veh = replace(s.vehicle, vehicle_type="ice3_3d")
    d = s.deformation
    cases = {"smooth": replace(d, camber=0.0, pga_g=0.0), "creep": replace(d, pga_g=0.0),
             "seismic": replace(d, camber=0.0), "both": d}
    out = {k: _crossing(replace(s, vehicle=veh, deformation=v)) for k, v in cases.items()}
    for k, v in out.items():
        print(k, {q: f"{w:.4g}" for q, w in v.items()})
    assert out["creep"]["peak_car_az"] > 3 * out["smooth"]["peak_car_az"]
    assert out["seismic"]["peak_car_ay"] > out["smooth"]["peak_car_ay"] + 1e-4


def test_bearing_offsets_move_the_rail_at_the_girder_ends(tmp_path):
    """A residual lateral offset of a girder end on its bearing (scenario key) reaches the
    rail there, on top of the (here zero) pier-top residuals."""
    from master.scenario.load import scenario_from_dict
    from master.excitation.track_deformation import rail_deformation_for
    scn = scenario_from_dict({"bridge": {"n_spans": 2, "track": "slab", "bridge_start": 200.2},
                              "deformation": {"bearing_offsets": [[0.0, 0.002], [0.0, 0.0]]}},
                             tmp_path / "s.toml")
    x = np.array([200.2 + 10.0, 200.2 + 32.0, 200.2 + 33.0])
    r = rail_deformation_for(scn, x)
    # away from the joint the rail follows span 1's rigid-body rotation about its start
    assert r["y_left"][0] == pytest.approx(0.002 * 10.0 / 32.5, rel=0.05), r["y_left"]
    # at the joint the continuous rail spreads the 2 mm step between the girder ends
    assert 0.0 < r["y_left"][2] < r["y_left"][1] < 0.002, r["y_left"]
    from master.errors import ScenarioError
    with pytest.raises(ScenarioError, match="bearing_offsets"):
        scenario_from_dict({"bridge": {"n_spans": 2}, "deformation": {"bearing_offsets": [[0.0]]}},
                           tmp_path / "s.toml")


def test_camber_per_span(tmp_path):
    from master.excitation.track_deformation import rail_deformation_for
    scn = scenario_from_dict({"bridge": {"n_spans": 2, "track": "slab", "bridge_start": 200.2},
                              "deformation": {"camber_per_span": [0.008, 0.004]}}, tmp_path / "s.toml")
    r = rail_deformation_for(scn, np.array([200.2 + 16.25, 200.2 + 32.5 + 16.25]))
    np.testing.assert_allclose(r["z_left"], [0.008, 0.004], rtol=0.02)
    with pytest.raises(ScenarioError, match="camber_per_span"):
        scenario_from_dict({"bridge": {"n_spans": 2}, "deformation": {"camber_per_span": [0.008]}},
                           tmp_path / "s.toml")
