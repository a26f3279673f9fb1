"""Run health (issue 18): every crossing judges its own numerical health.

``ds.attrs["status"]`` is ``ok``, ``suspect: <reasons>`` or ``failed: <reason>``; the checks
and their thresholds are in ``docs/health.md``. The static checks run for every shipped
scenario; each check is shown to fail on a made-up monitor state or dataset; one unstable
crossing (explicit coupling on the slab track) and one healthy one run the real FMUs.
"""
from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr

from master.cosim.health import HealthMonitor
from master.crossing import run
from master.results import health
from master.scenario.load import load_scenario
from master.results.write import write_results
from master.scenario.resolve import read_config

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = [p for p in sorted((ROOT / "scenarios").rglob("*.toml"))
             if {"run", "vehicle", "bridge"} & set(read_config(str(p)))]


def _scn(name: str, *overrides: str):
    return load_scenario(ROOT / "scenarios" / name, overrides=list(overrides))


# --- static checks ------------------------------------------------------------------------
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_every_shipped_scenario_passes_the_static_checks(path):
    found = health.static_findings(load_scenario(path))
    assert [f.text for f in found if f.level == "suspect"] == []


def test_paper_bridge_at_50_ms_is_suspect():
    """Peaks +53 % to +114 % against 1 ms: the macro step and the output interval are flagged."""
    scn = _scn("paper_bridge.toml", "run.macro_step=0.05", "run.output_interval=0.05")
    found = [f for f in health.static_findings(scn) if f.level == "suspect"]
    assert {f.check for f in found} == {"macro_step", "output_interval"}
    status, reasons = health.status_of("ok", found)
    assert status.startswith("suspect: ") and "wheel-rail contact" in status and "aliases" in status
    assert len(reasons) == 3      # contact period, bridge period, output interval


def test_contact_and_bridge_frequencies():
    scn = _scn("paper_bridge.toml")
    w = health.contact_frequency(scn)
    assert 170 < w / (2 * np.pi) < 190            # Hertz spring of ~1.5e9 N/m on 1200 kg
    assert health.contact_frequency(_scn("hslm_a1.toml")) is None       # moving loads
    assert health.contact_frequency(_scn("quickstart.toml")) is None    # rigid contact
    assert health.bridge_frequency(scn) == pytest.approx(9 * 5.98, rel=0.01)   # f3 of the girder


# --- each check can fail --------------------------------------------------------------------
def _monitor(nw=4, **kw):
    mon = SimpleNamespace(started=True, h=1e-3, energy_error=0.0, energy_error_max=0.0, work_abs=1e3,
                          residual_max=1e-9, residual_time=0.1, residual_wheel=1, rail_step_max=1e-6,
                          rail_peak=1e-3, contact_losses=np.zeros(nw, int),
                          contact_loss_steps=np.zeros(nw, int), longest_loss_steps=np.zeros(nw, int),
                          static_load=np.full(nw, 7e4), static_deflection=np.zeros(nw),
                          q_peak=np.full(nw, 9e4))
    for k, v in kw.items():
        setattr(mon, k, v)
    return mon


def _ds(nw=4, **peaks):
    data = {k: ("span" if "mid" in k else "car", np.atleast_1d(v)) for k, v in peaks.items()}
    return xr.Dataset(data, coords={"wheel": np.arange(1, nw + 1)}, attrs={"status": "ok"})


def _checks(scn, mon, ds, level="suspect"):
    return {f.check for f in health.findings(scn, mon, ds) if f.level == level}


def test_a_healthy_made_up_run_is_ok():
    scn = _scn("coupling_slab.toml", "run.coupling=gauss-seidel")
    ds, status, reasons = health.assess(scn, _monitor(), _ds(peak_mid_az=0.2, peak_car_az=0.1))
    assert status == "ok" and reasons == [] and ds.attrs["status"] == "ok"
    assert "wheel_contact_losses" in ds and json.loads(ds.attrs["health_reasons"]) == []


