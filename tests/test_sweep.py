"""Parameter sweeps (paper Figs. 9-11): scenario keys, the point scenarios, and small
sweeps through the FMUs whose values must equal those of the single studies/crossings."""
import tomllib

import numpy as np
import pytest

from master.uq.executor import Execution
from master.errors import ScenarioError
from master.paths import ROOT
from master.scenario.load import scenario_from_dict
from master.fmi.pool import POOL
from master.uq.study import crossing, run_study
from master.studies.sweep import grid, point_scenario, run_sweep

SMALL = ROOT / "scenarios" / "study_small.toml"


def _small(**sweep):
    d = tomllib.loads(SMALL.read_text())
    d["irregularity"]["n_terms"] = 1            # xi has 2 variables: 5 NPEM runs per point
    d["run"]["free_vibration"] = 0.05
    d["bridge"]["n_spans"] = 1
    d["sweep"] = {"span": 1, **sweep}
    return scenario_from_dict(d, SMALL)


@pytest.mark.parametrize("sweep, msg", [
    ({"x": "vehicle.colour", "x_values": [1.0]}, "no numeric key 'colour'"),
    ({"x": "nowhere.speed", "x_values": [1.0]}, "expected 'section.key'"),
    ({"x": "vehicle.speed_kmh", "x_values": []}, "non-empty list of numbers"),
    ({"x": "vehicle.speed_kmh", "x_values": [200, "fast"]}, "non-empty list of numbers"),
    ({"x": "vehicle.speed_kmh", "x_values": [200, 200]}, "repeated values"),
    ({"x": "vehicle.speed_kmh", "x_values": [200], "statistic": "median"}, "statistic = 'median'"),
    ({"x": "vehicle.speed_kmh", "x_values": [200], "control": "quadratic"}, "control = 'quadratic'"),
    ({"x": "vehicle.speed_kmh", "x_values": [200], "car": 3}, "car = 3"),
    ({"x": "vehicle.speed_kmh", "x_values": [200], "curves": "vehicle.speed_kmh",
      "curve_values": [1.0]}, "both"),
])
def test_bad_sweep_sections_name_the_problem(sweep, msg):
    with pytest.raises(ScenarioError, match=msg):
        _small(**sweep)


def test_npem_sweep_needs_a_random_track():
    d = tomllib.loads(SMALL.read_text())
    d["irregularity"] = {"type": "none"}
    d["sweep"] = {"x": "vehicle.speed_kmh", "x_values": [200.0], "span": 1}
    with pytest.raises(ScenarioError, match="needs \\[irregularity\\] type = 'kle'"):
        scenario_from_dict(d, SMALL)


def test_points_replace_the_keys():
    scn = _small(x="deformation.pga_g", x_values=[0.1, 0.3], curves="vehicle.speed_kmh",
                 curve_values=[200.0, 300.0])
    pts = grid(scn)
    assert [lab for lab, _ in pts] == ["speed_kmh=200,pga_g=0.1", "speed_kmh=200,pga_g=0.3",
                                       "speed_kmh=300,pga_g=0.1", "speed_kmh=300,pga_g=0.3"]
    p = point_scenario(scn, pts[3][1])
    assert p.vehicle.speed == pytest.approx(300 / 3.6, rel=1e-15)
    assert p.deformation.pga_g == 0.3 and scn.deformation.pga_g == 0.0
    assert p.run.name == "study_small[speed_kmh=300,pga_g=0.3]"


