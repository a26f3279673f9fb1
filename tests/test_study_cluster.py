"""A study through an external Dask scheduler whose workers run in working and temp folders
of their own (issue 23): the FMUs travel to them as bytes (``master.fmi.shipping``), the
results come back to the client, which alone writes the study folder."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from master.fmi.pool import fmu_paths
from master.fmi.shipping import FmuPack, pack
from master.scenario.load import load_scenario
from master.uq.executor import SERIAL, Execution
from master.uq.study import run_study

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "scenarios" / "study_small.toml"


@pytest.mark.fmu
def test_pack_writes_each_fmu_once_per_worker_folder(tmp_path, monkeypatch, fmus):
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    scn = load_scenario(SMALL)
    p = pack(scn)
    local = p.scenario(scn)
    v, b = Path(local.vehicle.fmu), Path(local.bridge.fmu)
    assert v.parent == b.parent == tmp_path / "ttbi-shipped-fmus"
    assert v.read_bytes() == fmu_paths(scn)[0].read_bytes() and b.read_bytes() == fmu_paths(scn)[1].read_bytes()
    mtime = v.stat().st_mtime_ns
    assert p.scenario(scn) == local and v.stat().st_mtime_ns == mtime     # written once
    assert FmuPack(b"x", b"y").scenario(scn).vehicle.fmu != local.vehicle.fmu


def _start(cmd, cwd: Path, env_tmp: Path):
    env_tmp.mkdir(parents=True, exist_ok=True)
    import os
    env = dict(os.environ, TMPDIR=str(env_tmp))
    return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.fmu
@pytest.mark.slow     # 20 s: a scheduler and two worker processes; run with -m slow
def test_study_on_an_external_scheduler_with_separate_worker_folders(tmp_path, fmus):
    """Two MCS samples of study_small through `dask scheduler` + `dask worker` processes
    started in folders of their own: equal to the serial study bit for bit."""
    sched_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    worker = [sys.executable, "-m", "distributed.cli.dask_worker"]
    procs = [_start(dask + ["--scheduler-file", str(sched_file), "--port", "0", "--dashboard-address", ":0"],
                    tmp_path, tmp_path / "s_tmp")]
    try:
        t_end = time.monotonic() + 60
        while not sched_file.is_file() and time.monotonic() < t_end:
            time.sleep(0.2)
        for k in range(2):
            wdir = tmp_path / f"worker{k}"
            wdir.mkdir()
            procs.append(_start(worker + ["--scheduler-file", str(sched_file), "--nthreads", "1",
                                          "--nworkers", "1", "--no-dashboard", "--local-directory", str(wdir)],
                                wdir, wdir / "tmp"))
        import json

        from distributed import Client
        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout=60) as client:     # both workers in before the study starts
            client.wait_for_workers(2, timeout=120)
        scn = load_scenario(SMALL)
        far = run_study(scn, "mcs", samples=2, out_dir=tmp_path / "cluster", plots=False,
                        execution=Execution(scheduler=address, progress=False)).dataset
        near = run_study(scn, "mcs", samples=2, out_dir=tmp_path / "serial", plots=False,
                         execution=SERIAL).dataset
        assert far.attrs["n_finished"] == 2 and far.attrs["last_session_workers"] == 2
        assert np.array_equal(far["mean_mid_z"].values, near["mean_mid_z"].values)
        shipped = list(tmp_path.glob("worker*/tmp/ttbi-shipped-fmus/*.fmu"))
        assert len(shipped) >= 2, shipped                  # each worker used its own copies
        assert not (tmp_path / "worker0" / "cluster").exists()  # results written by the client only
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
