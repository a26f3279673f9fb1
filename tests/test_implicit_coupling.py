"""FMU state save/restore and implicit coupling with rollback (issue 9)."""
import numpy as np
import pytest

from bridge_fmu.slab import SlabParams, SlabTrackBridge
from master.fmi.contract import check_bridge, check_vehicle
from master.cosim.exchange import Exchange
from master.cosim.algorithms import FixedPoint, GaussSeidel
from master.cosim.loop import simulate
from master.errors import CouplingError
from master.fmi.instance import FmuInstance
from master.cosim.observers import Recorder
from master.excitation.profiles import GridProfile, harmonic_profile
from master.fmi.slaves import FmuBridge, FmuVehicle, ModelBridge, ModelVehicle
from vehicle_fmu.factory import build_vehicle

pytestmark = pytest.mark.fmu

VEHICLE = dict(vehicle_type="sprung_mass", n_cars=1, speed=200 / 3.6, x_front=190.0, config="",
               train="ice3")
SLAB = dict(n_spans=1, span_length=32.5, pier_height=14.0, bridge_start=200.2, track="slab",
            girder_E=3.45e10, girder_A=8.705, girder_Iy=10.811, girder_Iz=80.945, girder_rho=2650.0,
            damping_ratio=0.03, config="")


def _fmu_run(fmus, algorithm, n_steps, bridge_params=SLAB, profile=None, h=1e-3):
    with FmuInstance(check_vehicle(fmus["vehicle"])) as vf, FmuInstance(check_bridge(fmus["bridge"])) as bf:
        ex = Exchange(FmuVehicle(vf, VEHICLE), FmuBridge(bf, bridge_params, 1),
                      profile or GridProfile.zero(), 0.0, h)
        rec = Recorder()
        simulate(ex, algorithm, n_steps, [rec])
    return rec


def test_restore_then_redo_is_bit_identical(fmus):
    """pythonfmu's default state holds the registered variables only; ours holds the
    model's numpy state too, so a step redone after a restore repeats exactly."""
    prof = harmonic_profile(7.0, 1e-3, 150.0, 400.0)
    with FmuInstance(check_vehicle(fmus["vehicle"])) as vf, FmuInstance(check_bridge(fmus["bridge"])) as bf:
        v, b = FmuVehicle(vf, VEHICLE), FmuBridge(bf, SLAB, 1)
        ex = Exchange(v, b, prof, 0.0, 1e-3)
        simulate(ex, GaussSeidel(), 0)
        for n in range(30):       # get off the static state first
            FixedPoint(tol=1e-12, accelerator="iqn-ils").step(ex, n)
        sv, sb = v.get_state(), b.get_state()
        rail0 = ex.rail.copy()
        first = []
        for n in range(30, 35):
            GaussSeidel().step(ex, n)
            first.append((ex.wheels.copy(), ex.rail.copy(), ex.spans.copy()))
        v.set_state(sv)
        b.set_state(sb)
        ex.rail = rail0
        for n, (w, r, s) in zip(range(30, 35), first):
            GaussSeidel().step(ex, n)
            assert np.array_equal(ex.wheels, w) and np.array_equal(ex.rail, r) \
                and np.array_equal(ex.spans, s), n


def test_gauss_seidel_fails_on_the_slab_track_where_implicit_coupling_converges(fmus):
    """A 2.4 t unsprung mass rigidly on a light rail is a strong added-mass coupling:
    explicit exchange loses contact within a few steps at any step size; Aitken and
    IQN-ILS converge to the same solution."""
    with pytest.raises(CouplingError, match="contact loss"):
        _fmu_run(fmus, GaussSeidel(), 40)
    with pytest.raises(CouplingError, match="did not converge"):
        _fmu_run(fmus, FixedPoint(tol=1e-12, max_iter=30), 40)
    iqn = FixedPoint(tol=1e-12, accelerator="iqn-ils")
    ait = FixedPoint(tol=1e-12, accelerator="aitken")
    a, b = _fmu_run(fmus, iqn, 40), _fmu_run(fmus, ait, 40)
    # both stop at a rail residual of 1e-12 m; through the ~1e9 N/m stiffness of the
    # wheel on its rail that leaves up to ~1e-3 N, 1e-8 of the wheel load
    scale = np.abs(a.wheels[:, 2]).max()
    assert np.max(np.abs(a.wheels[:, 2] - b.wheels[:, 2])) < 1e-7 * scale
    assert iqn.iterations < ait.iterations, (iqn.iterations, ait.iterations)
    assert iqn.rollbacks == iqn.iterations - 40


