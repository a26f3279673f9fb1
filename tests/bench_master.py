"""Benchmark (not a test): the master's own cost per macro step, with slaves that do
nothing (64 wheels, 8 cars, 5 spans), for a zero and for a random irregularity.

    python tests/bench_master.py
"""
import time

import numpy as np

from master.cosim.exchange import Exchange
from master.cosim.algorithms import GaussSeidel
from master.cosim.loop import simulate
from master.cosim.observers import Recorder
from master.excitation.profiles import GridProfile


class NullVehicle:
    def __init__(self, nw=64, nc=8):
        self.n_wheels, self.n_cars, self.speed = nw, nc, 55.0
        self.x0 = -np.repeat(np.arange(nw // 2) * 6.0, 2)
        self._w = np.zeros((5, nw))
        self._w[3] = 7e4
        self._c = np.zeros((2, nc))
        self.n = 0

    def init_begin(self, t0): pass
    def set_inputs(self, u): pass
    def init_end(self): pass

    def get_outputs(self):
        self._w[0] = self.x0 + self.speed * self.n * 1e-3
        return self._w, self._c

    def do_step(self, t, h):
        self.n += 1


class NullBridge:
    def __init__(self, nw=64, ns=5):
        self.n_spans = ns
        self._r, self._s = np.zeros((4, nw)), np.zeros((4, ns))

    def init_begin(self, t0, nw): pass
    def set_inputs(self, x, Fy, Fz): pass
    def init_end(self): pass
    def get_outputs(self): return self._r, self._s
    def do_step(self, t, h): pass


def bench(profile, n=20000):
    ex = Exchange(NullVehicle(), NullBridge(), profile, 0.0, 1e-3)
    t0 = time.perf_counter()
    simulate(ex, GaussSeidel(), n, [Recorder(every=2)])
    return (time.perf_counter() - t0) / n * 1e6


if __name__ == "__main__":
    rng = np.random.default_rng(1)
    x = np.arange(-500, 700, 0.2)
    p = GridProfile(-500.0, 0.2, *(1e-3 * rng.standard_normal((4, x.size))))
    out = np.empty((4, 64))
    xw = -np.repeat(np.arange(32) * 6.0, 2) + 100.0
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(20000):
            p.evaluate(xw, 55.0, out=out)
        best = min(best, (time.perf_counter() - t0) / 20000 * 1e6)
    print(f"GridProfile.evaluate, 64 wheels:  {best:6.1f} µs/call (best of 5)")
    from master.excitation.profiles import WheelIrregularity
    wi = WheelIrregularity(p, xw, 55.0, 1e-3)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for n in range(20000):
            out[:] = wi.at(n)
        best = min(best, (time.perf_counter() - t0) / 20000 * 1e6)
    print(f"irregularity at 64 wheels per macro step (as the master reads it): {best:6.2f} µs "
          f"(best of 5; target <= 10)")
    print(f"master only, zero irregularity:   {bench(GridProfile.zero()):6.1f} µs/step")
    print(f"master only, random irregularity: {bench(p):6.1f} µs/step")
