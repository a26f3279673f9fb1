"""Benchmark (not a test): µs per macro step of the 8-car ice3_3d model, h = 1 ms.

Run: python tests/bench_vehicle3d.py [n_steps [repeats]] [--no-numpy] [--compile]. Each case
runs with the step the model picks (the numba kernels of vehicle_fmu/ice3/kernels.py where they
apply) and with the numpy step (TTBI_NUMBA=0); --compile times a fresh process up to its first
step with an empty and with a filled kernel cache. Inputs: a harmonic vertical and lateral
irregularity of 1 mm at every wheel (so the contact iterations do real work), 200 km/h, default
cars (Table 4 + yaw dampers). Also times ``contact_forces`` alone. Measured (2-core shared
machine, numpy 2.4, load 1.1-1.5): 106 µs/step before the contact/step rework, 101-103 µs after;
contact_forces alone 57 -> 42.5 µs/call, but inside the step 43-46 µs before and after (timed
by a wrapper); the pure-Table-4 model of before the yaw dampers ran 97 µs on the same machine
(the 204 µs of the issue were measured on an earlier machine).
Profile-based contact (issue 5; the same inputs; load 2.6-2.9, a study running on both cores),
best of 3 x 1000 steps: cone 103 µs/step (1.05 iterations); S1002/UIC60 SHE 225 µs (2.13
iterations; 450 µs / 5.1 iterations before the extrapolated first guess and Anderson mixing);
LM/60kg SHE 142 µs (1.05); S1002/UIC60 Polach 608 µs (4.1). contact_forces alone with the
profile tables: 57 µs/call (64 wheels, tests/bench_contact_profiles.py inputs).
Elastic contact (default since 2026-12-15; load 2.9-3.2, the 1000-sample MCS on both cores, so
compare CPU times and iterations, not wall): S1002/UIC60 SHE 210-250 µs CPU/step, 1.36
iterations (rigid: 247 µs, 2.08); LM/60kg 157 µs, 1.15 (rigid 139 µs, 1.05); before B was
integrated by parts the elastic tables' curvature noise cost 1.98-2.00 iterations.
Compiled step (issue 23, 2026-12-16, AMD EPYC 2 cores, load 2.0; CPU µs/step, best of 5 x 2000,
numba 0.68.1 against TTBI_NUMBA=0, the same iterations and numbers): cone 63.4 (numpy 237.6),
S1002/UIC60 79.0 (279.5), S1002/UIC60 rigid 93.7 (331.7), LM/60kg 71.0 (253.8), Polach numpy
either way 362-367. --compile: a fresh process's prepare + first step 14.8 s CPU (cone) /
12.3 s (LM/60kg tables) with an empty kernel cache, 0.43-0.49 s with it filled.
2026-12-25, 2-core AMD EPYC with AVX-512, load 5 (`1000 3`), CPU µs/step numba (numpy):
cone 57.5 (223.9), S1002/UIC60 rigid 112.5 (287.5), LM/60kg 47.0 (152.4), Polach numpy 250-330;
the same iterations, numbers equal to round-off (numpy's AVX-512 cbrt, kernels.py).
"""
import os
import subprocess
import sys
import tempfile
import time
import timeit

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from vehicle_fmu import jit  # noqa: E402
from vehicle_fmu.ice3 import Ice3Train3D, profile_geometry  # noqa: E402

CASES = (("equivalent geometry (cone 1:20)", lambda: {}),
         ("profiles S1002/UIC60, Shen-Hedrick-Elkins", lambda: dict(geometry=profile_geometry("S1002", "UIC60"))),
         ("profiles S1002/UIC60 rigid contact, Shen-Hedrick-Elkins",
          lambda: dict(geometry=profile_geometry("S1002", "UIC60", contact="rigid"))),
         ("profiles LM/60kg, Shen-Hedrick-Elkins", lambda: dict(geometry=profile_geometry("LM", "60kg"))),
         ("profiles S1002/UIC60, Polach", lambda: dict(geometry=profile_geometry("S1002", "UIC60"),
                                                       creep_model="polach")))


def main(n_steps=2000, repeats=5, numpy_too=True):
    """Each case with the step the model picks (numba kernels where they apply) and, if
    ``numpy_too``, with the numpy step (TTBI_NUMBA=0) for comparison."""
    for label, kw in CASES:
        print(f"--- {label}")
        modes = ("1", "0") if numpy_too else ("1",)
        for mode in modes:
            old = os.environ.get(jit.DISABLE_ENV)
            os.environ[jit.DISABLE_ENV] = mode
            try:
                bench(Ice3Train3D(8, speed=200 / 3.6, **kw()), n_steps, repeats, contact=mode == "0")
            finally:
                os.environ.pop(jit.DISABLE_ENV) if old is None else os.environ.update({jit.DISABLE_ENV: old})


