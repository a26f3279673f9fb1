"""The numba kernels of the 3D vehicle step (vehicle_fmu.ice3.kernels, issue 23).

They must give the numpy step's numbers (kernels.py docstring: same operation order, the same
BLAS calls; bit for bit where numpy's cbrt, sin, cos, hypot are the C library's, to round-off
on CPUs with AVX-512), fall back to numpy where they do not apply, and keep numba's
compiled code on disk across FMU extractions (vehicle_fmu.jit: the kernel module is imported
from a copy named by its content, so a new extraction folder finds the cache again).
"""
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from vehicle_fmu import jit
from vehicle_fmu.ice3 import Ice3Train3D, profile_geometry
from vehicle_fmu.ice3.fast import KERNELS

pytest.importorskip("numba")

H = 1e-3
SPEED = 250 / 3.6


def drive(m, n_steps):
    """Run n_steps on irregular, moving rails with a 0.5 mm drop under the first wheel for
    3 steps (contact lost there); per step: the state, the outputs and the iterations."""
    k = 2 * np.pi / 20.0
    rows = []
    for n in range(n_steps):
        x = m.wheel_x((n + 1) * H)
        u = np.zeros((8, m.n_wheels))
        u[0] = 2e-5 * np.sin(0.3 * k * x)
        u[1] = -3e-4 * np.cos(0.1 * k * x)
        u[2] = 2e-5 * 0.3 * k * m.speed * np.cos(0.3 * k * x)
        u[3] = 3e-4 * 0.1 * k * m.speed * np.sin(0.1 * k * x)
        u[4], u[6] = 1e-3 * np.sin(0.5 * k * x), 0.5e-3 * k * m.speed * np.cos(0.5 * k * x)
        u[5], u[7] = 1e-3 * np.sin(k * x), 1e-3 * k * m.speed * np.cos(k * x)
        if 60 <= n < 63:
            u[1, 0] -= 5e-4
        m.step(n * H, H, u)
        rows.append(np.concatenate([m.get_state()["buffer"], m.contact_lost, [m.iterations]]))
    return np.array(rows)


CASES = {
    "cone, Shen-Hedrick-Elkins": {},
    "cone, Kalker linear": dict(creep_model="kalker_linear"),
    "profiles LM/60kg": dict(geometry=profile_geometry("LM", "60kg")),
    "profiles S1002/UIC60 rigid": dict(geometry=profile_geometry("S1002", "UIC60", contact="rigid")),
}


# Allowed difference of a trajectory, relative to each column's largest |value|: the kernels
# and numpy differ only in the last ulps of cbrt/sin/cos/hypot (AVX-512 numpy), which 120
# steps with a contact loss carry to at most 4e-11 (measured 2026-12-25); a kernel computing
# anything else is off by far more than 1e-9.
RTOL = 1e-9


def _simd_transcendentals() -> bool:
    """True when numpy runs its own AVX-512 routines for cbrt/sin/cos (then not bit for bit)."""
    x = np.linspace(0.1, 50.0, 4099)
    return not all(np.array_equal(f(x), np.array([g(v) for v in x]))
                   for f, g in ((np.cbrt, lambda v: math.cbrt(v)), (np.sin, math.sin),
                                (np.cos, math.cos)))


@pytest.mark.parametrize("case", CASES)
def test_kernels_reproduce_the_numpy_step(case, monkeypatch):
    runs, losses = {}, {}
    for flag in ("0", "1"):
        monkeypatch.setenv(jit.DISABLE_ENV, flag)
        m = Ice3Train3D(2, speed=SPEED, **CASES[case])
        m.prepare(H)
        assert m.kernel == ("numba" if flag == "1" else "numpy (numba off or not installed)")
        runs[flag] = drive(m, 120)
        losses[flag] = (m.contact_loss_count, m.unconverged_steps)
    assert losses["0"][0] > 0, "the rail drop should lift a wheel (the lost-contact path)"
    assert losses["0"] == losses["1"]
    if not _simd_transcendentals():          # numpy and numba both call the C library
        bad = np.argwhere(runs["0"] != runs["1"])
        assert bad.size == 0, f"{case}: first difference at step {bad[0][0]}, column {bad[0][1]}"
    scale = np.max(np.abs(runs["0"]), axis=0)
    err = np.max(np.abs(runs["1"] - runs["0"]), axis=0)
    worst = int(np.argmax(err - RTOL * scale))
    assert np.all(err <= RTOL * scale), (case, worst, err[worst], scale[worst])


