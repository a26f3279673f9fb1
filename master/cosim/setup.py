"""What a scenario sets in the time loop: the run length, the coupling algorithm, the
support motion and the safety recorder (used by the crossing and the in-process reference)."""
from __future__ import annotations

import logging
import math

import numpy as np

from master.cosim.algorithms import make_algorithm
from master.cosim.safety import SafetyRecorder
from master.excitation.ground_motion import support_motion_for
from master.scenario.spec import Scenario

log = logging.getLogger(__name__)


def n_steps_for(scn: Scenario, x_last0: float, x_front0: float | None = None,
                track_end: float | None = None) -> int:
    """Macro steps until the last wheel has left the bridge, plus the free vibration;
    shortened, with a warning, so that the front wheel stays on the modelled track
    (``track_end``, m) where the bridge FMU tells it: beyond, the rail is rigid and
    undeflected, and a loaded wheel running off the deflected track meets a step."""
    v = scn.vehicle.speed
    t_leave = max(0.0, (scn.bridge.bridge_end - x_last0) / v)
    t_end = t_leave + scn.run.free_vibration
    if track_end is not None and x_front0 is not None and math.isfinite(track_end):
        t_track = (track_end - x_front0) / v - scn.run.macro_step
        if t_end > t_track:
            log.warning("free vibration shortened from %.3g s to %.3g s: the front wheel would run "
                        "off the modelled track at x = %.6g m", scn.run.free_vibration,
                        max(t_track - t_leave, 0.0), track_end)
            t_end = max(t_track, scn.run.macro_step)
    return int(math.ceil(t_end / scn.run.macro_step - 1e-9))


def run_length(scn: Scenario, bridge):
    """The ``n_steps`` of ``simulate``: until the last wheel has left the bridge plus the
    free vibration, shortened so that the front wheel stays on ``bridge``'s modelled track."""
    return lambda ex: n_steps_for(scn, float(np.min(ex.x0)), float(np.max(ex.x0)),
                                  bridge.track[1] if bridge.track else None)


def aftershock_setup(scn: Scenario, every: int):
    """(support motion, safety recorder) of the scenario's [aftershock] section (issue 10),
    or (None, None); the support motion is None when only the safety indices are recorded."""
    if not scn.aftershock.records_safety:
        return None, None
    support = support_motion_for(scn) if scn.aftershock.active else None
    return support, SafetyRecorder(scn.aftershock, every, support)


def jacobian_for(scn: Scenario) -> str:
    """The coupling Jacobian model of ``[run] coupling_jacobian``, ``"auto"`` resolved:
    ``"flexibility"`` for the built-in 3D vehicle, whose Hertz contact leaves the learned
    ``"wheel"`` model at 3.4–3.5 sweeps per step (8-car paper case: 2.01 with
    ``"flexibility"``, 22 against 28 CPU s per smooth crossing, issue 23); ``"wheel"`` for the
    others, which converge in 2.0 sweeps with it and where the flexibility model's per-step
    work costs more than it saves (quick start 5.7 against 12.1 CPU s)."""
    jac = scn.run.coupling_jacobian
    if jac != "auto":
        return jac
    builtin_3d = scn.vehicle.vehicle_type == "ice3_3d" and not scn.vehicle.fmu
    return "flexibility" if builtin_3d else "wheel"


def algorithm_for(scn: Scenario):
    """The coupling scheme of the scenario's [run] section."""
    r = scn.run
    return make_algorithm(r.coupling, r.coupling_tol, r.coupling_max_iter, r.coupling_reuse,
                          r.coupling_predictor, jacobian_for(scn))
