"""Scenario files: TOML read once into the frozen dataclasses of :mod:`master.scenario.spec`,
every problem reported at once, in the file's own keys and units. Relative paths are
relative to the scenario file.
"""
from __future__ import annotations

import math
import re
import tomllib
from dataclasses import fields, replace
from pathlib import Path

from master.errors import ScenarioError
from master.scenario.resolve import bridge_fmu_defaults, seismic_params_of
from master.scenario.spec import (SWEEP_SECTIONS, AftershockSpec, BridgeSpec, DeformationSpec,
                                  IrregularitySpec, RunSpec, Scenario, StudySpec, SweepSpec,
                                  VehicleSpec)
from vehicle_fmu.trains import get_train


_TYPES = {float: (int, float), int: (int,), str: (str,), bool: (bool,), dict: (dict,),
          list: (list,)}


def _fill(cls, table: dict, section: str, problems: list, where: str, renames=None):
    """Build dataclass ``cls`` from ``table``, appending problems (unknown keys, types)."""
    renames = renames or {}
    kwargs = {}
    fields = {f.name: f for f in cls.__dataclass_fields__.values()}
    for key, value in table.items():
        name = renames.get(key, key)
        if name not in fields:
            problems.append(f"{where}: [{section}] unknown key '{key}' "
                            f"(known: {', '.join(sorted(set(fields) | set(renames)))})")
            continue
        ftype = fields[name].type
        base = {"float": float, "int": int, "str": str, "bool": bool, "dict": dict,
                "list": list, "float | None": float}.get(ftype, None)
        ok = base is None or (isinstance(value, _TYPES[base]) and not
                              (base in (int, float) and isinstance(value, bool)))
        if not ok:
            problems.append(f"{where}: [{section}] {key} = {value!r}: expected {base.__name__}")
            continue
        kwargs[name] = float(value) if base is float else value
    return cls(**kwargs)


def _positive(problems, where, section, obj, names):
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            problems.append(f"{where}: [{section}] {n} = {v!r}: expected a finite number > 0")


def _resolve(base: Path, p: str) -> str:
    if not p:
        return ""
    q = Path(p)
    return str(q if q.is_absolute() else (base / q).resolve())


