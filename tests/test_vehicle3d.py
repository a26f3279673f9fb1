"""Tests of the 3D ICE-3 train (vehicle_fmu.ice3, vehicle_fmu.contact), rigid track."""

import math

import numpy as np
import pytest

from vehicle_fmu.contact import EquivalentGeometry, contact_forces, hertz_constant_lm
from vehicle_fmu.base import VehicleConfigError
from vehicle_fmu.factory import build_vehicle
from vehicle_fmu.trains import G
from vehicle_fmu.ice3 import (BODY, BOGIE0, BOGIE1, NDOF, WS0, CarParams, Ice3Train3D,
                              car_matrices)

Y, Z, TH, PHI, PSI = 0, 1, 2, 3, 4  # body DOF offsets
WY, WZ, WTH, WPSI = 0, 1, 2, 3  # wheelset DOF offsets


def ws(w, d):
    return WS0 + 4 * w + d


@pytest.fixture(scope="module")
def trailer():
    p = CarParams.of("trailer")
    return p, car_matrices(p)


@pytest.fixture(scope="module")
def one_car():
    return Ice3Train3D(1, speed=200 / 3.6)


def zero_inputs(m):
    return np.zeros((8, m.n_wheels))


# ---------------------------------------------------------------------------------------------
# matrices

@pytest.mark.parametrize("kind", ["tractor", "trailer"])
def test_matrices_symmetric_psd_rigid_modes(kind):
    p = CarParams.of(kind)
    M, K, C, _ = car_matrices(p)
    for name, A in (("M", M), ("K", K), ("C", C)):
        assert np.array_equal(A, A.T), f"{name} not symmetric"
    ev = np.linalg.eigvalsh(K)
    scale = ev.max()
    assert ev.min() > -1e-12 * scale, f"K not PSD: min eigenvalue {ev.min():.3e}"
    nullity = int(np.sum(ev < 1e-10 * scale))
    assert nullity == 4, f"expected 4 rigid-body modes (y, z, roll, yaw), got {nullity}: {ev[:6]}"
    # the expected rigid motions
    x = {BODY: 0.0, BOGIE0: p.Lc, BOGIE1: -p.Lc}
    zc = {BODY: p.h3 + p.h2 + p.h1, BOGIE0: p.h3, BOGIE1: p.h3}
    bodies = [(b, x[b], zc[b], False) for b in (BODY, BOGIE0, BOGIE1)]
    bodies += [(WS0 + 4 * w, xw, 0.0, True)
               for w, xw in enumerate((p.Lc + p.Lt, p.Lc - p.Lt, -p.Lc + p.Lt, -p.Lc - p.Lt))]
    modes = {k: np.zeros(NDOF) for k in ("y", "z", "roll", "yaw", "pitch")}
    for blk, xb, zb, is_ws in bodies:
        modes["y"][blk + Y] = 1
        modes["z"][blk + Z] = 1
        modes["roll"][blk + TH] = 1
        modes["roll"][blk + Y] = -zb
        modes["yaw"][blk + (3 if is_ws else PSI)] = 1
        modes["yaw"][blk + Y] = xb
        modes["pitch"][blk + Z] = -xb
        if not is_ws:
            modes["pitch"][blk + PHI] = 1
    for k in ("y", "z", "roll", "yaw"):
        r = np.linalg.norm(K @ modes[k]) / (scale * np.linalg.norm(modes[k]))
        assert r < 1e-12, f"rigid {k} strains the suspension: {r:.2e}"
    # without longitudinal DOFs the rigid pitch stretches the longitudinal springs (module doc)
    assert np.linalg.norm(K @ modes["pitch"]) > 1e-3 * scale


