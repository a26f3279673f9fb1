"""The FMU interface contract ``ttbi-1`` (DESIGN.md §2) and its checker.

``check_vehicle`` / ``check_bridge`` read an FMU's model description and return an
:class:`Interface` (value references by name, the number of wheel and car/span slots),
or raise :class:`~master.errors.InterfaceError` listing every missing or mistyped
variable at once.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
from fmpy import read_model_description

from master.errors import InterfaceError

INTERFACE_VERSION = "ttbi-1"

# name: (type, causality)
VEHICLE_SCALARS = {
    "interface_version": ("String", "parameter"),
    "vehicle_type": ("String", "parameter"),
    "n_cars": ("Integer", "parameter"),
    "speed": ("Real", "parameter"),
    "x_front": ("Real", "parameter"),
    "config": ("String", "parameter"),
    "n_wheels": ("Integer", "output"),
}
VEHICLE_WHEEL_INPUTS = ("rail_y", "rail_z", "rail_vy", "rail_vz", "irr_y", "irr_z", "irr_vy", "irr_vz")
VEHICLE_WHEEL_OUTPUTS = ("x", "Fy", "Fz", "Q", "Yf")
VEHICLE_CAR_OUTPUTS = ("ay", "az")

BRIDGE_SCALARS = {
    "interface_version": ("String", "parameter"),
    "n_spans": ("Integer", "parameter"),
    "span_length": ("Real", "parameter"),
    "pier_height": ("Real", "parameter"),
    "bridge_start": ("Real", "parameter"),
    "track": ("String", "parameter"),
    "girder_E": ("Real", "parameter"),
    "girder_A": ("Real", "parameter"),
    "girder_Iy": ("Real", "parameter"),
    "girder_Iz": ("Real", "parameter"),
    "girder_rho": ("Real", "parameter"),
    "damping_ratio": ("Real", "parameter"),
    "config": ("String", "parameter"),
}
BRIDGE_WHEEL_INPUTS = ("x", "Fy", "Fz")
BRIDGE_WHEEL_OUTPUTS = ("rail_y", "rail_z", "rail_vy", "rail_vz")
BRIDGE_SPAN_OUTPUTS = ("mid_y", "mid_z", "mid_ay", "mid_az")

_INDEXED = re.compile(r"^(wheel|car|span)\[(\d+)\]\.(\w+)$")


@dataclass
class Interface:
    """What the checker found: value references and slot counts of one FMU."""

    path: str
    role: str                       # "vehicle" | "bridge"
    model_description: object
    vr: dict[str, int]              # every variable name -> value reference
    types: dict[str, str]
    n_slots: int                    # wheel slots N
    n_groups: int                   # car slots (vehicle) or span slots (bridge)
    blocks: dict[str, np.ndarray] = field(default_factory=dict)

    def block(self, kind: str, name: str, n: int | None = None) -> np.ndarray:
        """Value references of ``kind[1..n].name`` (kind = wheel, car, span), uint32 (n,)."""
        n = (self.n_slots if kind == "wheel" else self.n_groups) if n is None else n
        return np.array([self.vr[f"{kind}[{k}].{name}"] for k in range(1, n + 1)], dtype=np.uint32)

    def has(self, name: str) -> bool:
        return name in self.vr


def _ranges(ks: list[int]) -> str:
    """[1, 2, 3, 7, 9, 10] -> '1-3, 7, 9-10'."""
    out, start = [], ks[0]
    for a, b in zip(ks, ks[1:] + [None]):
        if b != a + 1:
            out.append(f"{start}" if start == a else f"{start}-{a}")
            start = b
    return ", ".join(out)


def _scan(md):
    vr, types, caus, slots = {}, {}, {}, {}
    for v in md.modelVariables:
        vr[v.name] = v.valueReference
        types[v.name] = v.type
        caus[v.name] = v.causality
        m = _INDEXED.match(v.name)
        if m:
            kind, k, _ = m.groups()
            slots[kind] = max(slots.get(kind, 0), int(k))
    return vr, types, caus, slots


def _check(path, role, scalars, indexed, group_kind):
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises plain exceptions for unreadable files
        raise InterfaceError(path, [f"cannot read the model description: {exc}"]) from None
    problems = []
    if md.coSimulation is None:
        problems.append("not a co-simulation FMU (no <CoSimulation> element)")
    if md.fmiVersion != "2.0":
        problems.append(f"fmiVersion is {md.fmiVersion!r}, expected '2.0'")
    vr, types, caus, slots = _scan(md)

    def expect(name, typ, causality):
        if name not in vr:
            problems.append(f"missing {causality} {typ} '{name}'")
            return
        if types[name] != typ:
            problems.append(f"'{name}' is {types[name]}, expected {typ}")
        if caus[name] != causality:
            problems.append(f"'{name}' has causality {caus[name]}, expected {causality}")

    for name, (typ, causality) in scalars.items():
        expect(name, typ, causality)
    n_slots = slots.get("wheel", 0)
    if n_slots < 2:
        problems.append("no wheel slots: expected wheel[1..N].* variables")
    n_groups = slots.get(group_kind, 0)
    if n_groups < 1:
        problems.append(f"no {group_kind} slots: expected {group_kind}[1..].* variables")
    for kind, names, causality in indexed:
        n = n_slots if kind == "wheel" else n_groups
        for name in names:
            missing = [k for k in range(1, n + 1) if f"{kind}[{k}].{name}" not in vr]
            if missing:
                problems.append(f"missing {causality} Real '{kind}[k].{name}' for k = {_ranges(missing)}")
            for k in range(1, n + 1):
                nm = f"{kind}[{k}].{name}"
                if nm in vr and (types[nm] != "Real" or caus[nm] != causality):
                    problems.append(f"'{nm}' is {caus[nm]} {types[nm]}, expected {causality} Real")
                    break
    iv = next((v for v in md.modelVariables if v.name == "interface_version"), None)
    if iv is not None and iv.start is not None and iv.start != INTERFACE_VERSION:
        problems.append(f"interface_version is {iv.start!r}, expected {INTERFACE_VERSION!r}")
    if problems:
        raise InterfaceError(path, problems)
    return Interface(str(path), role, md, vr, types, n_slots, n_groups)


def check_vehicle(path) -> Interface:
    """Check a vehicle FMU against ttbi-1 (raises InterfaceError with all problems)."""
    return _check(path, "vehicle", VEHICLE_SCALARS,
                  [("wheel", VEHICLE_WHEEL_INPUTS, "input"),
                   ("wheel", VEHICLE_WHEEL_OUTPUTS, "output"),
                   ("car", VEHICLE_CAR_OUTPUTS, "output")], "car")


def check_bridge(path) -> Interface:
    """Check a bridge FMU against ttbi-1 (raises InterfaceError with all problems)."""
    return _check(path, "bridge", BRIDGE_SCALARS,
                  [("wheel", BRIDGE_WHEEL_INPUTS, "input"),
                   ("wheel", BRIDGE_WHEEL_OUTPUTS, "output"),
                   ("span", BRIDGE_SPAN_OUTPUTS, "output")], "span")


def check_fmu(path) -> Interface:
    """Check an FMU of either role: the role is guessed from its variables."""
    md = read_model_description(str(path), validate=False)
    names = {v.name for v in md.modelVariables}
    if "vehicle_type" in names or "wheel[1].irr_z" in names:
        return check_vehicle(path)
    if "n_spans" in names or "wheel[1].rail_z" in names and "wheel[1].Fz" in names and \
            next(v for v in md.modelVariables if v.name == "wheel[1].Fz").causality == "input":
        return check_bridge(path)
    raise InterfaceError(path, ["neither a ttbi-1 vehicle (no 'vehicle_type') nor a bridge "
                                "(no 'n_spans')"])


# ---------------------------------------------------------------------------- extensions
# Seismic support motion (issue 10): a bridge FMU may offer the String parameter
# ``support_motion`` ("none" | "uniform" | "multiple") and inputs support[i].<name> for the
# support lines i = 1 (first abutment) .. n_spans + 1; an FMU without them meets ttbi-1 but
# cannot take an aftershock.
BRIDGE_SUPPORT_INPUTS = ("ug_y", "ug_z", "vg_y", "vg_z", "ag_y", "ag_z")


# Rail flexibility (issue 23): a bridge FMU may offer outputs wheel[k].<name> for
# BRIDGE_FLEX_OUTPUTS (bridge_fmu.interface.FLEX_ROWS: d rail / d F of the same wheel and of
# the other wheel of its wheelset, for the next step); without them the master's
# "flexibility" coupling Jacobian falls back to the learned "wheel" model.
BRIDGE_FLEX_OUTPUTS = ("c_yy", "c_yz", "c_zy", "c_zz", "cv_yy", "cv_yz", "cv_zy", "cv_zz",
                       "cp_yy", "cp_yz", "cp_zy", "cp_zz", "cvp_yy", "cvp_yz", "cvp_zy", "cvp_zz")


def has_flexibility(iface: Interface, n_wheels: int) -> bool:
    """Whether the bridge FMU offers the flexibility outputs for wheels 1..n_wheels."""
    return all(iface.types.get(f"wheel[{k}].{name}") == "Real"
               for name in BRIDGE_FLEX_OUTPUTS for k in range(1, n_wheels + 1))


def support_block(iface: Interface, name: str, n: int) -> np.ndarray:
    """Value references of ``support[1..n].name``, uint32 (n,)."""
    return np.array([iface.vr[f"support[{k}].{name}"] for k in range(1, n + 1)], dtype=np.uint32)


def check_support_motion(iface: Interface, n_supports: int) -> None:
    """Raise InterfaceError unless the bridge FMU offers the support-motion extension for
    ``n_supports`` support lines (listing everything missing)."""
    problems = []
    if iface.types.get("support_motion") != "String":
        problems.append("missing String parameter 'support_motion' (support-motion extension)")
    for name in BRIDGE_SUPPORT_INPUTS:
        missing = [k for k in range(1, n_supports + 1) if f"support[{k}].{name}" not in iface.vr]
        if missing:
            problems.append(f"missing input Real 'support[k].{name}' for k = {_ranges(missing)}")
    if problems:
        raise InterfaceError(iface.path, ["the aftershock needs the support-motion extension: "
                                          + p for p in problems])
