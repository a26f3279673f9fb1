"""Trustworthy runs (issue 18): the output folder claimed by one run, bad --out refused before
any FMU is touched, interrupts that keep the results and free the FMUs, one error funnel, and
a fault injected at random steps that always leaves readable results and no temp folder."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from master import cli
from master.cosim.interrupt import STOP, Interrupted
from master.results.folder import LOCK_NAME, FolderInUse, claim

ROOT = Path(__file__).resolve().parent.parent
SMALL = ('[run]\nname = "small"\ncoupling = "gauss-seidel"\nfree_vibration = {fv}\n'
         '[vehicle]\nvehicle_type = "sprung_mass"\nn_cars = 1\n{params}[bridge]\nn_spans = 1\n')


def _scenario(tmp_path, fv=0.2, fail_at=None) -> Path:
    params = "" if fail_at is None else f"[vehicle.parameters]\ndebug_fail_at = {fail_at}\n"
    p = tmp_path / "small.toml"
    p.write_text(SMALL.format(fv=fv, params=params))
    return p


_HOLD = ("import sys, time; sys.path.insert(0, {root!r})\n"
         "from master.results.folder import claim\n"
         "with claim({out!r}):\n    print('held', flush=True)\n    time.sleep({hold})\n")


def test_a_second_claim_is_refused_with_the_holder_and_released_after(tmp_path):
    out = tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", _HOLD.format(root=str(ROOT), out=str(out), hold=30)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(FolderInUse, match=f"pid {holder.pid} .*--force") as e:
            with claim(out):
                pass
        assert e.value.holder["pid"] == holder.pid
        with claim(out, force=True):          # --force proceeds without the lock
            pass
    finally:
        holder.kill()
        holder.wait()
    with claim(out) as folder:                 # the kernel released the dead holder's lock
        assert json.loads((folder / LOCK_NAME).read_text())["pid"] == os.getpid()


def test_bad_output_folder_is_refused_before_the_run(tmp_path, capsys):
    t0 = time.process_time()
    assert cli.main(["run", str(_scenario(tmp_path)), "--out", "/dev/null/x", "--quiet"]) == cli.EXIT_INPUT
    err = capsys.readouterr().err
    assert "cannot write results to /dev/null/x" in err and "Traceback" not in err, err
    assert time.process_time() - t0 < 5.0, "the crossing ran before the folder was checked"


def test_unexpected_error_is_one_line_and_a_log_file(tmp_path, monkeypatch, capsys, own_tmpdir):
    def boom(args):
        raise RuntimeError("something internal")
    monkeypatch.setattr(cli, "_run", boom)
    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    parser._subparsers._group_actions[0].choices["run"].set_defaults(func=boom)
    assert cli.main(["run", str(_scenario(tmp_path)), "--quiet"]) == cli.EXIT_FAILED
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "RuntimeError: something internal" in err and "Traceback" not in err, err
    log = Path(err.split("the traceback is in ")[1].split(";")[0])
    assert log.is_file() and "Traceback" in log.read_text() and log.is_relative_to(own_tmpdir)
    with pytest.raises(RuntimeError):
        cli.main(["run", str(_scenario(tmp_path)), "--quiet", "--debug"])


def test_stop_request_raises_at_a_step_boundary():
    STOP.clear()
    STOP.check(1.0)
    STOP.request()
    with pytest.raises(Interrupted, match="interrupted at t = 1.5 s"):
        STOP.check(1.5)
    STOP.clear()


def test_exit_status_of_a_run():
    assert cli.run_exit_status("ok") == 0
    assert cli.run_exit_status("suspect: contact lost") == 3
    assert cli.run_exit_status("failed: t = 1 s, wheel 3: NaN") == 1
    assert cli.run_exit_status("failed: interrupted (SIGINT) at t = 1 s") == 130


def _wait_for(predicate, timeout: float, what: str):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.mark.fmu
@pytest.mark.parametrize("signals", [1, 2], ids=["one signal", "two signals"])
def test_sigint_stops_the_run_keeps_results_and_frees_the_fmus(fmus, tmp_path, own_tmpdir, signals):
    """SIGINT during the steps: exit 130, no traceback; with one signal the results so far are
    written with the interrupted status; either way no extracted FMU is left in the temp folder."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "master.cli", "run", str(_scenario(tmp_path, fv=60.0)),
                             "--out", str(out), "--quiet", "--no-plots"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: len(list(own_tmpdir.glob("*/modelDescription.xml"))) == 2, 60, "both FMUs extracted")
        time.sleep(1.5)                        # into the time loop (the static start is well under 1 s)
        for _ in range(signals):
            proc.send_signal(signal.SIGINT)
            time.sleep(0.05)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err, err
    if signals == 1:
        ds = xr.load_dataset(out / "results.nc")
        assert ds.attrs["status"].startswith("failed: interrupted (SIGINT) at t = "), ds.attrs["status"]
        assert ds.attrs["steps_done"] > 0 and ds.sizes["time"] > 1
    assert list(own_tmpdir.glob("*/modelDescription.xml")) == []


@pytest.mark.fmu
def test_fault_at_random_steps_always_leaves_readable_results(fmus, tmp_path, own_tmpdir):
    """An FMU that raises at a random step (5 draws): each run ends with a readable results.nc,
    the failed status naming the FMU call, exit status 1, and no temp folder."""
    rng = np.random.default_rng(18)
    for k, t_fail in enumerate(rng.uniform(0.002, 1.0, 5)):
        out = tmp_path / f"out{k}"
        code = cli.main(["run", str(_scenario(tmp_path, fail_at=round(float(t_fail), 3))), "--out", str(out),
                         "--quiet", "--no-plots"])
        assert code == cli.EXIT_FAILED, (t_fail, code)
        ds = xr.load_dataset(out / "results.nc")
        assert ds.attrs["status"].startswith("failed: ") and "fmi2DoStep" in ds.attrs["status"], ds.attrs
        assert list(own_tmpdir.iterdir()) == [], list(own_tmpdir.iterdir())


def test_workers_are_checked_before_anything_runs(tmp_path, capsys):
    scn = ROOT / "scenarios" / "study_small.toml"
    assert cli.main(["study", str(scn), "--workers", "-3", "--out", str(tmp_path / "o")]) == cli.EXIT_INPUT
    err = capsys.readouterr().err
    assert "workers = -3: expected 0 (serial)" in err and not (tmp_path / "o").exists(), err
