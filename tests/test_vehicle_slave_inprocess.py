"""The vehicle FMU's slave class (vehicle_fmu.vehicle_slave.TtbiVehicle) in process, no FMU built.

PythonFMU slaves are plain objects (``Fmi2Slave.__init__`` takes ``instance_name``,
``resources``, ``visible``): without resources the slave has the default 128 wheel slots. The
FMI calls are made in the FMI 2.0 order (parameters, initialization mode, inputs, steps) by value
reference, as a master would; the outputs are checked against physics (static wheel loads sum to
the train's weight) and against the model stepped directly (the slave is a thin map: equal bit for
bit).
"""
import numpy as np
import pytest

from vehicle_fmu import interface as ifc
from vehicle_fmu.base import INPUT_ROWS
from vehicle_fmu.factory import build_vehicle
from vehicle_fmu.ice3 import CarParams
from vehicle_fmu.models import ice3_sprung_mass_defaults
from vehicle_fmu.trains import G, ice3
from vehicle_fmu.vehicle_slave import DEFAULT_SLOTS, TtbiVehicle

H = 1e-3
SPEED = 250 / 3.6


def make_slave(vehicle_type, n_cars, speed=SPEED, x_front=0.0):
    """A slave with its parameters set and in initialization mode; returns (slave, {name: vr})."""
    s = TtbiVehicle(instance_name="inprocess", resources=None)
    vr = {v.name: v.value_reference for v in s.vars.values()}
    s.set_string([vr[ifc.VEHICLE_TYPE]], [vehicle_type])
    s.set_integer([vr[ifc.N_CARS]], [n_cars])
    s.set_real([vr[ifc.SPEED], vr[ifc.X_FRONT]], [speed, x_front])
    s.setup_experiment(0.0, None, None)
    s.enter_initialization_mode()
    return s, vr


def block(vr, group, name, n):
    return [vr[v] for v in ifc.slot_names(group, name, n)]


def irregularity(t, x, nw):
    """Inputs (8, nw) at time t for wheels at x (m): a 1 mm lateral and 0.5 mm vertical
    irregularity of 20 m wavelength with its rates (m, m/s)."""
    u = np.zeros((len(INPUT_ROWS), nw))
    k = 2 * np.pi / 20.0
    u[4] = 1e-3 * np.sin(k * x)
    u[5] = 0.5e-3 * np.cos(k * x)
    u[6] = 1e-3 * k * SPEED * np.cos(k * x)
    u[7] = -0.5e-3 * k * SPEED * np.sin(k * x)
    return u


def set_inputs(s, vr, u):
    nw = u.shape[1]
    for row, name in zip(u, ifc.WHEEL_INPUTS):
        s.set_real(block(vr, ifc.WHEEL, name, nw), row.tolist())


def wheel_output(s, vr, name, n=DEFAULT_SLOTS):
    return np.array(s.get_real(block(vr, ifc.WHEEL, name, n)))


def train_weight(vehicle_type, n_cars):
    """Weight of the train (N): ICE-3 Table 4 masses per car."""
    if vehicle_type == "sprung_mass":
        d = ice3_sprung_mass_defaults(n_cars)
        return float(np.sum(d["sprung_mass"] + d["unsprung_mass"]) * G)
    cars = [CarParams.of(kind) for kind in ice3(n_cars).car_types]
    return sum((p.m_c + 2 * p.m_t + 4 * p.m_w) * G for p in cars)


def weight_tolerance(vehicle_type, n_cars):
    """Absolute tolerance (N) of the static sum: sprung masses are exact (P = (ms + mu) g at rest,
    round-off only); the 3D train's static solve stops at a residual of 1e-7 P0 per DOF
    (ice3.dynamics ``_newton_static``, P0 the largest static wheel load), 7 vertical DOFs per car
    (3 bodies, 4 wheelsets), so |ΣQ - W| <= 7 n_cars 1e-7 P0 (~0.05 N per car; measured 7e-9 N
    for 8 cars)."""
    if vehicle_type == "sprung_mass":
        return 1e-12 * train_weight(vehicle_type, n_cars)
    P0 = max(CarParams.of(kind).wheel_load for kind in ("tractor", "trailer"))
    return 7 * n_cars * 1e-7 * P0


