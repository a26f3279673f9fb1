"""The 3D ICE-3 on the profile-based wheel–rail contact (issue 5): the contact-dependent checks of
issue 4 with S1002/UIC60 (and LM/60 kg/m), the per-wheel Hertz/Kalker coefficients in the hot loop
against vehicle_fmu.tangential, the linearisation, the config keys and a run through the FMUs."""

import dataclasses
import math

import numpy as np
import pytest

from tests.test_vehicle3d import offset_run, power_balance, state_restore_check, zero_inputs
from vehicle_fmu.contact import ContactParams, contact_forces
from vehicle_fmu.hertz import kalker_coefficients
from vehicle_fmu.base import VehicleConfigError
from vehicle_fmu.factory import build_vehicle
from vehicle_fmu.tangential import creep_forces
from vehicle_fmu.trains import G
from vehicle_fmu.ice3 import CarParams, Ice3Train3D, profile_geometry


@pytest.fixture(scope="module")
def s1002():
    return profile_geometry("S1002", "UIC60")


@pytest.fixture(scope="module")
def lm():
    return profile_geometry("LM", "60kg")


def table4_cars():
    return dict(tractor=CarParams.table4("tractor"), trailer=CarParams.table4("trailer"))


# ---------------------------------------------------------------------------------------------
# issue-4 checks that depend on the contact

def test_static_wheel_loads_shared_by_geometry(s1002):
    m = Ice3Train3D(3, speed=200 / 3.6, geometry=s1002)
    expected = np.repeat([CarParams.of(t).wheel_load for t in m.car_types], 8)
    err = np.max(np.abs(m.Q - expected) / expected)
    assert err < 1e-3, f"static wheel loads off by {err:.2e}"
    weight = sum((p.m_c + 2 * p.m_t + 4 * p.m_w) * G for p in (CarParams.of(t) for t in m.car_types))
    assert -m.Fz.sum() == pytest.approx(weight, rel=1e-9)
    h = 1e-3
    for n in range(100):
        m.step(n * h, h, zero_inputs(m))
    err = np.max(np.abs(m.Q - expected) / expected)
    assert err < 1e-6 and m.contact_loss_count == 0, err
    # the normal force follows the wheel's own Hertz constant, not the LM formula of issue 4
    tab = s1002.evaluate_contact(np.zeros(2), np.array([1.0, -1.0]))
    comp = tab.G * m.N[:2] ** (2 / 3)
    assert comp[0] == pytest.approx(comp[1], rel=1e-9) and 3e-5 < comp[0] < 1.5e-4, comp


def test_power_balance_closes(s1002):
    """Issue 4's balance over the same irregularities, the lateral one faded in over 0.3 s (from
    when the static solve failed with the rigid point on S1002/UIC60's contact-point jump at this
    test's t = 0; with the least-norm Newton fallback both the elastic and the rigid contact now
    start on it without the ramp, measured error 5e-8 / 1.6e-8)."""
    m = Ice3Train3D(1, speed=200 / 3.6, geometry=s1002)
    W, D, dE, err = power_balance(m, lateral_ramp=0.3)
    assert err < 1e-2, f"work {W:.4e} J, dissipated {D:.4e} J, dE {dE:.4e} J: error {err:.2e}"
    print(f"contact losses (wheel-steps): {m.contact_loss_count}")  # 7 measured: short waves
    assert D > 0.1 * abs(W)


def test_state_restore_bit_identical(s1002):
    state_restore_check(Ice3Train3D(2, speed=250 / 3.6, geometry=s1002, creep_model="polach"))


@pytest.mark.parametrize("kmh", [200.0, 300.0, 400.0])
def test_lateral_offset_decays_lm_60kg(lm, kmh):
    """Default cars (yaw dampers) on LM/60 kg/m 1:40: a 3 mm wheelset offset decays to < 1 %
    within 4 s (measured 3 µm at 4 s for all three speeds)."""
    m = Ice3Train3D(3, speed=kmh / 3.6, geometry=lm)
    env = offset_run(m, 3e-3, 4000)
    print(f"LM/60kg {kmh} km/h: envelope {np.round(env * 1e3, 4)} mm")
    assert np.all(np.diff(env) < 0), env
    assert env[-1] < 0.01 * 3e-3 and m.contact_loss_count == 0


