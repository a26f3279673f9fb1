"""Benchmark (not a test): study throughput serial vs 2 local Dask workers, parallel
efficiency and memory per worker, on scenarios/study_small.toml (or the scenario given).

    python tests/bench_study.py [SCENARIO] [--runs K]

Each side is warmed first (KLE field built, FMUs extracted and instantiated), so the
figures are the steady-state rate of reused, reset instances.
"""
from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from master.uq.executor import Execution
from master.excitation.irregularity import random_field  # noqa: E402
from master.uq.mcs import mcs_points  # noqa: E402
from master.paths import ROOT
from master.scenario.load import load_scenario
from master.uq.study import crossing
from master.uq.executor import run_points


def _warm(path, field):
    from master.scenario.load import load_scenario as ls
    from master.uq.study import crossing as c
    c(ls(path), np.zeros(field.dim), field=field)


def _memory():
    import resource as r

    import psutil
    return psutil.Process().memory_info().rss, r.getrusage(r.RUSAGE_SELF).ru_maxrss * 1024


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios" / "study_small.toml"))
    ap.add_argument("--runs", type=int, default=24)
    args = ap.parse_args(argv)
    scn = load_scenario(args.scenario)
    field = random_field(scn)
    dim = field.dim
    pts = mcs_points(dim, args.runs, seed=99)
    tmp = Path(tempfile.mkdtemp(prefix="bench_study_"))

    crossing(scn, np.zeros(dim), field=field)              # warm: FMUs
    t = time.perf_counter()
    run_points(scn, pts, tmp / "serial", fn_kwargs={"field": field}, execution=Execution(workers=0, progress=False))
    t1 = time.perf_counter() - t
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    rate1 = 60 * args.runs / t1

    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=40) as cluster, Client(cluster) as client:
        client.run(_warm, args.scenario, field)
        t = time.perf_counter()
        run_points(scn, pts, tmp / "dask", fn_kwargs={"field": field}, execution=Execution(scheduler=cluster.scheduler_address, progress=False))
        t2 = time.perf_counter() - t
        mem = client.run(_memory)
    rate2 = 60 * args.runs / t2
    a = sorted((tmp / "serial" / "samples").glob("*.npz"))
    b = sorted((tmp / "dask" / "samples").glob("*.npz"))
    same = len(a) == len(b) == args.runs and all(
        all(np.array_equal(x[k], y[k]) for k in x.files if k != "wall")
        for x, y in ((np.load(p), np.load(q)) for p, q in zip(a, b)))
    print(f"scenario {args.scenario}: {args.runs} crossings, dim {dim}")
    print(f"serial (1 process, reused FMUs): {t1:.1f} s, {rate1:.1f} runs/min, {t1 / args.runs:.3f} s/run, "
          f"peak RSS {rss1 / 2**20:.0f} MiB")
    print(f"Dask, 2 workers:                 {t2:.1f} s, {rate2:.1f} runs/min, {t2 / args.runs:.3f} s/run")
    print(f"parallel efficiency 1 -> 2 workers: {rate2 / (2 * rate1):.1%}")
    for addr, (rss, peak) in mem.items():
        print(f"worker {addr}: RSS {rss / 2**20:.0f} MiB, peak {peak / 2**20:.0f} MiB")
    print(f"serial and Dask samples bit-identical: {same}")


if __name__ == "__main__":   # the guard matters: Dask spawns its workers
    main()
