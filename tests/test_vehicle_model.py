"""Unit tests of the pure vehicle models (vehicle_fmu.trains, base, models, factory)."""

import numpy as np
import pytest

from vehicle_fmu.base import INPUT_ROWS, VehicleConfigError
from vehicle_fmu.factory import build_vehicle
from vehicle_fmu.models import MovingLoads, SprungMass, ice3_sprung_mass_defaults
from vehicle_fmu.trains import G, TRAIN_NAMES, get_train

# ---------------------------------------------------------------------------------------------
# layouts

# Hand-derived from EN 1991-2 Annex E (Table E.1, Figure E.1): n_axles = 2N + 14 (2 x 4 power-car
# axles, 2 x 2 end-coach bogie axles, N + 1 articulated bogies), first-to-last axle
# 2 * (17 + 3.525 + 1.5) + (N + 2) D = 44.05 + (N + 2) D.
HSLM_EXPECTED = {  # name: (n_axles, length m, P N)
    "HSLM-A1": (50, 404.05, 170e3), "HSLM-A2": (48, 405.05, 200e3),
    "HSLM-A3": (46, 404.05, 180e3), "HSLM-A4": (44, 401.05, 190e3),
    "HSLM-A5": (42, 396.05, 170e3), "HSLM-A6": (40, 389.05, 180e3),
    "HSLM-A7": (40, 404.05, 190e3), "HSLM-A8": (38, 394.05, 190e3),
    "HSLM-A9": (36, 382.05, 210e3), "HSLM-A10": (36, 395.05, 210e3),
}


@pytest.mark.parametrize("name", list(HSLM_EXPECTED))
def test_hslm_layout(name):
    n_axles, length, P = HSLM_EXPECTED[name]
    t = get_train(name)
    assert t.n_axles == n_axles, f"{name}: {t.n_axles} axles"
    assert t.length == pytest.approx(length, abs=1e-9), f"{name}: length {t.length}"
    assert np.all(t.axle_loads == P), f"{name}: loads {np.unique(t.axle_loads)}"
    # power car 3 + 11 + 3 m, 3.525 m to the end coach, 3 m end-coach bogie
    np.testing.assert_allclose(t.axle_offsets[:6], [0, 3, 14, 17, 20.525, 23.525], atol=1e-12)
    # symmetric train
    np.testing.assert_allclose(t.length - t.axle_offsets[::-1], t.axle_offsets, atol=1e-9)
    assert t.n_cars == (n_axles - 14) // 2 + 4, t.n_cars  # N + 4


def test_hslm_a1_articulated_bogies():
    t = get_train("HSLM-A1")  # D = 18, d = 2: first articulated bogie centre 22.025 + 18
    np.testing.assert_allclose(t.axle_offsets[6:10], [39.025, 41.025, 57.025, 59.025],
                               atol=1e-12)


def test_ice3_layout_and_loads():
    t = get_train("ice3")
    assert (t.n_axles, t.n_cars) == (32, 8)
    # first axle 2.45 m behind the car front: length 8 * 24.775 - 2 * 2.45
    assert t.length == pytest.approx(8 * 24.775 - 2 * 2.45, abs=1e-9), t.length
    np.testing.assert_allclose(t.axle_offsets[:5], [0, 2.5, 17.375, 19.875, 24.775], atol=1e-12)
    # Table 4 weights: (m_c + 2 m_t + 4 m_w) g / 4
    tractor = (48000 + 2 * 3200 + 4 * 2400) * 9.81 / 4  # 156960 N
    trailer = (44000 + 2 * 2400 + 4 * 2400) * 9.81 / 4  # 143226 N
    expected = np.repeat([tractor] + [trailer] * 6 + [tractor], 4)
    np.testing.assert_allclose(t.axle_loads, expected, rtol=1e-15)
    assert t.weight == pytest.approx((2 * 64000 + 6 * 58400) * 9.81, rel=1e-14), t.weight
    np.testing.assert_array_equal(t.car_of_axle, np.repeat(np.arange(8), 4))
    assert t.car_types[0] == t.car_types[-1] == "tractor" and set(t.car_types[1:-1]) == {"trailer"}