@pytest.fixture(scope="module")
def s1002_rigid():
    return profile_geometry("S1002", "UIC60", contact="rigid")


@pytest.mark.parametrize("kmh, amp", [(200.0, 0.54), (300.0, 1.32), (400.0, 2.30)])
def test_s1002_uic60_rigid_contact_ends_in_a_small_limit_cycle(s1002_rigid, kmh, amp):
    """S1002/UIC60 1:40 (1435/1360) with the RIGID contact point: a 3 mm offset does not decay at
    200-400 km/h although the centred linearisation is stable (474 km/h): the rigid point jumps
    from the tread to the flange root at |y| = 0.2..0.3 mm (Δr steps by 0.44 mm; the pair's near
    two-point contact, gap 8.5 µm centred) and the wheelsets settle into a ~6.5 Hz limit cycle
    (measured 0.54 / 1.32 / 2.30 mm). The artefact the elastic contact (default) removes; this
    test pins it so that the comparison stays documented."""
    m = Ice3Train3D(3, speed=kmh / 3.6, geometry=s1002_rigid)
    env = offset_run(m, 3e-3, 3000)
    print(f"S1002/UIC60 rigid {kmh} km/h: envelope {np.round(env * 1e3, 4)} mm")
    assert env[-1] * 1e3 == pytest.approx(amp, rel=0.1) and m.contact_loss_count == 0
    assert env[-1] == pytest.approx(env[-2], rel=0.02)  # settled, neither decaying nor growing


@pytest.mark.parametrize("kmh", [200.0, 300.0])
def test_s1002_uic60_offset_decays_below_the_critical_speed(s1002, kmh):
    """Elastic contact (default): below the linear critical speed (336 km/h, tractor) a 3 mm
    offset decays to < 1 % within 5 s (measured 0.2 µm / 2.7 µm at 5 s for 200 / 300 km/h)."""
    m = Ice3Train3D(3, speed=kmh / 3.6, geometry=s1002)
    assert m.max_real_eigenvalue(kmh / 3.6, 0) < 0
    env = offset_run(m, 3e-3, 5000)
    print(f"S1002/UIC60 elastic {kmh} km/h: envelope {np.round(env * 1e3, 4)} mm")
    assert env[-1] < 0.01 * 3e-3 and m.contact_loss_count == 0


def test_s1002_uic60_hunts_above_the_critical_speed(s1002):
    """Elastic contact at 400 km/h, above the tractor's linear critical speed (336 km/h): the
    tractor's centred state is linearly unstable and the 3 mm offset settles into a hunting cycle
    (measured 2.49 mm), neither decaying nor growing into the flange (|y| < 6 mm)."""
    m = Ice3Train3D(3, speed=400 / 3.6, geometry=s1002)
    assert m.max_real_eigenvalue(400 / 3.6, 0) > 0
    env = offset_run(m, 3e-3, 5000)
    print(f"S1002/UIC60 elastic 400 km/h: envelope {np.round(env * 1e3, 4)} mm")
    assert 1e-3 < env[-1] < 6e-3 and env[-1] == pytest.approx(env[-2], rel=0.02)
    assert m.contact_loss_count == 0


# measured linear critical speeds (km/h; inf: none below 600 km/h), tractor / trailer, per
# profile pair, cars (default: with yaw dampers; table4: without) and contact
CRITICAL = {("LM", "60kg", "default", "elastic"): (math.inf, math.inf),
            ("LM", "60kg", "table4", "elastic"): (195.8, 185.0),
            ("LM", "60kg", "table4", "rigid"): (224.6, 210.7),
            ("S1002", "UIC60", "default", "elastic"): (335.7, 472.4),
            ("S1002", "UIC60", "table4", "elastic"): (144.5, 141.6),
            ("S1002", "UIC60", "default", "rigid"): (474.2, math.inf),
            ("S1002", "UIC60", "table4", "rigid"): (177.6, 168.8)}