def load_scenario(path: str | Path, overrides=()) -> Scenario:
    """Read and validate a scenario file; raise ScenarioError listing all problems.

    overrides : ``"section.key=value"`` strings (``ttbi ... --set``) applied to the file's
        tables before validation (:func:`apply_overrides`), so they are checked like the file.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ScenarioError(path, [f"cannot read the file: {exc.strerror}"]) from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, [f"not valid TOML: {exc}"]) from None
    if overrides:
        apply_overrides(data, overrides, path)
    return scenario_from_dict(data, path)


def apply_overrides(data: dict, overrides, path="<scenario>") -> dict:
    """Set ``"a.b=value"`` entries in the parsed scenario ``data`` (in place; returned).

    The value is a TOML value (``5``, ``0.2``, ``true``, ``"girder"``, ``[0.1, 0.2]``); a bare
    word or path without spaces (``girder``, ``iqn-ils``, ``cfg/lm.toml``) is taken as a string. Keys are dotted paths of at least two
    parts (section and key); missing sub-tables are created and the validation that follows
    reports unknown names. Raises ScenarioError listing every malformed entry.
    """
    problems = []
    for item in overrides:
        key, sep, raw = str(item).partition("=")
        key, raw = key.strip(), raw.strip()
        parts = key.split(".")
        if not sep or len(parts) < 2 or not all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_-]*", q) for q in parts):
            problems.append(f"--set {item!r}: expected SECTION.KEY=VALUE, e.g. irregularity.n_terms=5")
            continue
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            # a bare word or path (girder, iqn-ils, /data/vehicle.toml) is a string; something
            # that looks meant as TOML (brackets, quotes) or holds spaces must parse
            if not raw or re.search(r"\s", raw) or raw[0] in "[{\"'":
                problems.append(f"--set {item!r}: {raw!r} is not a TOML value (quote strings)")
                continue
            value = raw
        table = data
        for i, q in enumerate(parts[:-1]):
            sub = table.setdefault(q, {})
            if not isinstance(sub, dict):
                problems.append(f"--set {item!r}: {'.'.join(parts[:i + 1])} is a value, not a table")
                break
            table = sub
        else:
            table[parts[-1]] = value
    if problems:
        raise ScenarioError(path, problems)
    return data


def scenario_from_dict(data: dict, path: str | Path = "<scenario>") -> Scenario:
    """The Scenario of the parsed TOML ``data`` of the file ``path`` (relative paths in it are
    relative to that file); raises ScenarioError listing every problem at once."""
    path = Path(path)
    where, base = str(path), path.parent if path.suffix else Path.cwd()
    problems: list[str] = []
    _check_sections(data, where, problems)
    get = lambda k: data.get(k) if isinstance(data.get(k), dict) else {}  # noqa: E731

    run = _fill(RunSpec, get("run"), "run", problems, where)
    vehicle = _fill(VehicleSpec, _vehicle_table(get("vehicle"), where, problems), "vehicle", problems, where)
    bridge = _external_bridge(_fill(BridgeSpec, get("bridge"), "bridge", problems, where), get("bridge"), base)
    irr = _fill(IrregularitySpec, get("irregularity"), "irregularity", problems, where)
    deformation = _check_deformation(
        _fill(DeformationSpec, get("deformation"), "deformation", problems, where), bridge, problems,
        where, base)
    study = _fill(StudySpec, get("study"), "study", problems, where)
    _check_study(study, problems, where)
    _check_run(run, problems, where)
    _check_vehicle_bridge(vehicle, bridge, problems, where)
    _check_irregularity(irr, problems, where)
    vehicle, bridge, irr = _resolve_paths(vehicle, bridge, irr, base, problems, where)
    sweep = _check_sweep(_fill(SweepSpec, get("sweep"), "sweep", problems, where), vehicle, bridge,
                         irr, problems, where)
    aftershock = check_aftershock(_fill(AftershockSpec, get("aftershock"), "aftershock", problems, where),
                                  bridge, vehicle, run, problems, where, base)
    check_values({"run": run, "vehicle": vehicle, "bridge": bridge, "irregularity": irr, "study": study,
                  "deformation": deformation, "sweep": sweep, "aftershock": aftershock}, problems, where)
    if problems:
        raise ScenarioError(path, problems)
    return Scenario(str(path), run, vehicle, bridge, irr, study, deformation, sweep, aftershock=aftershock)


def _external_bridge(bridge: BridgeSpec, table: dict, base: Path) -> BridgeSpec:
    """An external bridge FMU (``[bridge] fmu``) keeps its own parameters (issue 21): the keys
    naming its parameters (the contract's and the extensions' it declares) that ``table`` (the
    [bridge] table, with the --set overrides) does not give take the FMU's start values, so
    that the master's geometry of the bridge (spans, span length, first abutment, track) is
    the FMU's; ``master.scenario.resolve.bridge_parameters`` passes it only the others. Our
    bridge FMU (no ``fmu``): unchanged, the scenario's defaults are its own."""
    path = _resolve(base, bridge.fmu)
    if not path or not Path(path).is_file():
        return bridge          # our FMU, or a missing file (_resolve_paths reports it)
    try:
        own = bridge_fmu_defaults(path)
    except ScenarioError:      # not an FMU: the contract check refuses it when a run starts
        return bridge
    return _replace(bridge, **{k: v for k, v in own.items() if k not in table})


def _check_sections(data: dict, where: str, problems: list) -> None:
    for key in data:
        if key not in ("run", "vehicle", "bridge", "irregularity", "study", "deformation", "sweep",
                       "aftershock"):
            problems.append(f"{where}: unknown section [{key}] (known: run, vehicle, bridge, irregularity, "
                            f"study, deformation, sweep, aftershock)")
    for key in ("run", "vehicle", "bridge", "irregularity", "study", "deformation", "sweep", "aftershock"):
        if key in data and not isinstance(data[key], dict):
            problems.append(f"{where}: '{key}' must be a table [{key}]")


