"""Study (not a test): what separates the IQN-ILS sweeps per macro step from 2 (issue 23,
"fewer sweeps").

Runs one crossing through the FMUs (``master.crossing.run``) with the implicit coupling
configured per case and records, per macro step, the residual max |R[:2]| (m) of every sweep
(a wrapper of the algorithm's sweep: r before the sweep, r̃ after). Prints sweeps per step,
the histogram of sweeps per step, the CPU seconds of the process (user + sys), the vehicle
steps spent on the vehicle's stiffness K (``WheelsetNewton.evaluations``), the ratio
|R_2| / |R_1| of the steps (the contraction of the first update: ~0 for an exact Newton
step), and the peaks (``peaks_table``) against a reference case.

    OPENBLAS_NUM_THREADS=1 nice -n 10 python tests/study_coupling_sweeps.py SCENARIO \
        --case NAME:key=value,key=value ... [--set section.key=value ...] [--trace N] [--csv f]

Case keys: ``jacobian`` (wheel, flexibility), ``refresh`` (steps between the finite-difference
K updates), ``secant`` (0/1: the Broyden update of K), any other FixedPoint attribute as
``name=value`` (``inner``, ``cross``, ``subspace``, ``predictor``, ``reuse``, ``CROSS_FORGET``;
numbers and true/false parsed). The first case is the reference for the peak differences.
The CPU seconds are the process's (user + sys) per crossing; on a shared machine they scatter
by ±20 %: repeat cases alternately (``--case A --case B --case A ...``).

Measured (issue 23; paper_3_1 with irregularity.type=none, deformation.pga_g=0, tol 1e-8 m):
    wheel 3.49 sweeps/step; flexibility before 2.79 (refresh 1: 2.64; Broyden update only:
    2.59); with the vehicle-only refinement and the learned wheelset coupling 2.01.
    python tests/study_coupling_sweeps.py scenarios/paper_3_1.toml \
        --set irregularity.type=none --set deformation.pga_g=0 --warmup \
        --case wheel:jacobian=wheel \
        --case old:jacobian=flexibility,secant=0,inner=0,cross=false \
        --case new:jacobian=flexibility
"""
from __future__ import annotations

import argparse
import csv
import resource
import time
from dataclasses import replace

import numpy as np

import master.crossing as crossing
from master.cosim.setup import algorithm_for
from master.results.dataset import peaks_table
from master.scenario.load import load_scenario


def _value(s):
    for f in (int, float):
        try:
            return f(s)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(s.lower(), s)


def _cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def run_case(scn, settings: dict):
    """One crossing; returns (dataset, per-step residual lists, algorithm, CPU s, wall s)."""
    jac = settings.get("jacobian", scn.run.coupling_jacobian)
    scn = replace(scn, run=replace(scn.run, coupling_jacobian=jac))
    alg = algorithm_for(scn)
    for k, v in settings.items():
        if k == "jacobian":
            continue
        if k == "refresh":
            alg.newton.refresh = v
        elif k == "secant":
            alg.newton.secant_update = bool(v)
        else:
            if not hasattr(alg, k):
                raise SystemExit(f"FixedPoint has no attribute {k!r}")
            setattr(alg, k, v)
    hist: list[list[float]] = []
    sweep = alg.sweep.step
    counter = {"n": -1}

    clock = {"sweeps": 0.0, "vehicle-only": 0.0}

    def traced(ex, n):
        if n != counter["n"]:
            hist.append([])
            counter["n"] = n
        r = ex.rail.copy()
        c = time.process_time()
        sweep(ex, n)
        clock["sweeps"] += time.process_time() - c
        hist[-1].append(float(np.max(np.abs(ex.rail[:2] - r[:2]))))

    forces = alg.newton.forces

    def timed_forces(*a):
        c = time.process_time()
        out = forces(*a)
        clock["vehicle-only"] += time.process_time() - c
        return out

    alg.sweep.step = traced
    alg.newton.forces = timed_forces
    alg.clock = clock
    orig = crossing.algorithm_for
    crossing.algorithm_for = lambda _scn: alg
    c0, w0 = _cpu(), time.perf_counter()
    try:
        res = crossing.run(scn)
    finally:
        crossing.algorithm_for = orig
    return res, hist, alg, _cpu() - c0, time.perf_counter() - w0


