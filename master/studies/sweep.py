"""Parameter sweeps of the paper (§3.2-3.4, Figs. 9-11): the maximum car-body and
mid-span accelerations against PGA, creep amplitude and train speed.

A sweep is a scenario with a ``[sweep]`` section (``master.scenario.load.SweepSpec``): the
abscissa ``x`` ("section.key") over ``x_values`` and optionally one curve per value of a
second key. At each point the scenario is the base one with those keys replaced, and
the statistic is

* ``npem`` (the paper): a ``[study]``-configured NPEM study over the KLE track; the
  reported value is the paper's "maximum value of system response", max |μ ± 3σ| of the
  acceleration history (``master.uq.npem.max_response``), plus the peak of the mean and of
  the standard deviation. Each point is its own resumable study (``<out>/points/<label>``).
* ``mcs``: the same quantities from a Monte Carlo study of ``[study] samples`` crossings per
  point (``--set study.samples=N``): unbiased, with the sampling error of N (the standard error
  of μ is σ/√N, of σ about σ/√(2(N-1))), for when 2n + 1 NPEM runs per point are out of reach
  (the paper's 261 at 130 variables). Each point is its own resumable study as for npem.
  Every point draws the same samples ([study] seed) on the same track field: common random
  numbers, so the change from one point to the next is known much better than each
  point's own standard error (the sampling errors of neighbouring points are correlated).
* ``cv``: the ``mcs`` statistic with a control variate. Per curve one control study is run
  at the *control point*: the base scenario with the curve's value and the scenario's own
  value of x (e.g. the paper's 0.2 g and 8 mm at each speed); ``[sweep] control`` "linear"
  (default: the n + 1-run linear design, ``master.uq.npem.linear_design``) or "npem" (the
  [study] univariate NPEM, 2n + 1 runs). On the paper case the linear surrogate follows the
  Monte Carlo crossings as closely as the NPEM's (residual spread 11.8 % of the car-body
  lateral std for both, 0.45 against 0.37 % for the mid-span vertical acceleration), so
  the cheaper control costs no precision. Its surrogate g(ξ) (the
  function whose mean and variance the study is exactly, ``master.uq.mcs.NpemSurrogate``) is
  evaluated at every Monte Carlo sample of every point of that curve, and the moments are
  the difference estimates μ̂ = E g + mean(y − g), σ̂² = Var g + s²(y) − s²(g)
  (``master.uq.mcs.cv_moments`` with β = 1). Where the random part of the response changes
  little along x (PGA and creep shift the deterministic rail shape), y − g has a small
  spread and a handful of samples per point give the moments to a small standard error,
  stored per point (``se_max_*``). The control studies live in ``<out>/../controls/<hash>``
  (hash of the control scenario, whatever the sweep's name), so sweeps that share a control
  point (Figs. 9 and 10 at the paper's 0.2 g, 8 mm) run it once. x must not change the
  crossing's duration (not the speed: put it in ``curves``).
* ``centre``: one crossing at ξ = 0, i.e. the creep + seismic rail deformation without
  the random part (the NPEM centre point): the deterministic trend at 1/(2n+1) of the
  cost, for screening; the reported value is the peak |acceleration|.

Results go to ``<out>/sweep.nc`` (dims ``curve`` × ``x``) and ``<out>/sweep.png`` (four
panels as the paper's figures, limits drawn). Finished points are never recomputed.
"""
from __future__ import annotations

import logging

import functools
import itertools
import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import xarray as xr

from master.errors import TtbiError
from master.scenario.spec import SWEEP_STATISTICS, Scenario
from master.scenario.load import sweep_target
from master.uq.study import scenario_key, config_record, with_configs
from master.excitation.irregularity import random_field
from master.fmi.pool import fmu_paths
from master.fmi.shipping import pack
from master.scenario.spec import SweepSpec
from master.uq.executor import Execution, run_points
from master.uq.mcs import NpemSurrogate, cv_moments, load_histories
from master.uq.npem import design, max_response
from master.uq.store import Sample, SampleError, atomic_write, fail_path, finished, sample_path
from master.uq.study import crossing, prepare_folder, recent_rate, run_study, study_root

log = logging.getLogger(__name__)