@pytest.mark.parametrize("vehicle_type, n_cars", [("sprung_mass", 8), ("ice3_3d", 8)])
def test_static_wheel_loads_sum_to_the_train_weight(vehicle_type, n_cars):
    s, vr = make_slave(vehicle_type, n_cars)
    s.exit_initialization_mode()
    nw = s.get_integer([vr[ifc.N_WHEELS]])[0]
    assert nw == 8 * n_cars  # 4 wheelsets per car
    assert s.get_integer([vr[ifc.N_CAR_OUTPUTS]])[0] == n_cars
    weight = train_weight(vehicle_type, n_cars)
    for n in range(5):
        assert s.do_step(n * H, H) is True
        Q = wheel_output(s, vr, "Q")
        assert np.all(Q[nw:] == 0.0) and np.all(Q[:nw] > 0)
        assert Q.sum() == pytest.approx(weight, rel=0, abs=weight_tolerance(vehicle_type, n_cars))
        assert np.array_equal(wheel_output(s, vr, "Fz")[:nw], -Q[:nw])
    x = wheel_output(s, vr, "x")[:nw]
    offsets = ice3(n_cars).axle_offsets
    assert np.allclose(x, 5 * H * SPEED - np.repeat(offsets, 2), rtol=0, atol=1e-12)
    assert s._failed is None


@pytest.mark.parametrize("vehicle_type, n_cars", [("sprung_mass", 8), ("ice3_3d", 2)])
def test_slave_steps_like_the_model(vehicle_type, n_cars):
    """Under an irregularity the slave's outputs equal those of the model built and stepped
    directly, bit for bit (wheel forces, car accelerations, monitors)."""
    s, vr = make_slave(vehicle_type, n_cars, x_front=3.0)
    m = build_vehicle(vehicle_type, n_cars, SPEED, 3.0, {})
    nw, nc = m.n_wheels, m.n_cars
    u0 = irregularity(0.0, m.wheel_x(0.0), nw)
    set_inputs(s, vr, u0)
    s.exit_initialization_mode()
    m.initialize(0.0, u0)
    for n in range(20):
        t1 = (n + 1) * H
        u = irregularity(t1, m.wheel_x(t1), nw)
        set_inputs(s, vr, u)
        assert s.do_step(n * H, H) is True
        m.step(n * H, H, u)
    for name in ("Fy", "Fz", "Q", "Yf"):
        assert np.array_equal(wheel_output(s, vr, name)[:nw], getattr(m, name)), name
    for name in ifc.CAR_OUTPUTS:
        got = np.array(s.get_real(block(vr, ifc.CAR, name, nc)))
        assert np.array_equal(got, getattr(m, "car_" + name)), name
    if vehicle_type == "ice3_3d":
        for name in ifc.WHEEL_MONITORS:
            assert np.array_equal(wheel_output(s, vr, name)[:nw], getattr(m, name)), name
        H_out = np.array(s.get_real(block(vr, ifc.AXLE, "H", m.n_axles)))
        assert np.array_equal(H_out, m.H)
        assert np.any(wheel_output(s, vr, "Yf")[:nw] > 0)  # the lateral irregularity acts
    assert s._failed is None


def test_unknown_vehicle_type_fails_the_instance_with_the_reason():
    """A bad parameter does not raise into the FMI layer: the call returns and the instance
    records the failure (fmi_base.guarded), with the factory's message."""
    s, vr = make_slave("no_such_train", 8)
    s.exit_initialization_mode()
    assert s._failed is not None and "vehicle_type: unknown 'no_such_train'" in s._failed
    assert s.do_step(0.0, H) is False