@pytest.mark.parametrize("case, check", [
    (dict(energy_error_max=100.0), "energy"),
    (dict(residual_max=5e-4), "residual"),
    (dict(contact_losses=np.array([1, 0, 0, 0]), contact_loss_steps=np.array([5, 0, 0, 0]),
          longest_loss_steps=np.array([5, 0, 0, 0])), "contact"),
    (dict(q_peak=np.array([9e4, 3e5, 9e4, 9e4])), "peaks"),
])
def test_each_monitor_check_can_fail(case, check):
    scn = _scn("coupling_slab.toml", "run.coupling=gauss-seidel")
    assert _checks(scn, _monitor(**case), _ds()) == {check}


def test_the_residual_is_judged_for_explicit_schemes_only():
    mon = _monitor(residual_max=5e-4)
    assert _checks(_scn("coupling_slab.toml"), mon, _ds()) == set()     # iqn-ils: its own tolerance


def test_allowed_contact_loss_is_information_unless_long():
    scn = _scn("coupling_slab.toml", "run.allow_contact_loss=true")
    short = dict(contact_losses=np.array([2, 0, 0, 0]), contact_loss_steps=np.array([20, 0, 0, 0]),
                 longest_loss_steps=np.array([12, 0, 0, 0]))
    assert _checks(scn, _monitor(**short), _ds()) == set()
    assert _checks(scn, _monitor(**short), _ds(), "note") >= {"contact"}
    long = {**short, "longest_loss_steps": np.array([150, 0, 0, 0])}
    assert _checks(scn, _monitor(**long), _ds()) == {"contact"}


@pytest.mark.parametrize("peaks", [dict(peak_mid_az=23.4), dict(peak_mid_ay=30.0), dict(peak_car_az=12.0),
                                   dict(peak_car_ay=10.5)])
def test_each_peak_bound_can_fail(peaks):
    scn = _scn("coupling_slab.toml")
    assert _checks(scn, _monitor(), _ds(**peaks)) == {"peaks"}


def test_each_step_check_can_fail():
    assert _checks(_scn("coupling_slab.toml", "run.macro_step=0.002", "run.output_interval=0.002"),
                   None, _ds()) == {"macro_step"}        # ω_c h = 2.25: the contact, not the bridge
    assert _checks(_scn("quickstart.toml", "run.macro_step=0.004", "run.output_interval=0.004"),
                   None, _ds()) == {"macro_step"}        # rigid contact: the bridge's 53.8 Hz
    assert _checks(_scn("quickstart.toml", "run.output_interval=0.01"), None, _ds()) == {"output_interval"}


def test_a_failed_run_stays_failed():
    scn = _scn("coupling_slab.toml", "run.coupling=gauss-seidel")
    ds = _ds(peak_mid_az=23.4)
    ds.attrs["status"] = "failed: t = 0.3 s: not finite"
    ds, status, reasons = health.assess(scn, _monitor(), ds)
    assert status == ds.attrs["status"] == "failed: t = 0.3 s: not finite" and reasons


# --- the monitor ------------------------------------------------------------------------------
class _FakeExchange:
    """Two wheels; rail moving as a sine; the vehicle saw last step's rail (Gauss–Seidel lag)."""

    def __init__(self, lag: bool, q=None):
        self.h, self.t0, self.n = 1e-3, 0.0, 0
        self.bridge = SimpleNamespace(track=(0.0, 100.0))
        self.lag, self.q = lag, q
        self._set(0)

    def time(self, n):
        return self.t0 + n * self.h

    def _rail(self, n):
        z = -1e-3 + 1e-4 * np.sin(2 * np.pi * 20 * n * self.h)
        vz = 1e-4 * 2 * np.pi * 20 * np.cos(2 * np.pi * 20 * n * self.h)
        return np.array([[0.0, 0.0], [z, z], [0.0, 0.0], [vz, vz]])

    def _set(self, n):
        q = 7e4 if self.q is None else self.q(n)
        self.wheels = np.array([[10.0, 10.0], [0.0, 0.0], [-7e4, -7e4], [q, q], [0.0, 0.0]])
        self.rail = self._rail(n)
        self.vehicle_rail = self._rail(n - 1 if self.lag and n else n)
        self.bridge_forces = self.wheels[1:3].copy()

    def step(self, n):
        self._set(n)