@pytest.mark.fmu
def test_centre_sweep_equals_the_single_crossings_and_resumes(tmp_path):
    scn = _small(x="vehicle.speed_kmh", x_values=[160.0, 240.0], statistic="centre")
    res = run_sweep(scn, out_dir=tmp_path, execution=Execution(workers=0, progress=False))
    assert res.failed == [] and (res.folder / "sweep.png").is_file()
    from master.excitation.irregularity import random_field
    field = random_field(scn)
    try:
        for j, (_, a) in enumerate(grid(scn)):
            s = crossing(point_scenario(scn, a), np.zeros(field.dim), field)
            for q in ("car_az", "mid_az", "mid_ay"):
                assert res.dataset[f"max_{q}"].values[0, j] == np.max(np.abs(s.histories[q][:, 0])), q
    finally:
        POOL.close()   # PythonFMU instances must not be left to interpreter shutdown
    # the faster crossing excites the span more (below the first resonance, v < f1 L)
    assert res.dataset["max_mid_az"].values[0, 1] > res.dataset["max_mid_az"].values[0, 0]
    with pytest.raises(Exception, match="--resume"):
        run_sweep(scn, out_dir=tmp_path, execution=Execution(workers=0, progress=False))
    stamp = [p.stat().st_mtime_ns for p in sorted((res.folder / "samples").glob("*.npz"))]
    again = run_sweep(scn, out_dir=tmp_path, resume=True, execution=Execution(workers=0, progress=False))
    assert [p.stat().st_mtime_ns for p in sorted((res.folder / "samples").glob("*.npz"))] == stamp
    np.testing.assert_array_equal(again.dataset["max_mid_az"].values, res.dataset["max_mid_az"].values)


@pytest.mark.fmu
@pytest.mark.slow     # 14 s; the cv sweep below runs the same machinery in the default suite
def test_npem_sweep_reports_the_studies_max_response(tmp_path):
    scn = _small(x="vehicle.speed_kmh", x_values=[180.0, 220.0])
    res = run_sweep(scn, out_dir=tmp_path / "sw", execution=Execution(workers=0, progress=False))
    assert res.failed == []
    for j, (_, a) in enumerate(grid(scn)):
        one = run_study(point_scenario(scn, a), "npem", out_dir=tmp_path / f"single{j}", plots=False, execution=Execution(workers=0, progress=False)).dataset
        assert one.attrs["n_finished"] == 5
        for q, ax, k in (("car_az", "car", 1), ("mid_az", "span", 1), ("mid_ay", "span", 1)):
            want = float(one[f"max_response_{q}"].sel({ax: k}))
            assert res.dataset[f"max_{q}"].values[0, j] == pytest.approx(want, rel=1e-12), q
        for q in ("car_az", "mid_az"):   # the sprung-mass car has no lateral dynamics
            assert res.dataset[f"peak_std_{q}"].values[0, j] > 0, q


@pytest.mark.fmu
def test_mcs_sweep_reports_the_monte_carlo_studies_max_response(tmp_path):
    """statistic = "mcs": each point is an MCS study of [study] samples (3 here) whose
    max |μ ± 3σ| the sweep reports, equal to the same study run alone; the report states the
    samples per point and the standard error they give."""
    from dataclasses import replace
    from master.studies.paper_report import write_report
    scn = _small(x="vehicle.speed_kmh", x_values=[180.0, 220.0], statistic="mcs")
    scn = replace(scn, study=replace(scn.study, samples=3),
                  run=replace(scn.run, name="paper_creep_speed"))
    res = run_sweep(scn, out_dir=tmp_path / "paper_creep_speed", execution=Execution(workers=0, progress=False))
    assert res.failed == [] and res.dataset.attrs["samples_per_point"] == 3
    # common random numbers: every point drew the same samples
    drawn = [np.load(f) for f in sorted((tmp_path / "paper_creep_speed").rglob("mcs/points.npy"))]
    assert len(drawn) == 2 and drawn[0].shape == (3, scn.irregularity.n_terms * 2)
    assert np.array_equal(drawn[0], drawn[1])
    one = run_study(point_scenario(scn, grid(scn)[1][1]), "mcs", out_dir=tmp_path / "single", plots=False, execution=Execution(workers=0, progress=False)).dataset
    assert one.attrs["n_finished"] == 3
    for q, ax in (("car_az", "car"), ("mid_az", "span")):
        want = float(one[f"max_response_{q}"].sel({ax: 1}))
        assert res.dataset[f"max_{q}"].values[0, 1] == pytest.approx(want, rel=1e-12), q
        assert res.dataset[f"peak_std_{q}"].values[0, 1] > 0, q
        # its standard error: σ √(1/N + 9/(2(N - 1))) at the time of the max of |μ| + 3σ
        mu, sd = (one[f"{s}_{q}"].sel({ax: 1}).values for s in ("mean", "std"))
        k = int(np.argmax(np.abs(mu) + 3 * sd))
        se = res.dataset[f"se_max_{q}"].values[0, 1]
        assert se == pytest.approx(sd[k] * np.sqrt(1 / 3 + 4.5 / 2), rel=1e-12) and se > 0, q
    text = write_report(tmp_path).read_text()
    assert "Statistic **mcs**" in text and "3 Monte Carlo samples per point" in text, text


