"""One crossing from a scenario: the only place where a crossing is assembled.

:func:`run` is used by ``ttbi run``, studies, sweeps and the aftershock map. Call order:
the composite track (``master.excitation.composite``) → an FMU pair (fresh, or leased from a
``master.fmi.pool.InstancePool``) → the slaves with the resolved parameters
(``master.scenario.resolve``) → the support motion and the observers (recorder, progress,
safety recorder, the caller's) → the coupling algorithm → ``master.cosim.loop.simulate``
→ a :class:`~master.results.dataset.Result` with the histories, peaks, safety indices and
the coupling counters. A run that stops early returns what it computed (``ok`` False).
"""
from __future__ import annotations

import time as _time

from master.cosim.exchange import Exchange
from master.cosim.health import HealthMonitor
from master.cosim.loop import simulate
from master.cosim.observers import Progress, Recorder
from master.cosim.setup import aftershock_setup, algorithm_for, jacobian_for, run_length
from master.errors import TtbiError
from master.excitation.composite import make_profile
from master.fmi.pool import InstancePool, fresh_pair
from master.fmi.slaves import FmuBridge, FmuVehicle
from master.results.dataset import Result, to_dataset
from master.results.health import assess
from master.scenario.resolve import bridge_parameters, vehicle_parameters
from master.scenario.spec import Scenario


def run(scn: Scenario, xi=None, *, field=None, pool: InstancePool | None = None, observers=(),
        progress: bool = False) -> Result:
    """Run one crossing of ``scn``; never raises for a run that stops early (``ok`` False,
    ``error`` set, the dataset holds everything up to that point).

    xi : (dim,) standard normal vector of the random field for ``[irregularity] type = "kle"``
        (the input of NPEM and Monte Carlo); by default drawn from the scenario's seed.
    field : the scenario's ``random_field``, computed once by a study (saves recomputing it).
    pool : reuse this process's FMU instances (reset per crossing) instead of a fresh pair.
    observers : further observers of the time loop (``start``/``observe``/``finish``).
    progress : show a progress bar.
    """
    t_start = _time.perf_counter()
    profile = make_profile(scn, xi, field)
    h = scn.run.macro_step
    every = int(round(scn.run.output_interval / h))
    support, safety = aftershock_setup(scn, every)   # ground motion, Q/P, ΔP/P, first exceedance
    rec = Recorder(every)
    health = HealthMonitor()   # run health (issue 18): judged by assess below
    watchers = [rec, health, Progress(scn.run.name, enabled=progress), *([safety] if safety else []), *observers]
    alg = algorithm_for(scn)
    error = None
    with (pool.lease(scn) if pool is not None else fresh_pair(scn)) as pair:
        vehicle = FmuVehicle(pair.vehicle, vehicle_parameters(scn))
        bridge = FmuBridge(pair.bridge, bridge_parameters(scn), scn.bridge.n_spans,
                           flexibility=jacobian_for(scn) == "flexibility")
        ex = Exchange(vehicle, bridge, profile, scn.run.t0, h,
                      allow_contact_loss=scn.run.allow_contact_loss, support=support)
        try:
            simulate(ex, alg, run_length(scn, bridge), watchers)
        except TtbiError as exc:
            error = exc
            pair.failed = True
    wall = _time.perf_counter() - t_start
    ds = to_dataset(scn, rec, ex, error, wall)
    if safety is not None:
        ds = safety.add_to(ds)
    for key in ("iterations", "rollbacks", "max_sweeps"):
        if hasattr(alg, key):
            ds.attrs[f"coupling_{key}"] = int(getattr(alg, key))
    if hasattr(alg, "jacobian"):   # the model "auto" resolved to ('flexibility' without the
        ds.attrs["coupling_jacobian"] = alg.jacobian   # bridge's outputs falls back, logged)
    ds = assess(scn, health, ds)[0]   # ds.attrs["status"]: ok, suspect: ..., failed: ...
    return Result(ds, error is None, error, wall)