def _drive(ex, steps=100):
    mon = HealthMonitor()
    mon.start(ex)
    mon.observe(ex, 0)
    for n in range(1, steps + 1):
        ex.step(n)
        mon.observe(ex, n)
    mon.finish(ex, steps)
    return mon


def test_the_monitor_measures_energy_error_and_residual():
    exact = _drive(_FakeExchange(lag=False))
    assert exact.energy_error == 0.0 and exact.residual_max == 0.0 and exact.work_abs > 0
    lagged = _drive(_FakeExchange(lag=True))
    ex = _FakeExchange(lag=True)
    expect = sum(ex.h * 2 * -7e4 * (ex._rail(n - 1)[3, 0] - ex._rail(n)[3, 0]) for n in range(1, 101))
    assert lagged.energy_error == pytest.approx(expect, rel=1e-12)
    assert lagged.residual_max == pytest.approx(np.max(np.abs(np.diff([ex._rail(n)[1, 0] for n in range(101)]))))
    assert lagged.static_load.tolist() == [7e4, 7e4]


def test_the_monitor_counts_contact_losses():
    lost = {*range(10, 15), *range(40, 43)}
    mon = _drive(_FakeExchange(lag=False, q=lambda n: 0.0 if n in lost else 7e4))
    assert mon.contact_losses.tolist() == [2, 2]
    assert mon.contact_loss_steps.tolist() == [8, 8] and mon.longest_loss_steps.tolist() == [5, 5]


# --- real crossings ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def unstable(fmus):
    return run(_scn("coupling_slab.toml", "run.coupling=gauss-seidel"))


@pytest.mark.fmu
def test_explicit_coupling_on_the_slab_track_is_suspect(unstable):
    """Known unstable: mid-span acceleration 23.4 m/s² against 0.20 with IQN-ILS, MN wheel loads,
    contact lost."""
    ds = unstable.dataset
    status = ds.attrs["status"]
    assert status.startswith(("suspect: ", "failed: ")), status
    if status.startswith("suspect"):
        reasons = " ".join(json.loads(ds.attrs["health_reasons"]))
        for key in ("energy error", "interface residual", "contact lost", "wheel load", "mid-span"):
            assert key in reasons, (key, reasons)
        assert int(ds["wheel_contact_losses"].sum()) > 0 and float(ds["wheel_contact_loss_time"].max()) > 0


@pytest.mark.fmu
def test_peaks_csv_and_plots_carry_the_status(unstable, tmp_path):
    files = write_results(unstable, tmp_path, plots=True)
    lines = (tmp_path / "peaks.csv").read_text().splitlines()
    assert lines[0] == "# status: " + unstable.dataset.attrs["status"] and lines[1] == "quantity,where,value,unit"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in files)   # no temporaries
    assert xr.open_dataset(tmp_path / "results.nc").attrs["status"].startswith("suspect")


@pytest.mark.fmu
def test_a_healthy_crossing_is_ok(fmus):
    ds = run(_scn("coupling_girder.toml")).dataset
    assert ds.attrs["status"] == "ok", ds.attrs["status"]
    assert ds.attrs["health_energy_error_max_J"] < 1e-4 * ds.attrs["health_interface_work_J"]
    assert int(ds["wheel_contact_losses"].sum()) == 0


@pytest.mark.slow
@pytest.mark.fmu
@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_every_shipped_scenario_runs_ok(fmus, path):
    ds = run(load_scenario(path)).dataset
    assert ds.attrs["status"] == "ok", ds.attrs["status"]
