"""Benchmark (not a test): the reduced approach track (``[track] approach_full_length``, issue
23) against the full model of the paper bridge: DOFs, non-zeros of the LDLᵀ factor of the
Newmark effective matrix (h = 1 ms) and their share on the approach rails, CPU ms per bare
solve and per model step (step + rail_response + monitors, 64 wheels), static rail deflection
under a wheel on the far approach.

    OPENBLAS_NUM_THREADS=1 nice -n 10 python tests/bench_slab_approach.py [--d inf 30 0]

Timings: CPU time (user + sys of this process), the variants interleaved over ``--reps``
rounds (the machine is shared), min and median per variant.
"""
from __future__ import annotations

import argparse
import resource

import numpy as np

from bridge_fmu.slab import DOF, SlabParams, SlabTrackBridge


def cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def factor_nnz(m: SlabTrackBridge, h: float) -> tuple[int, int]:
    """(nnz(L), nnz of L's columns that are approach-rail DOFs) of QDLDL's factor of K_eff."""
    import qdldl
    A = (m.K + 4.0 / h**2 * m.M + 2.0 / h * m.C).tocsc()
    A.eliminate_zeros()
    A.sort_indices()
    L, _, perm = qdldl.Solver(A).factors()
    mesh = m.mesh
    g = np.arange(mesh.n_grid + 1)
    appr = np.zeros(m.n_dof + 1, dtype=bool)
    for r in range(2):
        for c in range(6):
            appr[m.dof(mesh.rail[r, (g < mesh.g_b0) | (g > mesh.g_b1)], c)] = True
    cols = np.diff(L.tocsc().indptr)
    return int(L.nnz), int(cols[appr[np.asarray(perm)]].sum())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--d", type=float, nargs="+", default=[np.inf, 30.0, 10.0, 0.0],
                    help="approach_full_length values (m); inf = the full model")
    ap.add_argument("--h", type=float, default=1e-3)
    ap.add_argument("--reps", type=int, default=15)
    a = ap.parse_args(argv)
    h, nw = a.h, 64
    models = {d: SlabTrackBridge(SlabParams().replace(approach_full_length=d), nw)
              for d in a.d}
    rng = np.random.default_rng(0)
    for m in models.values():
        m.prepare(h)
    rhs = {d: rng.normal(size=m.n_dof) for d, m in models.items()}
    solve_ms = {d: [] for d in models}
    step_ms = {d: [] for d in models}
    F, Z = np.full(nw, -8.0e4), np.zeros(nw)
    for rep in range(a.reps):
        for d, m in models.items():
            s, b = m._integrator._solve, rhs[d]
            c0 = cpu()
            for _ in range(300):
                s(b)
            solve_ms[d].append((cpu() - c0) / 300 * 1e3)
            x = m.x0 + 150.0 - 2.0 * np.arange(nw) + 0.01 * rep
            c0 = cpu()
            for i in range(200):
                xx = x + 0.05 * i
                m.step(h, xx, Z, F)
                m.rail_response(xx)
                m.monitors()
            step_ms[d].append((cpu() - c0) / 200 * 1e3)
    print(f"{'d (m)':>6} {'DOFs':>6} {'nnz(L)':>7} {'appr.':>6} "
          f"{'solve ms min/med':>17} {'step ms min/med':>16} {'static rz (mm)':>15}")
    for d, m in models.items():
        nl, na = factor_nnz(m, h)
        x = np.full(nw, m.x0 + 100.1)                 # a wheel on the far entry approach
        Fz = np.zeros(nw)
        Fz[:2] = -1.0e5
        u = m.static_displacement(m.load_vector(x, Z, Fz))
        m.reset()
        m._integrator.set_state((u, 0 * u, 0 * u))
        rz = m.rail_response(x)[1][0]
        print(f"{d:6.1f} {m.n_dof:6d} {nl:7d} {na:6d} "
              f"{min(solve_ms[d]):8.3f}/{np.median(solve_ms[d]):.3f} "
              f"{min(step_ms[d]):7.3f}/{np.median(step_ms[d]):.3f} {1e3 * rz:15.6f}")
    m = next(iter(models.values()))
    print(f"(nnz(L) 'appr.': of the approach-rail columns; rail DOFs per node {DOF})")


if __name__ == "__main__":
    main()