def test_matrices_against_paper_eqs_8_to_12(trailer):
    """Legible entries of Eqs. 8–12 (x rows/cols dropped); disagreements are in the docstring."""
    p, (M, K, C, _) = trailer
    k1y, k1z, k1x, k2x, k2y, k2z = p.k1y, p.k1z, p.k1x, p.k2x, p.k2y, p.k2z
    h1, h2, h3, b1, b2, b3, b4, Lc, Lt = p.h1, p.h2, p.h3, p.b1, p.b2, p.b3, p.b4, p.Lc, p.Lt
    B, T1, T2 = BODY, BOGIE0, BOGIE1
    expect = {
        # Eq. 8, car body
        (B + Y, B + Y): 4 * k2y, (B + Z, B + Z): 4 * k2z, (B + Y, B + TH): 4 * h1 * k2y,
        (B + TH, B + TH): 4 * (b1 ** 2 * k2z + h1 ** 2 * k2y),
        (B + PHI, B + PHI): 4 * (h1 ** 2 * k2x + Lc ** 2 * k2z),
        (B + PSI, B + PSI): 4 * (b3 ** 2 * k2x + Lc ** 2 * k2y),
        # Eq. 9, bogie (y-roll: paper 2*2 h3 k1y; assembly adds -2 h2 k2y, see docstring)
        (T1 + Y, T1 + Y): 2 * (2 * k1y + k2y), (T1 + Z, T1 + Z): 2 * (2 * k1z + k2z),
        (T1 + TH, T1 + TH): 2 * (b1 ** 2 * k2z + 2 * b2 ** 2 * k1z + h2 ** 2 * k2y
                                 + 2 * h3 ** 2 * k1y),
        (T1 + PHI, T1 + PHI): 2 * (h2 ** 2 * k2x + 2 * h3 ** 2 * k1x + 2 * Lt ** 2 * k1z),
        (T1 + PSI, T1 + PSI): 2 * (b3 ** 2 * k2x + 2 * b4 ** 2 * k1x + 2 * Lt ** 2 * k1y),
        # Eq. 10, wheelset (roll: paper b0, assembly b2)
        (ws(0, WY), ws(0, WY)): 2 * k1y, (ws(0, WPSI), ws(0, WPSI)): 2 * b4 ** 2 * k1x,
        # Eq. 11, car body - bogie j (j = 1 front: (-1)^j = -1)
        (B + Y, T1 + Y): -2 * k2y, (B + Z, T1 + Z): -2 * k2z, (B + Y, T1 + TH): 2 * h2 * k2y,
        (B + TH, T1 + Y): -2 * h1 * k2y, (B + TH, T1 + TH): -2 * (b1 ** 2 * k2z - h1 * h2 * k2y),
        (B + PHI, T1 + Z): 2 * Lc * k2z, (B + PHI, T2 + Z): -2 * Lc * k2z,
        (B + PHI, T1 + PHI): 2 * h1 * h2 * k2x,
        (B + PSI, T1 + Y): -2 * Lc * k2y, (B + PSI, T2 + Y): 2 * Lc * k2y,
        (B + PSI, T1 + TH): 2 * h2 * Lc * k2y, (B + PSI, T1 + PSI): -2 * b3 ** 2 * k2x,
        # Eq. 12, bogie - wheelset
        (T1 + Y, ws(0, WY)): -2 * k1y, (T1 + TH, ws(0, WY)): -2 * h3 * k1y,
        (T1 + PSI, ws(0, WPSI)): -2 * b4 ** 2 * k1x,
    }
    bad = {k: (K[k], v) for k, v in expect.items() if not math.isclose(K[k], v, rel_tol=1e-12,
                                                                          abs_tol=1e-6)}
    assert not bad, f"entries (assembled, paper): {bad}"
    # documented disagreements
    assert K[T1 + Y, T1 + TH] == pytest.approx(2 * (2 * h3 * k1y - h2 * k2y), rel=1e-12)
    assert K[ws(0, WTH), ws(0, WTH)] == pytest.approx(2 * b2 ** 2 * k1z, rel=1e-12)
    assert K[T1 + TH, ws(0, WTH)] == pytest.approx(-2 * b2 ** 2 * k1z, rel=1e-12)
    assert K[T1 + PSI, ws(0, WY)] == pytest.approx(-2 * Lt * k1y, rel=1e-12)  # front wheelset
    # damping has the same form (k -> c): Eq. 8 bounce
    assert C[B + Z, B + Z] == pytest.approx(4 * p.c2z, rel=1e-12)
    assert C[ws(0, WZ), ws(0, WZ)] == pytest.approx(2 * p.c1z, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# static loads and body modes

def test_static_wheel_loads_shared_by_geometry():
    m = Ice3Train3D(8, speed=200 / 3.6)
    expected = np.repeat([CarParams.of(t).wheel_load for t in m.car_types], 8)
    err = np.max(np.abs(m.Q - expected) / expected)
    assert err < 1e-3, f"static wheel loads off by {err:.2e}"
    assert np.all(m.Fz < 0)
    weight = sum((p.m_c + 2 * p.m_t + 4 * p.m_w) * G
                 for p in (CarParams.of(t) for t in m.car_types))
    assert -m.Fz.sum() == pytest.approx(weight, rel=1e-9)
    # on a displaced rail the vertical equilibrium still holds
    rng = np.random.default_rng(3)
    u = zero_inputs(m)
    u[1] = rng.normal(0, 3e-4, m.n_wheels)
    m.initialize(0.0, u)
    assert -m.Fz.sum() == pytest.approx(weight, rel=1e-6), (-m.Fz.sum(), weight)
    h = 1e-3
    m.initialize(0.0, zero_inputs(m))
    for n in range(100):
        m.step(n * h, h, zero_inputs(m))
    err = np.max(np.abs(m.Q - expected) / expected)
    assert err < 1e-6 and m.contact_loss_count == 0, err


def test_static_solve_with_extrapolated_increments_is_the_plain_one():
    """The static solve on a rough rail (mm: a few hundred 20 µm increments) starts each
    increment's Newton from the extrapolation of the last two (issue 23): the same
    equilibrium as one Newton solve per increment from the previous solution, with under half
    the Newton iterations. Both stop at max |r| < 1e-7 P0 (8e-3 N), which leaves up to about
    1e-9 m in the softest static direction (a wheelset's lateral gravitational stiffness,
    order 1e7 N/m); measured 1.3e-11 m."""
    rng = np.random.default_rng(11)
    rail = np.zeros((4, 16))
    rail[0] = rng.normal(0, 1.5e-3, 16)
    rail[1] = rng.normal(0, 2e-3, 16) - 1e-3
    calls = {}

    def counting(m):
        inner = m._contact_jacobians

        def jac(*a):
            calls[m] = calls.get(m, 0) + 1
            return inner(*a)
        m._contact_jacobians = jac
        return m

    fast, plain = counting(Ice3Train3D(2, speed=50.0)), counting(Ice3Train3D(2, speed=50.0))
    q_fast = fast._static_solve(rail, fast.q_static)
    n_inc = int(math.ceil(np.abs(rail[:2]).max() / 20e-6))
    assert n_inc > 100
    q = plain.q_static
    for k in range(1, n_inc + 1):       # one increment per call: no extrapolation
        q = plain._static_solve(rail * (k / n_inc), q)
    assert np.abs(q_fast - q).max() < 1e-9
    assert calls[fast] < 0.5 * calls[plain], (calls[fast], calls[plain])


def test_kernel_trial_on_a_rough_rail():
    """The numba step's trial at ``prepare`` (vehicle_fmu/ice3/fast.py) steps around the rail
    the model stands on: on a rough rail (mm) it once stepped around a straight one, met a
    mm step at every wheel (23 MN of Hertz force, 200 contact iterations without
    convergence) and, on an AVX-512 CPU, rejected the kernels for most random-track
    crossings. Now the trial's forces stay physical and the kernels are taken."""
    from vehicle_fmu.ice3 import fast
    rng = np.random.default_rng(5)
    m = Ice3Train3D(2, speed=55.0)
    u = zero_inputs(m)
    u[4] = rng.normal(0, 1.5e-3, m.n_wheels)          # irregularity: alignment, vertical
    u[5] = rng.normal(0, 2e-3, m.n_wheels)
    m.initialize(0.0, u)
    m.prepare(1e-3)
    fast_path = m._fast
    m._fast = None
    after = fast._trial(m, m.step)
    m._fast = fast_path
    layout = dict(m._state_layout())
    assert layout["N"] == (m.n_wheels,)
    P0 = m.P0.max()
    N = after["N"] if "N" in after else None
    if N is None:                                      # the state as one float buffer
        off = 0
        for name, shape in m._state_layout():
            size = int(np.prod(shape))
            if name == "N":
                N = after["buffer"][off: off + size]
            off += size
    assert np.max(N) < 3 * P0, np.max(N)
    if fast.enabled():
        assert m.kernel == "numba", m.kernel


def body_closed_forms(p):
    """Body on its secondary suspension, bogies fixed, x held (Hz)."""
    m, Jx, Jy, Jz = p.m_c, p.J_cx, p.J_cy, p.J_cz
    f = {"bounce": math.sqrt(4 * p.k2z / m),
         "pitch": math.sqrt(4 * (p.Lc ** 2 * p.k2z + p.h1 ** 2 * p.k2x) / Jy),
         "yaw": math.sqrt(4 * (p.Lc ** 2 * p.k2y + p.b3 ** 2 * p.k2x) / Jz)}
    a, b = 4 * p.k2y / m, 4 * p.h1 * p.k2y / m
    c, d = 4 * p.h1 * p.k2y / Jx, 4 * (p.b1 ** 2 * p.k2z + p.h1 ** 2 * p.k2y) / Jx
    disc = math.sqrt((a - d) ** 2 + 4 * b * c)
    f["lower sway"] = math.sqrt((a + d - disc) / 2)
    f["upper sway (roll)"] = math.sqrt((a + d + disc) / 2)
    return {k: v / (2 * math.pi) for k, v in f.items()}


@pytest.mark.parametrize("kind", ["tractor", "trailer"])
def test_body_mode_frequencies(kind):
    p = CarParams.of(kind)
    M, K, _, _ = car_matrices(p)
    sl = slice(BODY, BODY + 5)
    w2 = np.linalg.eigvals(np.linalg.solve(M[sl, sl], K[sl, sl])).real
    f = np.sort(np.sqrt(w2)) / (2 * math.pi)
    ref = np.sort(list(body_closed_forms(p).values()))
    err = np.abs(f - ref) / ref
    assert np.all(err < 0.02), f"{kind}: assembled {f}, closed forms {ref}, errors {err}"


# ---------------------------------------------------------------------------------------------
# dynamics on a rigid track

def harmonic_inputs(m, t, A, w):
    """Same vertical irregularity A sin(w (t - offset/v)) on both rails at every wheel."""
    ph = w * (t - m.wheel_offsets / m.speed)
    u = zero_inputs(m)
    u[5] = A * np.sin(ph)
    u[7] = A * w * np.cos(ph)
    return u


@pytest.mark.parametrize("freq", [1.0, 5.0])
def test_harmonic_vertical_response_matches_linear_frf(one_car, freq):
    m = one_car
    h, A, w = 1e-3, 2e-5, 2 * math.pi * freq
    m.initialize(0.0, zero_inputs(m))
    zs = m.q[0, BODY + Z]
    n_tr, n_fit = 6000, 2000
    zt = np.empty(n_fit)
    pt = np.empty(n_fit)
    for n in range(n_tr + n_fit):
        m.step(n * h, h, harmonic_inputs(m, (n + 1) * h, A, w))
        if n >= n_tr:
            zt[n - n_tr] = m.q[0, BODY + Z] - zs
            pt[n - n_tr] = m.q[0, BODY + PHI]
    t = (np.arange(n_tr, n_tr + n_fit) + 1) * h
    X = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    cz = np.linalg.lstsq(X, zt, rcond=None)[0]
    cp = np.linalg.lstsq(X, pt, rcond=None)[0]
    # linear FRF of the assembled matrices: the rail enters where the wheelset z does; the yaw
    # dampers (Maxwell, pitch-coupled through their heights) as their impedance at w
    M, C, K = m.linear_matrices(omega=w)
    F = np.zeros(NDOF, dtype=complex)
    phase = np.exp(-1j * w * m.wheel_offsets[0::2] / m.speed)
    for w_ in range(4):
        F[WS0:] -= m.Jq[0][:, 4 * w_ + 1] * A * phase[w_]
    Xc = np.linalg.solve(K - w * w * M + 1j * w * C, F)
    amp_sim = math.hypot(cz[0], cz[1])
    print(f"FRF {freq} Hz: bounce {amp_sim / abs(Xc[BODY + Z]) - 1:+.2e}, "
          f"pitch {math.hypot(cp[0], cp[1]) / abs(Xc[BODY + PHI]) - 1:+.2e}")
    amp_lin = abs(Xc[BODY + Z])
    pamp_sim, pamp_lin = math.hypot(cp[0], cp[1]), abs(Xc[BODY + PHI])
    assert abs(amp_sim / amp_lin - 1) < 0.01, f"{freq} Hz bounce: sim {amp_sim:.4e}, FRF {amp_lin:.4e}"
    assert abs(pamp_sim / pamp_lin - 1) < 0.01, f"{freq} Hz pitch: sim {pamp_sim:.4e}, FRF {pamp_lin:.4e}"


def test_power_balance_closes(one_car):
    W, D, dE, err = power_balance(one_car)
    assert err < 1e-3, f"work {W:.4e} J, dissipated {D:.4e} J, dE {dE:.4e} J: error {err:.2e}"
    assert D > 0.1 * abs(W)
    assert np.max(np.abs(one_car.Fd)) > 0  # the yaw dampers took part


def power_balance(m, n_steps=2000, lateral_ramp=0.0):
    """Run m over random vertical and lateral irregularities: (work by the contact forces W,
    dissipated D, change of stored energy dE, relative error |W - D - dE|/max(|W|, D)).
    ``lateral_ramp`` (s) > 0 fades the lateral irregularity in (w = 3τ² - 2τ³, τ = t/ramp) so
    that the run starts from the static state on a laterally straight rail."""
    h = 1e-3
    m.initialize(0.0, zero_inputs(m))
    rng = np.random.default_rng(5)
    k = rng.uniform(0.2, 3.0, 6)  # rad/m
    amp = rng.uniform(0.5e-3, 1.5e-3, 6)
    phs = rng.uniform(0, 2 * np.pi, (6, 2))

    def inputs(t):
        x = m.wheel_x(t)
        u = zero_inputs(m)
        for i in range(6):
            arg = k[i] * x + phs[i, 0]
            u[5] += amp[i] * np.sin(arg)
            u[7] += amp[i] * k[i] * m.speed * np.cos(arg)
            arg = k[i] * x + phs[i, 1]
            u[4] += 0.5 * amp[i] * np.sin(arg)
            u[6] += 0.5 * amp[i] * k[i] * m.speed * np.cos(arg)
        if lateral_ramp > 0 and t < lateral_ramp:
            tau = t / lateral_ramp
            w, dw = 3 * tau ** 2 - 2 * tau ** 3, 6 * tau * (1 - tau) / lateral_ramp
            u[6] = w * u[6] + dw * u[4]
            u[4] *= w
        return u

    def fc(u):
        return m.contact_generalized(m._rail(u[:, :m.n_wheels]))

    m.initialize(0.0, inputs(0.0))
    E0 = m.energy()
    F_old = fc(inputs(0.0))
    W = D = 0.0
    for n in range(n_steps):
        q0, v0, Fd0 = m.q.copy(), m.v.copy(), m.Fd.copy()
        u = inputs((n + 1) * h)
        m.step(n * h, h, u)
        F_new = fc(u)
        W += float(np.sum(0.5 * (F_old + F_new) * (m.q - q0)))
        D += h * m.dissipation_rate(0.5 * (v0 + m.v), 0.5 * (Fd0 + m.Fd))
        F_old = F_new
    dE = m.energy() - E0
    err = abs(W - D - dE) / max(abs(W), D)
    print(f"power balance: W {W:.5e} J, D {D:.5e} J, dE {dE:.5e} J, error {err:.2e}")
    return W, D, dE, err


def offset_run(m, y0, n_steps, h=1e-3):
    """Every wheelset y0 to the left (rolled by the cone's kinematic roll σ y0/b0, or for a
    profile geometry raised and rolled to its rigid-contact pose, so that the wheel loads do not
    change), bodies at rest, flat rigid track: wheelset |y| envelope per 1 s."""
    geo = m.geometry
    m.q[:, WS0::4] += y0
    if hasattr(geo, "evaluate_contact"):  # ProfileGeometry tables
        m.q[:, WS0 + 1::4] += np.interp(y0, geo.y, geo.z_centre)
        m.q[:, WS0 + 2::4] += np.interp(y0, geo.y, geo.theta)
    else:
        m.q[:, WS0 + 2::4] += geo.roll_parameter * y0 / m._cp.b0
    env = np.empty(n_steps)
    for n in range(n_steps):
        m.step(n * h, h, zero_inputs(m))
        env[n] = np.max(np.abs(m.q[:, WS0::4]))
    return env.reshape(-1, round(1 / h)).max(axis=1)


def _least_damped_wheelset_mode(m, car):
    """Largest real part (1/s) among the linear modes of ``car`` whose displacement has more
    than 5 % of its norm in the wheelset lateral DOFs (the car-body modes, less damped, are
    hardly excited by a wheelset offset)."""
    w, V = np.linalg.eig(m.state_matrix(m.speed, car))
    q = V[:NDOF]
    ws = np.zeros(NDOF, bool)
    ws[WS0::4] = True
    part = (np.abs(q[ws]) ** 2).sum(axis=0) / (np.abs(q) ** 2).sum(axis=0)
    return float(np.max(w.real[part > 0.05]))


@pytest.mark.parametrize("kmh", [200.0, 300.0, 400.0])
def test_lateral_offset_decays_with_yaw_dampers(kmh):
    """Default (Table 4 + yaw dampers): a 3 mm wheelset offset decays at 200-400 km/h at the
    rate of the least damped linear mode with wheelset participation (module doc: -0.91, -1.54,
    -2.06 1/s, the trailer's). The envelope's log slope while it falls from 30 % to 0.1 % of
    the offset must match it within 20 % (the mode is not alone at first; below that a slow
    car-body mode, -0.48 1/s, carries a sub-µm tail)."""
    m = Ice3Train3D(3, speed=kmh / 3.6)  # tractor, trailer, tractor
    env = offset_run(m, 3e-3, 10_000)
    t = np.arange(len(env)) + 0.5
    sel = (env < 0.3 * 3e-3) & (env > 1e-3 * 3e-3)
    assert sel.sum() >= 3, env
    rate = -np.polyfit(t[sel], np.log(env[sel]), 1)[0]
    lin = -max(_least_damped_wheelset_mode(m, car) for car in (0, 1))
    print(f"{kmh} km/h: envelope {env * 1e3} mm, decay rate {rate:.3f} 1/s, linear {lin:.3f} 1/s")
    assert np.all(np.diff(env[1:int(t[sel][-1]) + 1]) < 0), env
    assert env[-1] < 1e-3 * env[0] and m.contact_loss_count == 0
    assert rate == pytest.approx(lin, rel=0.2)


@pytest.mark.parametrize("kmh", [150.0, 200.0])
def test_lateral_offset_decays_below_critical_speed_table4(kmh):
    """Pure Table 4 below its critical speed (244 km/h, trailer): a 1 mm offset decays."""
    m = Ice3Train3D(3, speed=kmh / 3.6, tractor=CarParams.table4("tractor"),
                    trailer=CarParams.table4("trailer"))
    env = offset_run(m, 1e-3, 4000)
    assert env[-1] < 0.5 * 1e-3, env


def test_lateral_offset_grows_above_critical_speed_table4():
    """Pure Table 4 (no yaw dampers): 260 km/h is above the trailer's linear critical speed
    (244 km/h): the motion grows."""
    m = Ice3Train3D(3, speed=260 / 3.6, tractor=CarParams.table4("tractor"),
                    trailer=CarParams.table4("trailer"))
    env = offset_run(m, 1e-3, 3000)
    assert env[2] > env[1] > env[0], env


@pytest.mark.parametrize("car, lo, hi", [(0, 255, 280), (1, 225, 250)])
def test_critical_speed_table4(car, lo, hi):
    """Pure Table 4 (no yaw dampers), cone λ = 1/20: linear critical speed per car type (0
    tractor, 1 trailer), measured 266.9 and 243.9 km/h; bogie hunting near the bogie's
    kinematic frequency."""
    m = Ice3Train3D(3, speed=200 / 3.6, tractor=CarParams.table4("tractor"),
                    trailer=CarParams.table4("trailer"))
    vc = m.critical_speed(10.0, 200.0, car=car) * 3.6
    print(f"critical speed (Table 4) car {car}: {vc:.1f} km/h")
    assert lo < vc < hi, vc
    assert m.max_real_eigenvalue(vc / 3.6 * 0.97, car) < 0 < m.max_real_eigenvalue(vc / 3.6 * 1.03, car)


@pytest.mark.parametrize("car", [0, 1])
def test_critical_speed_default_above_400_kmh(car):
    """Default (Table 4 + Maxwell yaw dampers): no linear instability up to 600 km/h; a high
    conicity (λ = 0.2) still hunts (module doc: 374.7 / 533.7 km/h), so the analysis can find
    an instability of the damped cars."""
    m = Ice3Train3D(3, speed=200 / 3.6)
    vc = m.critical_speed(10.0, 600 / 3.6, car=car)
    print(f"critical speed (default) car {car}: {vc * 3.6:.1f} km/h")
    assert vc == math.inf
    steep = Ice3Train3D(3, speed=200 / 3.6, geometry=EquivalentGeometry(conicity=0.2))
    vs = steep.critical_speed(10.0, 600 / 3.6, car=car) * 3.6
    assert (350 < vs < 400) if car == 0 else (500 < vs < 560), vs


def test_linear_stability_against_closed_forms():
    """The linearised contact (Jacobians) and the eigenvalue analysis on one wheelset, against
    Klingel's kinematic wavelength L = 2π sqrt(r0 b0/λ) (free wheelset, slow) and Wickens'
    critical speed of a wheelset restrained by ky, kψ to a fixed frame, for a pure cone (δ0 = 0,
    no roll coupling) without spin creep; 2·2 FD Jacobian columns give ~1e-3."""
    import dataclasses
    geo = EquivalentGeometry(contact_angle=0.0, roll_parameter=0.0)
    m = Ice3Train3D(1, speed=200 / 3.6, geometry=geo)
    m._cp = dataclasses.replace(m._cp, f23=0.0, f33=0.0)
    zero = np.zeros((1, NDOF))
    Jq, Jv = (J[0][:4, :4] for J in m._contact_jacobians(m.q_static, zero, np.zeros((4, 8))))
    p, cp = m.params[m.car_types[0]], m._cp
    c2 = (m.N[0] / cp.N0) ** (2 / 3)
    A, B = 2 * cp.f22 * c2, 2 * cp.f11 * c2  # wheelset creep coefficients at the static load
    lam, r0, b0, mw, J = geo.conicity, cp.r0, cp.b0, p.m_w, p.J_wz
    Mi = np.diag(1 / np.array([mw, mw, p.J_wx, J]))

    def eig(v, ky, kpsi):
        K = -Jq.copy()
        K[0, 0] += ky
        K[3, 3] += kpsi
        C = -Jv * m.speed / v
        C[1, 1] += 2 * p.c1z  # damp the Hertz bounce and roll (undamped alone: Re = 0 ± eps)
        C[2, 2] += 2 * p.b2 ** 2 * p.c1z
        return np.linalg.eigvals(np.block([[np.zeros((4, 4)), np.eye(4)], [-Mi @ K, -Mi @ C]]))

    for v in (1.0, 3.0):
        ev = eig(v, 0.0, 0.0)
        w = np.max(np.abs(ev.imag[np.abs(ev) < 100]))
        klingel = 2 * math.pi * math.sqrt(r0 * b0 / lam)
        assert 2 * math.pi * v / w == pytest.approx(klingel, rel=1e-4)
    for ky, kpsi in ((1.4e6, 2e6), (5e5, 1e6), (1e7, 1e6)):
        w2 = (A * kpsi + B * b0 ** 2 * ky) / (mw * B * b0 ** 2 + J * A)
        inv_v2 = ((mw * w2 - ky) * (J * w2 - kpsi) + A * B * lam * b0 / r0) / (A * B * b0 ** 2 * w2)
        vc = 1 / math.sqrt(inv_v2)
        assert eig(0.99 * vc, ky, kpsi).real.max() < 0 < eig(1.01 * vc, ky, kpsi).real.max(), (
            ky, kpsi, vc * 3.6)


def test_yaw_dampers_geometry_and_maxwell():
    """Yaw-damper rows strain none of the rigid motions y, z, roll, yaw; the discrete Maxwell law
    of the step matches the exact response to a harmonic elongation (trapezoidal, O(h²))."""
    from vehicle_fmu.ice3 import maxwell_impedance, yaw_dampers
    p = CarParams.of("trailer")
    Bd = yaw_dampers(p)
    assert Bd.shape == (4, NDOF) and yaw_dampers(CarParams.table4("trailer")).shape == (0, NDOF)
    _, K, _, _ = car_matrices(p)
    ev, V = np.linalg.eigh(K)
    null = V[:, ev < 1e-10 * ev.max()]
    assert np.max(np.abs(Bd @ null)) < 1e-12
    # relative yaw body-bogie psi: elongation -/+ b_yd psi (left/right)
    q = np.zeros(NDOF)
    q[BODY + PSI] = 1e-3
    np.testing.assert_allclose(Bd @ q, [-p.b_yd * 1e-3, p.b_yd * 1e-3] * 2, rtol=1e-12)
    c, k, w, h = p.c_yd, p.k_yd, 2 * math.pi * 2.0, 1e-4
    ke, ce = maxwell_impedance(c, k, w)
    alpha = 0.5 * h * k / c
    F, e_old = 0.0, 0.0
    t = np.arange(1, 40001) * h
    Fs = np.empty(t.size)
    for i, ti in enumerate(t):
        e = 1e-3 * math.sin(w * ti)
        F = ((1 - alpha) * F + k * (e - e_old)) / (1 + alpha)
        e_old = e
        Fs[i] = F
    tail = slice(30000, None)  # after the transient (time constant c/k = 0.03 s)
    exact = 1e-3 * (ke * np.sin(w * t[tail]) + ce * w * np.cos(w * t[tail]))
    assert np.max(np.abs(Fs[tail] - exact)) < 1e-4 * np.max(np.abs(exact))


def test_contact_loss_counted_and_q_zero(one_car):
    m = one_car
    m.initialize(0.0, zero_inputs(m))
    h = 1e-3
    u = zero_inputs(m)
    u[5, 0] = -1e-3  # the rail under wheel 1 drops 1 mm (static compression ~ 77 µm)
    m.step(0.0, h, u)
    assert m.contact_loss_count >= 1 and m.contact_lost[0]
    assert m.Q[0] == 0.0 and m.QP[0] == 0.0 and m.dPP[0] == pytest.approx(1.0)
    assert np.all(m.Q >= 0)


def test_outputs_and_monitors(one_car):
    m = one_car
    m.initialize(0.0, zero_inputs(m))
    h = 1e-3
    for n in range(300):
        m.step(n * h, h, harmonic_inputs(m, (n + 1) * h, 1e-4, 2 * math.pi * 3))
    np.testing.assert_array_equal(m.Q, -m.Fz)
    np.testing.assert_array_equal(m.Yf, np.abs(m.Fy))
    np.testing.assert_allclose(m.QP, m.Yf / m.Q, rtol=1e-15)
    np.testing.assert_allclose(m.H, m.Fy[0::2] + m.Fy[1::2], rtol=1e-15)
    np.testing.assert_allclose(m.dPP, 1 - m.Q / m.P0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(0.5 * (m.car_az_front + m.car_az_rear), m.car_az, rtol=1e-12)
    assert m.car_az_front[0] != m.car_az_rear[0]


def test_state_restore_bit_identical():
    state_restore_check(Ice3Train3D(2, speed=250 / 3.6))


def state_restore_check(m):
    """Steps after set_state(get_state()) repeat the original steps bit for bit."""
    h = 1e-3
    for n in range(50):
        m.step(n * h, h, harmonic_inputs(m, (n + 1) * h, 1e-4, 20.0))
    s = m.get_state()
    for n in range(50, 80):
        m.step(n * h, h, harmonic_inputs(m, (n + 1) * h, 1e-4, 20.0))
    first = m.get_state()
    m.set_state(s)
    for n in range(50, 80):
        m.step(n * h, h, harmonic_inputs(m, (n + 1) * h, 1e-4, 20.0))
    second = m.get_state()
    for k in first:
        assert np.array_equal(first[k], second[k]), k


def test_contact_function_hertz_and_saturation():
    from vehicle_fmu.contact import ContactParams
    cp = ContactParams.ice3(70e3)
    geo = EquivalentGeometry()
    side = np.array([1.0, -1.0])
    d = 1e-4
    qv = np.zeros((8, 1)); qv[1] = -d  # noqa: E702
    res = contact_forces(qv, np.zeros((4, 2)), 50.0, geo, cp, np.full(2, 70e3), side)
    np.testing.assert_allclose(res.N, (d / hertz_constant_lm(0.46)) ** 1.5, rtol=1e-12)
    # a large lateral creepage saturates at mu N (Shen–Hedrick–Elkins)
    qv[4] = 10.0  # lateral velocity: creepage 0.2
    res = contact_forces(qv, np.zeros((4, 2)), 50.0, geo, cp, np.full(2, 70e3), side)
    sd, cd = math.sin(geo.contact_angle), math.cos(geo.contact_angle)
    T = np.abs((-res.Fy + side * res.N * sd) / cd)  # creep force in the contact plane
    assert np.all(T < 0.3 * res.N * 1.06) and np.all(T > 0.3 * res.N * 0.9), (T, res.N)


def test_build_vehicle_ice3_3d_and_errors():
    m = build_vehicle("ice3_3d", 3, 60.0, 5.0, {"ice3_3d": {"trailer": {"k2z": 600e3}}})
    assert isinstance(m, Ice3Train3D) and m.n_cars == 3 and m.n_wheels == 24
    assert m.params["trailer"].k2z == 600e3
    pure = build_vehicle("ice3_3d", 3, 60.0, 5.0, {"ice3_3d": {"trailer": {"c_yd": 0.0},
                                                                 "tractor": {"c_yd": 0.0}}})
    assert not pure.Bd.any() and pure.params["trailer"] == CarParams.table4("trailer")
    with pytest.raises(VehicleConfigError) as exc:
        build_vehicle("ice3_3d", 0, -1.0, 0.0, {"ice3_3d": {"bogus": 1, "tol": -1,
                                                             "tractor": {"m_c": "x"},
                                                             "trailer": {"k_yd": 0.0}}})
    msg = str(exc.value)
    for key in ("n_cars", "speed", "[ice3_3d].bogus", "[ice3_3d].tol", "[ice3_3d.tractor].m_c",
                "[ice3_3d.trailer].k_yd"):
        assert key in msg, msg


@pytest.mark.fmu
def test_vehicle_fmu_ice3_3d_monitors(fmus):
    """The built vehicle FMU runs ice3_3d and exposes the added monitors consistently."""
    from fmpy import simulate_fmu
    names = ["wheel[1].Q", "wheel[1].Yf", "wheel[1].QP", "wheel[1].dPP", "axle[1].H",
             "wheel[1].Fy", "wheel[2].Fy", "car[1].az_front", "car[2].ay_rear"]
    r = simulate_fmu(str(fmus["vehicle"]), start_values={"vehicle_type": "ice3_3d", "n_cars": 2},
                     stop_time=0.02, output_interval=1e-3, step_size=1e-3, output=names)
    P0 = CarParams.of("tractor").wheel_load
    np.testing.assert_allclose(r["wheel[1].Q"], P0, rtol=1e-6)
    np.testing.assert_allclose(r["wheel[1].QP"], r["wheel[1].Yf"] / r["wheel[1].Q"], rtol=1e-12)
    np.testing.assert_allclose(r["axle[1].H"], r["wheel[1].Fy"] + r["wheel[2].Fy"], atol=1e-9)
    assert np.all(np.abs(r["wheel[1].dPP"]) < 1e-6)


def test_state_is_a_copy_and_checked():
    """get_state copies the one state buffer (later steps leave it alone); a state of a train
    of another length is refused by name, not copied in part."""
    m = Ice3Train3D(2, speed=250 / 3.6)
    s = m.get_state()
    before = s["buffer"].copy()
    m.step(0.0, 1e-3, harmonic_inputs(m, 1e-3, 1e-4, 20.0))
    assert np.array_equal(s["buffer"], before) and not np.array_equal(m.get_state()["buffer"], before)
    with pytest.raises(ValueError, match="'buffer' has shape"):
        m.set_state(Ice3Train3D(1, speed=250 / 3.6).get_state())
    with pytest.raises(ValueError, match="lacks"):
        m.set_state({"t": 0.0})
