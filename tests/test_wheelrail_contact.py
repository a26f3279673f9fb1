"""Wheel–rail contact from real profiles (issue 5): profiles, trace-method geometry, Hertz, Kalker,
creep force models. References are closed forms, published tables and invariants (module docs of
vehicle_fmu.profiles / wheelrail_geometry / hertz / tangential)."""
import math

import numpy as np
import pytest

from master.results.contact_plots import contact_geometry_main
from vehicle_fmu import profiles as P
from vehicle_fmu.contact import ContactParams, contact_forces
from vehicle_fmu.hertz import (KALKER_NAMES, combined_modulus, hertz_ellipse, kalker_coefficients,
                               kalker_table)
from vehicle_fmu.tangential import CREEP_MODELS, creep_forces, fastsim, kalker_linear
from vehicle_fmu.wheelrail_geometry import ProfileGeometry, TrackContact

MM = 1e-3
A_, B_, N_, G_, NU_, MU_ = 6e-3, 4e-3, 7e4, 8e10, 0.28, 0.3   # a typical wheel-rail patch


@pytest.fixture(scope="module")
def s1002_uic60():
    return ProfileGeometry("S1002", "UIC60")


# --- profiles -------------------------------------------------------------------------------------

def test_s1002_sections_join_with_continuous_value_and_slope():
    """A mistyped coefficient of the standard's sections shows as a jump at a section bound."""
    for b in P._S1002_BOUNDS[1:-1]:
        left, right = P._s1002_mm(np.array([b - 1e-7])), P._s1002_mm(np.array([b + 1e-7]))
        assert abs(left - right)[0] < 1e-3, (b, left, right)   # 1 µm: the published digits
        h = 1e-4
        sl = (P._s1002_mm(np.array([b - 1e-7])) - P._s1002_mm(np.array([b - h])))[0] / (h - 1e-7)
        sr = (P._s1002_mm(np.array([b + h])) - P._s1002_mm(np.array([b + 1e-7])))[0] / (h - 1e-7)
        assert abs(sl - sr) < 2e-3, (b, sl, sr)
    w = P.s1002()
    assert w(-55 * MM) == pytest.approx(28 * MM, abs=1e-6)            # flange height 28 mm
    assert math.degrees(math.atan(-w(-39 * MM, 1))) == pytest.approx(70.0, abs=0.01)  # flank 70°
    assert w(0.0) == pytest.approx(0.0, abs=1e-9)


def test_uic60_head_meets_the_en13674_drawing_breakpoints():
    """EN 13674-1 60E1 drawing (as quoted by the GENSYS manual, create_UIC60): R300 over a chord
    of 20.456 mm, R80 up to 52.053/2 mm, R13 to the 1:20 flank at 72/2 mm. The construction uses
    the first and the last; the R80 end follows by tangency and must land on the drawing's
    (1 µm: the drawing's three decimals). The Manchester benchmark profile MBench_UIC60_v3.prr
    (circle fits: R80 centre (7.70, -80.135) mm, R13 centre (23.017, -14.909) mm) lies within
    0.25 mm of these centres."""
    r = P.uic60()
    c2, c3 = r.construction["mid_centre"], r.construction["corner_centre"]
    assert r.construction["mid_end"] / MM == pytest.approx(52.053 / 2, abs=1e-3)
    assert 2 * r.construction["flank_start"][0] / MM == pytest.approx(72.0, abs=1e-6)
    assert c2[0] / MM == pytest.approx(7.70, abs=0.25) and c2[1] / MM == pytest.approx(-80.135, abs=0.02)
    assert c3[0] / MM == pytest.approx(23.017, abs=0.25) and c3[1] / MM == pytest.approx(-14.909, abs=0.25)
    assert -1 / r.curvature(0.0) / MM == pytest.approx(300.0, rel=1e-3)
    assert -1 / r.curvature(18 * MM) / MM == pytest.approx(80.0, rel=1e-3)
    assert -1 / r.curvature(30 * MM) / MM == pytest.approx(13.0, rel=1e-3)