def _vehicle_table(table: dict, where: str, problems: list) -> dict:
    """The [vehicle] table with ``speed_kmh`` turned into ``speed`` (m/s); a bad ``speed_kmh``
    is reported as given (km/h) and left out, so that ``speed`` is not reported again."""
    vt = dict(table)
    if "speed_kmh" in vt:
        if "speed" in vt:
            problems.append(f"{where}: [vehicle] give speed (m/s) or speed_kmh, not both")
        kmh = vt.pop("speed_kmh")
        if not _finite(kmh):
            problems.append(f"{where}: [vehicle] speed_kmh = {kmh!r}: expected a number (km/h)")
        elif not kmh > 0:
            problems.append(f"{where}: [vehicle] speed_kmh = {kmh!r}: expected a finite number > 0 (km/h)")
        else:
            vt["speed"] = kmh / 3.6
    return vt


# sections whose keys are the parameters of an FMU: with an external FMU (``fmu`` set) their
# enumerated keys are that FMU's to judge (it may accept other values)
FMU_SECTIONS = ("vehicle", "bridge")
# enumerated keys whose values are matched case-insensitively (vehicle_fmu/trains.py)
CASE_INSENSITIVE = {("vehicle", "train")}


def check_values(specs: dict, problems: list, where: str) -> None:
    """Every enumerated key of the sections ``specs`` ({section: its dataclass}): a field whose
    metadata has ``values`` holds one of them (a list key: only items among them)."""
    for section, spec in specs.items():
        if section in FMU_SECTIONS and spec.fmu:
            continue
        for f in fields(spec):
            allowed = f.metadata.get("values")
            if allowed is not None:
                _check_value(section, f.name, getattr(spec, f.name), allowed, problems, where)


def _check_value(section: str, key: str, value, allowed: tuple, problems: list, where: str) -> None:
    """One enumerated key (its type was checked by :func:`_fill`)."""
    fold = (section, key) in CASE_INSENSITIVE
    items = value if isinstance(value, list) else [value]
    if all(_allowed(v, allowed, fold) for v in items):
        return
    expected = "a list of" if isinstance(value, list) else "one of"
    names = ", ".join('""' if a == "" else str(a) for a in allowed)   # an empty default shown
    problems.append(f"{where}: [{section}] {key} = {value!r}: expected {expected} {names}")


def _allowed(value, allowed: tuple, fold: bool) -> bool:
    return value in allowed or (fold and isinstance(value, str) and value.lower() in allowed)


def _check_study(study: StudySpec, problems: list, where: str) -> None:
    if not 1 <= study.order <= 20:
        problems.append(f"{where}: [study] order = {study.order}: expected 1..20 Gauss-Hermite points")
    if study.samples < 2:
        problems.append(f"{where}: [study] samples = {study.samples}: expected >= 2")


def _check_run(run: RunSpec, problems: list, where: str) -> None:
    _positive(problems, where, "run", run, ["macro_step", "output_interval"])
    _positive(problems, where, "run", run, ["coupling_tol", "coupling_max_iter"])
    if run.coupling_reuse < 0:
        problems.append(f"{where}: [run] coupling_reuse = {run.coupling_reuse}: expected >= 0")
    if not (run.free_vibration >= 0):
        problems.append(f"{where}: [run] free_vibration = {run.free_vibration}: expected >= 0 s")
    if run.macro_step > 0 and run.output_interval > 0:
        ratio = run.output_interval / run.macro_step
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            problems.append(f"{where}: [run] output_interval = {run.output_interval} s: expected a "
                            f"whole multiple of macro_step = {run.macro_step} s")


def _check_vehicle_bridge(vehicle: VehicleSpec, bridge: BridgeSpec, problems: list, where: str) -> None:
    _positive(problems, where, "vehicle", vehicle, ["speed"])
    if vehicle.n_cars < 1:
        problems.append(f"{where}: [vehicle] n_cars = {vehicle.n_cars}: expected >= 1")
    _positive(problems, where, "bridge", bridge, ["span_length", "girder_E", "girder_A", "girder_Iy",
                                                  "girder_Iz", "girder_rho"])
    if bridge.n_spans < 1:
        problems.append(f"{where}: [bridge] n_spans = {bridge.n_spans}: expected >= 1")
    if not (0 <= bridge.damping_ratio < 1):
        problems.append(f"{where}: [bridge] damping_ratio = {bridge.damping_ratio}: expected 0 <= ζ < 1")
    if bridge.pier_height < 0:
        problems.append(f"{where}: [bridge] pier_height = {bridge.pier_height}: expected >= 0 m")