@pytest.mark.parametrize("key", list(CRITICAL))
def test_critical_hunting_speed(key):
    """Linear critical speed about the centred wheelset, per profile pair, with (default) and
    without (pure Table 4) yaw dampers; the values of CRITICAL within 1 %."""
    geo = profile_geometry(key[0], key[1], contact=key[3])
    cars = table4_cars() if key[2] == "table4" else {}
    m = Ice3Train3D(3, speed=200 / 3.6, geometry=geo, **cars)
    for car, ref in enumerate(CRITICAL[key]):
        vc = m.critical_speed(10.0, 600 / 3.6, car=car) * 3.6
        print(f"critical speed {key} car {car}: {vc:.1f} km/h")
        if math.isinf(ref):
            assert math.isinf(vc), vc
        else:
            assert vc == pytest.approx(ref, rel=0.01)
            assert m.max_real_eigenvalue(vc / 3.6 * 0.98, car) < 0 < m.max_real_eigenvalue(vc / 3.6 * 1.02, car)


def test_linearisation_uses_the_per_wheel_coefficients(s1002):
    """Kalker linear law: the lateral creep damping of a centred wheelset in Jv is -(f22_L + f22_R)/v
    with f22 = Gs a b C22 of each wheel at its static load (tables), and the critical speed
    changes when the tables' C22 does (it is not the fixed circular coefficient of issue 4)."""
    m = Ice3Train3D(1, speed=200 / 3.6, geometry=s1002, creep_model="kalker_linear")
    tab = s1002.evaluate_contact(np.zeros(2), np.array([1.0, -1.0]))
    N = m.N[:2]
    f22 = s1002.shear_modulus * tab.ka * tab.kb * N ** (2 / 3) * tab.C22
    np.testing.assert_allclose(m.Jv[0, 0, 0], -f22.sum() / m.speed, rtol=1e-5)
    f11 = s1002.shear_modulus * tab.ka * tab.kb * N ** (2 / 3) * tab.C11
    np.testing.assert_allclose(m.Jv[0, 3, 3], -(f11 * s1002.b0 ** 2).sum() / m.speed, rtol=1e-3)


@pytest.mark.parametrize("model", ["shen_hedrick_elkins", "polach", "kalker_linear"])
def test_hot_loop_creep_laws_match_vehicle_fmu_tangential(s1002, model):
    """contact_forces with the profile tables = tangential.creep_forces with the wheel's own
    ellipse (a, b from N and the Hertz constants) and Kalker's table at a/b, at a grid node."""
    g = s1002
    p = dataclasses.replace(ContactParams.ice3(7e4, r0=g.r0, b0=g.b0), creep_model=model)
    side = np.array([1.0, -1.0])
    v = 50.0
    qv = np.zeros((8, 1))
    qv[:, 0] = (2.0e-3, -8e-5, 0.0, 2e-3, 0.3, 0.0, 0.01, 0.02)  # y, z, θ, ψ and rates
    res = contact_forces(qv, np.zeros((4, 2)), v, g, p, np.full(2, 7e4), side)
    tab = g.evaluate_contact(np.full(2, qv[0, 0]), side)
    a, b = tab.ka * res.N ** (1 / 3), tab.kb * res.N ** (1 / 3)
    c = kalker_coefficients(tab.ka / tab.kb, g.poisson)
    np.testing.assert_allclose([tab.C11, tab.C22, tab.C23, tab.C33], c, rtol=1e-9)  # a node
    cd, sd = np.cos(tab.delta), np.sin(tab.delta)
    xi = -side * g.b0 * qv[7, 0] / v - tab.dr / g.r0
    eta = ((qv[4, 0] + g.r0 * qv[6, 0]) / v - qv[3, 0]) / cd
    phi = qv[7, 0] * cd / v - side * sd / g.r0
    Fx, Fy, Mz = creep_forces(model, a, b, res.N, g.shear_modulus, g.poisson, p.mu, (xi, eta, phi))
    np.testing.assert_allclose(-res.Fy, Fy * cd - side * res.N * sd, rtol=1e-9)
    np.testing.assert_allclose(-res.Fz, res.N * cd + side * Fy * sd, rtol=1e-9)
    yaw = np.sum(-side * g.b0 * Fx + Mz * cd)
    np.testing.assert_allclose(res.gen[3, 0], yaw, rtol=1e-9)
    if model != "kalker_linear":
        assert np.all(np.hypot(Fx, Fy) <= p.mu * res.N * (1 + 1e-12))