def test_ice3_other_car_counts():
    one = get_train("ICE-3", n_cars=1)
    assert one.n_axles == 4 and one.car_types == ("tractor",)
    three = get_train("ice3", n_cars=3)
    assert three.car_types == ("tractor", "trailer", "tractor")
    assert three.length == pytest.approx(3 * 24.775 - 4.9, abs=1e-9)


def test_get_train_unknown_lists_names():
    with pytest.raises(ValueError) as exc:
        get_train("TGV")
    for name in TRAIN_NAMES:
        assert name in str(exc.value), str(exc.value)


def test_train_arrays_read_only():
    t = get_train("ice3")
    with pytest.raises(ValueError):
        t.axle_offsets[0] = 1.0


# ---------------------------------------------------------------------------------------------
# helpers

def zero_inputs(m):
    return np.zeros((len(INPUT_ROWS), m.n_wheels))


def vertical_inputs(m, r, rd):
    """Inputs with rail surface r and rate rd per wheel, split between rail and irregularity."""
    u = zero_inputs(m)
    u[1], u[5] = 0.3 * r, 0.7 * r  # rail_z, irr_z
    u[3], u[7] = 0.3 * rd, 0.7 * rd  # rail_vz, irr_vz
    return u


def mixed_model(**kw):
    """3 axles: kind A (mu = 0), B (mu > 0 rigid), C (mu > 0, kc > 0)."""
    args = dict(sprung_mass=13600.0, stiffness=444444.0, damping=30000.0,
                unsprung_mass=[0.0, 2400.0, 2400.0], contact_stiffness=[0.0, 0.0, 2e8])
    args.update(kw)
    return SprungMass([0.0, 2.5, 17.0], speed=50.0, x_front=10.0, **args)


def all_models():
    return {
        "moving_loads ice3": build_vehicle("moving_loads", 8, 50.0, 0.0, {}),
        "moving_loads HSLM-A4": build_vehicle("moving_loads", 8, 50.0, 0.0, {},
                                              train="HSLM-A4"),
        "sprung_mass ice3": build_vehicle("sprung_mass", 8, 50.0, 0.0, {}),
        "sprung_mass mixed": mixed_model(),
    }


# ---------------------------------------------------------------------------------------------
# static equilibrium

@pytest.mark.parametrize("key", list(all_models()))
def test_static_wheel_loads(key):
    m = all_models()[key]
    weight = m.axle_loads.sum()
    rng = np.random.default_rng(1)
    # on a displaced, moving rail: the springs still carry exactly their static loads
    m.initialize(0.3, vertical_inputs(m, rng.normal(0, 5e-3, m.n_wheels),
                                      rng.normal(0, 1e-2, m.n_wheels)))
    rel = abs(-m.Fz.sum() - weight) / weight
    assert rel < 1e-12, f"{key}: relative load error {rel:.2e} after initialize"
    np.testing.assert_allclose(m.Fz, -np.repeat(m.axle_loads, 2) / 2, rtol=1e-12)
    # then on a flat rigid rail: stays
    m.initialize(0.0, zero_inputs(m))
    h = 1e-3
    for n in range(200):
        m.step(n * h, h, zero_inputs(m))
    rel = abs(-m.Fz.sum() - weight) / weight
    assert rel < 1e-12, f"{key}: relative load error {rel:.2e} after 200 steps"
    np.testing.assert_array_equal(m.Q, -m.Fz)
    np.testing.assert_array_equal(m.Yf, np.abs(m.Fy))
    assert np.all(m.car_az == 0) and np.all(m.car_ay == 0), (m.car_az, m.car_ay)


def test_outputs_valid_after_construction():
    m = build_vehicle("sprung_mass", 8, 50.0, 0.0, {})
    assert -m.Fz.sum() == pytest.approx(m.axle_loads.sum(), rel=1e-12)


def test_wheel_slots_and_positions():
    m = build_vehicle("moving_loads", 2, 80.0, 100.0, {})
    assert m.n_wheels == 2 * m.n_axles == 16
    x = m.wheel_x(0.5)
    np.testing.assert_allclose(x[0::2], 100.0 + 40.0 - m.axle_offsets, rtol=1e-15)
    np.testing.assert_array_equal(x[0::2], x[1::2])
    # axle a's load shared by wheels 2a, 2a+1
    np.testing.assert_array_equal(m.Fz[0::2] + m.Fz[1::2], -m.axle_loads)