def _check_irregularity(irr: IrregularitySpec, problems: list, where: str) -> None:
    if irr.type in ("bump", "ramp") and not irr.length > 0:
        problems.append(f"{where}: [irregularity] length = {irr.length}: expected > 0 m")
    if irr.type == "harmonic":
        if not irr.wavelength > 0:
            problems.append(f"{where}: [irregularity] wavelength = {irr.wavelength}: expected > 0 m")
        if not irr.x_end > irr.x_start:
            problems.append(f"{where}: [irregularity] x_end = {irr.x_end}: expected > x_start = {irr.x_start}")

    if irr.type in ("random", "kle"):
        if not irr.components:   # the items: check_values
            problems.append(f"{where}: [irregularity] components = []: expected a non-empty list")
        if not (0 < irr.lambda_min < irr.lambda_max):
            problems.append(f"{where}: [irregularity] lambda_min, lambda_max = {irr.lambda_min}, "
                            f"{irr.lambda_max}: expected 0 < lambda_min < lambda_max (m)")
        if not irr.dx > 0 or (irr.lambda_min > 0 and irr.dx > irr.lambda_min / 4):
            problems.append(f"{where}: [irregularity] dx = {irr.dx}: expected 0 < dx <= lambda_min/4")
        if irr.margin < 0:
            problems.append(f"{where}: [irregularity] margin = {irr.margin}: expected >= 0 m")
    if irr.type == "kle":
        if irr.n_terms < 1:
            problems.append(f"{where}: [irregularity] n_terms = {irr.n_terms}: expected >= 1")
        if irr.lambda_split and not (irr.lambda_min < irr.lambda_split < irr.lambda_max):
            problems.append(f"{where}: [irregularity] lambda_split = {irr.lambda_split}: expected 0 "
                            f"(off) or a wavelength between lambda_min and lambda_max (m)")


def _resolve_paths(vehicle, bridge, irr, base: Path, problems: list, where: str):
    """The file paths of [vehicle], [bridge] and [irregularity] made absolute (relative to the
    scenario file) and checked to exist."""
    vehicle = _replace(vehicle, fmu=_resolve(base, vehicle.fmu), config=_resolve(base, vehicle.config))
    bridge = _replace(bridge, fmu=_resolve(base, bridge.fmu), config=_resolve(base, bridge.config))
    irr = _replace(irr, path=_resolve(base, irr.path))
    for section, key, p in (("vehicle", "fmu", vehicle.fmu), ("vehicle", "config", vehicle.config),
                            ("bridge", "fmu", bridge.fmu), ("bridge", "config", bridge.config)):
        if p and not Path(p).is_file():
            problems.append(f"{where}: [{section}] {key} = {p!r}: file not found")
    if irr.type == "file":
        if not irr.path:
            problems.append(f"{where}: [irregularity] type = 'file' needs path = 'profile.csv'")
        elif not Path(irr.path).is_file():
            problems.append(f"{where}: [irregularity] path = {irr.path!r}: file not found")
    return vehicle, bridge, irr


_SECTION_SPECS = {"run": RunSpec, "vehicle": VehicleSpec, "bridge": BridgeSpec,
                  "irregularity": IrregularitySpec, "deformation": DeformationSpec}