def bench(m, n_steps, repeats, contact=True):
    h = 1e-3
    m.prepare(h)
    k = 2 * np.pi / 20.0  # 20 m wavelength
    U = np.zeros((n_steps, 8, m.n_wheels))
    for n in range(n_steps):
        x = m.wheel_x((n + 1) * h)
        U[n, 5] = 1e-3 * np.sin(k * x)
        U[n, 7] = 1e-3 * k * m.speed * np.cos(k * x)
        U[n, 4] = 1e-3 * np.sin(0.5 * k * x)
        U[n, 6] = 0.5e-3 * k * m.speed * np.cos(0.5 * k * x)
    u0 = U[0].copy()  # static start on the rail at t = 0 (no start-up transient)
    x = m.wheel_x(0.0)
    u0[5], u0[7] = 1e-3 * np.sin(k * x), 1e-3 * k * m.speed * np.cos(k * x)
    u0[4], u0[6] = 1e-3 * np.sin(0.5 * k * x), 0.5e-3 * k * m.speed * np.cos(0.5 * k * x)
    m.initialize(0.0, u0)
    state = m.get_state()
    walls, cpus = [], []
    for _ in range(repeats):  # best of several runs: the machine is shared
        m.set_state(state)
        its = 0
        t0, c0 = time.perf_counter(), time.process_time()
        for n in range(n_steps):
            m.step(n * h, h, U[n])
            its += m.iterations
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    print(f"ice3_3d, 8 cars, {n_steps} steps x {repeats}, step {m.kernel}: best "
          f"{min(walls) / n_steps * 1e6:.1f} µs/step wall (median "
          f"{sorted(walls)[len(walls) // 2] / n_steps * 1e6:.1f}), best "
          f"{min(cpus) / n_steps * 1e6:.1f} µs/step CPU; {its / n_steps:.2f} contact "
          f"iterations/step, contact losses {m.contact_loss_count}, load average "
          f"{os.getloadavg()[0]:.2f}")
    if not contact:
        return
    # the inner loop alone (numpy): contact_forces on the 64 wheels at the last state
    from vehicle_fmu.contact import contact_forces
    args = (np.concatenate((m._ws(m.q), m._ws(m.v))), m._rail(U[-1]), m.speed, m.geometry,
            m._cp, m.N_ref, m.side)
    n_call = 5000
    best = min(timeit.repeat(lambda: contact_forces(*args), number=n_call, repeat=repeats,
                             timer=time.process_time))
    print(f"contact_forces ({m.n_wheels} wheels, numpy): best {best / n_call * 1e6:.1f} µs/call CPU")


_FIRST_STEP = """
import os, time
os.environ["OPENBLAS_NUM_THREADS"] = "1"
c0 = time.process_time()
import numpy as np
from vehicle_fmu.ice3 import Ice3Train3D, profile_geometry
c1 = time.process_time()
m = Ice3Train3D(8, speed=200 / 3.6, **({GEOMETRY}))
c2 = time.process_time()
m.prepare(1e-3)
m.step(0.0, 1e-3, np.zeros((8, m.n_wheels)))
c3 = time.process_time()
print(f"{{c1 - c0:.2f}} {{c2 - c1:.2f}} {{c3 - c2:.2f}} {{m.kernel}}")
"""


def compile_cost(repeats=3):
    """CPU s of a fresh process up to its first step, with an empty kernel cache (numba
    compiles), with the cache filled by the run before (a later crossing or a new FMU
    extraction) and without numba; once per geometry kind (cone, LM/60kg tables)."""
    for label, geo in (("cone", "{}"), ("LM/60kg", 'dict(geometry=profile_geometry("LM", "60kg"))')):
        code = _FIRST_STEP.format(GEOMETRY=geo)
        with tempfile.TemporaryDirectory(prefix="ttbi-numba-") as cache:
            for kind in ["cold"] + ["warm"] * repeats + ["numpy"] * repeats:
                env = {**os.environ, jit.CACHE_ENV: cache, jit.DISABLE_ENV: "0" if kind == "numpy" else "1"}
                env.pop("NUMBA_CACHE_DIR", None)
                r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
                if r.returncode:
                    raise RuntimeError(r.stderr)
                imp, build, first, path = r.stdout.split(maxsplit=3)
                print(f"{label:8s} {kind:5s}: import {imp} s, build {build} s, prepare + first step "
                      f"{first} s CPU ({path.strip()}); load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    flags = {a for a in sys.argv[1:] if a.startswith("--")}
    nums = [int(a) for a in sys.argv[1:] if not a.startswith("--")]
    if "--compile" in flags:
        compile_cost()
    else:
        main(*nums[:2], numpy_too="--no-numpy" not in flags)