# ---------------------------------------------------------------------------------------------
# config and FMU

def test_config_keys_and_errors(tmp_path):
    m = build_vehicle("ice3_3d", 1, 60.0, 0.0, {"ice3_3d": {
        "wheel_profile": "LM", "rail_profile": "60kg", "gauge": 1.435, "rail_inclination": 0.025,
        "flangeback": 1.353, "creep_model": "polach"}})
    assert m.geometry.track.flangeback == 1.353 and m._cp.creep_model == "polach"
    assert m._cp.b0 == m.geometry.b0 and m._cp.r0 == m.geometry.r0
    assert m.geometry.penetration > 0 and not m.geometry.two_point  # elastic by default
    m = build_vehicle("ice3_3d", 1, 60.0, 0.0, {"ice3_3d": {
        "wheel_profile": "LM", "rail_profile": "60kg", "contact": "rigid"}})
    assert m.geometry.penetration == 0 and not m.geometry.two_point
    m = build_vehicle("ice3_3d", 1, 60.0, 0.0, {"ice3_3d": {
        "wheel_profile": "LM", "rail_profile": "60kg", "contact": "two_point"}})
    assert m.geometry.penetration == 0 and m.geometry.two_point
    bad = {"wheel_profile": "S1003", "rail_profile": str(tmp_path / "missing.csv"), "conicity": 0.1,
           "creep_model": "fastsim", "gauge": "wide"}
    with pytest.raises(VehicleConfigError) as exc:
        build_vehicle("ice3_3d", 1, 60.0, 0.0, {"ice3_3d": bad})
    msg = str(exc.value)
    for part in ("[ice3_3d].wheel_profile: unknown profile 'S1003'", "missing.csv' not found",
                 "[ice3_3d].conicity: equivalent-geometry key", "[ice3_3d].creep_model",
                 "FASTSIM is for validation", "[ice3_3d].gauge: expected a finite number"):
        assert part in msg, msg
    for table, part in (({"gauge": 1.435}, "only with wheel_profile"),
                        ({"creep_model": "polach"}, "'polach' needs the contact ellipse"),
                        ({"contact": "rigid"}, "[ice3_3d].contact: only with wheel_profile"),
                        ({"wheel_profile": "S1002", "rail_profile": "UIC60", "contact": "soft"},
                         "[ice3_3d].contact: expected one of elastic, rigid, two_point"),
                        ({"wheel_profile": "S1002"}, "[ice3_3d].rail_profile: missing"),
                        ({"wheel_profile": "S1002", "rail_profile": "UIC60", "gauge": 1435.0},
                         "gauge=1435.0 (expected 0.5..2.5 m)")):
        with pytest.raises(VehicleConfigError, match=None) as exc:
            build_vehicle("ice3_3d", 1, 60.0, 0.0, {"ice3_3d": table})
        assert part in str(exc.value), str(exc.value)


@pytest.mark.fmu
def test_one_car_scenario_with_a_csv_wheel_profile_through_the_fmus(tmp_path, fmus):
    """A 1-car ice3_3d scenario over one span through both FMUs, the wheel profile a CSV given
    relative to the vehicle config (resolved by the vehicle FMU); static wheel loads kept."""
    from master.crossing import run
    from master.scenario.load import scenario_from_dict
    from vehicle_fmu.profiles import s1002 as s1002_profile
    prof = s1002_profile()
    sub = tmp_path / "profiles"
    sub.mkdir()
    np.savetxt(sub / "s1002.csv", np.column_stack((prof.y, prof.z))[::10] * 1e3, delimiter=",",
               header="y_mm, z_mm")
    cfg = tmp_path / "vehicle.toml"
    cfg.write_text('[ice3_3d]\nwheel_profile = "profiles/s1002.csv"\nrail_profile = "UIC60"\n'
                   'creep_model = "polach"\n')
    scn = scenario_from_dict({
        "run": {"name": "profiles", "macro_step": 1e-3, "output_interval": 1e-3, "free_vibration": 0.0},
        "vehicle": {"vehicle_type": "ice3_3d", "n_cars": 1, "speed": 200 / 3.6, "x_front": -5.0,
                    "config": str(cfg)},
        "bridge": {"n_spans": 1, "span_length": 20.0},
    }, tmp_path / "scn.toml")
    res = run(scn, progress=False)
    assert res.ok, res.error
    ds = res.dataset
    Q = ds["wheel_Q"].values[:, :8] if "wheel_Q" in ds else None
    assert Q is not None, list(ds.data_vars)
    P0 = CarParams.of("tractor").wheel_load
    np.testing.assert_allclose(Q[0], P0, rtol=1e-3)
    assert np.all(Q > 0.5 * P0)