def test_lm_reconstruction_meets_its_characteristic_dimensions():
    w = P.lm()
    assert w.z.max() / MM == pytest.approx(27.0, abs=0.01)
    assert w(0.0, 1) == pytest.approx(-1 / 20, abs=1e-6)
    assert np.abs(np.diff(w(w.y, 1))).max() < 0.2     # tangent chain: no slope jumps


def test_csv_profile_round_trip_and_bad_input(tmp_path):
    f = tmp_path / "cone.csv"
    y = np.linspace(-60, 60, 121)
    f.write_text("y_mm,z_mm\n" + "\n".join(f"{a},{-a / 20}" for a in y))
    p = P.read_profile_csv(f, "wheel")
    assert p(10 * MM) == pytest.approx(-0.5 * MM, abs=1e-12) and p(5 * MM, 1) == pytest.approx(-0.05)
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n1,1\n1,2\n3,3\n")
    with pytest.raises(P.ProfileError, match="duplicate"):
        P.read_profile_csv(bad, "wheel")
    short = tmp_path / "short.csv"
    short.write_text("0,0\n1,1\n")
    with pytest.raises(P.ProfileError, match="at least 4"):
        P.read_profile_csv(short, "rail")
    with pytest.raises(P.ProfileError, match="unknown wheel profile"):
        P.wheel_profile("XP55")
    with pytest.raises(P.ProfileError, match="rail profile"):
        P.wheel_profile(P.uic60())


# --- Hertz -------------------------------------------------------------------------------------

def test_hertz_sphere_on_plane_closed_form():
    R, N = 0.02, 1e3
    Es = combined_modulus()
    h = hertz_ellipse(1 / (2 * R), 1 / (2 * R), N)
    a = (3 * N * R / (4 * Es)) ** (1 / 3)                      # Johnson eq. 4.22
    assert h.a == pytest.approx(a, rel=1e-9) and h.b == pytest.approx(a, rel=1e-9)
    assert h.p0 == pytest.approx(3 * N / (2 * math.pi * a * a), rel=1e-9)
    assert h.approach == pytest.approx(a * a / R, rel=1e-9)


@pytest.mark.parametrize("tau_deg, m, n", [(30, 2.731, 0.493), (60, 1.486, 0.717), (80, 1.128, 0.893)])
def test_hertz_crossed_cylinders_against_timoshenko_table(tau_deg, m, n):
    """Crossed cylinders R1 (axis along y) and R2 (axis along x): A = 1/(2R1), B = 1/(2R2);
    Hertz's m, n against cos τ = (B - A)/(A + B) (Timoshenko & Goodier 1970, §140 table)."""
    ct = math.cos(math.radians(tau_deg))
    A = 1.0
    B = A * (1 + ct) / (1 - ct)
    N, Es = 5e4, combined_modulus()
    h = hertz_ellipse(A, B, N)
    assert h.m == pytest.approx(m, rel=2e-3) and h.n == pytest.approx(n, rel=2e-3)
    c = (3 * N / (4 * Es * (A + B))) ** (1 / 3)
    assert h.a == pytest.approx(m * c, rel=2e-3)   # long axis along the smaller curvature sum A
    # equal crossed cylinders are a sphere on a plane
    R = 0.3
    assert hertz_ellipse(1 / (2 * R), 1 / (2 * R), N).a == pytest.approx((3 * N * R / (4 * Es)) ** (1 / 3))


def test_hertz_rejects_non_hertzian_input():
    with pytest.raises(ValueError, match="curvature"):
        hertz_ellipse(1.0, -0.1, 1e3)
    with pytest.raises(ValueError, match="normal_force"):
        hertz_ellipse(1.0, 1.0, -1.0)


# --- Kalker coefficients ----------------------------------------------------------------------

