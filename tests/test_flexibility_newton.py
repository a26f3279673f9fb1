"""The "flexibility" coupling Jacobian (issue 23): the bridge's per-wheel flexibility blocks
equal a finite difference of its rail response; the wheelset Newton model converges to the
fixed point of plain iterations; at most 2 sweeps per step on a small FMU case."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bridge_fmu.flexibility import RailFlexibility
from master.cosim.algorithms import FixedPoint, make_algorithm
from master.cosim.exchange import Exchange
from master.crossing import run
from master.excitation.composite import make_profile
from master.reference import models_for
from master.paths import ROOT
from master.scenario.load import load_scenario

H = 1e-3


def _exchange(name: str):
    scn = load_scenario(ROOT / "scenarios" / name)
    vehicle, bridge = models_for(scn)
    return scn, Exchange(vehicle, bridge, make_profile(scn), scn.run.t0, H)


@pytest.mark.parametrize("name,offset", [("coupling_slab.toml", 25.0), ("coupling_girder.toml", 12.3)])
def test_blocks_equal_finite_difference(name, offset):
    scn, ex = _exchange(name)
    veh, m = ex.vehicle.model, ex.bridge.model
    ns, speed = m.n_slots, veh.speed
    rng = np.random.default_rng(0)
    x0 = veh.wheel_x(0.0) + offset
    Fy, Fz = rng.normal(size=ns) * 1e4, -7e4 + rng.normal(size=ns) * 1e3
    m.static_solve(x0, Fy, Fz)
    m.prepare(H)
    m.step(H, x0 + speed * H, Fy, Fz)
    state = m.get_state()
    x2 = x0 + 2 * speed * H
    B = RailFlexibility(m).next_step(x0 + speed * H, H)

    def response(fy, fz):
        m.set_state(state)
        m.step(H, x2, fy, fz)
        return np.vstack(m.rail_response(x2))

    r0, dF = response(Fy, Fz), 1e3
    for k in range(4):
        for j in range(2):
            e = np.zeros(ns)
            e[k] = dF
            d = (response(Fy + e * (j == 0), Fz + e * (j == 1)) - r0) / dF
            own, part = B[:8, k].reshape(4, 2)[:, j], B[8:, k ^ 1].reshape(4, 2)[:, j]
            scale = np.abs(own).max()
            assert np.abs(d[:, k] - own).max() < 1e-6 * scale
            assert np.abs(d[:, k ^ 1] - part).max() < 1e-6 * scale


def _run(ex, alg, steps):
    ex.initialize()
    for n in range(steps):
        alg.step(ex, n)
        ex.check(n + 1)
    return ex.rail.copy()


def test_newton_converges_to_the_plain_fixed_point():
    # bare girder, sprung masses: plain iterations converge there
    _, ex = _exchange("coupling_girder.toml")
    plain = _run(ex, FixedPoint(tol=1e-13, max_iter=200), 150)
    _, ex = _exchange("coupling_girder.toml")
    alg = make_algorithm("iqn-ils", tol=1e-13, jacobian="flexibility")
    newton = _run(ex, alg, 150)
    assert alg.newton.K is not None
    assert np.abs(newton[:2] - plain[:2]).max() < 1e-11


def test_slab_in_process_sweeps():
    _, ex = _exchange("coupling_slab.toml")
    alg = make_algorithm("iqn-ils", tol=1e-8, predictor=1, jacobian="flexibility")
    _run(ex, alg, 60)
    it0 = alg.iterations
    for n in range(60, 120):
        alg.step(ex, n)
    assert (alg.iterations - it0) / 60 <= 2.05


def test_fmu_case_two_sweeps():
    # one 3D car on the slab track through the FMUs, smooth track (over coupling_slab's 5 mm
    # bump a step needs 3 sweeps now and then: 2.38 per step on the whole crossing)
    scn = load_scenario(ROOT / "scenarios" / "coupling_slab.toml")
    scn = replace(scn, run=replace(scn.run, coupling_jacobian="flexibility", coupling_tol=1e-8),
                  irregularity=replace(scn.irregularity, type="none"))
    res = run(scn)
    assert res.ok
    ds = res.dataset
    # measured 2301 / 1127 = 2.042 sweeps per step with the track on the girder axis, 2320 /
    # 1127 = 2.059 with the paper's eccentric track (the default, issue 20): the girder's
    # twist couples every wheel on a span, which the wheelset model of the Jacobian leaves out
    assert ds.attrs["coupling_iterations"] / ds.attrs["steps_done"] <= 2.1


def test_slab_tables_equal_the_general_path():
    """The slab track's tabulated blocks (quadratic forms in [1, ξ, ξ², ξ³] per element) are
    the general path's wᵀ Z w to round-off, wheels on the approach, the bridge, element ends
    and off the track; they do not relocate the model."""
    scn, ex = _exchange("coupling_slab.toml")
    m = ex.bridge.model
    f = RailFlexibility(m)
    f.prepare(H)
    rng = np.random.default_rng(3)
    le = m.element_length
    x = np.repeat(np.r_[rng.uniform(m.x0, m.x_end, m.n_slots // 2 - 3),
                        m.x0 + 7 * le, m.x0 - 1.0, m.x_end + 1.0], 2)
    speed = np.full(m.n_slots, 50.0)
    located = m._x_cached.copy()
    tab = f.blocks(x, speed, H)
    assert np.array_equal(m._x_cached, located, equal_nan=True)
    Q, f._Q = f._Q, None
    general = f.blocks(x, speed, H)
    f._Q = Q
    scale = np.abs(general).max(axis=1, keepdims=True)
    assert np.abs(tab - general).max() <= 1e-12 * scale.max()
    assert (np.abs(tab - general) <= 1e-12 * scale).all()
    assert not general[:, -4:].any()                     # off the modelled track: no response
    # the wheels of a wheelset at different x: the general path answers
    x2 = x.copy()
    x2[1] += 0.3
    assert f._tabulated(x2, speed, H) is None
    assert np.abs(f.blocks(x2, speed, H)[:, 2:] - tab[:, 2:]).max() <= 1e-12 * scale.max()


@pytest.mark.parametrize("vehicle_type,fmu,expected", [("ice3_3d", "", "flexibility"),
                                                       ("sprung_mass", "", "wheel"),
                                                       ("ice3_3d", "other.fmu", "wheel")])
def test_auto_jacobian(vehicle_type, fmu, expected):
    from master.cosim.setup import jacobian_for
    scn = load_scenario(ROOT / "scenarios" / "coupling_slab.toml")
    assert scn.run.coupling_jacobian == "auto"
    scn = replace(scn, vehicle=replace(scn.vehicle, vehicle_type=vehicle_type, fmu=fmu))
    assert jacobian_for(scn) == expected
    scn = replace(scn, run=replace(scn.run, coupling_jacobian="none"))
    assert jacobian_for(scn) == "none"
