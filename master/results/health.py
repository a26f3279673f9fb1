"""Run health (issue 18): a crossing's status, ``ok``, ``suspect: <reasons>`` or ``failed: <reason>``.

:func:`assess` turns what the :class:`~master.cosim.health.HealthMonitor` measured, the
scenario and the dataset into (status, reasons), writes ``ds.attrs["status"]`` and adds the
health variables; :func:`static_findings` are the checks that need only the scenario (macro
step and output interval against the shortest relevant periods), cheap enough to run for
every shipped scenario. Every threshold below is documented, with its reasoning and source,
in ``docs/health.md``.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import xarray as xr

from master.cosim.health import HealthMonitor
from master.scenario.resolve import read_config
from master.scenario.spec import Scenario

EXPLICIT = ("gauss-seidel", "gauss-seidel-bridge-first", "gauss-seidel-extrapolated", "jacobi",
            "jacobi-extrapolated")
G = 9.81                       # m/s²

# --- thresholds (docs/health.md gives each one's reasoning and source) ---------------------
ENERGY_TOL = 0.05              # |coupling energy error| / interface work
RESIDUAL_TOL = 0.1             # explicit schemes: interface residual / largest rail displacement
LOSS_LONG_S = 0.1              # s: a single contact loss longer than this is suspect even if allowed
WHEEL_LOAD_FACTOR = 3.0        # peak normal force / static wheel load
DECK_AZ_MAX = 1.0 * G          # m/s²: vertical mid-span acceleration (the girder would lift off)
DECK_AY_MAX = 2.0 * G          # m/s²: lateral mid-span acceleration
CAR_ACC_MAX = 1.0 * G          # m/s²: car-body acceleration
CONTACT_OMEGA_H = 2.0          # ω_c·h: explicit stability limit of the contact oscillator
STEPS_PER_PERIOD = 10          # macro steps per period of the highest relevant bridge frequency
F_ACC_FLOOR = 30.0             # Hz: EN 1990 A2.4.4.2.1: max(30 Hz, 1.5 f1, f3)
# typical values of the 3D ICE-3 (vehicle_type "ice3_3d") for the Hertz contact frequency
ICE3_WHEEL_LOAD = 78.5e3       # N: tractor static wheel load (m_c/8 + m_t/4 + m_w/2) g, Table 4
ICE3_WHEEL_MASS = 1200.0       # kg: half a wheelset, m_w = 2400 kg, paper Table 4
LM_HERTZ_G = 4.22e-8           # m/N^(2/3): LM tread, 3.86e-8 R^-0.115 at R = 0.46 m (Zhai 2020)


@dataclass(frozen=True)
class Finding:
    """One health check's verdict: ``level`` "suspect" (changes the status) or "note"
    (information in ``ds.attrs["health_notes"]``), ``check`` its name, ``text`` the reason."""
    check: str
    level: str
    text: str


def contact_frequency(scn: Scenario, static_load: float | None = None) -> float | None:
    """Angular frequency (rad/s) of the stiffest wheel–rail contact oscillator the scenario's
    vehicle has: a wheel's share of the unsprung mass on its contact spring against a rigid
    rail (the shortest wheelset-on-rail period); None when the contact is rigid (the wheel
    follows the rail) or there is none (moving loads)."""
    v = scn.vehicle
    if v.vehicle_type == "ice3_3d":
        p = static_load if static_load and static_load > 0 else ICE3_WHEEL_LOAD
        k_hertz = 1.5 * p ** (1.0 / 3.0) / LM_HERTZ_G        # dN/dδ of N = (δ/G)^(3/2)
        return math.sqrt(k_hertz / ICE3_WHEEL_MASS)
    if v.vehicle_type == "sprung_mass" and v.config:
        t = read_config(v.config).get("sprung_mass", {})
        kc = np.atleast_1d(np.asarray(t.get("contact_stiffness", 0.0), dtype=float))
        mu = np.atleast_1d(np.asarray(t.get("unsprung_mass", 0.0), dtype=float))
        kc, mu = np.broadcast_arrays(kc, mu)
        ok = (kc > 0) & (mu > 0)
        return float(np.sqrt(kc[ok] / mu[ok]).max()) if ok.any() else None
    return None


def bridge_frequency(scn: Scenario) -> float:
    """The highest bridge frequency that matters for deck accelerations (Hz), EN 1990
    A2.4.4.2.1: max(30 Hz, 1.5 f1, f3) with f_n = (nπ/L)²·√(EI/m)/(2π) of the bare
    simply supported girder (m = ρA; the track's mass only lowers it: an upper bound)."""
    b = scn.bridge
    f1 = (math.pi / b.span_length) ** 2 * math.sqrt(b.girder_E * b.girder_Iy / (b.girder_rho * b.girder_A)) \
        / (2 * math.pi)
    return max(F_ACC_FLOOR, 1.5 * f1, 9.0 * f1)


def static_findings(scn: Scenario, static_load: float | None = None) -> list[Finding]:
    """The checks that need only the scenario: the macro step against the contact period
    and the bridge period that matters, the output interval against the latter."""
    h, dt_out = scn.run.macro_step, scn.run.output_interval
    out = []
    w = contact_frequency(scn, static_load)
    if w is not None and w * h > CONTACT_OMEGA_H:
        out.append(Finding("macro_step", "suspect",
                           f"macro step {h:g} s too long for the wheel-rail contact: "
                           f"omega*h = {w * h:.3g} > {CONTACT_OMEGA_H:g} (contact period "
                           f"{2 * math.pi / w * 1e3:.3g} ms)"))
    f = bridge_frequency(scn)
    if h > 1.0 / (STEPS_PER_PERIOD * f):
        out.append(Finding("macro_step", "suspect",
                           f"macro step {h:g} s does not resolve the bridge's {f:.3g} Hz "
                           f"(needs <= {1.0 / (STEPS_PER_PERIOD * f):.3g} s)"))
    if dt_out > 1.0 / (2.0 * f):
        out.append(Finding("output_interval", "suspect",
                           f"output interval {dt_out:g} s aliases the bridge's {f:.3g} Hz "
                           f"(Nyquist {1.0 / (2.0 * f):.3g} s): recorded histories miss the "
                           "acceleration peaks"))
    elif dt_out > 1.0 / (STEPS_PER_PERIOD * f):
        miss = 1.0 - math.cos(math.pi * dt_out * f)
        out.append(Finding("output_interval", "note",
                           f"output interval {dt_out:g} s: recorded acceleration histories can miss "
                           f"up to {100 * miss:.0f} % of a {f:.3g} Hz peak (peaks.csv is taken at "
                           "every macro step)"))
    return out


def _coupling_findings(scn: Scenario, mon: HealthMonitor) -> list[Finding]:
    out = []
    scale = max(mon.work_abs, 1e-30)
    ratio = mon.energy_error_max / scale
    if mon.work_abs > 0 and ratio > ENERGY_TOL:
        out.append(Finding("energy", "suspect",
                           f"coupling energy error {mon.energy_error_max:.3g} J is {100 * ratio:.3g} % "
                           f"of the interface work {mon.work_abs:.3g} J (limit {100 * ENERGY_TOL:g} %)"))
    d0 = mon.rail_peak
    if scn.run.coupling in EXPLICIT and d0 > 0 and mon.residual_max > RESIDUAL_TOL * d0:
        out.append(Finding("residual", "suspect",
                           f"interface residual {mon.residual_max:.3g} m (wheel {mon.residual_wheel}, "
                           f"t = {mon.residual_time:.4g} s) is {mon.residual_max / d0:.3g} x the largest "
                           f"rail displacement {d0:.3g} m (limit {RESIDUAL_TOL:g})"))
    return out


def _contact_findings(scn: Scenario, mon: HealthMonitor) -> list[Finding]:
    out = []
    n_lost = int(mon.contact_losses.sum())
    if n_lost:
        k = int(np.argmax(mon.contact_loss_steps))
        total = float(mon.contact_loss_steps.sum()) * mon.h
        longest = float(mon.longest_loss_steps.max()) * mon.h
        text = (f"contact lost {n_lost} times on {int((mon.contact_losses > 0).sum())} wheels, "
                f"{total:.3g} s in all, longest {longest:.3g} s (most: wheel {k + 1})")
        if not scn.run.allow_contact_loss:
            out.append(Finding("contact", "suspect", text + " (run.allow_contact_loss is false)"))
        elif longest > LOSS_LONG_S:
            out.append(Finding("contact", "suspect", text + f" (a loss longer than {LOSS_LONG_S:g} s)"))
        else:
            out.append(Finding("contact", "note", text + " (allowed)"))
    p0 = mon.static_load
    live = p0 > 0
    if live.any():
        f = mon.q_peak[live] / p0[live]
        k = int(np.argmax(f))
        if f[k] > WHEEL_LOAD_FACTOR:
            wheel = int(np.flatnonzero(live)[k]) + 1
            out.append(Finding("peaks", "suspect",
                               f"wheel load {mon.q_peak[wheel - 1]:.3g} N on wheel {wheel} is {f[k]:.3g} x "
                               f"its static load (limit {WHEEL_LOAD_FACTOR:g})"))
    return out


def _peak_findings(ds: xr.Dataset) -> list[Finding]:
    out = []
    for name, limit, what in (("peak_mid_az", DECK_AZ_MAX, "vertical mid-span acceleration"),
                              ("peak_mid_ay", DECK_AY_MAX, "lateral mid-span acceleration"),
                              ("peak_car_az", CAR_ACC_MAX, "vertical car-body acceleration"),
                              ("peak_car_ay", CAR_ACC_MAX, "lateral car-body acceleration")):
        if name in ds and ds[name].size:
            v = ds[name].values
            i = int(np.argmax(v))
            if v[i] > limit:
                where = ds[name].dims[0]
                out.append(Finding("peaks", "suspect", f"{what} {v[i]:.3g} m/s2 ({where} {i + 1}) "
                                                       f"beyond {limit:.3g} m/s2"))
    return out


def findings(scn: Scenario, mon: HealthMonitor | None, ds: xr.Dataset) -> list[Finding]:
    """Every check's findings for one crossing (monitor None or not started: the static ones
    and the dataset's peaks only)."""
    started = mon is not None and mon.started
    load = float(np.max(mon.static_load)) if started and mon.static_load.size else None
    out = static_findings(scn, load)
    if started:
        out += _coupling_findings(scn, mon) + _contact_findings(scn, mon)
    return out + _peak_findings(ds)


def status_of(previous: str, found: list[Finding]) -> tuple[str, list[str]]:
    """(status, reasons): a failed run stays failed; else suspect with the suspect reasons,
    or ok."""
    reasons = [f.text for f in found if f.level == "suspect"]
    if previous.startswith("failed"):
        return previous, reasons
    return ("suspect: " + "; ".join(reasons) if reasons else "ok"), reasons


def _health_vars(mon: HealthMonitor, ds: xr.Dataset) -> xr.Dataset:
    if "wheel" not in ds.dims or ds.sizes["wheel"] != mon.contact_losses.size:
        return ds
    data = {"wheel_contact_losses": ("wheel", mon.contact_losses,
                                     {"units": "1", "long_name": "contact losses (Q <= 0 on the track)"}),
            "wheel_contact_loss_time": ("wheel", mon.contact_loss_steps * mon.h,
                                        {"units": "s", "long_name": "total time without contact"}),
            "wheel_static_load": ("wheel", mon.static_load,
                                  {"units": "N", "long_name": "static wheel load -Fz after initialization"})}
    return ds.assign(data)


def assess(scn: Scenario, mon: HealthMonitor | None, ds: xr.Dataset) -> tuple[xr.Dataset, str, list[str]]:
    """Judge one crossing: returns (dataset, status, reasons) with ``ds.attrs["status"]`` set
    (``ok``, ``suspect: r1; r2`` or the unchanged ``failed: ...``), ``health_reasons`` and
    ``health_notes`` (JSON lists of strings), the health figures as ``health_*`` attributes
    and the per-wheel contact-loss variables."""
    found = findings(scn, mon, ds)
    status, reasons = status_of(str(ds.attrs.get("status", "ok")), found)
    if mon is not None and mon.started:
        ds = _health_vars(mon, ds)
        ds.attrs.update({"health_energy_error_J": mon.energy_error,
                         "health_energy_error_max_J": mon.energy_error_max,
                         "health_interface_work_J": mon.work_abs, "health_residual_max_m": mon.residual_max,
                         "health_rail_step_max_m": mon.rail_step_max, "health_rail_peak_m": mon.rail_peak,
                         "health_contact_losses": int(mon.contact_losses.sum())})
    w = contact_frequency(scn, float(np.max(mon.static_load)) if mon is not None and mon.started
                          and mon.static_load.size else None)
    ds.attrs["health_contact_omega_h"] = float(w * scn.run.macro_step) if w else 0.0
    ds.attrs["health_bridge_f_acc_Hz"] = bridge_frequency(scn)
    ds.attrs["status"] = status
    ds.attrs["health_reasons"] = json.dumps(reasons)
    ds.attrs["health_notes"] = json.dumps([f.text for f in found if f.level == "note"])
    return ds, status, reasons