def test_kalker_coefficients_reproduce_table_points():
    ab, tab = kalker_table()
    for j, nu in enumerate((0.0, 0.25, 0.5)):
        got = kalker_coefficients(ab, nu)
        for k, name in enumerate(KALKER_NAMES):
            np.testing.assert_allclose(got[k], tab[name][:, j], rtol=1e-12, err_msg=f"{name} ν={nu}")
    # spot values of Kalker 1990 Table E3 (and the circle of vehicle_fmu.contact.KALKER_CIRCLE)
    assert kalker_coefficients(1.0, 0.25) == pytest.approx((4.12, 3.67, 1.47, 1.19))
    assert kalker_coefficients(0.5, 0.25) == pytest.approx((3.62, 3.01, 0.929, 1.93))
    assert kalker_coefficients(2.0, 0.5) == pytest.approx((6.11, 5.56, 2.96, 0.650))


def test_kalker_coefficients_interpolate_smoothly():
    ab, tab = kalker_table()
    g = np.exp(np.linspace(math.log(0.1), math.log(10.0) - 1e-9, 4001))   # table range
    u = np.log(g)
    for j, nu in enumerate((0.0, 0.25, 0.5)):
        for k, c in enumerate(kalker_coefficients(g, nu)):
            name = KALKER_NAMES[k]
            # no overshoot: between two table rows the value stays between their values
            seg = np.searchsorted(ab, g, side="right") - 1
            lo = np.minimum(tab[name][seg, j], tab[name][np.minimum(seg + 1, 18), j])
            hi = np.maximum(tab[name][seg, j], tab[name][np.minimum(seg + 1, 18), j])
            assert np.all((c >= lo - 1e-12) & (c <= hi + 1e-12)), (name, nu)
            # C¹: the slope dC/du has no jump larger than its local variation at the nodes
            slope = np.diff(c) / np.diff(u)
            jump = np.abs(np.diff(slope))
            assert jump.max() < 0.02 * np.abs(slope).max() + 1e-9, (name, nu, jump.max())
    # ν between the columns lies between them
    lo, mid, hi = (np.array(kalker_coefficients(0.7, nu)) for nu in (0.25, 0.3, 0.5))
    assert np.all((mid - lo) * (hi - mid) >= 0)
    # thin ellipse: C33 approaches Kalker's asymptote π²/(16 (1-ν) g) (a weak check of the C33 column)
    for nu in (0.0, 0.25, 0.5):
        assert kalker_coefficients(0.1, nu)[3] == pytest.approx(math.pi ** 2 / (16 * (1 - nu) * 0.1), rel=0.06)
    with pytest.raises(ValueError):
        kalker_coefficients(-1.0, 0.3)
    with pytest.raises(ValueError):
        kalker_coefficients(1.0, 0.6)


# --- tangential models ------------------------------------------------------------------------

@pytest.mark.parametrize("a_over_b", [0.4, 1.0, 2.5])
def test_fastsim_matches_kalker_linear_for_small_creepage(a_over_b):
    a, b = A_ * math.sqrt(a_over_b / 1.5), B_ * math.sqrt(1.5 / a_over_b)
    for cr, idx in (((1e-5, 0, 0), 0), ((0, 1e-5, 0), 1), ((0, 0, 1e-4), 1)):
        k = kalker_linear(a, b, N_, G_, NU_, MU_, cr)[idx]
        f = fastsim(a, b, N_, G_, NU_, MU_, cr, grid=(40, 40))[idx]
        assert f == pytest.approx(k, rel=0.02), (a_over_b, cr, f, k)


@pytest.mark.parametrize("model", sorted(CREEP_MODELS))
def test_creep_forces_saturate_at_mu_n(model):
    for cr in ((0.3, 0.0, 0.0), (0.0, -0.3, 0.0), (0.2, 0.2, 1.0)):
        Fx, Fy, _ = creep_forces(model, A_, B_, N_, G_, NU_, MU_, cr)
        if model == "kalker_linear":
            assert math.hypot(Fx, Fy) > 10 * MU_ * N_     # unbounded by construction
        elif model == "polach" and cr[2]:
            # Polach: spin enlarges s_C, so the resultant F s/s_C stays a little below μN
            assert 0.97 * MU_ * N_ < math.hypot(Fx, Fy) <= MU_ * N_ * (1 + 1e-12), (model, cr)
        else:
            assert math.hypot(Fx, Fy) == pytest.approx(MU_ * N_, rel=0.012), (model, cr)
            assert Fx * cr[0] <= 0 and Fy * cr[1] <= 0    # opposes the creepage