# (history, axis, label); the paper's panels a-d
QUANTITIES = (("car_ay", "car", "car-body lateral acceleration"),
              ("car_az", "car", "car-body vertical acceleration"),
              ("mid_ay", "span", "mid-span lateral acceleration"),
              ("mid_az", "span", "mid-span vertical acceleration"))
# m/s²: car body 1.3 (the paper's §3.2 limit, lateral and vertical); bridge deck vertical
# 5.0 for direct-fastened (slab) track, EN 1990:2002/A1:2005 A2.4.4.2.1(4)P (3.5 ballasted).
# No lateral deck-acceleration limit is drawn: EN 1990 A2 limits the lateral frequency
# (> 1.2 Hz) and deflection, not the acceleration.
LIMITS = {"car_ay": (1.3, "paper §3.2"), "car_az": (1.3, "paper §3.2"),
          "mid_az": (5.0, "EN 1990 A2.4.4.2.1, direct-fastened track")}


def _label(assignments: dict) -> str:
    """"key=value,..." of a point's {"section.key": value}."""
    return ",".join(f"{k.partition('.')[2]}={float(v):g}" for k, v in assignments.items())


def grid(scn: Scenario) -> list[tuple[str, dict]]:
    """The sweep's points in order: [(label, {"section.key": value})], the curve key
    outermost."""
    sw = scn.sweep
    if not sw.active:
        raise TtbiError(f"{scn.path}: no [sweep] section (x, x_values) in the scenario")
    curves = [(sw.curves, v) for v in sw.curve_values] if sw.curves else [None]
    pts = []
    for c, x in itertools.product(curves, sw.x_values):
        a = {} if c is None else {c[0]: c[1]}
        a[sw.x] = x
        pts.append((_label(a), a))
    return pts


def point_scenario(scn: Scenario, assignments: dict) -> Scenario:
    """``scn`` with the keys of ``assignments`` ({"section.key": value}) replaced; the run
    name gets the point's label."""
    out = scn
    for name, value in assignments.items():
        section, key, factor = sweep_target(name)
        spec = getattr(out, section)
        typ = spec.__dataclass_fields__[key].type
        val = int(value) if typ == "int" else float(value) * factor
        if section == "vehicle" and key == "speed" and not val > 0:
            raise TtbiError(f"{scn.path}: [sweep] {name} = {value}: a speed must be > 0")
        if section == "deformation" and key == "pga_g" and val < 0:
            raise TtbiError(f"{scn.path}: [sweep] {name} = {value}: a PGA must be >= 0")
        out = replace(out, **{section: replace(spec, **{key: val})})
    return replace(out, run=replace(out.run, name=f"{scn.run.name}[{_label(assignments)}]"))


def control_scenario(scn: Scenario, curve: dict) -> Scenario:
    """The control point of a ``cv`` sweep's curve: ``scn`` with the curve key set (``curve``
    {"section.key": value}, empty without curves) and its own x; run name "control" and no
    [sweep], so that two sweeps with the same control point have the same control study."""
    c = point_scenario(scn, curve)
    study = c.study
    if scn.sweep.control == "linear":
        study = replace(study, dimension_reduction="linear")
    return replace(c, run=replace(c.run, name="control"), sweep=SweepSpec(), study=study)


def control_folder(scn: Scenario, out_dir, cscn: Scenario) -> Path:
    """``<parent of the sweep's output root>/controls/<12 hex digits>``: the hash of the control
    scenario and its config files, so that sweeps under one root share control studies."""
    import hashlib

    key = json.dumps({"scenario": scenario_key(cscn), "configs": config_record(cscn),
                      "study": {"order": cscn.study.order,
                                "dimension_reduction": cscn.study.dimension_reduction}}, sort_keys=True)
    return study_root(scn, out_dir).parent / "controls" / hashlib.sha256(key.encode()).hexdigest()[:12]


def control_points(scn: Scenario, out_dir) -> list[tuple[str, Scenario, Path]]:
    """(label, control scenario, its study root) per curve of a ``cv`` sweep (one without
    curves); the control's NPEM/linear study is ``<root>/npem``."""
    sw = scn.sweep
    out = []
    for cval in (sw.curve_values if sw.curves else [None]):
        cscn = control_scenario(scn, {} if cval is None else {sw.curves: cval})
        label = "control" + ("" if cval is None else f" {_label({sw.curves: cval})}")
        out.append((label, cscn, control_folder(scn, out_dir, cscn)))
    return out