@pytest.mark.fmu
def test_paper_report_lists_what_is_missing_and_tabulates_a_sweep(tmp_path):
    from master.studies.paper_report import write_report
    scn = _small(x="deformation.camber", x_values=[0.0, 0.01], statistic="centre")
    from dataclasses import replace
    scn = replace(scn, run=replace(scn.run, name="paper_creep_speed"))
    run_sweep(scn, out_dir=tmp_path / "paper_creep_speed", execution=Execution(workers=0, progress=False))
    text = write_report(tmp_path).read_text()
    assert "Not run yet: `ttbi study scenarios/paper_3_1.toml`" in text
    assert "Not run yet: `ttbi sweep scenarios/paper_pga_speed_sweep.toml`" in text
    assert "| nan | 0.01 |" in text and "Statistic **centre**" in text
    # a 10 mm camber on one span shakes the car: the vertical trend must come out positive
    assert "vertical car-body acceleration grows with the creep camber (§3.3): ours +" in text


def test_report_names_the_wheel_rail_contact_of_each_result():
    """The paper report says which contact a result was run with, from its recorded scenario."""
    import json

    import xarray as xr

    from master.studies.paper_report import _vehicle_label
    from master.scenario.load import load_scenario
    from master.uq.study import config_record
    for path, want in ((ROOT / "scenarios" / "paper_3_1.toml", "equivalent cone"),
                       (ROOT / "scenarios" / "paper_pga_speed_sweep.toml", "LM on 60kg, elastic profile contact")):
        scn = load_scenario(path)
        key = json.dumps(scn.to_dict(), default=str)
        ds = xr.Dataset(attrs={"scenario": key, "configs": json.dumps(config_record(scn))})
        assert want in _vehicle_label(ds) and "report time" not in _vehicle_label(ds), _vehicle_label(ds)
        # results stored before configs were recorded: the file as it is now, and said so
        old = xr.Dataset(attrs={"scenario": key})
        assert want in _vehicle_label(old)
        assert ("read at report time" in _vehicle_label(old)) == (want != "equivalent cone")
    # the recorded contents win over the file as it is at report time
    ds = xr.Dataset(attrs={"scenario": key, "configs": json.dumps(
        {"vehicle": {"ice3_3d": {"wheel_profile": "S1002", "rail_profile": "UIC60", "contact": "rigid"}}})})
    assert _vehicle_label(ds).endswith("S1002 on UIC60, rigid profile contact"), _vehicle_label(ds)
    assert _vehicle_label(xr.Dataset()) == "vehicle: not recorded"


@pytest.mark.fmu
# both slow (30 s and 40 s): the control-variate algebra is tested without crossings in
# tests/test_study.py (test_npem_control_variate_measures_the_univariate_error)
@pytest.mark.parametrize("control, runs", [pytest.param("linear", 3, marks=pytest.mark.slow),
                                           pytest.param("npem", 5, marks=pytest.mark.slow)])
