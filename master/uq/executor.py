"""Running a study's points: serial in this process or on a Dask cluster (local or an
existing scheduler), each finished point stored as it completes, a failed point retried and
then recorded while the study goes on."""
from __future__ import annotations

import json
import logging
import os
import time as _time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

from master.cosim.interrupt import STOP, Interrupted
from master.errors import TtbiError
from master.fmi.pool import POOL
from master.scenario.spec import Scenario
from master.uq.store import atomic_write, fail_path, finished, sample_path

log = logging.getLogger(__name__)


def _attempt(fn, scn, i: int, xi, **kwargs):
    """Run one point; an Exception becomes a returned error (the study goes on), except a
    requested stop, which is not the point's failure: it ends the study (``Interrupted``)."""
    try:
        return i, fn(scn, xi, **kwargs), None
    except Exception as exc:  # noqa: BLE001 - every failure of a sample is recorded
        if isinstance(exc, Interrupted) or isinstance(exc.__cause__, Interrupted):
            raise Interrupted(what="interrupted") from None
        return i, None, f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"


@dataclass(frozen=True)
class Execution:
    """How a study's points are run (one options object for studies and sweeps).

    workers : 0 = serial in this process; None = a Dask LocalCluster with one worker per
        core; k >= 1 = k local Dask workers.
    scheduler : the address of an existing Dask scheduler (overrides ``workers``).
    retries : further attempts of a failed point before it is recorded as failed.
    retry_failed : run the points recorded as failed again (e.g. after a fix).
    progress : show a progress bar.
    """
    workers: int | None = None
    scheduler: str | None = None
    retries: int = 1
    retry_failed: bool = False
    progress: bool = True

    @property
    def in_process(self) -> bool:
        """Serial in this process (no Dask): nothing needs to travel to other processes."""
        return self.scheduler is None and self.workers == 0

    def __post_init__(self):
        if self.workers is not None and (isinstance(self.workers, bool) or not isinstance(self.workers, int)
                                         or self.workers < 0):
            raise TtbiError(f"workers = {self.workers!r}: expected 0 (serial), a number of local Dask "
                            f"workers >= 1, or none (one per core)")
        if not isinstance(self.retries, int) or self.retries < 0:
            raise TtbiError(f"retries = {self.retries!r}: expected a whole number >= 0")


SERIAL = Execution(workers=0, progress=False)   # in this process, quietly (tests, small studies)


class _Settler:
    """Stores each finished point as it completes; retries a failed one, then records it."""

    def __init__(self, folder: Path, points: np.ndarray, todo: list, retries: int, bar):
        self.folder, self.points, self.retries, self.bar = folder, points, retries, bar
        self.attempts = {i: 0 for i in todo}
        self.failed, self.computed = [], 0

    def __call__(self, i: int, sample, err: str | None, resubmit) -> None:
        self.attempts[i] += 1
        if err is None:
            sample.to_npz(sample_path(self.folder, i))
            self.computed += 1
            self.bar.update(1)
        elif self.attempts[i] <= self.retries:
            log.warning(f"sample {i} failed (attempt {self.attempts[i]}), retrying: {err.splitlines()[0]}")
            resubmit(i)
        else:
            record = {"index": i, "xi": self.points[i].tolist(), "attempts": self.attempts[i], "error": err}
            atomic_write(fail_path(self.folder, i), lambda f: f.write(json.dumps(record, indent=1).encode()))
            self.failed.append(i)
            self.bar.update(1)
            log.warning(f"sample {i} failed {self.attempts[i]} times; recorded, the study goes on")


def _todo(folder: Path, n: int, retry_failed: bool) -> list[int]:
    """The points of ``folder/samples`` still to run (clears cut-short writes first)."""
    (folder / "samples").mkdir(parents=True, exist_ok=True)
    for stale in (folder / "samples").glob(".*.tmp-*"):   # a write cut short by a kill
        stale.unlink(missing_ok=True)
    if retry_failed:
        for i in finished(folder, n)[1]:
            fail_path(folder, i).unlink()
    ok, bad = finished(folder, n)
    return [i for i in range(n) if i not in ok and i not in bad]


def _run_serial(fn, scn, points, todo, fn_kwargs, settle) -> int:
    queue = list(todo)
    try:
        while queue:
            i = queue.pop(0)
            _, s, e = _attempt(fn, scn, i, points[i], **fn_kwargs)
            settle(i, s, e, lambda j: queue.insert(0, j))
            STOP.check()
    finally:
        POOL.close()
    return 0