@pytest.mark.parametrize("model", ["shen_hedrick_elkins", "polach"])
def test_saturating_models_have_kalkers_slope(model):
    for cr, idx in (((1e-6, 0, 0), 0), ((0, 1e-6, 0), 1), ((0, 0, 1e-5), 1)):
        k = kalker_linear(A_, B_, N_, G_, NU_, MU_, cr)[idx]
        f = creep_forces(model, A_, B_, N_, G_, NU_, MU_, cr)[idx]
        assert f == pytest.approx(k, rel=2e-3), (model, cr, f, k)


def test_fastsim_converges_with_the_grid():
    cr = (1e-3, 1e-3, 0.2)     # partly sliding patch
    F = np.array([fastsim(A_, B_, N_, G_, NU_, MU_, cr, grid=(n, n))[:2] for n in (20, 40, 80, 160)])
    d = np.abs(np.diff(F, axis=0))
    assert np.all(d[1:] < 0.7 * d[:-1]), d                 # differences shrink (order ~1)
    extrap = 2 * F[-1] - F[-2]                             # Richardson, first order
    assert np.all(np.abs(F[-1] - extrap) < 0.01 * np.abs(extrap)), (F, extrap)


def test_creep_models_reject_bad_input():
    with pytest.raises(ValueError, match="unknown creep model"):
        creep_forces("magic", A_, B_, N_, G_, NU_, MU_, (0, 0, 0))
    with pytest.raises(ValueError, match="grid"):
        fastsim(A_, B_, N_, G_, NU_, MU_, (0, 0, 0), grid=(1, 10))
    with pytest.raises(ValueError, match="friction"):
        fastsim(A_, B_, N_, G_, NU_, 0.0, (0, 0, 0))


# --- geometry ---------------------------------------------------------------------------------

def test_equivalent_conicity_of_a_linear_delta_r_is_its_slope(s1002_uic60):
    """EN 15302 on a synthetic Δr = 2λy: both methods return λ (Klingel), any amplitude."""
    g = ProfileGeometry("S1002", "UIC60", y_max=6e-3, dy=0.1e-3)
    lam = 0.07
    g.delta_r = lambda y=None, rigid=False: 2 * lam * (g.y if y is None else y)
    for method in ("ode", "harmonic"):
        for amp in (1e-3, 4e-3):
            assert g.equivalent_conicity(amp, method) == pytest.approx(lam, rel=1e-6), (method, amp)


def test_conical_wheel_on_a_crowned_rail_against_the_tangency_construction():
    """A cone of taper λ on UIC60: in the wheelset frame the contact is the foot of the
    perpendicular from the rail's R300 crown centre onto the cone's generator, so the rolling
    radius follows from the solved pose (z_w, θ) alone; the trace solver must agree. Left contact
    angle atan λ + θ (the rolled generator)."""
    lam, R = 0.05, 0.3
    y = np.linspace(-60, 60, 241) * MM
    cone = P.Profile("cone", "wheel", y, -lam * y)
    g = ProfileGeometry(cone, "UIC60", y_max=6e-3, dy=0.1e-3)
    tc = g.track
    for i in range(0, len(g.y), 10):
        sol = g.solutions[i]
        c, s_ = math.cos(sol.theta), math.sin(sol.theta)
        for k, s in ((0, 1), (1, -1)):
            offset, ci, si, _, top = tc._rails[k].to_profile
            cy, cz = s * (offset + R * si), -R * ci - top               # crown centre, track frame
            dy_, dz_ = cy - g.y[i], cz - sol.z
            ey, ez = c * dy_ + s_ * dz_, -s_ * dy_ + c * dz_             # wheelset frame
            t_ = np.array([s, lam]) / math.hypot(1, lam)                  # generator direction
            p0 = np.array([s * (tc.flangeback / 2 + tc.tape_offset), -tc.wheel_radius])
            foot = p0 + np.dot(np.array([ey, ez]) - p0, t_) * t_
            xi = s * foot[0] - (tc.flangeback / 2 + tc.tape_offset)
            assert sol.radius[k] == pytest.approx(tc.wheel_radius - lam * xi, abs=2e-8), (i, k)
    np.testing.assert_allclose(g.columns[0]["delta"], math.atan(lam) + g.theta, atol=1e-6)