def summarise(name, res, hist, alg, cpu, wall, tol, ref=None, trace=0):
    ds = res.dataset
    n = np.array([len(h) for h in hist])
    steps = len(n)
    counts = np.bincount(n)
    line = (f"{name}: ok={res.ok} steps={steps} sweeps/step={n.mean():.3f} "
            f"hist={dict((k, int(c)) for k, c in enumerate(counts) if c)} "
            f"K-evals={getattr(alg.newton, 'evaluations', 0)} CPU={cpu:.1f}s wall={wall:.1f}s "
            f"(in sweeps {alg.clock['sweeps']:.1f} s, vehicle-only steps {alg.clock['vehicle-only']:.1f} s)")
    print(line)
    # contraction of the first update (steps with at least 2 sweeps) and where 3+ happen
    r1 = np.array([h[0] for h in hist if len(h) >= 2])
    r2 = np.array([h[1] for h in hist if len(h) >= 2])
    ok = r1 > 0
    q = r2[ok] / r1[ok]
    print(f"   |R1| median {np.median(r1):.2e} m, |R2| median {np.median(r2):.2e} m, "
          f"|R2|/|R1| median {np.median(q):.2e} p90 {np.percentile(q, 90):.2e}")
    three = [h for h in hist if len(h) >= 3]
    if three:
        a = np.array([h[1] for h in three])
        print(f"   3+ sweeps: {len(three)} steps; their |R2|/tol median {np.median(a) / tol:.2f}, "
              f"p90 {np.percentile(a, 90) / tol:.2f}, <2 tol: {np.mean(a < 2 * tol):.2f}, "
              f"|R1| median {np.median([h[0] for h in three]):.2e}")
    for i in np.linspace(0, steps - 1, trace).astype(int) if trace else ():
        print(f"   step {i}: " + " ".join(f"{v:.2e}" for v in hist[i]))
    cx, flex = getattr(alg, "_cx", None), getattr(alg, "_flex", None)
    if cx is not None and flex is not None:
        live = alg._nb >= 0
        ratio = np.abs(cx[live, 1, 1]) / np.abs(flex[3, live])      # (rail_z, Fz): flex row c_zz
        print(f"   learned neighbour-wheelset compliance (z, Fz) / own c_zz at the end: "
              f"median {np.median(ratio):.2e}, max {ratio.max():.2e}")
    rows = {(r[0], r[1]): r[2] for r in peaks_table(ds)}
    if ref is not None:
        worst = max(((abs(v - ref[k]) / max(abs(ref[k]), 1e-30), k) for k, v in rows.items() if k in ref),
                    default=(0.0, None))
        print(f"   peaks: worst relative difference to the reference {worst[0]:.2e} at {worst[1]}")
    return rows, line, n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--case", action="append", required=True, help="NAME:key=value,...")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--trace", type=int, default=0, help="print the residual history of N steps")
    ap.add_argument("--csv", help="per-step sweeps and residuals of every case")
    ap.add_argument("--warmup", action="store_true",
                    help="run the first case once untimed first (JIT compilation, FMU unpacking)")
    args = ap.parse_args(argv)
    scn = load_scenario(args.scenario, args.set)
    ref, out = None, []
    if args.warmup:
        name, _, kv = args.case[0].partition(":")
        run_case(scn, {k: _value(v) for k, v in (p.split("=", 1) for p in kv.split(",") if p)})
    for spec in args.case:
        name, _, kv = spec.partition(":")
        settings = {k: _value(v) for k, v in (p.split("=", 1) for p in kv.split(",") if p)}
        res, hist, alg, cpu, wall = run_case(scn, settings)
        rows, _, n = summarise(name, res, hist, alg, cpu, wall, scn.run.coupling_tol, ref, args.trace)
        ref = rows if ref is None else ref
        out.append((name, hist))
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["case", "step", "sweeps", "residuals"])
            for name, hist in out:
                for i, h in enumerate(hist):
                    w.writerow([name, i, len(h), " ".join(f"{v:.3e}" for v in h)])


if __name__ == "__main__":
    main()