def test_moving_loads_ignore_inputs():
    m = build_vehicle("moving_loads", 8, 50.0, 0.0, {})
    f0 = m.Fz.copy()
    m.step(0.0, 1e-3, np.ones((8, m.n_wheels)))
    np.testing.assert_array_equal(m.Fz, f0)


def test_inputs_shape_checked():
    m = mixed_model()
    with pytest.raises(ValueError, match="shape"):
        m.step(0.0, 1e-3, np.zeros((4, m.n_wheels)))
    # extra (inactive) slots are accepted and ignored
    m.step(0.0, 1e-3, np.zeros((8, 128)))


# ---------------------------------------------------------------------------------------------
# dynamics against frequency responses

def fit_amplitude(t, y, w):
    """Least-squares amplitude of the component of y at angular frequency w (plus a constant)."""
    A = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(np.hypot(coef[0], coef[1]))


def test_harmonic_steady_state_amplitudes():
    """Each axle (kinds A, B, C at three frequencies) under r = A sin(wt) on a rigid rail.

    A/B: base-excited SDOF, |zs| = |H| A with H = (k + iwc)/(k - ms w² + iwc); the dynamic
    contact force is -w² (ms zs + mu r). C: 2-DOF response (K - w² M + iw C) X = [0, kc A].
    h = 1 ms: Newmark average acceleration is the trapezoidal rule, whose steady state equals the
    exact one at the warped frequency (2/h) tan(wh/2), a relative shift (wh)²/12 < 2e-5 here, so
    the 1 % tolerance is loose on the discretisation and tight on modelling errors (a wrong
    damping or mass term moves these amplitudes by > 10 %). 20 s: the sprung transient decays as
    exp(-zeta wn t) ~ exp(-1.1 t), the wheel mode of kind C as exp(-6 t); fit the last 5 s.
    """
    ms, k, c, mu, kc = 13600.0, 444444.0, 30000.0, 2400.0, 2e8
    freqs = np.array([0.5, 0.91, 2.0])  # Hz; 0.91 Hz is the sprung resonance
    kinds = [(0.0, 0.0), (mu, 0.0), (mu, kc)]
    mus = np.repeat([q[0] for q in kinds], 3)
    kcs = np.repeat([q[1] for q in kinds], 3)
    w = np.tile(2 * np.pi * freqs, 3)
    m = SprungMass(np.arange(9.0) * 3.0, ms, k, c, mus, kcs, speed=50.0, x_front=0.0)
    amp, h, T = 1e-3, 1e-3, 20.0
    n_steps = int(round(T / h))
    wheel_w = np.repeat(w, 2)

    def inputs(t):
        return vertical_inputs(m, amp * np.sin(wheel_w * t), amp * wheel_w * np.cos(wheel_w * t))

    m.initialize(0.0, inputs(0.0))
    m.prepare(h)
    keep = int(round(5.0 / h))
    zs = np.empty((keep, 9))
    P = np.empty((keep, 9))
    ts = np.empty(keep)
    for n in range(n_steps):
        t1 = (n + 1) * h
        m.step(n * h, h, inputs(t1))
        j = n - (n_steps - keep)
        if j >= 0:
            ts[j], zs[j], P[j] = t1, m.zs, -(m.Fz[0::2] + m.Fz[1::2]) - m.axle_loads
    for a in range(9):
        wa = w[a]
        if kcs[a] == 0:
            H = (k + 1j * wa * c) / (k - ms * wa ** 2 + 1j * wa * c)
            xs = H * amp
            force = -wa ** 2 * (ms * xs + mus[a] * amp)
        else:
            M = np.diag([ms, mu])
            C = np.array([[c, -c], [-c, c]])
            K = np.array([[k, -k], [-k, k + kc]])
            X = np.linalg.solve(K - wa ** 2 * M + 1j * wa * C, np.array([0.0, kc * amp]))
            xs = X[0]
            force = kc * (amp - X[1])
        got_z = fit_amplitude(ts, zs[:, a], wa)
        got_f = fit_amplitude(ts, P[:, a], wa)
        err_z = abs(got_z - abs(xs)) / abs(xs)
        err_f = abs(got_f - abs(force)) / abs(force)
        label = f"axle {a} kind {m.kind[a]} f={wa / 2 / np.pi:.2f} Hz"
        assert err_z < 0.01, f"{label}: |zs| {got_z:.6e} vs {abs(xs):.6e} (err {err_z:.2e})"
        assert err_f < 0.01, f"{label}: |dP| {got_f:.6e} vs {abs(force):.6e} (err {err_f:.2e})"
    # car_az of config-defined axles: each axle is its own car
    np.testing.assert_array_equal(m.car_az, m.sprung_az)