def test_tables_are_symmetric_left_right(s1002_uic60):
    g = s1002_uic60
    for name in ("dr", "delta", "dz", "G", "C11", "C33", "gap2"):
        L, R = g.columns[0][name], g.columns[1][name][::-1]
        assert np.max(np.abs(L - R)) <= 1e-9 * max(1.0, np.max(np.abs(L))), name
    np.testing.assert_allclose(g.theta, -g.theta[::-1], atol=1e-12)
    assert g.delta_r()[len(g.y) // 2] == pytest.approx(0.0, abs=1e-12)


def test_centred_s1002_uic60_contact(s1002_uic60):
    """Centred S1002/UIC60 1:40, 1435/1360, r0 = 0.46 m. The wheel and rail are tangent at the
    contact point (same slope), the contact sits on the R300 crown near the rail axis and a few mm
    outside the tape circle, and a second (flange-root) minimum lies within ~0.01 mm: the known
    near two-point contact of this pair, the cause of its contact-point jump at small
    displacements (Δr rises steeply below 1 mm, conicity > 0.3 at 1 mm amplitude)."""
    s = s1002_uic60.solutions[len(s1002_uic60.y) // 2]
    w = P.s1002()
    for k in (0, 1):
        assert math.atan(-w(s.y_wheel[k], 1)) == pytest.approx(s.delta[k], abs=2e-4)  # tangency
    assert 0 < s.y_wheel[0] < 5 * MM and abs(s.y_rail[0]) < 2 * MM
    assert abs(s.radius[0] - 0.46) < 0.2 * MM and 0.015 < s.delta[0] < 0.035
    assert s.gap2[0] < 0.05 * MM
    assert s1002_uic60.e0 == pytest.approx(0.7533, abs=1e-3)


def test_against_contact_manchester_benchmark_a22():
    """CONTACT's reference results for the Manchester benchmark A-2.2 (S1002/UIC60 1:40, 1435,
    1360, r0 = 0.46 m; examples/mbench_a22_left.ref_out, github.com/eve70a/CONTACT; elastic, 10 kN):
    case 2 (wheelset 0.5 mm to the right, yaw 1.2 mrad): left-wheel contact 4.72 mm outside the
    tape circle, contact angle 0.0211 rad, roll 2.304e-5 rad. Case 1 (centred): 1.87 mm, 0.0290 rad.
    Differences come from the benchmark's digitised S1002 v3 against the polynomial definition and
    from elastic vs rigid contact; near the centred position the gap is flat (< 0.01 mm over
    ±8 mm of the wheel), so the rigid contact point moves by mm for µm changes: case 1 is checked
    through the gap at CONTACT's point, not the location."""
    tc = TrackContact("S1002", "UIC60")
    s = tc.solve(-0.5e-3, 1.2e-3)
    assert s.y_wheel[0] / MM == pytest.approx(4.72, abs=0.6)
    assert s.delta[0] == pytest.approx(0.0211, abs=0.002)
    assert abs(s.theta) == pytest.approx(2.304e-5, rel=0.08)
    c = tc.solve(0.0)
    (yt, g), _ = tc._gaps(0.0, c.theta, [tc._trace(k, 0.0) for k in (0, 1)])
    g = g + c.z
    assert np.interp(1.87 * MM, tc._xi[0], g) < 2e-6     # CONTACT's case-1 point: in contact to 2 µm


def test_flange_contact(s1002_uic60):
    g = s1002_uic60
    delta = g.columns[0]["delta"]
    y_flange = g.y[np.argmax(delta > 1.0)]   # first flank contact (contact angle > 57°)
    # nominal flangeway clearance (1435 - 1360 - 2·32.3)/2 = 5.2 mm; flange contact follows it
    assert 5.2 * MM < y_flange < 8 * MM, y_flange
    # S1002/UIC60 1:40 climbs continuously through the throat (R13 corner) before jumping to the
    # flank: the contact angle rises monotonically from the tread to the flange root
    sel = (g.y > 3 * MM) & (g.y < y_flange)
    assert np.all(np.diff(delta[sel]) > 0) and delta[sel][-1] > 0.5


def test_yaw_enters_the_trace_at_second_order():
    tc = TrackContact("S1002", "UIC60")
    ye0, ze0 = tc._trace(0, 0.0)
    psi = 0.01
    ye, ze = tc._trace(0, psi)
    xi = tc._xi[0]
    r = tc.wheel_radius + tc.wheels[0](xi)
    rp = tc.wheels[0](xi, 1)
    eta = tc.flangeback / 2 + tc.tape_offset + xi
    np.testing.assert_allclose(ye - ye0, -r * rp * psi ** 2 - eta * psi ** 2 / 2, rtol=2e-3, atol=1e-9)
    np.testing.assert_allclose(ze - ze0, r * rp ** 2 * psi ** 2 / 2, rtol=2e-3, atol=1e-12)


def test_evaluate_interpolates_the_solutions_and_zeroes_the_compression(s1002_uic60):
    g = s1002_uic60
    i = np.arange(0, len(g.y), 37)
    side = np.where(i % 2 == 0, 1.0, -1.0)
    dr, delta, dz = g.evaluate(g.y[i], side)
    k = np.where(side > 0, 0, 1)
    np.testing.assert_allclose(dr, [g.columns[kk]["dr"][ii] for kk, ii in zip(k, i)], atol=1e-15)
    # between nodes on the tread (no jumps): close to a fresh solve
    for yq in (0.71e-3, -2.33e-3):
        s = g.track.solve(yq)
        assert g.evaluate(np.array([yq]), np.array([1.0]))[1][0] == pytest.approx(s.delta[0], abs=2e-4)
    # contact_forces with the rigid-contact pose (z_w, θ) from the tables and the rails raised by
    # 1e-5 m: both wheels are compressed by 1e-5 m (dz consistent with its b0 θ term); each wheel
    # has its own Hertz constant, so the compression is G_k N^(2/3)
    params = ContactParams.ice3(7e4)
    g2 = ProfileGeometry("S1002", "UIC60", b0=params.b0, y_max=4e-3, dy=0.1e-3)
    for j in (5, 20, 60):
        qv = np.zeros((8, 1))
        qv[0, 0], qv[1, 0], qv[2, 0] = g2.y[j], g2.z_centre[j], g2.theta[j]
        rail = np.zeros((4, 2))
        rail[1] = 1e-5
        side = np.array([1.0, -1.0])
        res = contact_forces(qv, rail, 50.0, g2, params, np.full(2, 7e4), side)
        comp = g2.evaluate_contact(np.full(2, g2.y[j]), side).G * res.N ** (2 / 3)
        np.testing.assert_allclose(comp, 1e-5, rtol=1e-6, err_msg=f"j = {j}, N = {res.N}")


def test_profile_geometry_bad_input():
    with pytest.raises(P.ProfileError, match="gauge"):
        TrackContact("S1002", "UIC60", gauge=14.35)
    with pytest.raises(P.ProfileError, match="y_max"):
        ProfileGeometry("S1002", "UIC60", y_max=0.5)
    g = ProfileGeometry("S1002", "UIC60", y_max=4e-3, dy=0.2e-3)
    with pytest.raises(ValueError, match="amplitude"):
        g.equivalent_conicity(5e-3)


def test_equivalent_conicity_s1002_uic60_in_published_range(s1002_uic60):
    """New S1002 on UIC60 1:40, 1435 mm gauge, 1360 mm flange-back: tan γe(3 mm) is quoted around
    0.15–0.2 in the literature (e.g. O. Polach, VSD 48 Suppl. (2010), "Characteristic parameters of
    nonlinear wheel/rail contact geometry"; not retrievable here, so the band is kept wide). The ODE
    and harmonic methods agree to 2 % at 3 mm (no flange contact within the amplitude)."""
    ode = s1002_uic60.equivalent_conicity(3e-3)
    harm = s1002_uic60.equivalent_conicity(3e-3, "harmonic")
    assert 0.12 < ode < 0.25, ode
    assert harm == pytest.approx(ode, rel=0.02)


# --- elastic equivalent contact (Kik–Piotrowski virtual penetration) -----------------------------

def _dr_steps(g, half_width=3 * MM):
    sel = np.abs(g.y) <= half_width + 1e-12
    return g.columns[0]["dr"][sel], np.max(np.abs(np.diff(g.columns[0]["dr"][sel])))


def test_elastic_contact_tends_to_the_rigid_point_on_a_single_hertzian_contact():
    """LM on 60 kg/m (one contact zone across the tread): the penetration-weighted contact point
    approaches the rigid one as the virtual penetration vanishes; measured max |Δ dr| over |y| <= 3 mm
    69.9 / 29.3 / 15.1 µm for 16 / 4 / 1 µm (the deviation comes from the profile's asymmetry over
    the region, so it falls with the region width ~ sqrt(penetration))."""
    rigid = ProfileGeometry("LM", "60kg", centred_radius=True, y_max=4 * MM)
    dr0, _ = _dr_steps(rigid)
    errs = []
    for pen in (16e-6, 4e-6, 1e-6):
        el = ProfileGeometry("LM", "60kg", centred_radius=True, y_max=4 * MM, penetration=pen)
        dr, _ = _dr_steps(el)
        errs.append(np.max(np.abs(dr - dr0)))
    print("max |dr - dr_rigid| (m):", errs)
    assert errs[0] > errs[1] > errs[2] and errs[2] < 2e-5 and errs[0] < 1e-4
    # the by-parts curvature sum gives the point's own Hertz constant (measured 0.10 % at 1 µm)
    assert el.G_centre == pytest.approx(rigid.G_centre, rel=5e-3)


def test_elastic_contact_removes_the_s1002_uic60_contact_point_jump():
    """S1002/UIC60 1:40: the rigid Δr jumps by 0.44 mm within one table step (0.05 mm) where the
    tread and flange-root minima swap; with the default virtual penetration (0.55 × the Hertz
    approach under the trailer's 71.6 kN: 35.8 µm) no step over |y| <= 3 mm exceeds 30 µm
    (measured 20.7 µm, the LM's smooth tread has 27 µm), the tables stay left/right symmetric, and
    EN 15302's conicity (rigid by definition) is the same number as the rigid geometry's."""
    from vehicle_fmu.ice3 import CarParams, profile_geometry
    load = CarParams.of("trailer").wheel_load
    rigid = ProfileGeometry("S1002", "UIC60", centred_radius=True, y_max=4 * MM)
    el = ProfileGeometry("S1002", "UIC60", centred_radius=True, y_max=4 * MM,
                         elastic_load=load)
    assert el.penetration == pytest.approx(0.55 * rigid.G_centre * load ** (2 / 3), rel=1e-9)
    assert el.penetration == pytest.approx(35.8e-6, rel=0.01)
    (_, step_rigid), (_, step_el) = _dr_steps(rigid), _dr_steps(el)
    print(f"max dr step over |y| <= 3 mm: rigid {step_rigid * 1e6:.1f} µm, elastic {step_el * 1e6:.1f} µm")
    assert step_rigid > 0.4 * MM and step_el < 30e-6
    for f in ("dr", "delta", "dz", "G", "C22"):
        np.testing.assert_allclose(el.columns[0][f], el.columns[1][f][::-1], rtol=1e-9, atol=1e-12)
    assert el.equivalent_conicity(3 * MM) == pytest.approx(rigid.equivalent_conicity(3 * MM), rel=1e-9)
    # the elastic Δr has a smaller describing-function conicity at 0.5 mm (0.20 against the
    # rigid jump's 0.59) and a larger local slope at the centre (two zones share the load)
    assert el.equivalent_conicity(0.5 * MM, elastic=True) < 0.5 * rigid.equivalent_conicity(0.5 * MM)
    assert profile_geometry("S1002", "UIC60").penetration == pytest.approx(el.penetration, rel=1e-12)


def test_elastic_contact_bad_input():
    with pytest.raises(P.ProfileError, match="penetration"):
        ProfileGeometry("S1002", "UIC60", y_max=2 * MM, penetration=-1e-6)
    with pytest.raises(P.ProfileError, match="elastic_load"):
        ProfileGeometry("S1002", "UIC60", y_max=2 * MM, elastic_load=0.0)
    with pytest.raises(P.ProfileError, match="not both"):
        ProfileGeometry("S1002", "UIC60", y_max=2 * MM, penetration=1e-5, elastic_load=7e4)
    with pytest.raises(P.ProfileError, match="two_point"):
        ProfileGeometry("S1002", "UIC60", y_max=2 * MM, penetration=1e-5, two_point=True)
    from vehicle_fmu.ice3 import profile_geometry
    with pytest.raises(P.ProfileError, match="contact"):
        profile_geometry("S1002", "UIC60", contact="soft")
    with pytest.raises(P.ProfileError, match="wheel_load"):
        profile_geometry("S1002", "UIC60", contact="rigid", wheel_load=7e4)


def test_contact_geometry_main_writes_png(tmp_path):
    out = tmp_path / "cg.png"
    res = contact_geometry_main("S1002", "UIC60", str(out), y_max=8e-3, wheel_load=71613.0)
    assert out.stat().st_size > 10_000 and 0.1 < res["equivalent_conicity"] < 0.3
    assert res["penetration"] == pytest.approx(35.8e-6, rel=0.01)


def test_hot_columns_equal_the_full_evaluation(s1002_uic60):
    """``evaluate_hot`` (the single-contact hot loop's subset) returns exactly the same values as
    the corresponding columns of ``evaluate_contact``."""
    from vehicle_fmu.wheelrail_geometry import HotTables
    rng = np.random.default_rng(7)
    dy, side = rng.uniform(-13e-3, 13e-3, 64), np.tile([1.0, -1.0], 32)
    full, hot = s1002_uic60.evaluate_contact(dy, side), s1002_uic60.evaluate_hot(dy, side)
    for f in HotTables._fields:
        assert np.array_equal(getattr(hot, f), getattr(full, f)), f


def test_cone_ellipse_is_the_hertz_ellipse_of_its_curvatures():
    """The equivalent-cone contact's ellipse (ContactParams.ice3) is Hertz's for A = 1/(2 R_w),
    B = 1/(2 R_r) with the combined modulus of two steel bodies; for R_w = R_r = R (crossed
    cylinders, equal curvature sums) it is Johnson's sphere of radius R on a plane,
    a = (3 N R / (4 E*))^(1/3). (Until
    2026-12-15 it used one body's modulus: 2^(-1/3) of these semi-axes.) The public API of the
    contact module offers the general functions."""
    import vehicle_fmu.contact as c
    N, Rw, Rr = 71613.0, 0.46, 0.3
    a, b = c.cone_ellipse(N, Rw, Rr)
    h = hertz_ellipse(1 / (2 * Rw), 1 / (2 * Rr), N, combined_modulus())
    assert (a, b) == pytest.approx((h.a, h.b), rel=1e-12)
    R = 0.4
    a1, b1 = c.cone_ellipse(N, R, R)
    assert a1 == pytest.approx((3 * N * R / (4 * combined_modulus())) ** (1 / 3), rel=1e-12)
    assert b1 == pytest.approx(a1, rel=1e-12)
    cp = c.ContactParams.ice3(N)
    assert cp.f11 == pytest.approx(c.STEEL_G * a * b * 4.12, rel=1e-12)
    assert c.hertz_ellipse is hertz_ellipse and c.kalker_coefficients is kalker_coefficients
    assert callable(c.fastsim)