def sweep_target(name: str) -> tuple[str, str, float]:
    """(section, field, factor) that the sweep key ``name`` ("section.key") sets:
    the field gets value * factor (vehicle.speed_kmh sets vehicle.speed in m/s).
    Raises ValueError naming the problem."""
    section, _, key = name.partition(".")
    if section not in SWEEP_SECTIONS or not key:
        raise ValueError(f"{name!r}: expected 'section.key' with section one of {', '.join(SWEEP_SECTIONS)}")
    if (section, key) == ("vehicle", "speed_kmh"):
        return "vehicle", "speed", 1 / 3.6
    fields = _SECTION_SPECS[section].__dataclass_fields__
    if key not in fields or fields[key].type not in ("float", "int", "float | None"):
        numeric = sorted(k for k, f in fields.items() if f.type in ("float", "int", "float | None"))
        raise ValueError(f"{name!r}: [{section}] has no numeric key {key!r} (numeric keys: {', '.join(numeric)})")
    return section, key, 1.0


def _check_sweep(sw: SweepSpec, vehicle: VehicleSpec, bridge: BridgeSpec, irr: IrregularitySpec,
                 problems: list, where: str) -> SweepSpec:
    if not (sw.x or sw.x_values or sw.curves or sw.curve_values):
        return sw
    for name, values, label in ((sw.x, sw.x_values, "x"), (sw.curves, sw.curve_values, "curves")):
        if label == "curves" and not (name or values):
            continue
        try:
            sweep_target(name)
        except ValueError as exc:
            problems.append(f"{where}: [sweep] {label} = {exc}")
        if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                 and math.isfinite(v) for v in values):
            problems.append(f"{where}: [sweep] {label.rstrip('s')}_values = {values!r}: expected a "
                            f"non-empty list of numbers")
        elif len(set(values)) != len(values):
            problems.append(f"{where}: [sweep] {label.rstrip('s')}_values = {values!r}: repeated values")
    if sw.curves and sw.curves == sw.x:
        problems.append(f"{where}: [sweep] x and curves are both {sw.x!r}")
    if sw.statistic in ("npem", "mcs", "cv") and irr.type != "kle":
        problems.append(f"{where}: [sweep] statistic = {sw.statistic!r} needs [irregularity] type = 'kle' "
                        f"(got {irr.type!r}); use statistic = 'centre' for a deterministic track")
    if not 1 <= sw.car <= vehicle.n_cars:
        problems.append(f"{where}: [sweep] car = {sw.car}: expected 1 ... {vehicle.n_cars} ([vehicle] n_cars)")
    if not 1 <= sw.span <= bridge.n_spans:
        problems.append(f"{where}: [sweep] span = {sw.span}: expected 1 ... {bridge.n_spans} ([bridge] n_spans)")
    return sw


def _replace(obj, **changes):
    return replace(obj, **changes)


