"""Pier residual displacement after the main shock (issue 7): record, synthetic motions,
bilinear pier oscillator."""
import math

import numpy as np
import pytest

from bridge_fmu.slab import SlabParams
from master.excitation.seismic import (G, PierModel, SyntheticMotion, linear_exact, load_elcentro,
                            pier_residuals, simulate)


@pytest.fixture(scope="module")
def params():
    return SlabParams.from_toml({})


def test_elcentro_record():
    gm = load_elcentro()
    assert gm.dt == 0.02 and gm.acc.size == 1560
    assert gm.pga / G == pytest.approx(0.3188, abs=1e-4)
    assert load_elcentro(0.2).pga / G == pytest.approx(0.2, rel=1e-12)


def test_linear_limit_against_exact_oscillator():
    """A 0.5 s, 2 %-damped linear oscillator under the record peaks at about 0.068 m (Chopra,
    Dynamics of Structures, Fig. 6.4.1: D = 2.67 in). The exact piecewise-linear solution and
    the bilinear model with an unreachable yield force both give it within 2 %, and agree with
    each other within 1 % at the record's own step."""
    gm = load_elcentro()
    u_exact = linear_exact(0.5, 0.02, gm.acc, gm.dt)
    peak_exact = np.max(np.abs(u_exact))
    assert peak_exact == pytest.approx(0.068, rel=0.02), peak_exact
    m = 1.0
    model = PierModel(m, (2 * math.pi / 0.5) ** 2 * m, 1e30, 0.05, 0.02)
    r = simulate(model, gm.acc, gm.dt, free_decay=0.0, substeps=1)
    assert r.peak[0] == pytest.approx(peak_exact, rel=0.01), (r.peak[0], peak_exact)
    # the whole history converges at second order (Newmark's period error ∝ h²)
    err1 = np.max(np.abs(r.u[0] - u_exact))
    r4 = simulate(model, gm.acc, gm.dt, free_decay=0.0, substeps=4)
    err4 = np.max(np.abs(r4.u[0, ::4] - u_exact))
    assert err4 < 0.01 * peak_exact and err1 / err4 > 8, (err1, err4)


def test_hysteresis_energy_balance(params):
    """Bilinear pier under 0.6 g El Centro (peak about 3 yield displacements with the
    3.2 × 6.5 m pier): dissipated (viscous + plastic work at the yield force) = input −
    kinetic − elastic stored, within 1 % of the input; the loops dissipate a significant share
    (the test fails if the plastic work is not counted)."""
    model = PierModel.from_slab_params(params)
    gm = load_elcentro(0.6)
    r = simulate(model, gm.acc, gm.dt, free_decay=2.0)
    e_in = r.energy_input[0]
    dissipated = r.energy_damping[0] + r.energy_hysteretic[0]
    balance = e_in - r.energy_kinetic[0] - r.energy_strain[0]
    assert abs(dissipated - balance) < 0.01 * e_in, (dissipated, balance, e_in)
    assert r.energy_hysteretic[0] > 0.05 * e_in, (r.energy_hysteretic[0], e_in)
    assert r.peak[0] > 2 * model.yield_displacement      # well into the plastic range
    # loops: the spring force never exceeds the hardening envelope
    env = model.yield_force * (1 - model.hardening) + model.hardening * model.stiffness * np.abs(r.u[0])
    assert np.all(np.abs(r.fs[0]) <= env + 1e-6 * model.yield_force)


def test_pier_model_calibration(params):
    """k = 3EI/H³ with I = 3.2·6.5³/12 = 73.23 m⁴, E 32.5 GPa, H 14 m → 2.602e9 N/m; mass one
    span of girder + track + 33/140 of the pier."""
    m = PierModel.from_slab_params(params)
    assert m.stiffness == pytest.approx(3 * 3.25e10 * (3.2 * 6.5**3 / 12) / 14.0 ** 3, rel=1e-12)
    span_girder = 2650 * 8.705 * 32.5
    assert span_girder < m.mass < span_girder * 1.4
    assert 0.1 < m.period < 0.3 and 0.001 < m.yield_displacement < 0.01
    assert 0.2 < m.yield_force / (m.mass * G) < 1.0


def test_synthetic_motion_seeded_and_scaled():
    sm = SyntheticMotion()
    a = sm.sample(np.random.default_rng(3), 0.3)
    b = sm.sample(np.random.default_rng(3), 0.3)
    c = sm.sample(np.random.default_rng(4), 0.3)
    assert np.array_equal(a.acc, b.acc) and not np.array_equal(a.acc, c.acc)
    assert a.pga / G == pytest.approx(0.3, rel=1e-12)
    w = np.array([0.0, 1.0, sm.omega_g, 100.0])
    gain = sm.filter_gain(w)
    assert gain[0] == 0.0 and gain[2] > gain[1] and gain[2] > gain[3]   # band-pass around ωg


def test_small_motion_leaves_no_residual(params):
    res = pier_residuals(params, 0.05, record="elcentro")
    assert np.all(np.abs(res.residual) < 1e-7), res.residual


def test_residual_sensitivity_to_the_record(params):
    """Residual displacement of the piers at 0.3 g under 6 seeded synthetic motions each: mean,
    spread and the El Centro values (printed for the report). The spread must be real (motions
    differ) and the residual below the peak."""
    syn = pier_residuals(params, 0.3, record="synthetic", seed=7, n_motions=6)
    s = syn.summary()
    el = pier_residuals(params, 0.3, record="elcentro", seed=7)
    print(f"0.3 g synthetic: mean {1e3 * s['mean_residual_m']:.3f} mm, std "
          f"{1e3 * s['std_residual_m']:.3f} mm, mean |.| {1e3 * s['mean_abs_residual_m']:.3f} mm, "
          f"max |.| {1e3 * s['max_abs_residual_m']:.3f} mm, mean peak {1e3 * s['mean_peak_m']:.2f} mm; "
          f"El Centro piers {np.round(1e3 * el.residual, 3)} mm")
    assert syn.samples.shape == (4, 6)
    assert s["std_residual_m"] > 0
    assert np.all(np.abs(syn.samples) <= syn.peak)
    again = pier_residuals(params, 0.3, record="synthetic", seed=7, n_motions=6)
    assert np.array_equal(again.samples, syn.samples)
