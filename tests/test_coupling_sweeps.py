"""Fewer IQN-ILS sweeps with the "flexibility" Jacobian (issue 23): the Broyden update of the
vehicle's stiffness, the reduced (vehicle-only) Newton refinement of the first update and the
learned coupling of neighbouring wheelsets; the same converged answer in 2 sweeps per step."""
from __future__ import annotations

import numpy as np
import pytest

from master.cosim.algorithms import FixedPoint, WheelsetNewton, make_algorithm
from master.cosim.exchange import Exchange
from master.excitation.composite import make_profile
from master.paths import ROOT
from master.reference import models_for
from master.scenario.load import load_scenario

H = 1e-3
TOL = 1e-8          # m: coupling_tol of the scenarios
K_HERTZ = 1.3e9     # N/m: linearised wheel–rail contact stiffness of the 3D car (measured dF/dr)


def test_secant_update_meets_the_secant_condition():
    rng = np.random.default_rng(1)
    nw = 6
    wn = WheelsetNewton(secant_update=True)
    wn.K = rng.normal(size=(nw, 2, 8)) * 1e9
    wn._dead = {2}                                   # a rail row the vehicle ignores:
    wn.K[:, :, [2, 6]] = 0.0                         # zero columns, as the differences give
    K0 = wn.K.copy()
    r0 = rng.normal(size=(4, nw)) * 1e-5
    dr = rng.normal(size=(4, nw)) * 1e-6
    dr[:2, 5] = 1e-9                                 # wheel 5 hardly moved: left alone
    dr[2:, 5] = 1e-9
    r1 = r0 + dr
    F0, F1 = rng.normal(size=(2, nw)), rng.normal(size=(2, nw))
    wn.secant([r0, r1], [F0, F1], H)
    partner = np.arange(nw) ^ 1
    s = np.concatenate([dr, dr[:, partner]]).T
    moved = np.arange(nw) != 5
    lhs = np.einsum("wij,wj->wi", wn.K, s)[moved]
    y = (F1 - F0).T[moved]
    assert np.abs(lhs - y).max() < 1e-9 * np.abs(y).max()
    assert np.array_equal(wn.K[5], K0[5])
    assert np.array_equal(wn.K[:, :, [2, 6]], K0[:, :, [2, 6]])


def test_bridge_response_is_the_wheelset_flexibility():
    rng = np.random.default_rng(2)
    nw = 8
    flex, dF = rng.normal(size=(16, nw)), rng.normal(size=(2, nw))
    ref = np.zeros((4, nw))
    for i in range(nw):
        own, par = flex[:8, i].reshape(4, 2), flex[8:, i].reshape(4, 2)
        ref[:, i] = own @ dF[:, i] + par @ dF[:, i ^ 1]
    assert np.allclose(WheelsetNewton.bridge_response(flex, dF), ref, rtol=1e-13, atol=0)


def test_neighbours_pair_the_wheelsets_of_a_bogie():
    # one ICE-3 car: two bogies of 2.5 m wheelbase, 17.375 m apart (wheel pairs left/right)
    x = np.array([207.83, 207.83, 205.33, 205.33, 190.46, 190.46, 187.96, 187.96])
    nb = FixedPoint()._neighbours(x)
    assert nb.tolist() == [2, 3, 0, 1, 6, 7, 4, 5]
    assert FixedPoint()._neighbours(np.array([0.0, 0.0, 10.0, 10.0])).tolist() == [-1] * 4


def test_learned_cross_compliance_recovers_the_missing_part():
    # a bridge whose response is the wheelset flexibility plus a neighbour term: the sweeps'
    # force changes over a few steps determine the neighbour compliance
    rng = np.random.default_rng(3)
    x = np.array([10.0, 10.0, 7.5, 7.5])
    fp = FixedPoint(accelerator="iqn-ils", jacobian="flexibility")
    fp._nb = fp._neighbours(x)
    fp._flex = rng.normal(size=(16, 4)) * 1e-9
    Cx = rng.normal(size=(4, 4, 2)) * 5e-12          # (wheel, rail row, neighbour's force)
    for _ in range(6):
        F = [rng.normal(size=(2, 4)) * 1e4 for _ in range(2)]
        r = [WheelsetNewton.bridge_response(fp._flex, f)
             + np.einsum("wij,jw->iw", Cx, f[:, fp._nb]) for f in F]
        fp._learn_cross(r, F)
    assert np.abs(fp._cx - Cx).max() < 1e-4 * np.abs(Cx).max()


def _crossing(alg, steps):
    """In process: coupling_slab (one 3D car, slab track, 5 mm bump) for ``steps`` steps;
    the sweeps of each step and the rail z / wheel Fz histories."""
    scn = load_scenario(ROOT / "scenarios" / "coupling_slab.toml")
    vehicle, bridge = models_for(scn)
    ex = Exchange(vehicle, bridge, make_profile(scn), scn.run.t0, H)
    ex.initialize()
    sweeps, z, Fz = [], [], []
    for n in range(steps):
        it0 = alg.iterations
        alg.step(ex, n)
        ex.check(n + 1)
        sweeps.append(alg.iterations - it0)
        z.append(ex.rail[1].copy())
        Fz.append(ex.wheels[2].copy())
    return np.array(sweeps), np.array(z), np.array(Fz)


def test_two_sweeps_per_step_over_the_bump_with_the_same_answer():
    # the first wheel reaches the bump near step 315, the last leaves it near step 760
    steps = 800
    old = make_algorithm("iqn-ils", tol=TOL, predictor=1, jacobian="flexibility")
    old.inner, old.cross, old.newton.secant_update = 0, False, False
    s_old, z_old, F_old = _crossing(old, steps)
    new = make_algorithm("iqn-ils", tol=TOL, predictor=1, jacobian="flexibility")
    s_new, z_new, F_new = _crossing(new, steps)
    # measured over steps 50-800: 2.52 sweeps per step before (3 wherever the first residual
    # exceeds ~4 µm), 2.00 with the refinement (no step of 3+)
    assert s_old[50:].mean() > 2.2
    assert s_new[50:].mean() <= 2.01
    # both runs converged to TOL at every step: the rail states agree to a few TOL (measured
    # 1.3e-8 m at most, peaks 7e-9 m of 1.6 mm) and the wheel forces to the contact stiffness
    # times that (K_HERTZ ≈ 1.3e9 N/m, the vehicle's dFz/drail_z; measured 9.7 N of 1.0e5 N)
    assert np.abs(z_new - z_old).max() < 3 * TOL
    assert np.abs(np.abs(z_new).max() - np.abs(z_old).max()) < 3 * TOL
    assert np.abs(F_new - F_old).max() < 2 * K_HERTZ * TOL


@pytest.mark.parametrize("flag", ["inner", "cross"])
def test_the_refinement_is_what_removes_the_third_sweep(flag):
    # either part alone leaves third sweeps on the bump (the Hertz curvature without the
    # vehicle-only iteration; the bogie's rail coupling without the learned compliance)
    # measured: 2.41 sweeps per step without the vehicle-only iteration, 2.33 without the
    # learned coupling
    alg = make_algorithm("iqn-ils", tol=TOL, predictor=1, jacobian="flexibility")
    setattr(alg, flag, 0 if flag == "inner" else False)
    s, _, _ = _crossing(alg, 800)
    assert s[50:].mean() > 2.03