def test_newmark_energy_conserved_undamped():
    """Average-acceleration Newmark conserves the energy of an undamped linear system exactly
    (up to round-off: ~1e-16 per step, 5000 steps -> bound 1e-10)."""
    m = mixed_model(damping=0.0)
    h = 2e-3
    m.initialize(0.0, zero_inputs(m))
    s = m.get_state()
    s["zs"] += 0.01
    s["zu"][2] -= 1e-4  # kind C wheel displaced too
    # consistent initial accelerations (Newmark conserves energy only from a consistent start)
    s["as_"] = -m.k * (s["zs"] - s["zu"]) / m.ms
    s["au"][2] = (-m.k[2] * (s["zu"][2] - s["zs"][2]) - m.kc[2] * s["zu"][2]) / m.mu[2]
    m.set_state(s)
    e0 = m.energy()
    zmin = np.inf
    drift = 0.0
    for n in range(5000):
        m.step(n * h, h, zero_inputs(m))
        drift = max(drift, abs(m.energy() - e0) / e0)
        zmin = min(zmin, m.zs.min())
    assert zmin < -0.009, f"no oscillation: min zs {zmin}"
    assert drift < 1e-10, f"relative energy drift {drift:.2e}"


def test_car_az_is_mean_over_car_axles():
    m = build_vehicle("sprung_mass", 3, 50.0, 0.0, {})
    rng = np.random.default_rng(3)
    m.step(0.0, 1e-3, vertical_inputs(m, rng.normal(0, 1e-3, m.n_wheels), np.zeros(m.n_wheels)))
    np.testing.assert_allclose(m.car_az, m.sprung_az.reshape(3, 4).mean(axis=1), rtol=1e-14)
    assert np.any(m.car_az != 0)


# ---------------------------------------------------------------------------------------------
# state save / restore

@pytest.mark.parametrize("key", ["sprung_mass mixed", "sprung_mass ice3", "moving_loads ice3"])
def test_state_restore_bit_identical(key):
    m = all_models()[key]
    rng = np.random.default_rng(7)
    h = 1e-3
    us = [vertical_inputs(m, rng.normal(0, 1e-3, m.n_wheels), rng.normal(0, 1e-2, m.n_wheels))
          for _ in range(6)]
    m.initialize(0.0, us[0])
    for n in range(4):
        m.step(n * h, h, us[n + 1])
    saved = m.get_state()
    m.step(4 * h, h, us[5])
    first = {name: np.copy(v) for name, v in m.get_state().items()}
    m.set_state(saved)
    m.step(4 * h, h, us[5])
    second = m.get_state()
    for name in first:
        assert np.array_equal(first[name], second[name]), f"{key}: {name} differs after redo"


def test_get_state_returns_copies():
    m = mixed_model()
    s = m.get_state()
    s["zs"][:] = 99.0
    s["Fz"][:] = 0.0
    assert np.all(m.zs == 0) and np.all(m.Fz < 0), (m.zs, m.Fz)


# ---------------------------------------------------------------------------------------------
# factory

