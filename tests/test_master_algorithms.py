"""The master's algorithms with mock slaves: call order and data flow checked exactly."""
import numpy as np
import pytest

from master.cosim.exchange import Exchange
from master.cosim.algorithms import FixedPoint, GaussSeidel, Jacobi
from master.cosim.loop import simulate
from master.errors import CouplingError
from master.cosim.observers import Recorder
from master.excitation.profiles import GridProfile


class MockVehicle:
    """Each step k (1-based) outputs Fz = -1000·k on both wheels and records the rail
    value it received; rail and outputs are tagged so the data flow can be traced."""

    def __init__(self, log, speed=10.0, q=None):
        self.log, self.speed = log, speed
        self.n_wheels, self.n_cars = 2, 1
        self.x0 = np.array([5.0, 5.0])
        self.k = 0
        self.t = 0.0
        self.q = q
        self.seen_rail = []

    def init_begin(self, t0):
        self.t = t0
        self.log.append(("V.init_begin",))

    def set_inputs(self, u):
        self.log.append(("V.set", float(u[1, 0])))
        self.u = u.copy()

    def get_outputs(self):
        self.log.append(("V.get",))
        x = self.x0 + self.speed * self.t
        fz = np.full(2, -1000.0 * self.k - 500.0)
        q = -fz if self.q is None else self.q(self.k)
        return np.vstack([x, np.zeros(2), fz, q, np.zeros(2)]), np.zeros((2, 1))

    def init_end(self):
        self.log.append(("V.init_end",))

    def do_step(self, t, h):
        self.log.append(("V.step", round(t, 12)))
        self.seen_rail.append(float(self.u[1, 0]))
        self.k += 1
        self.t = t + h

    def get_state(self):
        return (self.k, self.t)

    def set_state(self, s):
        self.k, self.t = s


class MockBridge:
    """Each step outputs rail_z = -1e-6·|Fz received| (a linear spring), tagging flow."""

    def __init__(self, log):
        self.log = log
        self.n_spans = 1
        self.fz = np.zeros(2)
        self.rz = 0.0
        self.seen_fz = []

    def init_begin(self, t0, nw):
        self.log.append(("B.init_begin",))

    def set_inputs(self, x, Fy, Fz):
        self.log.append(("B.set", float(Fz[0])))
        self.fz = np.array(Fz, dtype=float)
        self.x = np.array(x, dtype=float)

    def get_outputs(self):
        self.log.append(("B.get",))
        rail = np.zeros((4, 2))
        rail[1] = self.rz if self.rz else 1e-6 * self.fz[0]
        return rail, np.zeros((4, 1))

    def init_end(self):
        self.log.append(("B.init_end",))

    def do_step(self, t, h):
        self.log.append(("B.step", round(t, 12)))
        self.seen_fz.append(float(self.fz[0]))
        self.rz = 1e-6 * self.fz[0]

    def get_state(self):
        return (self.rz, self.fz.copy())

    def set_state(self, s):
        self.rz, self.fz = s[0], s[1].copy()


def run(algorithm, n_steps=3, **kw):
    log = []
    v, b = MockVehicle(log, **kw), MockBridge(log)
    ex = Exchange(v, b, GridProfile.zero(), 0.0, 0.01)
    simulate(ex, algorithm, n_steps)
    return log, v, b, ex


def step_log(log):
    start = max(i for i, e in enumerate(log) if e[0] == "B.init_end") + 3  # after init reads
    return [e[0] for e in log[start:]]


def test_gauss_seidel_vehicle_first_order_and_data():
    log, v, b, ex = run(GaussSeidel(vehicle_first=True))
    assert step_log(log) == ["V.set", "V.step", "V.get", "B.set", "B.step", "B.get"] * 3
    # the bridge at step n gets the forces the vehicle computed in the same step (t_{n+1})
    assert b.seen_fz == [-1500.0, -2500.0, -3500.0]
    # the vehicle at step n gets the rail from the bridge's previous step (t_n)
    assert v.seen_rail == pytest.approx([-500e-6, -1500e-6, -2500e-6], abs=1e-15)


