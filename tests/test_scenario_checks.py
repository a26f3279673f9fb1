"""Checks made before any FMU is touched (issue 18, items 4, 6, 7): every enumerated key
against its allowed values, the speed in the unit the file gave, the train's wheels and the
bridge's spans against the built FMUs' slots, and a refused ``--resume`` naming what differs.
All but the last test need no FMU."""
import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from master.errors import ScenarioError, TtbiError
from master.fmi.capacity import check_capacity
from master.fmi.contract import Interface
from master.scenario import spec
from master.scenario.load import load_scenario, scenario_from_dict, train_axles
from master.uq.study import dict_differences, prepare_folder, scenario_key

ROOT = Path(__file__).resolve().parent.parent
QUICKSTART = ROOT / "scenarios" / "quickstart.toml"
SECTIONS = {"run": spec.RunSpec, "vehicle": spec.VehicleSpec, "bridge": spec.BridgeSpec,
            "irregularity": spec.IrregularitySpec, "study": spec.StudySpec,
            "deformation": spec.DeformationSpec, "sweep": spec.SweepSpec,
            "aftershock": spec.AftershockSpec}
ENUMERATED = [(s, f.name, f.metadata["values"]) for s, cls in SECTIONS.items() for f in fields(cls)
              if f.metadata.get("values") is not None]


def _problems(data: dict, path="s.toml") -> list[str]:
    with pytest.raises(ScenarioError) as ei:
        scenario_from_dict(data, path)
    return ei.value.problems


def _bad(values):
    """A value of the key's type that is not allowed."""
    first = values[0]
    return 7 if isinstance(first, int) else "bogus"


def test_the_enumerated_keys_are_the_expected_ones():
    names = {f"{s}.{k}" for s, k, _ in ENUMERATED}
    assert {"bridge.track", "vehicle.train", "vehicle.vehicle_type", "irregularity.direction",
            "run.coupling", "run.coupling_jacobian", "run.coupling_predictor",
            "deformation.cement_class", "deformation.camber_shape", "aftershock.coherency",
            "irregularity.components"} <= names, names


@pytest.mark.parametrize("section, key, values", ENUMERATED, ids=[f"{s}.{k}" for s, k, _ in ENUMERATED])
def test_every_enumerated_key_is_checked_against_its_values(section, key, values):
    bad = _bad(values)
    value = [bad] if key == "components" else bad
    probs = [p for p in _problems({section: {key: value}}) if f"[{section}] {key} = {value!r}: expected" in p]
    assert len(probs) == 1, probs
    assert probs[0].endswith(" " + ", ".join('""' if v == "" else str(v) for v in values)), probs
    # no allowed value is refused as such (some need other keys: an aftershock file its path)
    for v in values:
        try:
            scenario_from_dict({section: {key: [v] if key == "components" else v}}, "s.toml")
        except ScenarioError as exc:
            assert not [p for p in exc.problems if f"[{section}] {key} = {v!r}: expected" in p], exc.problems


@pytest.mark.parametrize("section, key", [("vehicle", "vehicle_type"), ("vehicle", "train"),
                                          ("bridge", "track")])
def test_an_external_fmu_judges_its_own_enumerated_keys(section, key, tmp_path):
    fmu = tmp_path / "other.fmu"
    fmu.write_bytes(b"")
    scn = scenario_from_dict({section: {"fmu": str(fmu), key: "gravel"}}, tmp_path / "s.toml")
    assert getattr(getattr(scn, section), key) == "gravel"
    assert f"[{section}] {key} = 'gravel'" in _problems({section: {key: "gravel"}})[0]


def test_train_names_are_case_insensitive_as_in_the_trains_module():
    assert scenario_from_dict({"vehicle": {"train": "HSLM-A4"}}).vehicle.train == "HSLM-A4"


def test_the_quickstart_cases_of_the_issue_are_refused_in_the_files_keys():
    for item, needle in (("bridge.track=gravel", "[bridge] track = 'gravel': expected one of none, slab"),
                         ("vehicle.train=tgv", "[vehicle] train = 'tgv': expected one of ice3, hslm-a1")):
        with pytest.raises(ScenarioError) as ei:
            load_scenario(QUICKSTART, [item])
        assert len(ei.value.problems) == 1 and ei.value.problems[0].startswith(f"{QUICKSTART}: {needle}")


