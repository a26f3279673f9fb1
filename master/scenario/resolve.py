"""The one resolver from a scenario to model parameters.

Precedence everywhere: the model's defaults < the scenario's keys < the model's config file
(``[vehicle] config``, ``[bridge] config``). The FMU parameters of :func:`vehicle_parameters`
and :func:`bridge_parameters` are the ``ttbi-1`` contract names (DESIGN.md §2); the bridge
FMU and the in-process models resolve them through the same ``SlabParams.resolve``. Config
files are parsed once per (path, modification time) in a process.
"""
from __future__ import annotations

import copy
import functools
import os
import tomllib
from pathlib import Path

from bridge_fmu.girder import GirderParams
from bridge_fmu.slab import SlabParams
from master.errors import ScenarioError
from master.scenario.spec import Scenario

# the contract's bridge parameters that the scenario sets (DESIGN.md §2)
BRIDGE_KEYS = ("n_spans", "span_length", "pier_height", "bridge_start", "track", "girder_E", "girder_A",
               "girder_Iy", "girder_Iz", "girder_rho", "damping_ratio", "config")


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
    """The bridge FMU's parameters {contract name: value} for ``scn``."""
    b = scn.bridge
    p = {k: getattr(b, k) for k in BRIDGE_KEYS}
    if scn.aftershock.active:   # extension: seismic support motion (issue 10)
        p["support_motion"] = scn.aftershock.excitation
    p.update(b.parameters)
    return p


def girder_params(scn: Scenario) -> GirderParams:
    """The bare-girder parameters of ``scn`` (``track = "none"``), as the bridge FMU builds them."""
    return GirderParams.resolve(bridge_parameters(scn), read_config(scn.bridge.config))


def slab_params(scn: Scenario) -> SlabParams:
    """The slab-track parameters of ``scn``, as the bridge FMU builds them: defaults
    (bridge_fmu/slab_params.toml) < scenario keys < the bridge config file."""
    return SlabParams.resolve(bridge_parameters(scn), read_config(scn.bridge.config),
                              source=f"bridge config {scn.bridge.config}")
