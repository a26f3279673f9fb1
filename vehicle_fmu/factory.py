"""Build a vehicle model from the FMU parameters and the parsed vehicle config (TOML).

The level above the models: :mod:`vehicle_fmu.models` (moving loads, sprung masses) and
:mod:`vehicle_fmu.ice3` (3D multibody ICE-3).
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_fmu.base import VehicleConfigError, VehicleModel, is_number, read_array, read_axles, read_table
from vehicle_fmu.ice3 import build_ice3_3d
from vehicle_fmu.models import MovingLoads, SprungMass, ice3_sprung_mass_defaults
from vehicle_fmu.trains import Train, get_train

VEHICLE_TYPES = ("moving_loads", "sprung_mass", "ice3_3d")
# Tables a config file may hold besides the one of the chosen type (other vehicle types).
KNOWN_TABLES = ("moving_loads", "sprung_mass", "ice3_3d")
_SPRUNG_KEYS = ("axles", "sprung_mass", "stiffness", "damping", "unsprung_mass",
                "contact_stiffness")
_MOVING_KEYS = ("train", "axles", "axle_loads")


def build_vehicle(vehicle_type: str, n_cars: int, speed: float, x_front: float, config: dict,
                  train: str = "ice3") -> VehicleModel:
    """Build a vehicle model from the FMU parameters and the parsed TOML ``config``.

    Parameters
    ----------
    vehicle_type : "moving_loads", "sprung_mass" or "ice3_3d" (3D multibody ICE-3,
        :mod:`vehicle_fmu.ice3`; table ``[ice3_3d]``, see ``build_ice3_3d``)
    n_cars : cars of the built-in ICE-3 layout (ignored by HSLM trains and explicit axles)
    speed : forward speed (m/s, > 0)
    x_front : x of the front axle at t = 0 (m)
    config : parsed TOML (possibly empty). ``[moving_loads]``: either ``train`` (a built-in name)
        or ``axles`` (offsets behind the front axle, m) with ``axle_loads`` (N, scalar or list);
        empty = the train named by ``train``. ``[sprung_mass]``: ``axles``, ``sprung_mass``,
        ``stiffness``, ``damping``, ``unsprung_mass``, ``contact_stiffness`` (scalar or one value
        per axle). Without ``axles``: ICE-3 layout with Table 4 defaults, other keys override.
        With ``axles``: ``sprung_mass`` and ``stiffness`` are required, the others default to 0.
        Each explicit axle is its own car.
    train : default built-in train for "moving_loads" (the FMU uses "ice3").

    Raises
    ------
    VehicleConfigError (a ValueError) listing every problem found, each naming its key.
    """
    problems = []
    n_cars_ok = _check_parameters(vehicle_type, n_cars, speed, x_front, problems)
    if config is None:
        config = {}
    if not isinstance(config, dict):
        problems.append(f"config: expected a table (dict), got {type(config).__name__}")
        config = {}
    for key in config:
        if key not in KNOWN_TABLES:
            problems.append(f"config: unknown table or key {key!r}; known: {', '.join(KNOWN_TABLES)}")
    model = None
    if vehicle_type == "moving_loads":
        model = _build_moving_loads(config, n_cars_ok, train, speed, x_front, problems)
    elif vehicle_type == "sprung_mass":
        model = _build_sprung_mass(config, n_cars_ok, speed, x_front, problems)
    elif vehicle_type == "ice3_3d":
        # with earlier problems the table is still checked (one error lists everything)
        model = build_ice3_3d(config.get("ice3_3d", {}), n_cars_ok if not problems else None,
                              speed, x_front, problems)
    else:  # unknown type: still check the tables given, so that one error lists everything
        if "moving_loads" in config:
            _build_moving_loads(config, n_cars_ok, train, speed, x_front, problems)
        if "sprung_mass" in config:
            _build_sprung_mass(config, n_cars_ok, speed, x_front, problems)
    if problems:
        raise VehicleConfigError(problems)
    return model


def _check_parameters(vehicle_type, n_cars, speed, x_front, problems) -> int | None:
    """Check the FMU parameters ``vehicle_type``, ``n_cars``, ``speed`` (m/s) and ``x_front`` (m);
    problems go to ``problems``. Returns ``n_cars`` as an int, None if it is invalid."""
    if vehicle_type not in VEHICLE_TYPES:
        problems.append(f"vehicle_type: unknown {vehicle_type!r}; valid: {', '.join(VEHICLE_TYPES)}")
    if not is_number(speed) or not math.isfinite(speed) or speed <= 0:
        problems.append(f"speed: must be a finite number > 0 (m/s), got {speed!r}")
    if not is_number(x_front) or not math.isfinite(x_front):
        problems.append(f"x_front: must be a finite number (m), got {x_front!r}")
    if isinstance(n_cars, bool) or not isinstance(n_cars, (int, np.integer)) or n_cars < 1:
        problems.append(f"n_cars: must be an integer >= 1, got {n_cars!r}")
        return None
    return int(n_cars)


def _build_moving_loads(config, n_cars, train_name, speed, x_front, problems):
    table = read_table(config, "moving_loads", _MOVING_KEYS, problems)
    train = None
    if "axles" in table or "axle_loads" in table:
        if "train" in table:
            problems.append("[moving_loads].train: give either train or axles/axle_loads, not both")
        if "axles" not in table:
            problems.append("[moving_loads].axles: required with axle_loads")
        if "axle_loads" not in table:
            problems.append("[moving_loads].axle_loads: required with axles")
        axles = read_axles("moving_loads", table.get("axles", []), problems) \
            if "axles" in table else None
        loads = None
        if axles is not None and "axle_loads" in table:
            loads = read_array("moving_loads", "axle_loads", table["axle_loads"], problems,
                                n=axles.size, positive=True)
        if axles is not None and loads is not None:
            loads = np.broadcast_to(loads, axles.shape)
            train = Train("config", axles, loads, np.arange(axles.size), axles.size,
                          ("axle",) * axles.size)
    else:
        name = table.get("train", train_name)
        where = "[moving_loads].train" if "train" in table else "train"
        if not isinstance(name, str):
            problems.append(f"{where}: expected a train name, got {name!r}")
        elif n_cars is not None:
            try:
                train = get_train(name, n_cars)
            except ValueError as exc:
                problems.append(f"{where}: {exc}")
    if problems or train is None:
        return None
    return MovingLoads(train, float(speed), float(x_front))


def _build_sprung_mass(config, n_cars, speed, x_front, problems):
    table = read_table(config, "sprung_mass", _SPRUNG_KEYS, problems)
    params = {}
    car_of_axle = None
    n_cars_model = None
    if "axles" in table:
        axles = read_axles("sprung_mass", table["axles"], problems)
        n = None if axles is None else axles.size
        for key in ("sprung_mass", "stiffness"):
            if key not in table:
                problems.append(f"[sprung_mass].{key}: required when axles are given")
        defaults = {"damping": 0.0, "unsprung_mass": 0.0, "contact_stiffness": 0.0}
    else:
        if n_cars is None:
            return None
        d = ice3_sprung_mass_defaults(n_cars)
        axles = d["train"].axle_offsets
        n = axles.size
        car_of_axle, n_cars_model = d["train"].car_of_axle, d["train"].n_cars
        defaults = {key: d[key] for key in _SPRUNG_KEYS[1:]}
    for key in _SPRUNG_KEYS[1:]:
        if key in table:
            params[key] = read_array("sprung_mass", key, table[key], problems, n=n,
                                      positive=(key == "sprung_mass"))
        elif key in defaults:
            params[key] = defaults[key]
    if axles is not None and n is not None and "unsprung_mass" in params \
            and "contact_stiffness" in params \
            and params["unsprung_mass"] is not None and params["contact_stiffness"] is not None:
        mu = np.broadcast_to(params["unsprung_mass"], (n,))
        kc = np.broadcast_to(params["contact_stiffness"], (n,))
        bad = np.flatnonzero((mu == 0) & (kc > 0))
        if bad.size:
            problems.append(
                f"[sprung_mass].contact_stiffness: > 0 with unsprung_mass = 0 on axles "
                f"{bad.tolist()}: a massless wheel on a contact spring has a singular mass matrix;"
                " give the wheel a mass or fold the contact compliance into stiffness with "
                "contact_stiffness = 0")
    if problems or axles is None:
        return None
    return SprungMass(axles, params["sprung_mass"], params["stiffness"], params["damping"],
                      params["unsprung_mass"], params["contact_stiffness"], speed=float(speed),
                      x_front=float(x_front), car_of_axle=car_of_axle, n_cars=n_cars_model)


__all__ = ["VEHICLE_TYPES", "KNOWN_TABLES", "build_vehicle"]