@pytest.mark.parametrize("table, needle", [
    ({"speed_kmh": -200}, "[vehicle] speed_kmh = -200: expected a finite number > 0 (km/h)"),
    ({"speed_kmh": 0.0}, "[vehicle] speed_kmh = 0.0: expected a finite number > 0 (km/h)"),
    ({"speed_kmh": float("nan")}, "[vehicle] speed_kmh = nan: expected a number (km/h)"),
    ({"speed": -5.0}, "[vehicle] speed = -5.0: expected a finite number > 0"),
])
def test_a_bad_speed_is_reported_in_the_key_and_unit_of_the_file(table, needle):
    probs = _problems({"vehicle": table})
    assert len(probs) == 1 and needle in probs[0], probs


# ------------------------------------------------------------------------------- slot counts
def _iface(role, n_slots=128, n_groups=10, path=None):
    return Interface(path or f"/fmus/{role}.fmu", role, None, {}, {}, n_slots, n_groups)


def _capacity(overrides=(), vehicle=None, bridge=None):
    scn = load_scenario(QUICKSTART, overrides)
    check_capacity(scn, vehicle or _iface("vehicle", 128, 64), bridge or _iface("bridge"))


def test_the_default_scenario_fits_the_default_slots():
    _capacity()


def test_too_many_cars_and_spans_are_refused_with_the_build_command():
    with pytest.raises(ScenarioError) as ei:
        _capacity(["vehicle.n_cars=1000", "bridge.n_spans=50"])
    e = ei.value
    assert e.path == str(QUICKSTART) and len(e.problems) == 3, e.problems
    assert e.problems[0].startswith("[vehicle] n_cars = 1000: 4000 axles"), e.problems
    assert "8000 wheels: more than the wheel slots of the vehicle FMU /fmus/vehicle.fmu (128) and of " \
           "the bridge FMU /fmus/bridge.fmu (128)" in e.problems[0]
    assert e.problems[1] == "[bridge] n_spans = 50: more than the 10 span slots of the bridge FMU /fmus/bridge.fmu"
    assert "ttbi build-fmus --wheel-slots 8000 --span-slots 50" in e.problems[2]


def test_spans_alone_keep_the_wheel_slots_in_the_hint():
    with pytest.raises(ScenarioError) as ei:
        _capacity(["bridge.n_spans=11"])
    assert len(ei.value.problems) == 2
    assert "ttbi build-fmus --wheel-slots 128 --span-slots 11" in ei.value.problems[1]


def test_the_wheels_of_each_vehicle_type_and_train():
    assert train_axles("sprung_mass", 8, "hslm-a1", {})[0] == 32        # the train key is not used
    assert train_axles("ice3_3d", 3, "ice3", {})[0] == 12
    assert train_axles("moving_loads", 8, "hslm-a1", {})[0] == 2 * 18 + 14  # EN 1991-2 Annex E
    assert train_axles("moving_loads", 8, "ice3", {"moving_loads": {"train": "HSLM-A10"}})[0] == 36
    assert train_axles("moving_loads", 8, "ice3", {"moving_loads": {"axles": [0.0, 3.0, 9.0]}})[0] == 3
    assert train_axles("sprung_mass", 8, "ice3", {"sprung_mass": {"axles": [0.0, 2.5]}})[0] == 2
    assert train_axles("hovercraft", 8, "ice3", {}) is None
    assert train_axles("moving_loads", 8, "tgv", {}) is None


def test_an_hslm_train_on_a_small_bridge_fmu(tmp_path):
    with pytest.raises(ScenarioError) as ei:
        _capacity(["vehicle.vehicle_type=moving_loads", "vehicle.train=hslm-a1"],
                  bridge=_iface("bridge", 96))
    assert ei.value.problems[0] == ("[vehicle] train = 'hslm-a1': 50 axles (22 cars), 100 wheels: more "
                                    "than the wheel slots of the bridge FMU /fmus/bridge.fmu (96)")


def test_the_axles_of_a_vehicle_config_file(tmp_path):
    cfg = tmp_path / "v.toml"
    cfg.write_text("[sprung_mass]\naxles = [0.0, 2.5, 5.0]\nsprung_mass = 1e4\nstiffness = 1e6\n")
    with pytest.raises(ScenarioError) as ei:
        _capacity([f"vehicle.config={cfg}"], vehicle=_iface("vehicle", 4, 2))
    assert ei.value.problems[0].startswith("[vehicle] config: [sprung_mass] axles: 3 axles, 6 wheels")


