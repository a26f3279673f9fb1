"""Our FMUs in an established FMI master (libcosim through libcosimpy, from PyPI), and the
SSP 1.0 export (``ttbi export-ssp``) that it loads and runs.

libcosim's fixed-step algorithm is a Jacobi scheme: every slave steps from t_n with the
values the others had at t_n, the bridge included for the wheel positions (our Jacobi
hands the bridge x(t_{n+1})). In the Yang–Yau crossing the axle starts at rest over the
support, where the first step changes nothing, so libcosim reproduces our Jacobi run
delayed by exactly one macro step (measured: 5e-13 of the peak after the shift). At
equal times the histories differ by the one-step delay (0.3 % of the peak); the peaks
agree to 1e-12.
"""
import zipfile
from pathlib import Path

import numpy as np
import pytest

from master.fmi.cbuild import sprung_mass_parameters
from master.cli import main
from master.errors import TtbiError
from master.crossing import run
from master.scenario.load import load_scenario, scenario_from_dict
from master.studies.ssp import export_ssp, run_ssp_libcosim
from tests.test_cosim import YY, yang_yau_scenario

try:
    import libcosimpy  # noqa: F401
    HAVE_LIBCOSIM = True
except ImportError:
    HAVE_LIBCOSIM = False

needs_libcosim = pytest.mark.skipif(not HAVE_LIBCOSIM, reason="libcosimpy not installed "
                                    "(pip install -e '.[external]')")
pytestmark = pytest.mark.fmu


def _jacobi(scn):
    import dataclasses
    return dataclasses.replace(scn, run=dataclasses.replace(scn.run, coupling="jacobi"))


def _c_scenario_toml(tmp_path, c_fmu) -> Path:
    """The Yang–Yau crossing with the C vehicle, as a scenario file ([vehicle.parameters])."""
    p = sprung_mass_parameters({"axles": [0.0], "sprung_mass": YY["Mv"], "stiffness": YY["kv"]})
    params = "\n".join(f'"{k}" = {v}' for k, v in p.items())
    f = tmp_path / "yy_c.toml"
    f.write_text(f"""[run]
name = "yang-yau-c"
macro_step = 5e-4
output_interval = 5e-4
free_vibration = 0.0
coupling = "jacobi"

[vehicle]
fmu = "{c_fmu}"
vehicle_type = "sprung_mass"
speed = {YY['v']!r}
x_front = 0.0

[vehicle.parameters]
{params}

[bridge]
n_spans = 1
span_length = {YY['L']}
girder_E = {YY['E']}
girder_Iy = {YY['I']}
girder_Iz = {10 * YY['I']}
girder_A = 1.0
girder_rho = {YY['m']}
damping_ratio = 0.0
pier_height = 0.0
""")
    return f


@pytest.fixture(scope="module")
def c_fmu(fmus):
    if "vehicle_c" not in fmus:
        pytest.skip("no C compiler: fmus/vehicle_c.fmu was not built")
    return fmus["vehicle_c"]


@needs_libcosim
@pytest.mark.parametrize("vehicle", ["pythonfmu", "c"])
def test_libcosim_runs_the_exported_system_like_our_jacobi(tmp_path, fmus, c_fmu, vehicle):
    scn = (_jacobi(yang_yau_scenario(tmp_path)) if vehicle == "pythonfmu"
           else load_scenario(_c_scenario_toml(tmp_path, c_fmu)))
    ours = run(scn, progress=False)
    assert ours.ok, ours.error
    n = ours.dataset.attrs["steps_done"]
    ssp = export_ssp(scn, tmp_path / "yy.ssp")
    rec = run_ssp_libcosim(ssp, [("bridge", "span[1].mid_z"), ("vehicle", "car[1].az")], n,
                           scn.run.macro_step)
    mid, mid_lc = ours.dataset["mid_z"].values[:, 0], rec[:, 0]
    peak = np.abs(mid).max()
    # the criterion of issue 9: same algorithm and step, within 1 % at the peak
    assert mid_lc.min() == pytest.approx(mid.min(), rel=1e-2), (mid_lc.min(), mid.min())
    same_time = np.max(np.abs(mid_lc[1:] - mid[1:])) / peak
    assert same_time < 1e-2, f"histories at equal times differ by {same_time:.3g} of the peak"
    # and what libcosim does exactly: our Jacobi one step later (see the module docstring)
    shifted = np.max(np.abs(mid_lc[2:] - mid[1:-1])) / peak
    assert shifted < 1e-9, f"libcosim vs our Jacobi delayed by one step: {shifted:.3g} of the peak"
    acc, acc_lc = ours.dataset["car_az"].values[:, 0], rec[:, 1]
    assert np.max(np.abs(acc_lc[2:] - acc[1:-1])) < 1e-9 * np.abs(acc).max()


def test_export_ssp_archive_is_valid_ssp_1_0(tmp_path, fmus):
    from fmpy.ssp.ssd import read_ssd
    ssp = export_ssp(yang_yau_scenario(tmp_path), tmp_path / "yy.ssp")
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", "resources/vehicle.fmu", "resources/bridge.fmu",
            "resources/vehicle.ssv", "resources/bridge.ssv"} <= names
    ssd = read_ssd(str(ssp), validate=True)  # against the SSP 1.0 schemas shipped with fmpy
    conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
             for c in ssd.system.connections}
    # one axle = wheel slots 1 and 2 only
    expected = {("vehicle", f"wheel[{k}].{n}", "bridge", f"wheel[{k}].{n}") for k in (1, 2)
                for n in ("x", "Fy", "Fz")}
    expected |= {("bridge", f"wheel[{k}].{n}", "vehicle", f"wheel[{k}].{n}") for k in (1, 2)
                 for n in ("rail_y", "rail_z", "rail_vy", "rail_vz")}
    assert conns == expected
    with zipfile.ZipFile(ssp) as z:
        ssv = z.read("resources/bridge.ssv").decode()
    assert 'name="span_length"><ssv:Real value="25.0"' in ssv
    assert 'name="track"><ssv:String value="none"' in ssv