# ---------------------------------------------------------------------------------------------
# two-point contact (second contact candidate, ProfileGeometry(two_point=True))

@pytest.fixture(scope="module")
def s1002_two():
    return profile_geometry("S1002", "UIC60", contact="two_point")


def test_second_contact_tables(s1002_rigid, s1002_two):
    """The second candidate of S1002/UIC60 1:40: centred 8.5 µm above the first (flange root,
    δ2 = 0.0616 rad, r2 - r1 = 0.438 mm; UIC60 per the EN 13674-1 drawing), symmetric; the first contact's columns unchanged
    (bit for bit); none (gap GAP2_CAP, no load) where the gap has a single minimum (|y| = 1 mm)."""
    from vehicle_fmu.wheelrail_geometry import GAP2_CAP
    side = np.array([1.0, -1.0])
    dy = np.zeros(2)
    t2 = s1002_two.evaluate_contact2(dy, side)
    t1 = s1002_two.evaluate_contact(dy, side)
    assert t2.gap2[0] == pytest.approx(8.48e-6, abs=0.2e-6) and t2.gap2[0] == pytest.approx(t2.gap2[1], rel=1e-9)
    assert t2.delta[0] == pytest.approx(0.0616, abs=5e-4) and (t2.dr - t1.dr)[0] == pytest.approx(0.438e-3, abs=0.01e-3)
    np.testing.assert_allclose(t2.dz - t1.dz, t2.gap2, rtol=1e-9, atol=1e-12)
    rng = np.random.default_rng(3)
    y = rng.uniform(-10e-3, 10e-3, 64)
    sides = np.tile(side, 32)
    both, one, ref = s1002_two.evaluate_contacts(y, sides), s1002_two.evaluate_contact(y, sides), \
        s1002_rigid.evaluate_contact(y, sides)
    for a, b, c in zip(both, one, ref):
        assert np.array_equal(a[:64], b) and np.array_equal(b, c)
    far = s1002_two.evaluate_contact2(np.full(2, 1e-3), side)
    assert np.all(far.gap2 == GAP2_CAP)


def _left_wheel_sweep(g, ys, d=7e-5):
    """Left wheel of one wheelset at lateral positions ys, its first-contact compression held at d
    (no roll), at rest at 50 m/s: (ΣFy by the wheel on the rail, N total, N2)."""
    p = ContactParams.ice3(7e4, r0=g.r0, b0=g.b0)
    side = np.array([1.0, -1.0])
    out = []
    for y in ys:
        dz = g.evaluate(np.array([y, y]), side)[2][0]
        qv = np.zeros((8, 1))
        qv[0], qv[1] = y, -(d + dz)
        r = contact_forces(qv, np.zeros((4, 2)), 50.0, g, p, np.full(2, 7e4), side)
        out.append((r.Fy[0], r.N[0], 0.0 if r.N2 is None else r.N2[0]))
    return np.array(out).T