def _point_folder(folder: Path, label: str) -> Path:
    """The study root of the sweep point ``label`` (e.g. ``pga_g=0.2``) in the sweep folder."""
    return folder / "points" / label.replace("=", "_")


def _runs(scn: Scenario, statistic: str, dim: int) -> tuple[int, int]:
    """(runs per point, runs per control study) of a sweep with ``dim`` random variables."""
    if statistic == "centre":
        return 1, 0
    if statistic == "mcs":
        return scn.study.samples, 0
    if statistic == "npem":
        return len(design(dim, scn.study.order, scn.study.dimension_reduction).points), 0
    cst = control_scenario(scn, {}).study
    return scn.study.samples, len(design(dim, cst.order, cst.dimension_reduction).points)


def _cv_value(npem_folder: Path, mcs_folder: Path, sw, surrogates: dict):
    """{quantity: (max |μ ± 3σ|, peak |μ|, peak σ, standard error of the max)} of one point
    from its MCS samples with the control's NPEM surrogate (module docstring). The standard
    error of the max is that of μ̂ ± 3σ̂ at the time of the max, the errors of μ̂ and σ̂ taken
    as uncorrelated (exact for a Gaussian residual y − g). ``surrogates`` caches the control's
    surrogates by (folder, quantity, component): the points of a curve share them."""
    import math

    out = {}
    meta = json.loads((mcs_folder / "study.json").read_text())
    xi_all = np.load(mcs_folder / "points.npy")
    wanted = [(q, sw.car if axis == "car" else sw.span) for q, axis, _ in QUANTITIES]
    hist = load_histories(mcs_folder, wanted)      # each sample file read once
    for q, k in wanted:
        key = (npem_folder, q, k)
        if key not in surrogates:
            surrogates[key] = NpemSurrogate(npem_folder, q, k)
        sur = surrogates[key]
        if sur.scenario["irregularity"] != meta["scenario"]["irregularity"] or sur.design.n != meta["dim"]:
            raise TtbiError(f"{mcs_folder}: its [irregularity] differs from the control's in {npem_folder}: "
                            f"the control variate needs the same random variables")
        h = hist[(q, k)]
        if h["x"].shape[1] != sur.H.shape[1]:
            raise TtbiError(f"{mcs_folder}: {h['x'].shape[1]} output times against the control's "
                            f"{sur.H.shape[1]}: the cv statistic needs x not to change the crossing's "
                            f"duration (put the speed in [sweep] curves)")
        c = cv_moments(h["x"], sur.g(xi_all[h["indices"]]), sur.mean, sur.var, beta=1.0)
        env = max_response(c["mean"], c["std"], axis=None)
        j = int(np.argmax(env))
        se = math.sqrt(c["mean_se"][j] ** 2 + 9 * c["std_se"][j] ** 2) if c["std"][j] > 0 else float(c["mean_se"][j])
        out[q] = (float(env[j]), float(np.max(np.abs(c["mean"]))), float(np.max(c["std"])), se)
    return out


def planned_crossings(scn: Scenario, statistic: str, dim: int) -> str:
    """One line: how many crossings the sweep runs (finished ones are not run again), so that
    a sweep set up with far too many samples per point is seen before it starts."""
    sw = scn.sweep
    n_pts = len(sw.x_values) * (len(sw.curve_values) if sw.curves else 1)
    n_curves = len(sw.curve_values) if sw.curves else 1
    per_point, per_control = _runs(scn, statistic, dim)
    if statistic == "centre":
        return f"sweep: {n_pts} points x 1 crossing = {n_pts} crossings"
    if statistic == "npem":
        return f"sweep: {n_pts} points x {per_point} NPEM runs = {n_pts * per_point} crossings"
    if statistic == "mcs":
        return f"sweep: {n_pts} points x {per_point} Monte Carlo samples = {n_pts * per_point} crossings"
    return (f"sweep: {n_curves} control studies ({sw.control}) x {per_control} runs + {n_pts} points x "
            f"{per_point} Monte Carlo samples = {n_curves * per_control + n_pts * per_point} crossings "
            f"(controls shared with other sweeps are run once)")


