"""Benchmark (not a test): profile-based contact geometry tables for 64 wheels per call (issue 5).

Run: python tests/bench_contact_profiles.py [n_calls]. Times ``ProfileGeometry.evaluate`` (the
``(dr, delta, dz)`` protocol of contact_forces), ``evaluate_contact`` (all 17 per-wheel columns,
incl. Hertz constants and Kalker coefficients), the same for EquivalentGeometry for reference, and
``contact_forces`` with each geometry; best of 5 repeats (the machine is shared), random lateral
displacements within ±8 mm (tread, throat and flange). Target of the issue: ≤ 60 µs per call.
Also prints the table build time and the equivalent conicity at 3 mm of the built-in pairs.
Measured 2026-12-15 (load 2.8, a 2-worker study on both cores; CPU time): contact_forces with
the S1002/UIC60 tables 59.3-59.5 µs before and 54.9-55.8 µs after the hot-column subset
(``evaluate_hot``: 9 of the 17 columns gathered), equivalent cone 41-43 µs.
Measured 2026-12-15 on the idle machine (x86_64 Intel Xeon, 2 cores, Python 3.11.7, numpy 2.4.6;
two runs): contact_forces 64 wheels, elastic S1002/UIC60 tables 51.2 / 52.7 µs wall (52 µs
CPU), rigid 51.5 / 52.9 µs, equivalent cone 36.9 / 40.5 µs: the 60 µs target is met.
"""
import math
import os
import sys
import time
import timeit

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from vehicle_fmu.contact import ContactParams, EquivalentGeometry, contact_forces  # noqa: E402
from vehicle_fmu.wheelrail_geometry import ProfileGeometry  # noqa: E402


def best_us(fn, n):
    return min(timeit.repeat(fn, number=n, repeat=5)) / n * 1e6


def best_cpu_us(fn, n, repeats=5):
    """Best CPU (process) time per call: on a shared machine the wall time also counts the
    waits for a core, the CPU time only the cache contention."""
    best = math.inf
    for _ in range(repeats):
        t = time.process_time()
        for _ in range(n):
            fn()
        best = min(best, time.process_time() - t)
    return best / n * 1e6


def main(n_calls=5000):
    rng = np.random.default_rng(1)
    dy = rng.uniform(-8e-3, 8e-3, 64)
    side = np.tile([1.0, -1.0], 32)
    t0 = time.perf_counter()
    g = ProfileGeometry("S1002", "UIC60")
    build = time.perf_counter() - t0
    eq = EquivalentGeometry()
    print(f"table build S1002/UIC60 ±12 mm, 0.05 mm: {build:.2f} s ({len(g.y)} positions)")
    print(f"ProfileGeometry.evaluate, 64 wheels: {best_us(lambda: g.evaluate(dy, side), n_calls):.1f} µs/call")
    print(f"ProfileGeometry.evaluate_contact, 64 wheels: "
          f"{best_us(lambda: g.evaluate_contact(dy, side), n_calls):.1f} µs/call")
    print(f"EquivalentGeometry.evaluate, 64 wheels: {best_us(lambda: eq.evaluate(dy, side), n_calls):.1f} µs/call")
    p = ContactParams.ice3(7e4)
    qv = np.zeros((8, 32))
    qv[0] = dy[::2]
    rail = np.zeros((4, 64))
    rail[1] = 1e-4
    nref = np.full(64, 7e4)
    from vehicle_fmu.ice3 import profile_geometry
    for name, geo in (("profile (rigid)", g), ("profile (elastic, the vehicle's default)",
                                               profile_geometry("S1002", "UIC60")), ("equivalent", eq)):
        call = lambda: contact_forces(qv, rail, 50.0, geo, p, nref, side)  # noqa: E731
        us, cpu = best_us(call, n_calls // 2), best_cpu_us(call, n_calls // 2)
        print(f"contact_forces with the {name} geometry, 64 wheels: {us:.1f} µs/call wall, {cpu:.1f} µs CPU")
    for pair in (("S1002", "UIC60"), ("S1002", "60kg"), ("LM", "60kg"), ("LM", "UIC60")):
        gg = ProfileGeometry(*pair)
        print(f"tan γe(3 mm) {pair[0]}/{pair[1]} 1:40, 1435/1360: {gg.equivalent_conicity(3e-3):.4f} "
              f"(harmonic {gg.equivalent_conicity(3e-3, 'harmonic'):.4f})")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:2]))