def _check_deformation(d: DeformationSpec, bridge: BridgeSpec, problems: list, where: str,
                       base: Path) -> DeformationSpec:
    """Validate [deformation] (appending to ``problems``); resolve its file path."""
    sec = f"{where}: [deformation]"
    if d.creep_model != "none" and d.camber:
        problems.append(f"{sec} give camber (m) or creep_model, not both")
    if not math.isfinite(d.camber):
        problems.append(f"{sec} camber = {d.camber}: expected a finite number (m)")
    if d.camber_per_span:
        ok = len(d.camber_per_span) == bridge.n_spans and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in d.camber_per_span)
        if not ok or d.camber or d.creep_model != "none":
            problems.append(f"{sec} camber_per_span = {d.camber_per_span!r}: expected {bridge.n_spans} "
                            f"finite cambers (m), one per span, without camber or creep_model")
    if d.creep_model != "none":
        if not 0 < d.age_prestress < d.age_track < d.age_service:
            problems.append(f"{sec} age_prestress, age_track, age_service = {d.age_prestress}, "
                            f"{d.age_track}, {d.age_service}: expected 0 < age_prestress < age_track "
                            f"< age_service (days)")
        if not 40 <= d.relative_humidity <= 100:
            problems.append(f"{sec} relative_humidity = {d.relative_humidity}: expected 40..100 (%)")
    if not (math.isfinite(d.pga_g) and 0 <= d.pga_g <= 2):
        problems.append(f"{sec} pga_g = {d.pga_g}: expected 0..2 (g)")
    if d.n_motions < 1:
        problems.append(f"{sec} n_motions = {d.n_motions}: expected >= 1")
    if not 0 <= d.strength_cov < 1:
        problems.append(f"{sec} strength_cov = {d.strength_cov}: expected 0 <= c.o.v. < 1")
    given = [k for k in ("pga_g", "pier_offsets", "pier_offsets_file") if getattr(d, k)]
    if len(given) > 1:
        problems.append(f"{sec} give one of pga_g, pier_offsets, pier_offsets_file, not {', '.join(given)}")
    if d.pier_offsets:
        ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                 for v in d.pier_offsets)
        if not ok or len(d.pier_offsets) != bridge.n_spans - 1:
            problems.append(f"{sec} pier_offsets = {d.pier_offsets!r}: expected {bridge.n_spans - 1} "
                            f"numbers (m), one per pier")
    if d.bearing_offsets:
        ok = (len(d.bearing_offsets) == bridge.n_spans and all(
            isinstance(r, list) and len(r) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in r)
            for r in d.bearing_offsets))
        if not ok:
            problems.append(f"{sec} bearing_offsets = {d.bearing_offsets!r}: expected {bridge.n_spans} "
                            f"pairs [start, end] of lateral offsets (m), one per span")
    if (d.pga_g or d.pier_offsets or d.pier_offsets_file) and not bridge.pier_height > 0:
        problems.append(f"{sec} seismic residuals need piers: [bridge] pier_height = {bridge.pier_height}")
    path = _resolve(base, d.pier_offsets_file)
    if path and not Path(path).is_file():
        problems.append(f"{sec} pier_offsets_file = {path!r}: file not found")
    if d.uses_nonlinear and d.n_motions > 1 and d.record != "synthetic":
        problems.append(f"{sec} n_motions = {d.n_motions} with seismic_model = 'nonlinear' is an "
                        f"ensemble of synthetic motions: needs record = 'synthetic', not {d.record!r}")
    if not math.isfinite(d.wave_speed) or 0 < abs(d.wave_speed) < 50:
        problems.append(f"{sec} wave_speed = {d.wave_speed}: expected 0 (uniform) or |c| >= 50 m/s")
    if not (math.isfinite(d.seismic_scale) and d.seismic_scale >= 0):
        problems.append(f"{sec} seismic_scale = {d.seismic_scale}: expected a finite factor >= 0")
    if d.wave_speed and d.seismic_model != "nonlinear":
        problems.append(f"{sec} wave_speed needs seismic_model = 'nonlinear'")
    sp_path = _resolve(base, d.seismic_params_file)
    if sp_path:
        if not Path(sp_path).is_file():
            problems.append(f"{sec} seismic_params_file = {sp_path!r}: file not found")
        else:
            try:
                seismic_params_of(replace(d, seismic_params_file=sp_path))
            except (ScenarioError, ValueError) as exc:
                problems.append(f"{sec} seismic_params_file = {sp_path!r}: {exc}")
    return _replace(d, pier_offsets_file=path, seismic_params_file=sp_path)


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def check_aftershock(a: AftershockSpec, bridge, vehicle, run, problems: list, where: str,
                     base: Path) -> AftershockSpec:
    """Validate [aftershock] (appending to ``problems``); resolve its file paths. ``bridge``,
    ``vehicle``, ``run``: the scenario's BridgeSpec, VehicleSpec and RunSpec."""
    sec = f"{where}: [aftershock]"
    if not (_finite(a.pga_g) and 0 <= a.pga_g <= 2):
        problems.append(f"{sec} pga_g = {a.pga_g}: expected 0..2 (g)")
    if not (_finite(a.vertical_ratio) and 0 <= a.vertical_ratio <= 2):
        problems.append(f"{sec} vertical_ratio = {a.vertical_ratio}: expected 0..2")
    if not _finite(a.start):
        problems.append(f"{sec} start = {a.start}: expected a finite time (s)")
    if not _finite(a.wave_speed):
        problems.append(f"{sec} wave_speed = {a.wave_speed}: expected a finite speed (m/s), 0 = no delay")
    elif a.wave_speed and a.excitation == "uniform":
        problems.append(f"{sec} wave_speed = {a.wave_speed} needs excitation = 'multiple' "
                        "(uniform excitation has no delay)")
    if a.coherency != "full" and (a.record != "synthetic" or a.excitation != "multiple"):
        problems.append(f"{sec} coherency = {a.coherency!r} needs record = 'synthetic' and "
                        "excitation = 'multiple' (a record is the same at every support)")
    if not (_finite(a.luco_wong_alpha) and a.luco_wong_alpha >= 0):
        problems.append(f"{sec} luco_wong_alpha = {a.luco_wong_alpha}: expected >= 0 (s/m)")
    for key in ("qp_limit", "dpp_limit", "car_az_limit", "car_ay_limit"):
        if not (_finite(getattr(a, key)) and getattr(a, key) > 0):
            problems.append(f"{sec} {key} = {getattr(a, key)!r}: expected a number > 0")
    path, path_z = (str((base / p).resolve()) if p and not Path(p).is_absolute() else p
                    for p in (a.path, a.path_z))
    if a.record == "file":
        if not path:
            problems.append(f"{sec} record = 'file' needs path = 'record.AT2' (or .csv)")
        for key, p in (("path", path), ("path_z", path_z)):
            if p and not Path(p).is_file():
                problems.append(f"{sec} {key} = {p!r}: file not found")
    elif a.path or a.path_z:
        problems.append(f"{sec} path / path_z need record = 'file', not {a.record!r}")
    if a.active:
        if bridge.track != "slab" and not bridge.fmu:
            problems.append(f"{sec} support motion needs [bridge] track = 'slab' (the bare-girder "
                            f"model has none), not {bridge.track!r}")
        x_front = bridge.bridge_start if vehicle.x_front is None else vehicle.x_front
        if _finite(a.start) and vehicle.speed > 0:
            t_arrival = (bridge.bridge_start - x_front) / vehicle.speed + a.start
            if t_arrival < run.t0 - 1e-12:
                problems.append(f"{sec} start = {a.start} s: the motion would arrive at t = "
                                f"{t_arrival:.6g} s, before the run starts (t0 = {run.t0} s); the "
                                "coupled system starts at rest: start the train further back "
                                "([vehicle] x_front) or the motion later")
    return replace(a, path=path, path_z=path_z)


