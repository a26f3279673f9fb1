"""Benchmark (not a test): µs per macro step of the 8-car ice3_3d model, h = 1 ms.

Run: python tests/bench_vehicle3d.py [n_steps [repeats]]. Inputs: a harmonic vertical and lateral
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
"""
import os
import sys
import time
import timeit

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from vehicle_fmu.ice3 import Ice3Train3D, profile_geometry  # noqa: E402


def main(n_steps=2000, repeats=5):
    for label, kw in (("equivalent geometry (cone 1:20)", {}),
                      ("profiles S1002/UIC60, Shen-Hedrick-Elkins", dict(geometry=profile_geometry("S1002", "UIC60"))),
                      ("profiles S1002/UIC60 rigid contact, Shen-Hedrick-Elkins",
                       dict(geometry=profile_geometry("S1002", "UIC60", contact="rigid"))),
                      ("profiles LM/60kg, Shen-Hedrick-Elkins", dict(geometry=profile_geometry("LM", "60kg"))),
                      ("profiles S1002/UIC60, Polach", dict(geometry=profile_geometry("S1002", "UIC60"),
                                                            creep_model="polach"))):
        print(f"--- {label}")
        bench(Ice3Train3D(8, speed=200 / 3.6, **kw), n_steps, repeats)


def bench(m, n_steps, repeats):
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
    print(f"ice3_3d, 8 cars, {n_steps} steps x {repeats}: best {min(walls) / n_steps * 1e6:.1f} µs/step "
          f"wall (median {sorted(walls)[len(walls) // 2] / n_steps * 1e6:.1f}), best "
          f"{min(cpus) / n_steps * 1e6:.1f} µs/step CPU; {its / n_steps:.2f} contact "
          f"iterations/step, contact losses {m.contact_loss_count}, load average "
          f"{os.getloadavg()[0]:.2f}")
    # the inner loop alone: contact_forces on the 64 wheels at the last state
    from vehicle_fmu.contact import contact_forces
    args = (np.concatenate((m._ws(m.q), m._ws(m.v))), m._rail(U[-1]), m.speed, m.geometry,
            m._cp, m.N_ref, m.side)
    n_call = 5000
    best = min(timeit.repeat(lambda: contact_forces(*args), number=n_call, repeat=repeats))
    print(f"contact_forces ({m.n_wheels} wheels): best {best / n_call * 1e6:.1f} µs/call")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