def test_outside_the_kernels_the_numpy_step_runs(monkeypatch):
    monkeypatch.setenv(jit.DISABLE_ENV, "1")
    m = Ice3Train3D(1, speed=SPEED, geometry=profile_geometry("S1002", "UIC60"), creep_model="polach")
    m.prepare(H)
    assert m.kernel == "numpy (creep model 'polach')" and m._fast is None
    m.step(0.0, H, np.zeros((8, m.n_wheels)))   # and it steps
    assert np.all(np.isfinite(m.Fz))


def test_kernel_copy_is_named_by_content(tmp_path, monkeypatch):
    """Two FMU extractions (two folders, same kernel source) map to ONE stable copy."""
    monkeypatch.setenv(jit.CACHE_ENV, str(tmp_path / "cache"))
    data = open(KERNELS, "rb").read()
    paths = []
    for folder in ("extract1", "extract2"):
        (tmp_path / folder).mkdir()
        src = tmp_path / folder / "kernels.py"
        shutil.copy(KERNELS, src)
        paths.append(jit.stable_copy(src, data, "ttbi_kernels_test"))
    assert paths[0] == paths[1] == tmp_path / "cache" / "ttbi_kernels_test.py"
    assert paths[0].read_bytes() == data


_PROBE = """
import sys
import numpy as np
from vehicle_fmu import jit
k = jit.load_kernels(sys.argv[1])
k.max_abs_change(np.zeros((2, 16)), np.ones((2, 16)))
print(k.__file__, sum(k.max_abs_change.stats.cache_hits.values()))
"""


def test_numba_cache_survives_a_new_extraction_folder(tmp_path):
    """A process loading the kernels from a second folder finds the code compiled by a
    process that loaded them from a first (the FMU's case: a new folder per crossing)."""
    env = {**os.environ, jit.CACHE_ENV: str(tmp_path / "cache"), jit.DISABLE_ENV: "1"}
    env.pop("NUMBA_CACHE_DIR", None)
    out = []
    for folder in ("extract1", "extract2"):
        (tmp_path / folder).mkdir()
        src = tmp_path / folder / "kernels.py"
        shutil.copy(KERNELS, src)
        r = subprocess.run([sys.executable, "-c", _PROBE, str(src)], env=env, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        out.append(r.stdout.split())
    assert out[0][0] == out[1][0] and out[0][0].startswith(str(tmp_path / "cache"))
    assert (out[0][1], out[1][1]) == ("0", "1"), out   # compiled once, then loaded


_TWO_INSTANCES = """
import sys
from master.crossing import run
from master.scenario.load import scenario_from_dict
common = {"run": {"macro_step": 2e-3, "output_interval": 2e-3, "free_vibration": 0.02},
          "bridge": {"n_spans": 1, "span_length": 20.0, "track": "none"}}
for vehicle in ({"vehicle_type": "sprung_mass", "n_cars": 1},
                {"vehicle_type": "ice3_3d", "n_cars": 1, "x_front": 0.0}):
    res = run(scenario_from_dict({**common, "vehicle": vehicle}, sys.argv[1]))
    print(vehicle["vehicle_type"], res.ok, res.error)
import os
os._exit(0)
"""


@pytest.mark.fmu
def test_a_later_fmu_instance_loads_the_kernels_after_the_first_folder_is_gone(tmp_path, fmus):
    """The FMU's private package stays imported for the process while the extraction folder
    of the instance that imported it is removed when that instance is freed: the 3D model of a
    later instance must still find its kernel source (read at import, vehicle_fmu.jit)."""
    env = {**os.environ, "TMPDIR": str(tmp_path)}    # the session's kernel cache (conftest)
    r = subprocess.run([sys.executable, "-c", _TWO_INSTANCES, str(tmp_path / "s.toml")], env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split("\n")[:2] == ["sprung_mass True None", "ice3_3d True None"], r.stdout + r.stderr[-2000:]