def test_implicit_coupling_through_fmus_equals_the_monolithic_reference(fmus):
    """Converged implicit coupling through the FMUs reproduces the same models coupled
    in process and iterated to convergence."""
    n = 25
    fmu = _fmu_run(fmus, FixedPoint(tol=1e-13, accelerator="iqn-ils"), n)
    veh = build_vehicle("sprung_mass", 1, VEHICLE["speed"], VEHICLE["x_front"], {})
    br = SlabTrackBridge(SlabParams.from_toml({}, n_spans=1, bridge_start=200.2), veh.n_wheels)
    ex = Exchange(ModelVehicle(veh), ModelBridge(br, 1), GridProfile.zero(), 0.0, 1e-3)
    rec = Recorder()
    simulate(ex, FixedPoint(tol=1e-13, accelerator="iqn-ils"), n, [rec])
    scale = np.abs(rec.wheels[:, 2]).max()
    np.testing.assert_allclose(fmu.wheels[:, 2], rec.wheels[:, 2], rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(fmu.rail[:, 1], rec.rail[:, 1], rtol=0,
                               atol=1e-8 * np.abs(rec.rail[:, 1]).max())


def test_run_keeps_the_wheels_on_the_modelled_slab_track(fmus, tmp_path, logs):
    """A free vibration that would take the front wheel off the exit approach is cut
    short with a warning (beyond, a rigid undeflected rail would meet the wheel with a
    step of its static deflection)."""
    from master.crossing import run
    from master.scenario.load import scenario_from_dict
    scn = scenario_from_dict({
        "run": {"macro_step": 1e-3, "output_interval": 1e-3, "free_vibration": 5.0,
                "coupling": "iqn-ils"},
        "vehicle": {"vehicle_type": "moving_loads", "n_cars": 1, "speed_kmh": 200.0, "x_front": 190.0},
        "bridge": {"n_spans": 1, "track": "slab", "bridge_start": 200.2,
                   "config": str(_short_approach(tmp_path))}}, tmp_path / "s.toml")
    res = run(scn, progress=False)
    assert res.ok, res.error
    assert any("free vibration shortened" in m for m in logs), logs
    x_front_end = float(res.dataset["wheel_x"].values[-1].max())
    end = 200.2 + 32.5 + 39.0
    assert x_front_end <= end and x_front_end > end - 1.0, x_front_end


def _short_approach(tmp_path):
    cfg = tmp_path / "slab.toml"
    cfg.write_text("[track]\napproach_length = 39.0\n")  # 60 fastener bays each side
    return cfg


def test_predictor_changes_the_cost_not_the_converged_answer(fmus):
    """The first guess of each step's iterations (extrapolation order 0, 1, 2) only
    changes where IQN-ILS starts: converged to tol = 1e-11 m in rail displacement, the
    displacements agree to 100 tol and the velocities (Newmark: v1 = 2/h (u1 - u0) - v0)
    to 5 (2/h) tol. (The sweeps it saves depend on the case: 6.66 -> 6.00 per step with
    order 1 on the 8-car paper case, none on this one-car case.)"""
    TOL = 1e-11
    prof = harmonic_profile(7.0, 1e-3, 150.0, 400.0)
    recs, sweeps = {}, {}
    for order in (0, 1, 2):
        alg = FixedPoint(tol=TOL, max_iter=60, accelerator="iqn-ils", predictor=order)
        recs[order] = _fmu_run(fmus, alg, 150, profile=prof)
        sweeps[order] = alg.iterations
    for order in (1, 2):
        tol, h = 1e-11, 1e-3
        for name in ("rail", "spans"):
            a, b = getattr(recs[order], name), getattr(recs[0], name)
            np.testing.assert_allclose(a[:, :2], b[:, :2], rtol=0, atol=100 * tol, err_msg=name)
            np.testing.assert_allclose(a[:, 2:], b[:, 2:], rtol=0, atol=5 * 2 / h * tol,
                                       err_msg=name)
    assert all(n >= 2 * 150 for n in sweeps.values()), sweeps   # really iterated
    with pytest.raises(Exception, match="predictor"):
        FixedPoint(predictor=3)


def test_wheel_jacobian_model_changes_the_cost_not_the_converged_answer(fmus):
    """IQN-ILS with the learned per-wheel secant Jacobian outside its subspace
    (``jacobian = "wheel"``) converges to the same rail state as plain IQN-ILS (the
    identity there) within the tolerance's reach — displacements to 100 tol, velocities
    to 5 (2/h) tol as in the predictor test — and with fewer sweeps: the model only
    changes the path. (8-car paper case: 5.8 -> 3.05 sweeps per step; README, coupling.)"""
    TOL, h, n = 1e-11, 1e-3, 150
    prof = harmonic_profile(7.0, 1e-3, 150.0, 400.0)
    recs, sweeps = {}, {}
    for jac in ("none", "wheel"):
        alg = FixedPoint(tol=TOL, max_iter=60, accelerator="iqn-ils", predictor=1, jacobian=jac)
        recs[jac] = _fmu_run(fmus, alg, n, profile=prof)
        sweeps[jac] = alg.iterations
    for name in ("rail", "spans"):
        a, b = getattr(recs["wheel"], name), getattr(recs["none"], name)
        np.testing.assert_allclose(a[:, :2], b[:, :2], rtol=0, atol=100 * TOL, err_msg=name)
        np.testing.assert_allclose(a[:, 2:], b[:, 2:], rtol=0, atol=5 * 2 / h * TOL, err_msg=name)
    assert sweeps["wheel"] < 0.8 * sweeps["none"], sweeps
    with pytest.raises(Exception, match="Jacobian model"):
        FixedPoint(accelerator="iqn-ils", jacobian="full")
