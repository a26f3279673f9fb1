"""Bad input gets a clear error naming what is wrong and where; nothing computed is lost."""
import shutil
from pathlib import Path
import subprocess
import sys
import zipfile

import pytest
import xarray as xr

from master.fmi.contract import check_bridge, check_vehicle
from master.errors import CouplingError, FMUCallError, InterfaceError, ScenarioError
from master.crossing import run
from master.results.write import write_results
from master.scenario.load import load_scenario


def test_malformed_scenario_lists_every_problem(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("""
[run]
macro_step = -1e-3
output_interval = 0.0025
coupling = "magic"
coupling_jacobian = "full"
colour = "blue"

[vehicle]
speed_kmh = "fast"
vehicle_type = "hovercraft"
config = "missing.toml"

[bridge]
n_spans = 0
damping_ratio = 1.5
girder_E = "concrete"

[irregularity]
type = "file"

[extra]
""")
    with pytest.raises(ScenarioError) as ei:
        load_scenario(p)
    probs = "\n".join(ei.value.problems)
    for needle in ("[run] macro_step", "[run] coupling", "coupling_jacobian = 'full'",
                   "unknown key 'colour'", "speed_kmh",
                   "vehicle_type = 'hovercraft'", "[vehicle] config", "file not found",
                   "[bridge] n_spans", "damping_ratio", "girder_E", "type = 'file' needs path",
                   "unknown section [extra]"):
        assert needle in probs, f"{needle!r} not reported in:\n{probs}"
    assert str(p) in str(ei.value)
    assert len(ei.value.problems) == 12, probs  # output_interval is not judged against a bad step


def test_unreadable_scenario(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[run\nmacro_step = 1")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(p)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "nope.toml")


def _doctor(src, dst, edit):
    """Copy an FMU, rewriting its modelDescription.xml with ``edit(text) -> text``."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            zout.writestr(item, data)


def _drop_variable(text, name):
    """Rename the variable away (removing it would shift the ModelStructure indices)."""
    return text.replace(f'name="{name}"', f'name="{name}_renamed"', 1)


@pytest.mark.fmu
def test_fmu_missing_contract_variables_is_refused_with_the_list(fmus, tmp_path):
    bad = tmp_path / "bad_vehicle.fmu"

    def edit(t):
        for name in ("wheel[7].irr_z", "wheel[8].irr_z", "n_wheels", "car[3].az"):
            t = _drop_variable(t, name)
        i = t.index('name="speed"')
        j = t.index('causality="parameter"', i)
        return t[:j] + 'causality="input"' + t[j + len('causality="parameter"'):]

    _doctor(fmus["vehicle"], bad, edit)
    with pytest.raises(InterfaceError) as ei:
        check_vehicle(bad)
    probs = "\n".join(ei.value.problems)
    assert "missing input Real 'wheel[k].irr_z' for k = 7-8" in probs, probs
    assert "missing output Integer 'n_wheels'" in probs, probs
    assert "'car[k].az' for k = 3" in probs, probs
    assert "'speed' has causality input, expected parameter" in probs, probs
    assert len(ei.value.problems) == 4, probs
    # a vehicle is not a bridge: every bridge variable is reported missing at once
    with pytest.raises(InterfaceError) as ei:
        check_bridge(fmus["vehicle"])
    assert len(ei.value.problems) > 10


def _contact_loss_scenario(tmp_path):
    veh = tmp_path / "veh.toml"
    veh.write_text("[sprung_mass]\naxles = [0.0, 2.5]\nsprung_mass = 12000.0\nstiffness = 1e6\n"
                   "damping = 2e4\nunsprung_mass = 2000.0\ncontact_stiffness = 1.5e9\n")
    scn = tmp_path / "loss.toml"
    scn.write_text(f"""
[run]
name = "contact-loss"
macro_step = 0.001
output_interval = 0.001
[vehicle]
vehicle_type = "sprung_mass"
speed_kmh = 300.0
config = "{veh}"
[bridge]
n_spans = 2
[irregularity]
type = "bump"
x_center = 40.0
length = 0.5
depth = -0.02
""")
    return scn


@pytest.mark.fmu
def test_contact_loss_stops_with_coupling_error_and_keeps_results(fmus, tmp_path, own_tmpdir):
    scn = load_scenario(_contact_loss_scenario(tmp_path))
    res = run(scn, progress=False)
    assert not res.ok and isinstance(res.error, CouplingError)
    e = res.error
    assert e.variable.startswith("wheel[") and e.variable.endswith("].Q") and e.wheel in (1, 2, 3, 4)
    # the wheels reach the 20 mm dip at x = 40 m at about (40 - 0.25)/83.3 s
    assert 0.45 < e.time < 0.52, e.time
    files = write_results(res, tmp_path / "out")
    ds = xr.open_dataset(files[0])
    assert ds.attrs["status"].startswith("failed: t = ")
    assert ds.sizes["time"] == ds.attrs["steps_done"] + 1 > 400
    assert (tmp_path / "out" / "spans_vertical.png").exists()


@pytest.mark.fmu
def test_cli_reports_a_failed_run_and_exits_nonzero(fmus, tmp_path, own_tmpdir):
    scn = _contact_loss_scenario(tmp_path)
    out = tmp_path / "cli_out"
    res = subprocess.run([sys.executable, "-m", "master.cli", "run", str(scn), "--out", str(out),
                          "--quiet"], capture_output=True, text=True)
    assert res.returncode == 1, res.stderr
    assert "contact loss" in res.stderr
    assert (out / "results.nc").exists() and (out / "peaks.csv").exists()


@pytest.mark.fmu
def test_bad_vehicle_config_reaches_the_user_through_the_fmu(fmus, tmp_path, own_tmpdir):
    cfg = tmp_path / "v.toml"
    cfg.write_text("[sprung_mass]\naxles = [0.0]\nsprung_mass = 1e4\nstiffness = -5\nbogus = 3\n")
    scn = tmp_path / "s.toml"
    scn.write_text(f'[vehicle]\nconfig = "{cfg}"\n[bridge]\nn_spans = 1\n')
    res = run(load_scenario(scn), progress=False)
    assert isinstance(res.error, FMUCallError)
    msg = str(res.error)
    assert "[sprung_mass].bogus: unknown key" in msg and "[sprung_mass].stiffness" in msg, msg


def test_build_refuses_bad_slot_counts(tmp_path):
    from master.fmi.build import build_fmus
    with pytest.raises(ValueError, match="even"):
        build_fmus(tmp_path, wheel_slots=7)


@pytest.mark.fmu
def test_build_skips_up_to_date_and_rebuilds_on_change(tmp_path, logs):
    from master.fmi.build import build_fmus
    build_fmus(tmp_path, wheel_slots=8, span_slots=2)
    build_fmus(tmp_path, wheel_slots=8, span_slots=2)
    assert sum("up to date" in m for m in logs) == 2, logs
    build_fmus(tmp_path, wheel_slots=10, span_slots=2)
    assert sum("building" in m for m in logs) == 4, logs
    assert check_vehicle(tmp_path / "vehicle.fmu").n_slots == 10
    shutil.rmtree(tmp_path)


@pytest.mark.fmu
def test_fmu_error_mid_run_stops_with_fmucallerror_and_keeps_results(fmus, tmp_path, own_tmpdir,
                                                                       monkeypatch):
    """An FMU whose doStep fails mid-run: FMUCallError names the function, the time and
    the status, the results so far are written and every instance and folder is freed (the
    test's own temporary folder, ``own_tmpdir``, holds no extracted FMU afterwards: other
    processes using FMUs in /tmp do not disturb it)."""
    import tempfile
    made, mkdtemp = [], tempfile.mkdtemp
    monkeypatch.setattr(tempfile, "mkdtemp", lambda *a, **k: made.append(mkdtemp(*a, **k)) or made[-1])
    scn = tmp_path / "fail.toml"
    scn.write_text('[run]\ncoupling = "gauss-seidel"\n[vehicle]\nvehicle_type = "sprung_mass"\n'
                   'n_cars = 1\n[vehicle.parameters]\ndebug_fail_at = 0.05\n[bridge]\nn_spans = 1\n')
    res = run(load_scenario(scn), progress=False)
    # the crossing's temporary folders (the two extracted FMUs) were made in own_tmpdir
    assert len(made) >= 2 and all(Path(d).parent == own_tmpdir for d in made), made
    e = res.error
    assert isinstance(e, FMUCallError), e
    assert (e.function, e.status) == ("fmi2DoStep", 3) and e.time == pytest.approx(0.05), str(e)
    assert "debug_fail_at" in str(e)
    files = write_results(res, tmp_path / "out")
    ds = xr.open_dataset(files[0])
    assert ds.attrs["steps_done"] == 50 and ds.sizes["time"] > 10
    assert "fmi2DoStep" in ds.attrs["status"]
    leftover = [d for d in own_tmpdir.iterdir() if (d / "modelDescription.xml").exists()]
    assert not leftover, leftover