def _centre_crossing(scn, xi, *, scenarios, dim, field=None, fmus=None):
    """Point ``int(xi[0])`` of the sweep at ξ = 0 (module level: Dask pickles it); ``fmus``:
    the FMUs shipped as bytes to Dask workers."""
    return crossing(scenarios[int(xi[0])], np.zeros(dim), field, fmus)


@dataclass
class SweepResult:
    dataset: xr.Dataset
    folder: Path
    files: list
    failed: list


def _check_statistic(scn: Scenario, statistic: str) -> None:
    """Refuse a statistic that the scenario cannot support, saying why."""
    sw = scn.sweep
    if statistic not in SWEEP_STATISTICS:
        raise TtbiError(f"sweep statistic {statistic!r}: expected one of {', '.join(SWEEP_STATISTICS)}")
    if statistic == "cv" and sw.control == "npem" and scn.study.dimension_reduction != "univariate":
        raise TtbiError(f"{scn.path}: the cv statistic's npem control is a univariate NPEM study "
                        f"([study] dimension_reduction = 'univariate', or [sweep] control = 'linear')")
    if statistic == "cv" and sw.x in ("vehicle.speed", "vehicle.speed_kmh"):
        raise TtbiError(f"{scn.path}: the cv statistic compares histories at equal times: x = {sw.x!r} "
                        f"changes the crossing's duration; sweep the speed as [sweep] curves")
    if statistic == "cv" and scn.study.samples < 2:
        raise TtbiError(f"{scn.path}: the cv statistic needs [study] samples >= 2 per point")
    if statistic in ("npem", "mcs", "cv") and scn.irregularity.type != "kle":
        raise TtbiError(f"{scn.path}: the {statistic} statistic needs [irregularity] type = 'kle'")


def _centre_points(scn, pts, scns, folder, points, field, execution, values, failures) -> None:
    """The centre statistic: one crossing at xi = 0 per point, as the points of one study."""
    sw = scn.sweep
    fn = functools.partial(_centre_crossing, scenarios=scns, dim=field.dim if field is not None else 0)
    kwargs = {"field": field} if field is not None else {}
    if execution.in_process:
        fmu_paths(scn)                    # built here, before the first point
    else:
        kwargs["fmus"] = pack(scn)        # built and shipped; the points' FMUs are the scenario's
    run_points(scn, points, folder, fn=fn, desc=f"{scn.run.name} sweep", execution=execution, fn_kwargs=kwargs)
    for i in range(len(pts)):
        p = sample_path(folder, i)
        if p.is_file():
            s = Sample.from_npz(p)
            values[i] = {q: _centre_value(s.histories[q], s.dims[q], sw) for q, *_ in QUANTITIES}
        elif fail_path(folder, i).is_file():
            err = json.loads(fail_path(folder, i).read_text())["error"].splitlines()[0]
            failures.append({"point": pts[i][0], "error": err})


def _study_ok(scn, method, out_dir, execution, label, failures):
    """``run_study`` of one point or control (resumed where it was started); None, with the
    failure recorded, when it failed."""
    try:
        res = run_study(scn, method, out_dir=out_dir, resume=(out_dir / method / "study.json").is_file(),
                        plots=False, execution=execution)
    except (TtbiError, SampleError) as exc:
        failures.append({"point": label, "error": str(exc).splitlines()[0]})
        return None
    if res.dataset.attrs.get("status") != "ok":
        failures.append({"point": label, "error": res.dataset.attrs.get("status")})
        return None
    return res