# glibc malloc settings of our local Dask workers (issue 23). Dask starts its workers with
# MALLOC_TRIM_THRESHOLD_=65536 (to hand memory back to the OS); setting that option also
# freezes glibc's mmap threshold at 128 KiB, so every temporary of 128 KiB or more (the
# bridge's state copies are 361 KB) becomes a fresh mmap whose pages fault in again: a
# 3-crossing study of paper_3_1 on one worker took 3.8 M page faults and 14.5 s of system
# time. With these values: 0.15 M and 4.0 s, 119.5 → 107.2 user s, wall 128 → 106 s
# (2026-12-25, docs/performance.md). A worker still returns memory above 128 MiB.
WORKER_MALLOC = {"MALLOC_TRIM_THRESHOLD_": 128 * 2**20, "MALLOC_MMAP_THRESHOLD_": 32 * 2**20}


# Dask's statistical profiler samples each worker's task thread every 10 ms (for the
# dashboard); on a crossing of paper_3_1 that cost 14 %: a 6-crossing study on one worker
# 184.6 → 159.1 s wall, 27.4 → 23 s per crossing (2026-12-25).
WORKER_CONFIG = {"distributed.worker.profile.enabled": False}


def _local_cluster(n_workers: int):
    """A LocalCluster of single-threaded worker processes with ``WORKER_MALLOC`` and
    ``WORKER_CONFIG``."""
    import dask
    from distributed import LocalCluster
    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_MALLOC}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ, **WORKER_CONFIG}):
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            dashboard_address=":0", silence_logs=40)


def _run_dask(fn, scn, points, todo, fn_kwargs, settle, execution: Execution, desc: str) -> int:
    """Every point of ``todo`` on a Dask cluster; returns the number of workers."""
    from distributed import Client, as_completed   # heavy: only for Dask runs
    cluster = None
    if execution.scheduler is None:
        cluster = _local_cluster(execution.workers or os.cpu_count() or 1)
    client = Client(execution.scheduler or cluster)
    try:
        n_workers = len(client.scheduler_info().get("workers", {}))
        scn_f = client.scatter(scn, broadcast=True)
        kw_f = {k: client.scatter(v, broadcast=True) for k, v in fn_kwargs.items()}
        tag = f"{desc}-{os.getpid()}-{_time.time_ns()}"
        index = {}

        def submit(i):
            fut = client.submit(_attempt, fn, scn_f, i, points[i], pure=False,
                                key=f"{tag}-{i}-{settle.attempts[i]}", **kw_f)
            index[fut.key] = i
            return fut
        ac = as_completed([submit(i) for i in todo])
        for fut in ac:
            STOP.check()                 # a requested stop: the stored points stay, the rest is cancelled
            try:
                i, s, e = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. the worker died (KilledWorker)
                STOP.check()             # workers killed by the same Ctrl-C are not failed points
                if isinstance(exc, Interrupted):
                    raise
                i, s, e = index[fut.key], None, f"{type(exc).__name__}: {exc}"
            fut.release()
            settle(i, s, e, lambda j: ac.add(submit(j)))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return n_workers


def run_points(scn: Scenario, points: np.ndarray, folder: Path, *, fn: Callable,
               fn_kwargs: dict | None = None, desc: str = "study",
               execution: Execution = Execution()) -> dict:
    """Run ``fn(scn, points[i])`` for every i not yet stored in ``folder/samples``, storing
    each result as it completes (``execution`` says where and how). ``fn_kwargs``: further
    keyword arguments of ``fn`` (sent once to every worker). Returns {"computed", "failed",
    "wall_s", "workers"}."""
    fn_kwargs = dict(fn_kwargs or {})
    n = len(points)
    todo = _todo(folder, n, execution.retry_failed)
    bar = tqdm(total=n, initial=n - len(todo), desc=desc, unit="run", disable=not execution.progress,
               dynamic_ncols=True, smoothing=0.1)
    settle = _Settler(folder, points, todo, execution.retries, bar)
    t0 = _time.perf_counter()
    n_workers = 0
    try:
        if todo and execution.in_process:
            _run_serial(fn, scn, points, todo, fn_kwargs, settle)
        elif todo:
            n_workers = _run_dask(fn, scn, points, todo, fn_kwargs, settle, execution, desc)
    finally:
        bar.close()
    return {"computed": settle.computed, "failed": settle.failed, "wall_s": _time.perf_counter() - t0,
            "workers": n_workers}