# ---------------------------------------------------------------------------- the train's axles
def train_axles(vehicle_type: str, n_cars, train: str, config: dict) -> tuple[int, str] | None:
    """(axles, where they come from in the file's keys) of the train that our vehicle FMU
    builds from its parameters and the parsed ``[vehicle] config`` (as
    ``vehicle_fmu.factory.build_vehicle`` does: explicit ``axles`` in the config, else the
    built-in train); None when the parameters do not name a train (the FMU reports them)."""
    if isinstance(n_cars, bool) or not isinstance(n_cars, int) or n_cars < 1 \
            or not isinstance(config, dict):
        return None
    table = config.get(vehicle_type, {}) if vehicle_type in ("moving_loads", "sprung_mass") else {}
    if not isinstance(table, dict):
        return None
    if "axles" in table:
        axles = table["axles"]
        return (len(axles), f"[vehicle] config: [{vehicle_type}] axles: {len(axles)} axles") \
            if isinstance(axles, list) and axles else None
    if vehicle_type == "moving_loads":
        name = table.get("train", train)
        given = (f"[vehicle] config: [moving_loads] train = {name!r}" if "train" in table
                 else f"[vehicle] train = {name!r}")
    elif vehicle_type in ("sprung_mass", "ice3_3d"):
        name, given = "ice3", f"[vehicle] vehicle_type = {vehicle_type!r}"
    else:
        return None
    return _built_in_axles(name, n_cars, given)


def _built_in_axles(name, n_cars: int, given: str) -> tuple[int, str] | None:
    """The axles of the built-in train ``name``, explained after ``given`` (the key naming it)."""
    try:
        t = get_train(name, n_cars)
    except (ValueError, TypeError):
        return None
    if t.name == "ice3":
        return t.n_axles, (f"[vehicle] n_cars = {n_cars}: {t.n_axles} axles ({given}: the ICE-3, "
                           f"{t.n_axles // t.n_cars} axles a car)")
    return t.n_axles, f"{given}: {t.n_axles} axles ({t.n_cars} cars)"