def test_export_refuses_an_irregularity_it_cannot_carry(tmp_path, fmus):
    scn = yang_yau_scenario(tmp_path)
    d = {"run": {"name": "bumpy", "macro_step": 1e-3, "output_interval": 1e-3, "free_vibration": 0.0},
         "vehicle": {"vehicle_type": "sprung_mass", "speed": 30.0, "x_front": 0.0,
                     "config": scn.vehicle.config},
         "bridge": {"n_spans": 1, "span_length": 25.0},
         "irregularity": {"type": "bump", "x_center": 10.0, "length": 1.0, "depth": 1e-3}}
    with pytest.raises(TtbiError, match="irregularity"):
        export_ssp(scenario_from_dict(d, tmp_path / "b.toml"), tmp_path / "b.ssp")
    assert not (tmp_path / "b.ssp").exists()


def test_cli_export_ssp(tmp_path, fmus, c_fmu, capsys):
    out = tmp_path / "sub" / "yy_c.ssp"
    assert main(["export-ssp", str(_c_scenario_toml(tmp_path, c_fmu)), "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with zipfile.ZipFile(out) as z:
        ssv = z.read("resources/vehicle.ssv").decode()
        with z.open("resources/vehicle.fmu") as f, zipfile.ZipFile(f) as inner:
            assert "binaries/linux64/TtbiVehicleC.so" in inner.namelist()
    assert '"axle[1].sprung_mass"><ssv:Real value="5750.0"' in ssv
    assert '"n_axles"><ssv:Integer value="1"' in ssv


def _bump_csv(path):
    from master.excitation.profiles import bump_profile
    p = bump_profile(8.0, 5.0, 0.002, dx=0.05)
    np.savetxt(path, np.column_stack([p.x, p.y_left, p.z_left]), delimiter=",",
               header="x,irr_y,irr_z", comments="")
    return path


def _yy_with_track(tmp_path, own_profile: bool):
    """Yang–Yau with a 2 mm bump: given to the master ([irregularity] file) or read by the
    vehicle FMU itself ([track] profile in its config)."""
    csv = _bump_csv(tmp_path / "bump.csv")
    cfg = tmp_path / ("veh_track.toml" if own_profile else "veh.toml")
    cfg.write_text(f"[sprung_mass]\naxles = [0.0]\nsprung_mass = {YY['Mv']}\nstiffness = {YY['kv']}\n"
                   + (f'[track]\nprofile = "{csv}"\n' if own_profile else ""))
    d = {"run": {"name": "yy-bump", "macro_step": 5e-4, "output_interval": 5e-4, "free_vibration": 0.0,
                 "coupling": "jacobi"},
         "vehicle": {"vehicle_type": "sprung_mass", "speed": YY["v"], "x_front": 0.0, "config": str(cfg)},
         "bridge": {"n_spans": 1, "span_length": YY["L"], "girder_E": YY["E"], "girder_Iy": YY["I"],
                    "girder_Iz": 10 * YY["I"], "girder_A": 1.0, "girder_rho": YY["m"],
                    "damping_ratio": 0.0, "pier_height": 0.0}}
    if not own_profile:
        d["irregularity"] = {"type": "file", "path": str(csv)}
    return scenario_from_dict(d, tmp_path / "yy_bump.toml")


def test_vehicle_reads_its_own_track_profile_like_the_master_supplies_it(tmp_path, fmus):
    a = run(_yy_with_track(tmp_path, own_profile=False), progress=False)
    b = run(_yy_with_track(tmp_path, own_profile=True), progress=False)
    assert a.ok and b.ok, (a.error, b.error)
    za, zb = a.dataset["mid_z"].values[:, 0], b.dataset["mid_z"].values[:, 0]
    aa, ab = a.dataset["car_az"].values[:, 0], b.dataset["car_az"].values[:, 0]
    assert np.max(np.abs(za - zb)) <= 1e-12 * np.abs(za).max()
    assert np.max(np.abs(aa - ab)) <= 1e-9 * np.abs(aa).max()
    # the bump matters: it is not the smooth crossing
    smooth = run(_jacobi(yang_yau_scenario(tmp_path)), progress=False)
    assert np.abs(aa).max() > 2 * np.abs(smooth.dataset["car_az"].values).max()


@needs_libcosim
def test_libcosim_with_the_irregularity_from_a_vehicle_parameter_file(tmp_path, fmus):
    """Issue 9: our FMUs in libcosim with the track irregularity supplied through the
    vehicle's parameter file; span mid-span history against our master within 1 % at
    the peak (same Jacobi algorithm and step)."""
    scn = _yy_with_track(tmp_path, own_profile=True)
    ours = run(scn, progress=False)
    assert ours.ok, ours.error
    n = ours.dataset.attrs["steps_done"]
    ssp = export_ssp(scn, tmp_path / "yy_bump.ssp")
    rec = run_ssp_libcosim(ssp, [("bridge", "span[1].mid_z"), ("vehicle", "car[1].az")], n,
                           scn.run.macro_step)
    mid, mid_lc = ours.dataset["mid_z"].values[:, 0], rec[:, 0]
    assert mid_lc.min() == pytest.approx(mid.min(), rel=1e-2), (mid_lc.min(), mid.min())
    acc, acc_lc = ours.dataset["car_az"].values[:, 0], rec[:, 1]
    assert np.abs(acc_lc).max() == pytest.approx(np.abs(acc).max(), rel=2e-2)