def test_two_point_contact_near_flange(s1002_two):
    """Near flange contact (S1002/UIC60: the flange candidate appears at y = 3.9 mm 162 µm above
    the tread contact, takes over at 4.84 mm, the tread candidate vanishes at 5.38 mm; at 6 mm the
    gap has a single minimum, on the flange): at 4.75-4.95 mm both contacts carry > 10 % of the load, and the
    lateral force ΣFy is continuous in y: on a 1 µm sweep its slope stays below the lateral Hertz
    stiffness 1.5 N^(1/3)/G sin δ_flange (measured max 9.5e7 N/m vs the bound ~4.7e8)."""
    ys = np.arange(4.3e-3, 5.5e-3, 1e-6)
    Fy, N, N2 = _left_wheel_sweep(s1002_two, ys)
    both = (ys > 4.75e-3) & (ys < 4.95e-3)
    assert np.all(N2[both] > 0.1 * N[both]) and np.all(N[both] - N2[both] > 0.1 * N[both])
    tab = s1002_two.evaluate_contacts(np.array([5e-3, 5e-3]), np.array([1.0, -1.0]))
    bound = 1.5 * N.max() ** (1 / 3) / tab.G[:2].min() * math.sin(0.30)
    slope = np.abs(np.diff(Fy)) / 1e-6
    print(f"max |dΣFy/dy| {slope.max():.3e} N/m, bound {bound:.3e} N/m")
    assert slope.max() < bound
    # and the normal force follows the second contact's own Hertz law, N2 = ((d - gap2)/G2)^1.5
    i = np.argmin(np.abs(ys - 5e-3))
    t2 = s1002_two.evaluate_contact2(np.array([ys[i], ys[i]]), np.array([1.0, -1.0]))
    assert N2[i] == pytest.approx(((7e-5 - t2.gap2[0]) / t2.G[0]) ** 1.5, rel=1e-9)


def test_two_point_power_balance_and_static_loads(s1002_two):
    m = Ice3Train3D(1, speed=200 / 3.6, geometry=s1002_two)
    expected = np.repeat([CarParams.of(t).wheel_load for t in m.car_types], 8)
    assert np.max(np.abs(m.Q - expected) / expected) < 1e-3
    W, D, dE, err = power_balance(m, lateral_ramp=0.3)
    print(f"two-point: work {W:.4e} J, dissipated {D:.4e} J, dE {dE:.4e} J: error {err:.2e}")
    assert err < 1e-2


def test_two_point_state_restore_bit_identical(s1002_two):
    state_restore_check(Ice3Train3D(2, speed=250 / 3.6, geometry=s1002_two))


@pytest.mark.parametrize("kmh, amp", [(200.0, 0.0), (300.0, 1.35), (400.0, 2.46)])
def test_two_point_s1002_uic60_offset(s1002_two, kmh, amp):
    """With the second contact: a 3 mm offset decays at 200 km/h (measured 2e-4 mm after 4 s)
    but still ends in a limit cycle at 300 / 400 km/h (measured 1.35 / 2.46 mm, with contact
    losses 243 / 724 wheel-steps in 4 s): the flange-root/tread second minimum vanishes at
    |y| ≈ 0.4-0.5 mm with a 10-23 µm gap, its load dropping to 0 within one table cell (the
    elastic contact, default, decays at 300 km/h: test above)."""
    m = Ice3Train3D(3, speed=kmh / 3.6, geometry=s1002_two)
    env = offset_run(m, 3e-3, 4000)
    print(f"two-point S1002/UIC60 {kmh} km/h: envelope {np.round(env * 1e3, 4)} mm, "
          f"losses {m.contact_loss_count}")
    if amp == 0.0:
        assert env[-1] < 1e-3 * 3e-3, env
    else:
        assert env[-1] * 1e3 == pytest.approx(amp, rel=0.1), env


def test_shipped_lm_60kg_vehicle_config_loads_through_set():
    """scenarios/vehicles/lm_60kg.toml, given by ``--set vehicle.config=...`` relative to the
    scenario file, resolves and builds the profile-contact ICE-3 (elastic, LM on 60 kg/m)."""
    import tomllib
    from master.paths import ROOT
    from master.scenario.load import load_scenario
    scn = load_scenario(ROOT / "scenarios" / "paper_3_1.toml", ["vehicle.config=vehicles/lm_60kg.toml"])
    cfg = tomllib.loads(open(scn.vehicle.config).read())
    m = build_vehicle("ice3_3d", 1, 200 / 3.6, 0.0, cfg)
    assert m.geometry.track.wheels[0].name == "LM" and m.geometry.track.rails[0].name == "60kg"
    assert m.geometry.penetration == pytest.approx(54.5e-6, rel=0.01)
