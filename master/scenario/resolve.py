"""The one resolver from a scenario to model parameters.

Precedence everywhere: the model's defaults < the scenario's keys < the model's config file
(``[vehicle] config``, ``[bridge] config``). The FMU parameters of :func:`vehicle_parameters`
and :func:`bridge_parameters` are the ``ttbi-1`` contract names (DESIGN.md §2); the bridge
FMU and the in-process models resolve them through the same ``SlabParams.resolve``. Config
files are parsed once per (path, modification time) in a process.

An external bridge FMU (``[bridge] fmu``) keeps its own parameters unless the scenario sets
them (issue 21): :func:`master.scenario.load.scenario_from_dict` gives the contract keys that
``[bridge]`` leaves out the FMU's start values (:func:`bridge_fmu_defaults`), so that the
master's view of the bridge (spans, span length, first abutment: monitors, run length,
track) is the FMU's; :func:`bridge_parameters` then hands such an FMU only the keys whose
value differs from its own start value.
"""
from __future__ import annotations

import copy
import functools
import logging
import os
import tomllib
from dataclasses import fields
from pathlib import Path

from fmpy import read_model_description

from bridge_fmu.girder import GirderParams
from bridge_fmu.seismic.params import SeismicParams, seismic_params
from bridge_fmu.slab import SlabParams
from master.errors import ScenarioError
from master.scenario.spec import BridgeSpec, DeformationSpec, Scenario

log = logging.getLogger(__name__)

# the contract's bridge parameters that the scenario sets (DESIGN.md §2)
BRIDGE_KEYS = ("n_spans", "span_length", "pier_height", "bridge_start", "track", "girder_E", "girder_A",
               "girder_Iy", "girder_Iz", "girder_rho", "damping_ratio", "config")
# every [bridge] key that names a bridge FMU parameter (the contract's and the extensions'): an
# external FMU's start values of these are its own (bridge_fmu_defaults)
SPEC_KEYS = tuple(f.name for f in fields(BridgeSpec) if f.name not in ("fmu", "parameters"))
_CAST = {"int": int, "float": float, "str": str}


@functools.cache
def _parsed(path: str, mtime_ns: int) -> dict:
    try:
        return tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(path, [f"cannot read the config file: {exc}"]) from None


def read_config(path: str) -> dict:
    """The parsed TOML config file at ``path`` ({} for ""): parsed once per modification
    time; every caller gets its own copy, so none can change another's."""
    if not path:
        return {}
    return copy.deepcopy(_parsed(str(path), os.stat(path).st_mtime_ns))


def vehicle_parameters(scn: Scenario) -> dict:
    """The vehicle FMU's parameters {contract name: value} for ``scn``."""
    v = scn.vehicle
    p = {"vehicle_type": v.vehicle_type, "n_cars": v.n_cars, "speed": v.speed,
         "x_front": scn.x_front, "config": v.config}
    if not v.fmu:
        p["train"] = v.train
    p.update(v.parameters)
    return p


def bridge_parameters(scn: Scenario) -> dict:
    """The bridge FMU's parameters {contract name: value} for ``scn``: for our bridge FMU every
    contract key (its defaults are the scenario's), the extension the run needs
    (``support_motion``) and ``[bridge] parameters``; for an external one (``[bridge] fmu``)
    of these only the keys whose value is not the FMU's own start value, i.e. those the
    scenario sets (the others hold that start value: module docstring)."""
    p = _model_parameters(scn)
    if scn.bridge.fmu:
        own = bridge_fmu_defaults(scn.bridge.fmu)
        p = {k: v for k, v in p.items() if k not in own or own[k] != v}
        _log_passed(scn.bridge.fmu, tuple(p), tuple(k for k in SPEC_KEYS if k in own and k not in p))
    return p


def _model_parameters(scn: Scenario) -> dict:
    """Every bridge parameter as the scenario resolves it (the models' view)."""
    b = scn.bridge
    p = {k: getattr(b, k) for k in BRIDGE_KEYS}
    # extension (issue 20): the eccentric track; master.fmi.slaves.FmuBridge gives it only to
    # a bridge FMU that declares it (contract.BRIDGE_OPTIONAL_PARAMETERS)
    p["track_eccentricity"] = b.track_eccentricity
    if scn.aftershock.active:   # extension: seismic support motion (issue 10)
        p["support_motion"] = scn.aftershock.excitation
    p.update(b.parameters)
    return p


@functools.cache
def _log_passed(path: str, passed: tuple, kept: tuple) -> None:
    """Once per process and combination: what an external bridge FMU is given."""
    log.info("bridge FMU %s: parameters passed: %s; kept its own: %s", Path(path).name,
             ", ".join(passed) or "none", ", ".join(kept) or "none")


def bridge_fmu_defaults(path: str) -> dict:
    """The start values of the parameters named by [bridge] keys (:data:`SPEC_KEYS`: the
    contract's, :data:`BRIDGE_KEYS`, and the extensions') that the bridge FMU at ``path``
    declares, typed as the :class:`BridgeSpec` fields {name: value}; read once per (path,
    modification time). Raises ScenarioError if its model description cannot be read."""
    return dict(_start_values(str(path), os.stat(path).st_mtime_ns))


@functools.cache
def _start_values(path: str, mtime_ns: int) -> tuple:
    try:
        md = read_model_description(path, validate=False)
    except Exception as exc:  # noqa: BLE001 - fmpy raises plain exceptions for unreadable files
        raise ScenarioError(path, [f"cannot read the model description of the bridge FMU: {exc}"]) from None
    types = {f.name: _CAST.get(f.type) for f in fields(BridgeSpec)}
    out = []
    for v in md.modelVariables:
        if v.name in SPEC_KEYS and v.causality == "parameter" and v.start is not None:
            try:
                out.append((v.name, types[v.name](v.start)))
            except ValueError:   # a mistyped variable: the contract check reports it
                continue
    return tuple(out)


def girder_params(scn: Scenario) -> GirderParams:
    """The bare-girder parameters of ``scn`` (``track = "none"``), as the bridge FMU builds them."""
    return GirderParams.resolve(_model_parameters(scn), read_config(scn.bridge.config))


def slab_params(scn: Scenario) -> SlabParams:
    """The slab-track parameters of ``scn``, as the bridge FMU builds them: defaults
    (bridge_fmu/slab_params.toml) < scenario keys < the bridge config file."""
    return SlabParams.resolve(_model_parameters(scn), read_config(scn.bridge.config),
                              source=f"bridge config {scn.bridge.config}")


def seismic_params_of(d: DeformationSpec) -> SeismicParams:
    """The nonlinear seismic analysis' parameters of [deformation]: the defaults
    (bridge_fmu/seismic_params.toml) < ``seismic_params_file`` < ``pier_hysteresis``."""
    extra = {"pier_hysteresis": d.pier_hysteresis} if d.pier_hysteresis else {}
    return seismic_params(read_config(d.seismic_params_file), **extra)
