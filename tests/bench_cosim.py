"""Benchmark (not a test): µs per macro step of a co-simulated crossing, split into
FMI exchange (get/set of all coupling values, both FMUs), vehicle doStep, bridge
doStep and the master (transfers, irregularity, checks, observers).

    python tests/bench_cosim.py [SCENARIO] [--steps N]

Defaults to scenarios/quickstart.toml (8-car ICE-3, 64 active wheels). The static
initialisation (the vehicle's static Newton iterations run inside the FMI get/set calls)
is timed apart and left out of the per-step figures, which would otherwise overstate the
exchange cost of short runs.
"""
from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

from master.fmi.contract import check_bridge, check_vehicle
from master.cosim.exchange import Exchange
from master.cosim.algorithms import make_algorithm
from master.cosim.loop import simulate
from master.fmi.instance import FmuInstance
from master.cosim.observers import Recorder
from master.scenario.resolve import bridge_parameters, vehicle_parameters
from master.fmi.pool import fmu_paths
from master.excitation.composite import make_profile
from master.paths import ROOT
from master.scenario.load import load_scenario
from master.fmi.slaves import FmuBridge, FmuVehicle


class Timed:
    """Proxy adding the wall time of each slave call to a bucket."""

    def __init__(self, slave, buckets, prefix):
        self._s, self._b, self._p = slave, buckets, prefix

    def __getattr__(self, name):
        attr = getattr(self._s, name)
        if name not in ("set_inputs", "get_outputs", "do_step"):
            return attr
        key = "exchange" if name != "do_step" else self._p
        b = self._b

        def timed(*a, **k):
            t0 = time.perf_counter()
            r = attr(*a, **k)
            b[key] += time.perf_counter() - t0
            return r
        return timed


class StepClock:
    """Observer zeroing the buckets once the coupled system is initialised (``start`` runs
    right after ``Exchange.initialize``), so the per-step figures hold the macro steps only."""

    def __init__(self, buckets):
        self.buckets, self.init = buckets, None

    def start(self, ex):
        self.init = time.perf_counter()
        for k in self.buckets:
            self.buckets[k] = 0.0

    def observe(self, ex, n):
        pass

    def finish(self, ex, n):
        pass


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "quickstart.toml"))
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--coupling", default="gauss-seidel",
                    help="scheme (default gauss-seidel: one exchange per macro step)")
    args = ap.parse_args()
    scn = load_scenario(args.scenario)
    vpath, bpath = fmu_paths(scn)
    with FmuInstance(check_vehicle(vpath)) as vf, FmuInstance(check_bridge(bpath)) as bf:
        buckets = dict(exchange=0.0, vehicle=0.0, bridge=0.0)
        v = Timed(FmuVehicle(vf, vehicle_parameters(scn)), buckets, "vehicle")
        b = Timed(FmuBridge(bf, bridge_parameters(scn), scn.bridge.n_spans), buckets, "bridge")
        ex = Exchange(v, b, make_profile(scn), 0.0, scn.run.macro_step)
        rec = Recorder(int(round(scn.run.output_interval / scn.run.macro_step)))
        clock = StepClock(buckets)
        t0 = time.perf_counter()
        simulate(ex, make_algorithm(args.coupling), args.steps, [clock, rec])
        t1 = time.perf_counter()
        init, total = clock.init - t0, t1 - clock.init
    n = args.steps
    master = total - sum(buckets.values())
    print(f"machine: {platform.machine()} {platform.processor() or ''}, Python {platform.python_version()}, "
          f"numpy {np.__version__}")
    print(f"scenario: {Path(args.scenario).name}, {ex.nw} active wheels, {n} macro steps, "
          f"coupling {args.coupling}")
    print(f"static initialisation {init:.2f} s (not in the figures below)")
    print(f"{'part':<18}{'µs/step':>10}")
    for k in ("exchange", "vehicle", "bridge"):
        print(f"{('FMI ' if k == 'exchange' else '') + k:<18}{1e6 * buckets[k] / n:>10.1f}")
    print(f"{'master':<18}{1e6 * master / n:>10.1f}")
    print(f"{'master + exchange':<18}{1e6 * (master + buckets['exchange']) / n:>10.1f}   (target <= 60)")
    print(f"{'total':<18}{1e6 * total / n:>10.1f}")


if __name__ == "__main__":
    main()