def test_build_sprung_mass_defaults_table4():
    d = ice3_sprung_mass_defaults(8)
    k_tractor = 6e6 * 480e3 / (6e6 + 480e3)  # 2 k1z in series with k2z
    k_trailer = 10e6 * 560e3 / (10e6 + 560e3)
    np.testing.assert_allclose(d["sprung_mass"][[0, 4, 31]], [13600, 12200, 13600])
    np.testing.assert_allclose(d["stiffness"][[0, 4, 31]], [k_tractor, k_trailer, k_tractor])
    np.testing.assert_allclose(d["damping"][[0, 4, 31]], [30e3, 25e3, 30e3])
    np.testing.assert_array_equal(d["unsprung_mass"], 2400.0)
    np.testing.assert_array_equal(d["contact_stiffness"], 0.0)
    m = build_vehicle("sprung_mass", 8, 50.0, 0.0, {})
    # static weights equal the train's Table 4 weights
    np.testing.assert_allclose(m.axle_loads, get_train("ice3").axle_loads, rtol=1e-14)
    assert m.n_cars == 8


def test_build_sprung_mass_overrides_and_explicit():
    m = build_vehicle("sprung_mass", 8, 50.0, 0.0, {"sprung_mass": {"damping": 1.0e4}})
    np.testing.assert_array_equal(m.c, 1.0e4)
    assert m.ms[0] == 13600.0
    cfg = {"sprung_mass": {"axles": [0.0, 2.5, 20.0], "sprung_mass": 1000.0,
                           "stiffness": [1e5, 2e5, 3e5], "unsprung_mass": 100.0,
                           "contact_stiffness": [0.0, 1e8, 0.0]}}
    m = build_vehicle("sprung_mass", 8, 50.0, 0.0, cfg)
    assert (m.n_axles, m.n_cars) == (3, 3)
    assert list(m.kind) == ["B", "C", "B"]
    np.testing.assert_allclose(m.axle_loads, 1100.0 * G)


def test_build_moving_loads_variants():
    m = build_vehicle("moving_loads", 8, 50.0, 0.0, {"moving_loads": {"train": "HSLM-A10"}})
    assert isinstance(m, MovingLoads) and m.n_axles == 36
    m = build_vehicle("moving_loads", 8, 50.0, 0.0,
                      {"moving_loads": {"axles": [0, 3], "axle_loads": [1e5, 2e5]}})
    np.testing.assert_array_equal(m.Fz, [-5e4, -5e4, -1e5, -1e5])


def test_build_vehicle_reports_all_problems():
    cfg = {
        "sprung_mass": {
            "axles": [0.0, 3.0, 2.0],  # not increasing
            "sprung_mass": -5.0,  # negative
            "stiffness": "stiff",  # wrong type
            "damping": [1.0, 2.0],  # wrong length
            "wheel_radius": 0.46,  # unknown key
        },
        "extra": {},  # unknown table
    }
    with pytest.raises(VehicleConfigError) as exc:
        build_vehicle("sprung_mass", 8, 0.0, 0.0, cfg)  # speed <= 0
    msg = str(exc.value)
    for needle in ("[sprung_mass].axles", "[sprung_mass].sprung_mass", "[sprung_mass].stiffness",
                   "[sprung_mass].wheel_radius", "'extra'", "speed"):
        assert needle in msg, f"{needle!r} not reported in:\n{msg}"
    assert len(exc.value.problems) >= 6, exc.value.problems
    assert isinstance(exc.value, ValueError)


def test_build_vehicle_more_problems():
    with pytest.raises(ValueError) as exc:
        build_vehicle("ice3_2d", 0, -3.0, float("nan"),
                      {"moving_loads": {"train": "nope", "oops": 1}})
    msg = str(exc.value)
    for needle in ("vehicle_type", "n_cars", "speed", "x_front", "[moving_loads].oops"):
        assert needle in msg, f"{needle!r} not reported in:\n{msg}"


def test_massless_wheel_on_contact_spring_rejected():
    with pytest.raises(ValueError, match="singular mass matrix"):
        build_vehicle("sprung_mass", 8, 50.0, 0.0,
                      {"sprung_mass": {"axles": [0.0], "sprung_mass": 1e3, "stiffness": 1e5,
                                       "contact_stiffness": 1e9}})
    with pytest.raises(ValueError, match="singular mass matrix"):
        SprungMass([0.0], 1e3, 1e5, 0.0, 0.0, 1e9, speed=1.0, x_front=0.0)
