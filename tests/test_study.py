"""The study runner: NPEM/MCS over a crossing function, retries, checkpoint/resume
(killed twice), Dask against serial, and a tiny end-to-end study through the FMUs."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from master.uq.executor import SERIAL, Execution
from master.uq.npem import univariate_design, moments
from master.paths import ROOT
from master.scenario.load import load_scenario
from master.uq.store import Sample
from master.uq.study import run_study

SMALL = ROOT / "scenarios" / "study_small.toml"
T = np.linspace(0.0, 1.0, 21)
DIM = 4


def analytic(scn, xi):
    """A cheap stand-in for a crossing: histories (21, 2) and peaks of a smooth,
    nonlinear function of ξ."""
    xi = np.asarray(xi, dtype=float)
    a = 1.0 + 0.3 * xi[0] + 0.1 * xi[1] ** 2 + 0.05 * xi[2] * xi[3]
    hist = np.stack([a * np.sin(2 * np.pi * T), (a + 0.2 * xi[3]) * T], axis=1)
    return Sample(T.copy(), {"mid_z": hist}, {"peak_mid_z": np.abs(hist).max(axis=0)},
                  {"mid_z": "span", "peak_mid_z": "span"}, 0.0)


def slow_analytic(scn, xi):
    time.sleep(0.03)
    return analytic(scn, xi)


_CALLS = {}


def flaky(scn, xi):
    """Fails on the first attempt of every point with xi[0] > 0.5; point 3 always."""
    key = tuple(np.round(xi, 12))
    _CALLS[key] = _CALLS.get(key, 0) + 1
    if np.array_equal(xi, _FAIL_ALWAYS):
        raise RuntimeError("deliberate failure")
    if xi[0] > 0.5 and _CALLS[key] == 1:
        raise RuntimeError("transient failure")
    return analytic(scn, xi)


from master.uq.mcs import mcs_points  # noqa: E402
_FAIL_ALWAYS = mcs_points(DIM, 20, 2026)[3]   # [study] seed of study_small.toml


@pytest.fixture(scope="module")
def scn():
    return load_scenario(SMALL)


def test_npem_study_matches_direct_combination(scn, tmp_path):
    res = run_study(scn, "npem", out_dir=tmp_path, fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False))
    ds = xr.load_dataset(tmp_path / "npem" / "study.nc")
    d = univariate_design(DIM, 3)
    vals = np.array([analytic(scn, x).histories["mid_z"] for x in d.points])
    mu, var = moments(d, vals)
    assert np.array_equal(ds["mean_mid_z"].values, mu)
    np.testing.assert_allclose(ds["std_mid_z"].values, np.sqrt(var), rtol=1e-15)
    assert ds.attrs["n_points"] == 2 * DIM + 1 and ds.attrs["n_failed"] == 0 and ds.attrs["status"] == "ok"
    assert res.failed == [] and len(list((tmp_path / "npem" / "samples").glob("*.npz"))) == 9
    # every sample records the code that computed it; the study counts them
    from master.uq.store import code_version
    v = code_version()
    assert v and json.loads(ds.attrs["code_versions"]) == {v: 9}
    assert Sample.from_npz(tmp_path / "npem" / "samples" / "000004.npz").code == v


def test_failed_sample_retried_then_recorded(scn, tmp_path, logs):
    _CALLS.clear()
    res = run_study(scn, "mcs", samples=20, out_dir=tmp_path, fn=flaky, dim=DIM, plots=False, execution=Execution(workers=0, progress=False))
    st = res.dataset
    assert st.attrs["n_finished"] == 19 and st.attrs["n_failed"] == 1, st.attrs
    assert [f["index"] for f in res.failed] == [3] and "deliberate" in res.failed[0]["error"]
    rec = json.loads((tmp_path / "mcs" / "samples" / "000003.failed.json").read_text())
    assert rec["attempts"] == 2
    assert any("sample 3 failed (attempt 1), retrying" in m for m in logs), logs
    assert scn.study.seed == 2026
    pts = mcs_points(DIM, 20, scn.study.seed)
    transient = [i for i in range(20) if pts[i, 0] > 0.5 and i != 3]
    assert transient and all(_CALLS[tuple(np.round(pts[i], 12))] == 2 for i in transient)
    assert st["samples_peak_mid_z"].shape == (19, 2)
    assert st.attrs["status"].startswith("incomplete")
    # a resume skips the recorded failure; --retry-failed runs it again (here: it works now)
    again = run_study(scn, "mcs", samples=20, out_dir=tmp_path, fn=analytic, dim=DIM, plots=False, resume=True, execution=Execution(workers=0, progress=False))
    assert again.dataset.attrs["n_failed"] == 1
    fixed = run_study(scn, "mcs", samples=20, out_dir=tmp_path, fn=analytic, dim=DIM, plots=False, resume=True, execution=Execution(workers=0, progress=False, retry_failed=True))
    assert fixed.dataset.attrs["n_finished"] == 20 and fixed.dataset.attrs["status"] == "ok"


def test_resume_refuses_an_edited_config_file(scn, tmp_path):
    """The scenario only names its config files: a study records their contents, so a resume
    after the file was edited is refused (mixed samples of two models) and the results carry
    the configuration they were run with."""
    from dataclasses import replace

    from master.errors import TtbiError
    cfg = tmp_path / "vehicle.toml"
    cfg.write_text('[ice3_3d]\nwheel_profile = "LM"\nrail_profile = "60kg"\n')
    s = replace(scn, vehicle=replace(scn.vehicle, config=str(cfg)))
    kw = dict(samples=6, out_dir=tmp_path / "out", execution=SERIAL, fn=analytic, dim=DIM,
              plots=False)
    ds = run_study(s, "mcs", **kw).dataset
    assert json.loads(ds.attrs["configs"])["vehicle"]["ice3_3d"]["wheel_profile"] == "LM"
    run_study(s, "mcs", resume=True, **kw)                 # unchanged file: resumes
    cfg.write_text('[ice3_3d]\nwheel_profile = "S1002"\nrail_profile = "UIC60"\n')
    with pytest.raises(TtbiError, match="cannot resume, the study differs in configs"):
        run_study(s, "mcs", resume=True, **kw)
    # a study without config files records none (and old studies without the key resume)
    plain = run_study(scn, "mcs", **{**kw, "out_dir": tmp_path / "plain"}).dataset
    assert json.loads(plain.attrs["configs"]) == {}
    assert "configs" not in json.loads((tmp_path / "plain" / "mcs" / "study.json").read_text())


def test_mcs_study_extends_to_more_samples_of_the_same_seed(scn, tmp_path):
    """``--resume`` with more samples continues a finished MCS study from the same seeded
    stream: the finished samples are not run again (files untouched) and the result equals
    a study run with that many samples from the start; fewer samples, or another seed, are
    refused with the reason."""
    from dataclasses import replace

    from master.errors import TtbiError
    kw = dict(out_dir=tmp_path / "grow", execution=SERIAL, fn=analytic, dim=DIM, plots=False)
    run_study(scn, "mcs", samples=6, **kw)
    files = sorted((tmp_path / "grow" / "mcs" / "samples").glob("*.npz"))
    stamps = [f.stat().st_mtime_ns for f in files]
    grown = run_study(scn, "mcs", samples=10, resume=True, **kw).dataset
    assert [f.stat().st_mtime_ns for f in files] == stamps
    assert grown.attrs["n_finished"] == 10
    fresh = run_study(scn, "mcs", samples=10, **{**kw, "out_dir": tmp_path / "fresh"}).dataset
    for v in ("mean_mid_z", "std_mid_z", "peak_of_std_mid_z"):
        np.testing.assert_array_equal(grown[v].values, fresh[v].values)
    with pytest.raises(TtbiError, match="differs in n_points, points_sha256 .*not fewer"):
        run_study(scn, "mcs", samples=8, resume=True, **kw)
    other = replace(scn, study=replace(scn.study, seed=scn.study.seed + 1))
    with pytest.raises(TtbiError, match="differs in n_points, seed, points_sha256$"):
        run_study(other, "mcs", samples=12, resume=True, **kw)


def _study_script(out, n):
    return ("import sys; sys.path.insert(0, %r)\n"
            "from master.scenario.load import load_scenario\n"
            "from master.uq.study import run_study\n"
            "from master.uq.executor import SERIAL\n"
            "from tests.test_study import slow_analytic, DIM\n"
            "run_study(load_scenario(%r), 'mcs', samples=%d, out_dir=%r, execution=SERIAL, fn=slow_analytic,"
            " dim=DIM, plots=False, resume=True)\n" % (str(ROOT), str(SMALL), n, str(out)))


def test_resume_after_two_kills_is_identical(scn, tmp_path):
    n = 60
    ref = run_study(scn, "mcs", samples=n, out_dir=tmp_path / "ref", fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False)).dataset
    out = tmp_path / "killed"
    samples = out / "mcs" / "samples"
    rng = np.random.default_rng(42)
    done_before = []
    for kill in range(2):
        target = len(list(samples.glob("*.npz"))) if samples.exists() else 0
        target += int(rng.integers(5, 20))
        p = subprocess.Popen([sys.executable, "-c", _study_script(out, n)], cwd=ROOT)
        t0 = time.time()
        while (not samples.exists() or len(list(samples.glob("*.npz"))) < target) and time.time() - t0 < 60:
            time.sleep(0.005)
        time.sleep(float(rng.uniform(0, 0.03)))   # land anywhere in a sample, also mid-write
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
        done_before.append(len(list(samples.glob("*.npz"))))
    assert 0 < done_before[0] < done_before[1] < n, done_before
    res = run_study(scn, "mcs", samples=n, out_dir=out, fn=analytic, dim=DIM, plots=False, resume=True, execution=Execution(workers=0, progress=False)).dataset
    assert res.attrs["last_session_computed"] == n - done_before[1]
    assert not list(samples.glob(".*.tmp-*"))
    for v in ref.data_vars:
        assert np.array_equal(ref[v].values, res[v].values, equal_nan=True), v
    with pytest.raises(Exception, match="resume"):
        run_study(scn, "mcs", samples=n, out_dir=out, fn=analytic, dim=DIM, execution=Execution(workers=0, progress=False))
    with pytest.raises(Exception, match="differs"):      # fewer samples (more extend: below)
        run_study(scn, "mcs", samples=n - 1, out_dir=out, fn=analytic, dim=DIM, resume=True, execution=Execution(workers=0, progress=False))


def test_dask_two_workers_equals_serial(scn, tmp_path):
    a = run_study(scn, "mcs", samples=30, out_dir=tmp_path / "s", fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False)).dataset
    b = run_study(scn, "mcs", samples=30, out_dir=tmp_path / "d", fn=analytic, dim=DIM, plots=False, execution=Execution(workers=2, progress=False)).dataset
    assert b.attrs["last_session_workers"] == 2
    for v in a.data_vars:
        assert np.array_equal(a[v].values, b[v].values, equal_nan=True), v


def _worker_environ(names):
    import dask
    return {**{k: os.environ.get(k) for k in names},
            "profile": dask.config.get("distributed.worker.profile.enabled")}


def test_local_workers_get_the_malloc_settings():
    """Our local Dask workers start with WORKER_MALLOC (not Dask's MALLOC_TRIM_THRESHOLD_ of
    64 KiB, which pins glibc's mmap threshold at 128 KiB: page faults on every large
    temporary), keep Dask's other pre-spawn settings, and run without Dask's statistical
    profiler (WORKER_CONFIG)."""
    from distributed import Client

    from master.uq.executor import WORKER_MALLOC, _local_cluster
    with _local_cluster(1) as cluster, Client(cluster) as client:
        env = next(iter(client.run(_worker_environ, [*WORKER_MALLOC, "OMP_NUM_THREADS"]).values()))
    assert env == {**{k: str(v) for k, v in WORKER_MALLOC.items()}, "OMP_NUM_THREADS": "1",
                   "profile": False}


def test_track_profile_from_shipped_field_is_make_profile(scn):
    from master.excitation.irregularity import random_field
    from master.excitation.composite import make_profile
    xi = np.linspace(-1, 1, random_field(scn).dim)
    a, b = make_profile(scn, xi), make_profile(scn, xi, random_field(scn))
    for k in ("x0", "dx", "z_left", "z_right", "y_left", "y_right"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


@pytest.mark.fmu
def test_end_to_end_npem_through_fmus(scn, tmp_path):
    """13 crossings (6 KLE variables) through the real FMUs, serial, reused instances."""
    run_study(scn, "npem", out_dir=tmp_path, execution=Execution(workers=0, progress=False))
    ds = xr.load_dataset(tmp_path / "npem" / "study.nc")
    assert ds.attrs["n_points"] == 13 and ds.attrs["n_failed"] == 0 and ds.attrs["status"] == "ok"
    mz = ds["peak_of_mean_mid_z"].values
    sz = ds["peak_of_std_mid_z"].values
    assert np.all(np.isfinite(mz)) and np.all(mz > 1e-4) and np.all(sz > 0), (mz, sz)
    assert np.all(ds["max_response_mid_az"].values >= ds["peak_of_mean_mid_az"].values)
    assert (tmp_path / "npem" / "fig8.png").is_file()
    # the centre point is the smooth-track crossing of the same FMUs: reuse gave no drift
    c = Sample.from_npz(tmp_path / "npem" / "samples" / "000000.npz")
    import pickle

    from master.uq.study import crossing
    again = crossing(scn, np.zeros(6), field=pickle.loads((tmp_path / "npem" / "field.pkl").read_bytes()))
    assert np.array_equal(c.histories["mid_z"], again.histories["mid_z"])
    print(f"\nNPEM (13 runs): peak mean |mid_z| {1e3 * mz} mm, peak std {1e3 * sz} mm, "
          f"peak mean |mid_az| {ds['peak_of_mean_mid_az'].values} m/s2")


@pytest.mark.fmu
def test_cli_study_mcs_and_resume(tmp_path, capsys):
    from master.cli import main
    args = ["study", str(SMALL), "--method", "mcs", "--samples", "2", "--workers", "0", "--quiet",
            "--out", str(tmp_path)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "mcs: 2 of 2 runs" in out and (tmp_path / "mcs" / "study.nc").is_file(), out
    assert main(args) == 2                      # exists: refuses without --resume
    assert main(args + ["--resume"]) == 0       # nothing left to compute
    ds = xr.load_dataset(tmp_path / "mcs" / "study.nc")
    assert ds.attrs["last_session_computed"] == 0 and ds.attrs["n_finished"] == 2


def test_status_reports_progress_and_interim_monte_carlo_estimates(scn, tmp_path):
    """``study_status`` reads a study folder only: on a finished 40-sample MCS its interim
    estimates are the study's own mean and standard deviation at the peak; with samples removed
    (a stopped study) it counts what is left; a folder without a study is a clear error."""
    from master.uq.study import study_status
    ds = run_study(scn, "mcs", samples=40, out_dir=tmp_path, fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False)).dataset
    st = study_status(scn, "mcs", tmp_path)
    assert (st["done"], st["failed"], st["n_points"]) == (40, 0, 40) and st["eta_h"] == 0.0
    comp, pm, se_m, ps, se_s = st["interim"]["mid_z"]
    k = int(comp.split()[1]) - 1
    mean, std = ds["mean_mid_z"].values[:, k], ds["std_mid_z"].values[:, k]
    j = int(np.argmax(np.abs(mean)))
    assert pm == pytest.approx(abs(mean[j]), rel=1e-12) and ps == pytest.approx(std.max(), rel=1e-12)
    assert se_m == pytest.approx(std[j] / np.sqrt(40), rel=1e-12)
    assert se_s == pytest.approx(std.max() / np.sqrt(78), rel=1e-12)
    files = sorted((tmp_path / "mcs" / "samples").glob("*.npz"))
    for f in files[:15]:
        f.unlink()
    for k, f in enumerate(files[15:]):   # finished 60 s apart: 1 per minute over the last hour
        os.utime(f, (1e9 + 60 * k, 1e9 + 60 * k))
    st = study_status(scn, "mcs", tmp_path)
    assert st["done"] == 25 and st["recent_rate_per_h"] == pytest.approx(60.0, rel=1e-9)
    assert st["eta_h"] == pytest.approx(15 / 60, rel=1e-9)
    with pytest.raises(Exception, match="no study there yet"):
        study_status(scn, "npem", tmp_path)


def test_running_peaks_end_at_the_study_and_the_convergence_plots(scn, tmp_path, capsys):
    """The running peak mean and std after the last sample are the study's own
    peak_of_mean/peak_of_std; `ttbi study --status --plot` draws them against N beside the
    NPEM study in the same root; --plot alone is refused."""
    from master.cli import main
    from master.errors import TtbiError
    from master.uq.mcs import running_peaks
    mcs = run_study(scn, "mcs", samples=25, out_dir=tmp_path, fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False)).dataset
    run_study(scn, "npem", out_dir=tmp_path, fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False))
    for k in (1, 2):
        r = running_peaks(tmp_path / "mcs", "mid_z", k)
        assert list(r["n"]) == list(range(1, 26)) and np.isnan(r["peak_std"][0])
        assert r["peak_mean"][-1] == pytest.approx(float(mcs["peak_of_mean_mid_z"].sel(span=k)), rel=1e-12)
        assert r["peak_std"][-1] == pytest.approx(float(mcs["peak_of_std_mid_z"].sel(span=k)), rel=1e-10)
        assert np.all(r["se_mean"][1:] > 0)
    with pytest.raises(TtbiError, match="component 3 outside 1..2"):
        running_peaks(tmp_path / "mcs", "mid_z", 3)
    with pytest.raises(TtbiError, match="need a Monte Carlo study"):
        running_peaks(tmp_path / "npem", "mid_z", 1)
    assert main(["study", str(SMALL), "--method", "mcs", "--out", str(tmp_path), "--plot"]) != 0
    assert "--plot goes with --status" in capsys.readouterr().err
    assert main(["study", str(SMALL), "--method", "mcs", "--out", str(tmp_path), "--status", "--plot"]) == 0
    png = tmp_path / "mcs" / "convergence_mid_z.png"
    assert f"wrote {png}" in capsys.readouterr().out and png.stat().st_size > 10_000


def test_load_histories_reads_each_sample_once_and_equals_load_history(scn, tmp_path, monkeypatch):
    """Several history components in one pass over the sample files: each file opened once
    for all requests, each value equal to the one-request load_history, duplicates merged,
    n_max honoured, and a wrong component still a clear error."""
    from master.uq import study as st
    from master.errors import TtbiError
    from master.uq.mcs import load_histories, load_history
    run_study(scn, "mcs", samples=12, out_dir=tmp_path, fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False))
    folder = tmp_path / "mcs"
    want = [("mid_z", 1), ("mid_z", 2), ("mid_z", 1)]
    one = {r: load_history(folder, *r) for r in want}
    opened = []
    real = st.Sample.from_npz
    monkeypatch.setattr(st.Sample, "from_npz", staticmethod(lambda p: opened.append(p) or real(p)))
    many = load_histories(folder, want)
    assert len(opened) == 12 and len(set(opened)) == 12 and sorted(many) == [("mid_z", 1), ("mid_z", 2)]
    for r in many:
        assert np.array_equal(many[r]["x"], one[r]["x"]) and many[r]["dim"] == one[r]["dim"]
        assert np.array_equal(many[r]["time"], one[r]["time"])
        assert np.array_equal(many[r]["indices"], one[r]["indices"])
    assert not np.array_equal(many[("mid_z", 1)]["x"], many[("mid_z", 2)]["x"])
    assert load_histories(folder, want, n_max=5)[("mid_z", 2)]["x"].shape[0] == 5
    with pytest.raises(TtbiError, match="component 3 outside 1..2"):
        load_histories(folder, [("mid_z", 1), ("mid_z", 3)])


def test_paper_report_compares_the_standard_deviations_three_ways(scn, tmp_path):
    """With an NPEM study and stored MCS samples under paper_3_1/, the report tabulates the
    std comparison (peaks, at the NPEM peak time, window RMS) from the samples stored so far,
    also before the MCS has finished (no mcs/study.nc yet), and draws the convergence."""
    from master.studies.paper_report import write_report
    root = tmp_path / "out"
    run_study(scn, "npem", out_dir=root / "paper_3_1", fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False))
    run_study(scn, "mcs", samples=30, out_dir=root / "paper_3_1", fn=analytic, dim=DIM, plots=False, execution=Execution(workers=0, progress=False))
    (root / "paper_3_1" / "mcs" / "study.nc").unlink()      # as while the MCS is still running
    (root / "paper_3_1" / "mcs" / "samples" / "000029.npz").unlink()
    text = write_report(root).read_text()
    assert "NPEM against the 29 Monte Carlo samples stored" in text, text
    row = next(line for line in text.splitlines() if line.startswith("| span 2 mid-span displacement (mm)"))
    assert row.count("%") == 3 and row.count("±") == 4, row
    assert (root / "paper_3_1" / "mcs" / "convergence_mid_z.png").is_file()
    # and the NPEM's own error from its surrogate as a control variate
    assert "NPEM's own error, measured on the same 29 MCS samples" in text
    cv = next(line for line in text.splitlines() if line.startswith("| span 2 mid-span displacement |"))
    assert cv.count("%") == 5 and cv.count("±") == 3, cv
    # the §3.1 table's control-variate columns: the peak std equal to the cv table's, and the
    # issue's criteria stated against both estimates
    from master.uq.mcs import npem_control_variate
    c = npem_control_variate(root / "paper_3_1" / "npem", root / "paper_3_1" / "mcs", "mid_z", 2)
    row = next(line for line in text.splitlines() if line.startswith("| peak std (mm) |")).split("|")
    assert row[8].strip().startswith(f"{1e3 * c['std_cv'].max():.5f} ± "), row
    crit = next(line for line in text.splitlines() if line.startswith("- Issue 8's criteria"))
    assert "peak std vs MCS_cv" in crit and "MCS_cv from 29 samples" in crit and "peak mean vs MCS " not in crit, crit


def additive(scn, xi):
    """``analytic`` without its interaction term 0.05 ξ2 ξ3: an additive model, for which the
    univariate NPEM (r = 3, the ξ1² term within the rule's degree) is exact."""
    xi = np.asarray(xi, dtype=float)
    a = 1.0 + 0.3 * xi[0] + 0.1 * xi[1] ** 2
    hist = np.stack([a * np.sin(2 * np.pi * T), (a + 0.2 * xi[3]) * T], axis=1)
    return Sample(T.copy(), {"mid_z": hist}, {"peak_mid_z": np.abs(hist).max(axis=0)},
                  {"mid_z": "span", "peak_mid_z": "span"}, 0.0)


@pytest.mark.parametrize("fn", [analytic, additive])
def test_npem_control_variate_measures_the_univariate_error(scn, tmp_path, fn):
    """The NPEM surrogate as a control variate on MCS samples: for the additive model the
    measured NPEM error is zero to round-off (and the surrogate reproduces every MCS sample);
    for ``analytic`` it recovers the variance the univariate reduction misses, Var(0.05 ξ2 ξ3)
    = 0.0025 (× sin²(2πt) resp. × t²), within 4 of its standard errors, which are a fraction of
    the raw Monte Carlo standard error of the variance."""
    from master.uq.mcs import npem_control_variate
    n = 200
    for method in ("npem", "mcs"):
        run_study(scn, method, samples=n, out_dir=tmp_path, fn=fn, dim=DIM, plots=False, execution=Execution(workers=0, progress=False))
    mcs = xr.load_dataset(tmp_path / "mcs" / "study.nc")
    for k, shape in ((1, np.sin(2 * np.pi * T) ** 2), (2, T ** 2)):
        c = npem_control_variate(tmp_path / "npem", tmp_path / "mcs", "mid_z", k)
        npem = xr.load_dataset(tmp_path / "npem" / "study.nc")
        np.testing.assert_allclose(c["std_npem"], npem["std_mid_z"].sel(span=k).values, rtol=1e-12, atol=1e-15)
        assert c["n"] == n
        if fn is additive:
            np.testing.assert_allclose(c["var_diff"], 0.0, atol=1e-13)
            np.testing.assert_allclose(c["mean_diff"], 0.0, atol=1e-13)
            np.testing.assert_allclose(c["std_cv"], c["std_npem"], rtol=1e-9, atol=1e-12)
            continue
        want = 0.0025 * shape
        sel = want > 1e-4
        assert np.all(np.abs(c["var_diff"] - want)[sel] < 4 * c["var_diff_se"][sel]), k
        assert np.all(np.abs(c["mean_diff"])[sel] < 4 * c["mean_diff_se"][sel] + 1e-15), k
        raw_var_se = np.sqrt(2.0 / (n - 1)) * mcs["std_mid_z"].sel(span=k).values ** 2
        assert np.all(c["var_diff_se"][sel] < 0.5 * raw_var_se[sel]), k


def suspect_when_large(scn, xi):
    """The analytic stand-in, reporting its crossing as suspect where xi[0] > 1."""
    s = analytic(scn, xi)
    if xi[0] > 1.0:
        s.health = "suspect: made-up reason for the test"
    return s


@pytest.mark.parametrize("method", ["npem", "mcs"])
def test_study_counts_and_flags_suspect_crossings(scn, tmp_path, method):
    """A study is only as healthy as its crossings (issue 18): the samples keep their run
    status, study.nc counts the suspect ones and the study's status says so."""
    run_study(scn, method, samples=20, out_dir=tmp_path, fn=suspect_when_large, dim=DIM, plots=False,
              execution=Execution(workers=0, progress=False))
    ds = xr.load_dataset(tmp_path / method / "study.nc")
    points = univariate_design(DIM, 3).points if method == "npem" else mcs_points(DIM, 20, scn.study.seed)
    expected = [i for i, x in enumerate(points) if x[0] > 1.0]
    assert expected, "the design must contain suspect points for this test to mean anything"
    found = json.loads(ds.attrs["suspect"])
    assert [r["index"] for r in found] == expected and ds.attrs["n_suspect"] == len(expected)
    assert found[0]["reason"] == "made-up reason for the test"
    assert ds.attrs["status"].startswith(f"suspect: {len(expected)} of {len(points)} crossings suspect")
    assert Sample.from_npz(tmp_path / method / "samples" / f"{expected[0]:06d}.npz").health.startswith("suspect")
    # a healthy study stays "ok"
    run_study(scn, method, samples=20, out_dir=tmp_path / "ok", fn=analytic, dim=DIM, plots=False,
              execution=Execution(workers=0, progress=False))
    ok = xr.load_dataset(tmp_path / "ok" / method / "study.nc")
    assert ok.attrs["status"] == "ok" and ok.attrs["n_suspect"] == 0