def test_gauss_seidel_bridge_first_order_and_data():
    log, v, b, ex = run(GaussSeidel(vehicle_first=False))
    assert step_log(log) == ["B.set", "B.step", "B.get", "V.set", "V.step", "V.get"] * 3
    assert b.seen_fz == [-500.0, -1500.0, -2500.0]        # forces of t_n
    assert v.seen_rail == pytest.approx([-500e-6, -1500e-6, -2500e-6], abs=1e-15)  # rail of t_{n+1}


def test_jacobi_order_and_data():
    log, v, b, ex = run(Jacobi())
    assert step_log(log) == ["V.set", "B.set", "V.step", "B.step", "V.get", "B.get"] * 3
    assert b.seen_fz == [-500.0, -1500.0, -2500.0]        # both lag by one step
    assert v.seen_rail == pytest.approx([-500e-6, -500e-6, -1500e-6], abs=1e-15)


def test_integer_time_and_kinematic_positions():
    log, v, b, ex = run(GaussSeidel(), n_steps=3)
    times = [e[1] for e in log if e[0] == "V.step"]
    assert times == [0.0, 0.01, 0.02]
    assert b.x[0] == 5.0 + 10.0 * 3 * 0.01


def test_static_initialization_is_a_fixed_point():
    log, v, b, ex = run(GaussSeidel(), n_steps=0)
    # the vehicle's inputs after initialization carry the bridge's static deflection
    assert ex.u[1, 0] == pytest.approx(1e-6 * -500.0)
    assert log[-4:] == [("V.init_end",), ("B.init_end",), ("V.get",), ("B.get",)]


def test_fixed_point_rolls_back_and_converges():
    log, v, b, ex = run(FixedPoint(tol=1e-15), n_steps=2)
    # converged: the vehicle's last sweep saw the rail of its own forces at t_{n+1}
    assert v.k == 2
    sweeps = [e for e in log if e[0] == "V.step"]
    assert len(sweeps) > 2


def test_nan_stops_with_coupling_error_naming_wheel_and_variable():
    q = lambda k: np.array([1.0, np.nan]) if k >= 2 else np.array([1.0, 1.0])  # noqa: E731
    with pytest.raises(CouplingError) as ei:
        run(GaussSeidel(), n_steps=5, q=q)
    e = ei.value
    assert (e.wheel, e.variable) == (2, "wheel[2].Q")
    assert e.time == pytest.approx(0.02)


def test_contact_loss_not_allowed():
    q = lambda k: np.array([-5.0, 1.0]) if k == 3 else np.array([1.0, 1.0])  # noqa: E731
    log = []
    ex = Exchange(MockVehicle(log, q=q), MockBridge(log), GridProfile.zero(), 0.0, 0.01)
    rec = Recorder()
    with pytest.raises(CouplingError) as ei:
        simulate(ex, GaussSeidel(), 10, [rec])
    assert ei.value.wheel == 1 and "contact loss" in str(ei.value)
    # what was computed before the failure is kept
    assert rec.steps_done == 2 and rec.count == 3 and len(rec.t) == 3
    ex2 = Exchange(MockVehicle([], q=q), MockBridge([]), GridProfile.zero(), 0.0, 0.01,
                   allow_contact_loss=True)
    simulate(ex2, GaussSeidel(), 10)


def test_recorder_peaks_cover_unrecorded_steps():
    log = []
    ex = Exchange(MockVehicle(log), MockBridge(log), GridProfile.zero(), 0.0, 0.01)
    rec = Recorder(every=4)
    simulate(ex, GaussSeidel(), 6, [rec])
    assert list(rec.t) == pytest.approx([0.0, 0.04])
    assert rec.q_max[0] == pytest.approx(6500.0)  # the step-6 value, never recorded