def test_an_external_vehicle_fmu_counts_its_own_wheels(tmp_path):
    fmu = tmp_path / "external.fmu"
    fmu.write_bytes(b"")   # no build info of ours
    _capacity([f"vehicle.fmu={fmu}", "vehicle.n_cars=1000"], vehicle=_iface("vehicle", 8, 4, str(fmu)))
    with pytest.raises(ScenarioError, match=r"\[bridge\] n_spans = 12"):
        _capacity([f"vehicle.fmu={fmu}", "bridge.n_spans=12"], vehicle=_iface("vehicle", 8, 4, str(fmu)))


@pytest.mark.fmu
def test_the_built_fmus_slots(fmus):
    from master.fmi.contract import check_bridge, check_vehicle
    v, b = check_vehicle(fmus["vehicle"]), check_bridge(fmus["bridge"])
    check_capacity(load_scenario(QUICKSTART), v, b)
    with pytest.raises(ScenarioError) as ei:
        check_capacity(load_scenario(QUICKSTART, ["vehicle.n_cars=1000", "bridge.n_spans=50"]), v, b)
    assert f"wheel slots of the vehicle FMU {fmus['vehicle']} ({v.n_slots})" in ei.value.problems[0]
    assert f"more than the {b.n_groups} span slots" in ei.value.problems[1]
    # our own vehicle FMU named by [vehicle] fmu is counted too (a build with more slots)
    with pytest.raises(ScenarioError, match="8000 wheels"):
        check_capacity(load_scenario(QUICKSTART, [f"vehicle.fmu={fmus['vehicle']}",
                                                  "vehicle.n_cars=1000"]), v, b)


# ------------------------------------------------------------------------- resume, differences
def test_the_differences_of_nested_tables():
    old = {"vehicle": {"speed": 200 / 3.6, "parameters": {}}, "bridge": {"n_spans": 5, "track": "none"}}
    new = {"vehicle": {"speed": 300 / 3.6, "parameters": {"a": 1}}, "bridge": {"n_spans": 5, "track": "slab"}}
    assert dict_differences(old, new) == [
        f"vehicle.speed: {200 / 3.6!r} m/s (200 km/h) → {300 / 3.6!r} m/s (300 km/h)",
        "vehicle.parameters.a: (unset) → 1", "bridge.track: 'none' → 'slab'"]
    assert dict_differences(old, old) == []


def _meta(scn):
    return {"method": "mcs", "n_points": 4, "seed": 1, "points_sha256": "x", "scenario": scenario_key(scn)}


def test_resume_names_the_keys_of_an_edited_scenario(tmp_path):
    points = np.zeros((4, 2))
    scn = load_scenario(QUICKSTART)
    prepare_folder(tmp_path / "mcs", _meta(scn), points, resume=False)
    prepare_folder(tmp_path / "mcs", _meta(scn), points, resume=True)       # the same: resumes
    edited = load_scenario(QUICKSTART, ["vehicle.speed_kmh=300", "bridge.n_spans=3"])
    with pytest.raises(TtbiError) as ei:
        prepare_folder(tmp_path / "mcs", _meta(edited), points, resume=True)
    msg = str(ei.value)
    assert "cannot resume, the study differs in scenario (" in msg, msg
    assert "vehicle.speed: 55.55555555555556 m/s (200 km/h) → 83.33333333333333 m/s (300 km/h)" in msg, msg
    assert "bridge.n_spans: 5 → 3" in msg and "run." not in msg, msg
    # a sweep's record (labels, configs) is compared alike
    meta = {**_meta(scn), "labels": ["a"], "configs": {"vehicle": {"ice3_3d": {"wheel_profile": "LM"}}}}
    prepare_folder(tmp_path / "sweep", meta, points, resume=False)
    changed = {**meta, "configs": {"vehicle": {"ice3_3d": {"wheel_profile": "S1002"}}}}
    with pytest.raises(TtbiError, match=r"differs in configs \(vehicle\.ice3_3d\.wheel_profile: "
                                        r"'LM' → 'S1002'\)$"):
        prepare_folder(tmp_path / "sweep", changed, points, resume=True)
    assert json.loads((tmp_path / "sweep" / "study.json").read_text())["configs"] == meta["configs"]
