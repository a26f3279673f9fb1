"""The monolithic reference: the same models coupled in process, without FMI, and
iterated to convergence at every macro step (fixed point with state rollback).

It measures the coupling error of the explicit schemes: a Gauss–Seidel or Jacobi run
through the FMUs minus ``reference_run`` of the same scenario and macro step is the
error of the exchange alone (the discretisation inside the models is the same). It
imports the model packages, so it covers our built-in models only.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from bridge_fmu.girder import GirderBridge
from bridge_fmu.slab import SlabTrackBridge
from master.cosim.algorithms import FixedPoint, make_algorithm
from master.cosim.exchange import Exchange
from master.cosim.loop import simulate
from master.cosim.observers import Recorder
from master.cosim.setup import run_length
from master.excitation.composite import make_profile
from master.fmi.slaves import ModelBridge, ModelVehicle
from master.results.dataset import to_dataset
from master.scenario.resolve import girder_params, read_config, slab_params
from master.scenario.spec import Scenario
from vehicle_fmu.factory import build_vehicle
from vehicle_fmu.ice3 import resolve_profile_paths


def models_for(scn: Scenario):
    """In-process vehicle and bridge models of a scenario (built-in types only), with the
    parameters the FMUs would resolve (``master.scenario.resolve``)."""
    v, b = scn.vehicle, scn.bridge
    if v.fmu or b.fmu:
        raise ValueError("the monolithic reference covers the built-in models only (no external FMUs)")
    cfg = resolve_profile_paths(read_config(v.config), Path(v.config).parent) if v.config else {}
    veh = build_vehicle(v.vehicle_type, v.n_cars, v.speed, scn.x_front, cfg, train=v.train)
    if b.track == "slab":
        br = SlabTrackBridge(slab_params(scn), veh.n_wheels)
    else:
        br = GirderBridge(girder_params(scn), veh.n_wheels)
    return ModelVehicle(veh), ModelBridge(br, b.n_spans)


def reference_run(scn: Scenario, algorithm: str | None = "fixed-point", tol: float = 1e-13):
    """Run the scenario in process; ``algorithm`` "fixed-point" (the monolithic
    reference, default) or any explicit scheme name. Returns an xarray Dataset like
    ``master.crossing.run``."""
    vehicle, bridge = models_for(scn)
    ex = Exchange(vehicle, bridge, make_profile(scn), scn.run.t0, scn.run.macro_step,
                  allow_contact_loss=scn.run.allow_contact_loss)
    alg = FixedPoint(tol=tol) if algorithm == "fixed-point" else make_algorithm(algorithm)
    rec = Recorder(int(round(scn.run.output_interval / scn.run.macro_step)))
    # the run length of ``ttbi run``: shortened so the front wheel stays on the modelled track
    simulate(ex, alg, run_length(scn, bridge), [rec])
    ds = to_dataset(replace(scn, run=replace(scn.run, coupling=algorithm)), rec, ex, None, 0.0)
    if isinstance(alg, FixedPoint):
        ds.attrs["coupling_iterations"] = alg.iterations
        ds.attrs["coupling_rollbacks"] = alg.rollbacks
    return ds