def test_cv_sweep_matches_the_npem_of_every_point_and_shares_its_control(tmp_path, control, runs):
    """statistic = "cv": one control study (linear, 3 runs, or NPEM, 5 runs) at the control point
    (the scenario's own damping 0.03), 6 MCS samples per point with its surrogate as control
    variate. At each point the estimate equals
    the point's own full NPEM within 4 of its standard errors (the sprung-mass response is
    additive, so the NPEM is exact there), and those errors are below a tenth of the plain
    Monte Carlo error of 6 samples. A second sweep with another name and the same control point
    reuses the control study; a speed on x is refused before anything runs."""
    from dataclasses import replace

    from master.errors import TtbiError
    from master.studies.sweep import control_folder, control_scenario
    scn = _small(x="bridge.damping_ratio", x_values=[0.02, 0.05], statistic="cv", control=control)
    scn = replace(scn, study=replace(scn.study, samples=6))
    assert scn.bridge.damping_ratio == 0.03
    res = run_sweep(scn, out_dir=tmp_path / "a", execution=Execution(workers=0, progress=False))
    assert res.failed == [] and res.dataset.attrs["samples_per_point"] == 6
    try:
        for j, (_, a) in enumerate(grid(scn)):
            one = run_study(point_scenario(scn, a), "npem", out_dir=tmp_path / f"single{j}", plots=False, execution=Execution(workers=0, progress=False)).dataset
            mcs = run_study(point_scenario(scn, a), "mcs", out_dir=res.folder / "points" /
                            f"damping_ratio_{a['bridge.damping_ratio']:g}", plots=False, resume=True, execution=Execution(workers=0, progress=False)).dataset
            for q, ax in (("car_az", "car"), ("mid_az", "span")):
                want = float(one[f"max_response_{q}"].sel({ax: 1}))
                got, se = res.dataset[f"max_{q}"].values[0, j], res.dataset[f"se_max_{q}"].values[0, j]
                assert 0 < se and abs(got - want) < 4 * se, (q, j, got, want, se)
                plain = float(mcs[f"peak_of_std_{q}"].sel({ax: 1})) * np.sqrt(1 / 6 + 4.5 / 5)
                assert se < 0.1 * plain, (q, se, plain)   # >= 100x fewer samples for that SE
    finally:
        POOL.close()
    from master.studies.sweep import sweep_status
    st = sweep_status(scn, out_dir=tmp_path / "a")
    assert st["rows"] == [("control", runs, 0, runs), ("damping_ratio=0.02", 6, 0, 6),
                          ("damping_ratio=0.05", 6, 0, 6)]
    assert (st["done"], st["planned"]) == (runs + 12, runs + 12)
    cfold = control_folder(scn, tmp_path / "a", control_scenario(scn, {}))
    stamp = [f.stat().st_mtime_ns for f in sorted((cfold / "npem" / "samples").glob("*.npz"))]
    assert len(stamp) == runs
    other = replace(scn, run=replace(scn.run, name="another_sweep"), sweep=replace(scn.sweep, x_values=[0.04]))
    assert control_folder(other, tmp_path / "b", control_scenario(other, {})) == cfold
    again = run_sweep(other, out_dir=tmp_path / "b", execution=Execution(workers=0, progress=False))
    assert again.failed == []
    assert [f.stat().st_mtime_ns for f in sorted((cfold / "npem" / "samples").glob("*.npz"))] == stamp
    with pytest.raises(TtbiError, match="changes the crossing's duration"):
        run_sweep(replace(scn, sweep=replace(scn.sweep, x="vehicle.speed_kmh", x_values=[180.0])), out_dir=tmp_path / "c", execution=Execution(workers=0, progress=False))


def test_planned_crossings_are_announced():
    """The sweep says how many crossings it will run before it starts (e.g. the cv statistic
    with the scenario's 1000 MCS samples per point instead of --set study.samples=10)."""
    from master.scenario.load import load_scenario
    from master.studies.sweep import planned_crossings
    scn = load_scenario(ROOT / "scenarios" / "paper_pga_speed_sweep.toml")
    assert planned_crossings(scn, "centre", 130) == "sweep: 20 points x 1 crossing = 20 crossings"
    assert planned_crossings(scn, "npem", 130).endswith("= 5220 crossings")
    assert planned_crossings(scn, "cv", 130).startswith(
        "sweep: 5 control studies (linear) x 131 runs + 20 points x 1000 Monte Carlo samples = 20655 crossings")
    from dataclasses import replace
    npem_ctl = replace(scn, sweep=replace(scn.sweep, control="npem"))
    assert planned_crossings(npem_ctl, "cv", 130).startswith(
        "sweep: 5 control studies (npem) x 261 runs + 20 points x 1000 Monte Carlo samples = 21305 crossings")