def _study_points(scn, statistic, pts, scns, folder, out_dir, execution, values, failures) -> None:
    """The npem, mcs and cv statistics: one study per point (cv: and one control per curve)."""
    sw = scn.sweep
    controls = {}          # curve index -> NPEM folder of its control point (cv)
    nx = len(sw.x_values)
    surrogates = {}
    if statistic == "cv":
        for ci, (clabel, cscn, cfold) in enumerate(control_points(scn, out_dir)):
            log.info(f"sweep {clabel}: NPEM study in {cfold}")
            if _study_ok(cscn, "npem", cfold, execution, clabel, failures) is not None:
                controls[ci] = cfold / "npem"
    method = "mcs" if statistic == "cv" else statistic
    for i, ((label, _), pscn) in enumerate(zip(pts, scns)):
        if statistic == "cv" and i // nx not in controls:
            failures.append({"point": label, "error": "its curve's control study failed"})
            continue
        log.info(f"sweep point {i + 1}/{len(pts)}: {label}")
        pfolder = _point_folder(folder, label)
        res = _study_ok(pscn, method, pfolder, execution, label, failures)
        if res is None:
            continue
        if statistic == "cv":
            try:
                values[i] = _cv_value(controls[i // nx], pfolder / "mcs", sw, surrogates)
            except TtbiError as exc:
                failures.append({"point": label, "error": str(exc).splitlines()[0]})
            continue
        value = _mcs_value if method == "mcs" else _npem_value
        values[i] = {q: value(res.dataset, q, ax, sw) for q, ax, _ in QUANTITIES}


def run_sweep(scn: Scenario, statistic: str | None = None, *, out_dir=None, resume: bool = False,
              plots: bool = True, execution: Execution = Execution()) -> SweepResult:
    """Run every point of ``scn``'s sweep (see the module docstring). ``statistic``
    overrides ``[sweep] statistic``. A failed point is recorded (NaN in the results, its
    error in ``failures``) while the sweep goes on; ``execution.retry_failed`` (with
    ``resume``) runs recorded failures again."""
    sw = scn.sweep
    statistic = statistic or sw.statistic
    _check_statistic(scn, statistic)
    pts = grid(scn)
    folder = study_root(scn, out_dir) / f"sweep-{statistic}"
    scns = [point_scenario(scn, a) for _, a in pts]
    values = {}                      # (point index) -> {quantity: (value, mean peak, std peak)}
    failures = []
    field = None
    if scn.irregularity.type == "kle":
        field = random_field(scn)    # the same track field at every point (only x/curves vary)
    points = np.arange(len(pts), dtype=float)[:, None]
    meta = {"method": f"sweep-{statistic}", "dim": 1, "n_points": len(pts),
            "labels": [lab for lab, _ in pts], "scenario": scenario_key(scn)}
    meta = with_configs(meta, scn)
    prepare_folder(folder, meta, points, resume)     # a second sweep into the same folder needs --resume
    log.info(planned_crossings(scn, statistic, field.dim if field is not None else 0))
    if statistic == "centre":
        _centre_points(scn, pts, scns, folder, points, field, execution, values, failures)
    else:
        _study_points(scn, statistic, pts, scns, folder, out_dir, execution, values, failures)
    ds = _dataset(scn, pts, values, statistic, failures)
    files = [folder / "sweep.nc"]
    atomic_write(files[0], lambda f: f.write(ds.to_netcdf()))
    if plots:
        files.append(plot_sweep(ds, folder / "sweep.png"))
        if sw.curves:   # e.g. Fig. 11 (speed on the abscissa) from the points of Fig. 9
            files.append(plot_sweep(ds, folder / "sweep_by_curve.png", transpose=True))
    return SweepResult(ds, folder, files, failures)


def sweep_status(scn: Scenario, statistic: str | None = None, out_dir=None) -> dict:
    """Progress of a sweep (running, stopped or finished), read from its folders only:
    ``ttbi sweep SCENARIO --status``. Returns {"folder", "statistic", "rows": [(label, runs
    done, failed, runs planned)] (the control studies first, then the points; for centre one
    row), "done", "failed", "planned" (totals), "rate_per_h" (runs finished per hour over the
    last hour, all studies of the sweep together), "eta_h"}."""
    import math

    sw = scn.sweep
    statistic = statistic or sw.statistic
    folder = study_root(scn, out_dir) / f"sweep-{statistic}"
    if not (folder / "study.json").is_file():
        raise TtbiError(f"{folder}: no sweep there yet (run `ttbi sweep {scn.path} --statistic {statistic}` "
                        f"with the same --out)")
    pts = grid(scn)
    dim = 0
    if scn.irregularity.type == "kle":
        dim = random_field(scn).dim
    per_point, per_control = _runs(scn, statistic, dim) if dim or statistic == "centre" else (0, 0)
    studies = []                     # (label, study folder, runs planned)
    if statistic == "centre":
        studies.append(("points", folder, len(pts)))
    else:
        if statistic == "cv":
            studies += [(lab, cfold / "npem", per_control) for lab, _, cfold in control_points(scn, out_dir)]
        method = "mcs" if statistic == "cv" else statistic
        for label, _ in pts:
            studies.append((label, _point_folder(folder, label) / method, per_point))
    rows, stamps = [], []
    for label, f, n in studies:
        if (f / "study.json").is_file():
            n = int(json.loads((f / "study.json").read_text())["n_points"])
            ok, bad = finished(f, n)
            stamps += [sample_path(f, i).stat().st_mtime for i in ok]
        else:
            ok, bad = set(), set()
        rows.append((label, len(ok), len(bad), n))
    done, failed, planned = (sum(r[k] for r in rows) for k in (1, 2, 3))
    rate = recent_rate(stamps) if stamps else math.nan
    left = planned - done - failed
    return {"folder": folder, "statistic": statistic, "rows": rows, "done": done, "failed": failed,
            "planned": planned, "rate_per_h": rate * 3600,
            "eta_h": left / rate / 3600 if rate > 0 else math.nan}


def _centre_value(hist, dim, sw):
    k = (sw.car if dim == "car" else sw.span) - 1
    v = float(np.max(np.abs(hist[:, k])))
    return v, v, 0.0, np.nan


def _npem_value(ds, q, axis, sw):
    """(max, peak mean, peak std, standard error of the max: nan, none computed per point)."""
    sel = {axis: sw.car if axis == "car" else sw.span}
    return (float(ds[f"max_response_{q}"].sel(sel)), float(ds[f"peak_of_mean_{q}"].sel(sel)),
            float(ds[f"peak_of_std_{q}"].sel(sel)), np.nan)


def _mcs_value(ds, q, axis, sw):
    """``_npem_value`` of a Monte Carlo study with the standard error of the max: at the time
    t* of the max of |μ| + 3σ, SE = σ(t*) √(1/N + 9/(2(N − 1))), from SE(μ̂) = σ/√N and
    SE(σ̂) ≈ σ/√(2(N − 1)) (normal samples; the two nearly independent), N the study's
    finished crossings. It ignores that t* itself is estimated (the max of a noisy envelope
    is biased upward by about that SE)."""
    value = _npem_value(ds, q, axis, sw)
    sel = {axis: sw.car if axis == "car" else sw.span}
    mu, sd = ds[f"mean_{q}"].sel(sel).values, ds[f"std_{q}"].sel(sel).values
    n = int(ds.attrs.get("n_finished", 0))
    if n < 2 or not np.any(np.isfinite(mu)):
        return value
    k = int(np.nanargmax(np.abs(mu) + 3.0 * sd))
    return value[:3] + (float(sd[k] * np.sqrt(1.0 / n + 4.5 / (n - 1))),)


def _dataset(scn, pts, values, statistic, failures) -> xr.Dataset:
    sw = scn.sweep
    nc, nx = (len(sw.curve_values) if sw.curves else 1), len(sw.x_values)
    data = {}
    for j, (q, axis, label) in enumerate(QUANTITIES):
        arr = np.full((4, nc, nx), np.nan)
        for i in range(len(pts)):
            if i in values:
                arr[:, i // nx, i % nx] = values[i][q]
        which = f"car {sw.car}" if axis == "car" else f"span {sw.span}"
        u = {"units": "m/s2"}
        data[f"max_{q}"] = (("curve", "x"), arr[0], {**u, "long_name": f"max {label}, {which}"})
        data[f"peak_mean_{q}"] = (("curve", "x"), arr[1], {**u, "long_name": f"peak of the mean {label}"})
        data[f"peak_std_{q}"] = (("curve", "x"), arr[2], {**u, "long_name": f"peak of the std {label}"})
        data[f"se_max_{q}"] = (("curve", "x"), arr[3], {**u, "long_name": f"standard error of max {label} "
                                                          f"(cv and mcs statistics; nan otherwise)"})
    coords = {"x": ("x", np.asarray(sw.x_values, float), {"long_name": sw.x}),
              "curve": ("curve", np.asarray(sw.curve_values if sw.curves else [np.nan], float),
                        {"long_name": sw.curves or "-"})}
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({"statistic": statistic, "x_key": sw.x, "curve_key": sw.curves, "car": sw.car,
                     "span": sw.span, "failures": json.dumps(failures),
                     "n_points": len(pts), "n_done": len(values),
                     "limits": json.dumps({k: v for k, v in LIMITS.items()}),
                     "scenario": json.dumps(scenario_key(scn)),
                     "configs": json.dumps(config_record(scn)),
                     "definition": {"npem": "max |mu +- 3 sigma| of the history (paper section 3)",
                                    "mcs": f"max |mu +- 3 sigma| of the history, {scn.study.samples} Monte "
                                           f"Carlo samples per point",
                                    "cv": f"max |mu +- 3 sigma| of the history, {scn.study.samples} Monte "
                                          f"Carlo samples per point with the surrogate of the curve's "
                                          f"{sw.control} control study as control variate",
                                    "centre": "peak |history| of the crossing at xi = 0"}[statistic]})
    if statistic in ("mcs", "cv"):
        ds.attrs["samples_per_point"] = scn.study.samples
    if statistic == "cv":
        ds.attrs["control"] = sw.control
    return ds


def plot_sweep(ds: xr.Dataset, path: Path, transpose: bool = False) -> Path:
    """The paper's Figs. 9-11 layout: (a) car-body lateral, (b) car-body vertical, (c)
    mid-span lateral, (d) mid-span vertical acceleration against x, one line per curve
    value (``transpose``: against the curve key, one line per x value), limits dashed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(10.5, 7.0))
    x, cvals = ds["x"].values, ds["curve"].values
    xkey, ckey = ds.attrs["x_key"], ds.attrs["curve_key"]
    if transpose:
        x, cvals, xkey, ckey = cvals, x, ckey, xkey
    for ax, (q, axis, label), tag in zip(axes.ravel(), QUANTITIES, "abcd"):
        val = ds[f"max_{q}"].values.T if transpose else ds[f"max_{q}"].values
        se = ds[f"se_max_{q}"].values if f"se_max_{q}" in ds else np.full_like(val, np.nan)
        se = se.T if transpose else se
        for c, cv in enumerate(cvals):
            lab = f"{ckey.partition('.')[2]} = {cv:g}" if ckey else None
            line, = ax.plot(x, val[c], "o-", ms=4, lw=1.2, label=lab)
            if np.any(np.isfinite(se[c])):   # ± 2 standard errors (cv statistic)
                ax.errorbar(x, val[c], yerr=2 * np.nan_to_num(se[c]), fmt="none", ecolor=line.get_color(),
                            elinewidth=0.9, capsize=2)
        if np.all(~(np.abs(val) > 1e-9)):   # round-off only: say so instead of zooming into it
            ax.set_ylim(-0.05, 1.1 * LIMITS[q][0] if q in LIMITS else 1.0)
            ax.text(0.5, 0.5, "no response (< 1e-9 m/s²)", transform=ax.transAxes, ha="center",
                    fontsize=8, color="0.4")
        if q in LIMITS:
            lim, src = LIMITS[q]
            ax.axhline(lim, color="k", ls="--", lw=0.9, label=f"limit {lim:g} m/s² ({src})")
        which = f"car {ds.attrs['car']}" if axis == "car" else f"span {ds.attrs['span']}"
        ax.set_title(f"({tag}) {label}, {which}", fontsize=9)
        ax.set_xlabel(xkey)
        ax.set_ylabel("max (m/s²)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    n = ds.attrs.get("samples_per_point", "?")
    stat = {"npem": "max |μ ± 3σ| (NPEM)",
            "mcs": f"max |μ ± 3σ| (Monte Carlo, {n} samples per point)",
            "cv": f"max |μ ± 3σ| (Monte Carlo, {n} samples per point, control variate from the "
                  f"{ds.attrs.get('control', '?')} control study; bars ± 2 SE)",
            "centre": "peak of the crossing at ξ = 0 (no random track)"}[ds.attrs["statistic"]]
    fig.suptitle(f"{stat}; {ds.attrs['n_done']}/{ds.attrs['n_points']} points", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
