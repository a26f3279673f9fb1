"""The ``[ice3_3d]`` table of the vehicle config: checks, profile geometry, the train.

:func:`build_ice3_3d` (called by :func:`vehicle_fmu.factory.build_vehicle`),
:func:`profile_geometry` (cached profile tables), :func:`resolve_profile_paths` (CSV paths
relative to the config file, for the FMU).
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from vehicle_fmu.base import is_number
from vehicle_fmu.contact import CREEP_MODELS, EquivalentGeometry
from vehicle_fmu.ice3.dynamics import Ice3Train3D
from vehicle_fmu.ice3.params import CAR_PARAM_NAMES, GEOMETRY, CarParams
from vehicle_fmu.profiles import RAIL_PROFILES, WHEEL_PROFILES, ProfileError
from vehicle_fmu.wheelrail_geometry import ProfileGeometry

_GEOMETRY_KEYS = ("conicity", "contact_angle", "contact_angle_rate", "roll_parameter")
_TRACK_KEYS = ("gauge", "rail_inclination", "flangeback")  # ProfileGeometry/TrackContact keywords
PROFILE_KEYS = ("wheel_profile", "rail_profile", "contact") + _TRACK_KEYS
ICE3_3D_KEYS = ("tractor", "trailer", "tol", "max_iter", "creep_model") + _GEOMETRY_KEYS + PROFILE_KEYS
_PROFILE_CACHE: dict = {}


CONTACT_MODES = ("elastic", "rigid", "two_point")


def profile_geometry(wheel_profile, rail_profile, wheel_radius: float = GEOMETRY["r0"], *,
                     contact: str = "elastic", wheel_load: float | None = None, **track):
    """The vehicle's :class:`~vehicle_fmu.wheelrail_geometry.ProfileGeometry` (``centred_radius``;
    default table ±12 mm, 0.05 mm), cached per arguments (and CSV modification times): building
    the tables takes ~1 s.

    contact : "elastic" (default) — the Kik–Piotrowski equivalent contact point over the region
        of virtual penetration ε δ0, δ0 the Hertz approach of the centred wheelset under
        ``wheel_load`` (N; default ``CarParams.of("trailer").wheel_load``, its static 71.6 kN):
        S1002/UIC60 35.8 µm, LM/60 kg/m 54.5 µm; "rigid" — the rigid contact point (jumps where
        the gap has two near-equal minima); "two_point" — rigid plus each wheel's second contact
        candidate (package doc, "Profile-based contact").
    """
    if contact not in CONTACT_MODES:
        raise ProfileError(f"contact: expected one of {', '.join(CONTACT_MODES)}, got {contact!r}")
    if contact != "elastic" and wheel_load is not None:
        raise ProfileError("wheel_load applies to contact = 'elastic' only")
    if contact == "elastic":
        load = float(CarParams.of("trailer").wheel_load if wheel_load is None else wheel_load)
    else:
        load = None
    stamp = tuple(Path(x).stat().st_mtime_ns if str(x).lower().endswith(".csv") else None
                  for x in (wheel_profile, rail_profile))
    key = (str(wheel_profile), str(rail_profile), float(wheel_radius), tuple(sorted(track.items())), stamp,
           contact, load)
    g = _PROFILE_CACHE.get(key)
    if g is None:
        if len(_PROFILE_CACHE) > 16:
            _PROFILE_CACHE.clear()
        g = _PROFILE_CACHE[key] = ProfileGeometry(wheel_profile, rail_profile, wheel_radius=wheel_radius,
                                                  centred_radius=True, two_point=contact == "two_point",
                                                  elastic_load=load, **track)
    return g


def resolve_profile_paths(config: dict, base) -> dict:
    """``config`` (parsed vehicle TOML) with relative CSV paths of ``[ice3_3d]`` ``wheel_profile``
    / ``rail_profile`` made relative to the directory ``base`` (the config file's), in place.
    Used by the vehicle FMU, whose working directory is not the user's."""
    table = config.get("ice3_3d") if isinstance(config, dict) else None
    if isinstance(table, dict):
        for key in ("wheel_profile", "rail_profile"):
            val = table.get(key)
            if isinstance(val, str) and val.lower().endswith(".csv") and not Path(val).is_absolute():
                table[key] = str(Path(base) / val)
    return config


def _profile_spec(key, val, registry, problems):
    """Check a wheel_profile / rail_profile value: a built-in name or an existing .csv file."""
    if not isinstance(val, str) or not val:
        problems.append(f"[ice3_3d].{key}: expected a profile name or a .csv path, got {val!r}")
    elif val not in registry:
        if not val.lower().endswith(".csv"):
            problems.append(f"[ice3_3d].{key}: unknown profile {val!r}; built-in: "
                            f"{', '.join(sorted(registry))}, or a .csv file of (y, z) points in mm")
        elif not Path(val).is_file():
            problems.append(f"[ice3_3d].{key}: CSV file {val!r} not found (relative paths are "
                            f"relative to the vehicle config file's directory)")


def build_ice3_3d(table: dict, n_cars, speed, x_front, problems: list):
    """Build :class:`~vehicle_fmu.ice3.Ice3Train3D` from the ``[ice3_3d]`` table; every problem
    goes to ``problems``. Returns None when there are problems or ``n_cars`` is None (check only).

    Keys: ``tractor`` / ``trailer`` sub-tables overriding :class:`~vehicle_fmu.ice3.CarParams`
    fields (SI: N/m, N·s/m, kg, kg·m², m; ``c_yd = 0`` in both gives the pure paper Table 4, no
    yaw dampers); ``conicity``, ``contact_angle``, ``contact_angle_rate``, ``roll_parameter``
    (equivalent geometry); OR the profile-based contact: ``wheel_profile`` ("S1002", "LM" or a
    .csv path) and ``rail_profile`` ("UIC60"/"60E1", "60kg"/"CHN60" or a .csv path), both
    required, with the optional ``gauge`` (m, default 1.435), ``rail_inclination`` (tan, default
    1/40) and ``flangeback`` (m, default 1.360) (:mod:`vehicle_fmu.wheelrail_geometry`; the wheel
    radius at the tape circle is the cars' ``r0``); ``creep_model`` ("shen_hedrick_elkins"
    default, "polach" (profiles only), "kalker_linear"); ``tol`` (N), ``max_iter``.
    """
    if not isinstance(table, dict):
        problems.append(f"[ice3_3d]: expected a table, got {type(table).__name__}")
        return None
    for key in table:
        if key not in ICE3_3D_KEYS:
            problems.append(f"[ice3_3d].{key}: unknown key; allowed: {', '.join(ICE3_3D_KEYS)}")
    cars = _read_cars(table, problems)
    geo = _read_equivalent_geometry(table, problems)
    profiled = "wheel_profile" in table or "rail_profile" in table
    if profiled:
        _check_profiles(table, cars, geo, problems)
    track = _read_track(table, profiled, problems)
    kw = _read_solver(table, profiled, problems)
    if problems:
        return None
    geometry = _geometry(table, cars, geo, track, profiled, problems)
    if geometry is None or n_cars is None:
        return None
    return Ice3Train3D(n_cars, float(speed), float(x_front), tractor=cars.get("tractor"),
                       trailer=cars.get("trailer"), geometry=geometry, **kw)


def _finite(x) -> bool:
    """A finite real number (not a bool)."""
    return is_number(x) and math.isfinite(x)


def _read_cars(table: dict, problems: list) -> dict:
    """``{"tractor": CarParams, "trailer": CarParams}`` from the ``[ice3_3d.tractor]`` /
    ``[ice3_3d.trailer]`` sub-tables (SI overrides of the defaults ``CarParams.of``); a kind whose
    sub-table is not a table is left out."""
    cars = {}
    for kind in ("tractor", "trailer"):
        sub = table.get(kind, {})
        if not isinstance(sub, dict):
            problems.append(f"[ice3_3d.{kind}]: expected a table, got {type(sub).__name__}")
            continue
        ov = {}
        for k, val in sub.items():
            if k not in CAR_PARAM_NAMES:
                problems.append(f"[ice3_3d.{kind}].{k}: unknown key; allowed: "
                                f"{', '.join(CAR_PARAM_NAMES)}")
            elif not _finite(val):
                problems.append(f"[ice3_3d.{kind}].{k}: expected a finite number, got {val!r}")
            elif val < 0 and k != "h3":
                problems.append(f"[ice3_3d.{kind}].{k}: must be >= 0, got {val!r}")
            elif (k.startswith(("m_", "J_")) or k in ("r0", "b0", "k_yd")) and val <= 0:
                problems.append(f"[ice3_3d.{kind}].{k}: must be > 0, got {val!r}")
            else:
                ov[k] = float(val)
        cars[kind] = CarParams.of(kind, **ov)
    return cars


def _read_equivalent_geometry(table: dict, problems: list) -> dict:
    """The equivalent-geometry keys given (conicity, contact angle (rad), its rate (rad/m), roll
    parameter), as floats: keywords of :class:`~vehicle_fmu.contact.EquivalentGeometry`."""
    geo = {}
    for k in _GEOMETRY_KEYS:
        if k in table:
            if not _finite(table[k]):
                problems.append(f"[ice3_3d].{k}: expected a finite number, got {table[k]!r}")
            else:
                geo[k] = float(table[k])
    return geo


def _check_profiles(table: dict, cars: dict, geo: dict, problems: list) -> None:
    """Checks of the profile-based contact: both profiles given and valid, no equivalent-geometry
    key, one r0 (m) for tractor and trailer (one profile table)."""
    for key, reg in (("wheel_profile", WHEEL_PROFILES), ("rail_profile", RAIL_PROFILES)):
        if key not in table:
            problems.append(f"[ice3_3d].{key}: missing; wheel_profile and rail_profile go together")
        else:
            _profile_spec(key, table[key], reg, problems)
    for k in geo:
        problems.append(f"[ice3_3d].{k}: equivalent-geometry key, not allowed with wheel_profile/"
                        f"rail_profile (the profiles define the geometry)")
    if "tractor" in cars and "trailer" in cars and cars["tractor"].r0 != cars["trailer"].r0:
        problems.append("[ice3_3d]: tractor and trailer r0 must be equal with wheel_profile "
                        "(one profile table)")


def _read_track(table: dict, profiled: bool, problems: list) -> dict:
    """Check ``contact`` and read the track keywords of the profile contact: ``gauge``,
    ``flangeback`` (m) and ``rail_inclination`` (tan), as floats."""
    if "contact" in table:
        if not profiled:
            problems.append("[ice3_3d].contact: only with wheel_profile and rail_profile")
        elif table["contact"] not in CONTACT_MODES:
            problems.append(f"[ice3_3d].contact: expected one of {', '.join(CONTACT_MODES)}, "
                            f"got {table['contact']!r}")
    track = {}
    for k in _TRACK_KEYS:
        if k in table:
            if not profiled:
                problems.append(f"[ice3_3d].{k}: only with wheel_profile and rail_profile")
            elif not _finite(table[k]):
                problems.append(f"[ice3_3d].{k}: expected a finite number (m; rail_inclination: "
                                f"tan, e.g. 0.025 for 1:40), got {table[k]!r}")
            else:
                track[k] = float(table[k])
    return track


def _read_solver(table: dict, profiled: bool, problems: list) -> dict:
    """Keywords ``creep_model``, ``tol`` (N, float) and ``max_iter`` (int) of
    :class:`~vehicle_fmu.ice3.Ice3Train3D` given in the table."""
    kw = {}
    if "creep_model" in table:
        cm = table["creep_model"]
        if cm not in CREEP_MODELS:
            problems.append(f"[ice3_3d].creep_model: expected one of {', '.join(CREEP_MODELS)}, got {cm!r}"
                            + (" (FASTSIM is for validation only: vehicle_fmu.tangential.fastsim)"
                               if cm == "fastsim" else ""))
        elif cm == "polach" and not profiled:
            problems.append("[ice3_3d].creep_model: 'polach' needs the contact ellipse of the "
                            "profile-based contact (wheel_profile, rail_profile)")
        else:
            kw["creep_model"] = cm
    if "tol" in table:
        if not _finite(table["tol"]) or table["tol"] <= 0:
            problems.append(f"[ice3_3d].tol: expected a number > 0 (N), got {table['tol']!r}")
        else:
            kw["tol"] = float(table["tol"])
    if "max_iter" in table:
        mi = table["max_iter"]
        if isinstance(mi, bool) or not isinstance(mi, int) or mi < 1:
            problems.append(f"[ice3_3d].max_iter: expected an integer >= 1, got {mi!r}")
        else:
            kw["max_iter"] = mi
    return kw


def _geometry(table: dict, cars: dict, geo: dict, track: dict, profiled: bool, problems: list):
    """The contact geometry of a checked table: the cached profile tables (:func:`profile_geometry`
    at the trailer's r0 (m) and, elastic contact, its static wheel load (N)) or the equivalent
    geometry with ``geo``; None (problem appended) if the profiles cannot be read."""
    if not profiled:
        return replace(EquivalentGeometry(), **geo)
    try:
        contact = table.get("contact", "elastic")
        load = cars["trailer"].wheel_load if contact == "elastic" else None
        return profile_geometry(table["wheel_profile"], table["rail_profile"],
                                wheel_radius=cars["trailer"].r0, contact=contact,
                                wheel_load=load, **track)
    except (ProfileError, OSError) as exc:
        problems.append(f"[ice3_3d] profiles: {exc}")
        return None


__all__ = ["ICE3_3D_KEYS", "PROFILE_KEYS", "CONTACT_MODES", "profile_geometry", "resolve_profile_paths",
           "build_ice3_3d"]
