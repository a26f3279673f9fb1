"""Aftershock during the crossing (issue 10): seismic support motion of the slab-track bridge,
ground motions at the supports, safety indices, scenario keys and the map command."""
import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse.linalg

from bridge_fmu.slab import SlabParams, SlabTrackBridge
from master.cosim.safety import SafetyRecorder
from master.cosim.exchange import Exchange
from master.cosim.algorithms import FixedPoint
from master.cosim.loop import simulate
from master.errors import ScenarioError
from master.scenario.spec import AftershockSpec
from master.excitation.ground_motion import SupportMotion, baseline_corrected, coherent_synthetic, harichandran_vanmarcke, prepare, read_record, wave_delays
from master.cosim.observers import Recorder
from master.excitation.profiles import GridProfile
from master.scenario.load import scenario_from_dict
from master.excitation.seismic import G, SyntheticMotion, linear_exact, load_elcentro
from master.fmi.slaves import ModelBridge, ModelVehicle
from vehicle_fmu.factory import build_vehicle

H = 1e-3
UNDAMPED = dict(damping_ratio=0.0, fastener_cx=0.0, fastener_cy=0.0, fastener_cz=0.0,
                mortar_loss_factor=0.0, connection_loss_factor=0.0)


def small_bridge(n_slots=2, **kw):
    """Two 32.5 m spans on one 14 m pier, 13 m approaches: a few thousand DOFs."""
    return SlabTrackBridge(SlabParams.from_toml(None, n_spans=2, approach_length=13.0, **kw),
                           n_slots)


def elcentro_supports(model, pga_g, wave_speed, t0=0.01, ratio=2 / 3):
    """El Centro (y) and its 2/3 (z) at every support line, with a wave-passage delay."""
    x = model.node_x[model.support_base_nodes]
    gm = load_elcentro()
    n = x.size
    gy, gz = prepare(gm, pga_g), prepare(gm, pga_g * ratio)
    starts = t0 + np.broadcast_to(wave_delays(x, wave_speed), (2, n))
    return SupportMotion([[gy] * n, [gz] * n], starts, x)


def drive(model, motion, n_steps, x=None, F=None, h=H):
    """Step the bridge alone under the support motion (step h, s); histories of the total
    monitors."""
    x = np.full(model.n_slots, -1e3) if x is None else x          # wheels off the track
    z = np.zeros(model.n_slots)
    Fz = z if F is None else F
    g = lambda t: motion.at(t).reshape(3, -1)                       # noqa: E731
    model.static_solve(x, z, Fz, ground=g(0.0))
    model.prepare(h)
    out = {k: [] for k in ("mid_y", "mid_z", "pier_top_y")}
    for n in range(1, n_steps + 1):
        model.step(h, x, z, Fz, ground=g(n * h))
        mon = model.monitors()
        for k in out:
            out[k].append(mon[k].copy())
    return {k: np.array(v) for k, v in out.items()}


# ---------------------------------------------------------------- ground motions

def test_baseline_corrected_motion_ends_at_rest_and_is_exactly_integrated():
    gm = prepare(load_elcentro(), 0.1)
    assert abs(gm.pga - 0.1 * G) < 1e-12
    sm = SupportMotion([[gm], [None]], [[0.0], [0.0]])
    T = gm.dt * (gm.acc.size - 1)
    end = sm.at(T + 1.0)
    assert np.all(end == sm.at(T + 5.0))
    assert abs(end[0, 0, 0]) < 1e-12 and abs(end[1, 0, 0]) < 1e-12, end[:2, 0, 0]
    # (u, v, a) consistent: central differences of u and v reproduce v and a to O(dt²)
    t, d = 3.3071, 1e-4
    (u0, v0, a0), (u1, v1, a1), (u2, v2, a2) = (sm.at(s)[:, 0, 0].copy() for s in (t - d, t, t + d))
    jerk = np.max(np.abs(np.diff(gm.acc))) / gm.dt      # bounds u''' (truncation d²/6 u''')
    assert abs((u2 - u0) / (2 * d) - v1) <= d * d / 6 * jerk + 1e-12
    assert abs((v2 - v0) / (2 * d) - a1) <= 1e-9               # exact within a linear piece
    assert np.all(sm.at(-0.1) == 0.0)
    raw = load_elcentro()
    # the correction is small: a drift well below the record's own level
    assert np.max(np.abs(baseline_corrected(raw).acc - raw.acc)) < 0.01 * raw.pga


def test_wave_passage_delays_and_at2_reader(tmp_path):
    assert np.allclose(wave_delays([0.0, 32.5, 65.0], 500.0), [0, 0.065, 0.13])
    assert np.allclose(wave_delays([0.0, 32.5, 65.0], -500.0), [0.13, 0.065, 0])
    assert np.all(wave_delays([0.0, 32.5], 0.0) == 0)
    gm = load_elcentro()
    vals = gm.acc / G
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD", "test", "ACCELERATION TIME SERIES IN UNITS OF G",
             f"NPTS= {vals.size}, DT= {gm.dt:.4f} SEC"]
    lines += [" ".join(f"{v:.7E}" for v in vals[i:i + 5]) for i in range(0, vals.size, 5)]
    (tmp_path / "r.AT2").write_text("\n".join(lines) + "\n")
    rec = read_record(tmp_path / "r.AT2")
    assert rec.dt == gm.dt and np.allclose(rec.acc, gm.acc, rtol=1e-6, atol=1e-9)
    (tmp_path / "r.csv").write_text("t,a\n" + "\n".join(f"{i * 0.01},{v}" for i, v in enumerate([0, 0.1, -0.2, 0])))
    rec = read_record(tmp_path / "r.csv")
    assert rec.dt == pytest.approx(0.01) and rec.pga == pytest.approx(0.2 * G)
    (tmp_path / "bad.csv").write_text("t,a\n0,0\n0.01,1\n0.03,0\n")
    with pytest.raises(ValueError, match="uniform"):
        read_record(tmp_path / "bad.csv")


def test_coherent_synthetic_motions_have_the_target_coherency():
    """Sample coherency of 2 stations 100 m apart over many seeds against Harichandran–
    Vanmarcke at 1–3 Hz (the noise spectra are mixed per frequency, so the estimate is the
    model within its sampling error ~ 1/sqrt(n_samples · bins))."""
    syn = SyntheticMotion(duration=10.0)
    x = np.array([0.0, 100.0])
    rng = np.random.default_rng(5)
    n_t = int(round(syn.duration / syn.dt)) + 1
    w = 2 * np.pi * np.fft.rfftfreq(n_t, syn.dt)
    band = (w > 2 * np.pi * 1.0) & (w < 2 * np.pi * 3.0)
    s12 = s11 = s22 = 0.0
    for _ in range(40):
        a, b = (gm.acc / syn.envelope(syn.dt * np.arange(n_t)).clip(1e-3)
                for gm in coherent_synthetic(x, rng, 0.1, "harichandran_vanmarcke", syn))
        A, B = np.fft.rfft(a)[band], np.fft.rfft(b)[band]
        s12 += np.real(A * np.conj(B)).sum()
        s11 += (np.abs(A) ** 2).sum()
        s22 += (np.abs(B) ** 2).sum()
    est = s12 / math.sqrt(s11 * s22)
    target = float(np.mean(harichandran_vanmarcke(100.0, w[band])))
    assert abs(est - target) < 0.05, (est, target)
    full = coherent_synthetic(x, np.random.default_rng(1), 0.1, "full", syn)
    assert full[0] is full[1]


# ---------------------------------------------------------------- bridge alone

def test_support_motion_off_and_zero_motion_change_nothing():
    """Enabling support motion with the ground at rest gives bit-identical results."""
    runs = []
    for mode in ("none", "multiple", "uniform"):
        m = small_bridge(4)
        if mode != "none":
            m.enable_support_motion(mode)
        x = m.params.x_bridge + np.array([10.0, 10.0, 12.5, 12.5])
        Fz, Fy = np.full(4, -7e4), np.array([1e3, -1e3, 1e3, -1e3])
        kw = {} if mode == "none" else {"ground": np.zeros((3, m.n_support_inputs))}
        m.static_solve(x, Fy, Fz, **kw)
        m.prepare(H)
        for k in range(30):
            m.step(H, x + 0.05 * (k + 1), Fy, Fz * (1 + 0.1 * math.sin(k)), **kw)
        runs.append((np.array(m.rail_response(x + 1.5)), m.monitors()))
    for r, mon in runs[1:]:
        assert np.array_equal(r, runs[0][0])
        assert all(np.array_equal(mon[k], runs[0][1][k]) for k in mon)


def test_uniform_equals_multiple_with_identical_motions():
    """Zero wave-passage delay, identical motions: the influence matrix R reproduces the
    rigid-body translation ι (R·1 = ι); both formulations agree to round-off."""
    res = {}
    for mode in ("uniform", "multiple"):
        m = small_bridge()
        m.enable_support_motion(mode)
        motion = elcentro_supports(m, 0.2, 0.0)
        if mode == "uniform":      # one support drives all
            motion = SupportMotion([[prepare(load_elcentro(), 0.2)],
                                    [prepare(load_elcentro(), 0.2 * 2 / 3)]], [[0.01], [0.01]])
        res[mode] = drive(m, motion, 1500)
    for k in res["uniform"]:
        a, b = res["uniform"][k], res["multiple"][k]
        err = np.max(np.abs(a - b)) / np.max(np.abs(a))
        assert err < 1e-7, (k, err)


def test_restore_then_redo_is_bit_identical_with_support_motion():
    m = small_bridge()
    m.enable_support_motion("multiple")
    motion = elcentro_supports(m, 0.2, 400.0)
    x, z = np.full(2, -1e3), np.zeros(2)
    g = lambda t: motion.at(t).reshape(3, -1)      # noqa: E731
    m.static_solve(x, z, z, ground=g(0.0))
    for n in range(1, 800):
        m.step(H, x, z, z, ground=g(n * H))
    s = m.get_state()
    first = []
    for n in range(800, 820):
        m.step(H, x, z, z, ground=g(n * H))
        first.append(np.array(list(m.monitors().values())))
    m.set_state(s)
    for n, ref in zip(range(800, 820), first):
        m.step(H, x, z, z, ground=g(n * H))
        assert np.array_equal(np.array(list(m.monitors().values())), ref)


def test_pier_top_and_midspan_against_modal_time_history():
    """Bridge alone (no train), undamped 2-span slab bridge under El Centro at 0.2 g (y) and
    2/3 of it (z) with a 400 m/s wave passage: the pier-top and mid-span total displacements of
    the Newmark model against the modal time history of the same model (exact piecewise-linear
    modal oscillators, Nigam & Jennings, for the lowest 40 modes plus the mode-acceleration
    static correction of the rest). Undamped, Newmark's period error (ωh)²/12 accumulates as
    a phase drift (at h = 1 ms a 10 Hz mode drifts by 0.06 rad in 3 s, 2 % of the history);
    at h = 0.5 ms over 2.5 s the history error is ~4× smaller, well inside the 2 % asked."""
    m = small_bridge(**UNDAMPED)
    m.enable_support_motion("multiple")
    motion = elcentro_supports(m, 0.2, 400.0)
    h, n_steps = 0.5e-3, 5000
    res = drive(m, motion, n_steps, h=h)
    t = h * np.arange(n_steps + 1)
    g = motion.history(t)                                   # (nt, 3, 2, ns)
    ug = g[:, 0].reshape(len(t), -1)
    ag = g[:, 2].reshape(len(t), -1)
    p = -(ag @ m._L.T)                                      # (nt, n) effective load
    n_modes = 40
    lam, phi = scipy.sparse.linalg.eigsh(m.K.tocsc(), k=n_modes, M=m.M.tocsc(), sigma=-1.0)
    om = np.sqrt(lam)
    fm = p @ phi                                            # modal loads (nt, n_modes)
    # linear_exact solves q'' + ω² q = −acc: pass −f for q'' + ω² q = f
    q = np.column_stack([linear_exact(2 * np.pi / om[j], 0.0, -fm[:, j], h) for j in range(n_modes)])
    u_static = np.column_stack([m.static_displacement(p[i]) for i in range(0, len(t))])  # (n, nt)
    corr = u_static - phi @ (fm / lam).T
    u_qs = m._R @ ug.T                                                       # quasi-static
    u_dyn = (phi @ q.T) + corr                                               # (n, nt)
    idx = m._mon_idx
    pier_y = m._pier_top[1][0]
    worst, peaks = 0.0, []
    # the dynamic part (total minus the quasi-static R u_g) is what the check is about: the
    # total is dominated by the ground displacement itself (checked too)
    for name, dof, got in (("pier_top_y", pier_y, res["pier_top_y"][:, 0]),
                           ("mid_y span 1", idx["mid_y"][0], res["mid_y"][:, 0]),
                           ("mid_z span 2", idx["mid_z"][1], res["mid_z"][:, 1]),
                           ("total pier_top_y", pier_y, None)):
        if got is None:
            got, ref = res["pier_top_y"][:, 0], u_dyn[dof, 1:] + u_qs[dof, 1:]
        else:
            got, ref = got - u_qs[dof, 1:], u_dyn[dof, 1:]
        err = np.max(np.abs(got - ref)) / np.max(np.abs(ref))
        peak_err = abs(np.max(np.abs(got)) / np.max(np.abs(ref)) - 1)
        worst = max(worst, err)
        peaks.append(f"{name} {peak_err:.1e}")
        assert err < 0.02 and peak_err < 0.02, (name, err, peak_err)
    print(f"modal check: worst history error {worst:.2e} of the peak, peaks {peaks}")


# ---------------------------------------------------------------- vehicle on a stiff bridge

STIFF = 1e4   # measured errors 3e-3 / 3e-4 / 3e-5 at 1e2 / 1e3 / 1e4: ∝ 1/STIFF; 0.6 at 1


def stiff_params():
    """Every stiffness of the track and bridge × STIFF: the bridge moves with the ground."""
    p = SlabParams.from_toml(None, n_spans=2, approach_length=39.0)
    keys = ("E", "pier_E", "rail_E", "slab_E", "base_E", "mortar_E", "fastener_kx", "fastener_ky",
            "fastener_kz", "connection_kx", "connection_ky", "connection_kz", "bearing_kz",
            "bearing_ky", "bearing_kx_fixed")
    return p.replace(**{k: getattr(p, k) * STIFF for k in keys})


class RigidMovingRail:
    """Bridge slave: a rigid rail that follows the (uniform) ground motion exactly."""

    def __init__(self, n_spans):
        self.n_spans = n_spans
        self._g = np.zeros((3, 2, 1))

    def init_begin(self, t0, nw):
        self.nw = nw

    def set_support(self, g):
        self._g = np.array(g)[:, :, :1]

    def set_inputs(self, x, Fy, Fz):
        pass

    def get_outputs(self):
        u, v = self._g[0, :, 0], self._g[1, :, 0]
        rail = np.repeat(np.array([u[0], u[1], v[0], v[1]])[:, None], self.nw, axis=1)
        return rail, np.zeros((4, self.n_spans))

    def init_end(self):
        pass

    def do_step(self, t, h):
        pass

    def get_state(self):
        return self._g.copy()

    def set_state(self, s):
        self._g = s.copy()


def crossing(bridge, motion, x_front, n_steps=700):
    veh = build_vehicle("ice3_3d", 1, 200 / 3.6, x_front, {})
    ex = Exchange(ModelVehicle(veh), bridge, GridProfile.zero(), 0.0, H, support=motion)
    rec = Recorder(1)
    simulate(ex, FixedPoint(tol=1e-10, accelerator="iqn-ils", max_iter=60), n_steps, [rec])
    return rec


def test_stiff_bridge_moving_with_the_ground_equals_a_rigid_moving_rail():
    """One 3D car crossing a very stiff 2-span slab bridge (all stiffnesses × STIFF) while the
    supports shake identically (El Centro 0.2 g lateral + 2/3 vertical, from t = 0.05 s):
    car-body accelerations and wheel forces equal those of the same car on a rigid rail whose
    motion is the ground motion, within the residual flexibility of the stiff track: the
    difference falls as 1/STIFF (see STIFF), 3e-5 of the peaks at 1e4, tested at 1e-3."""
    p = stiff_params()
    model = SlabTrackBridge(p, 8)
    model.enable_support_motion("multiple")
    n = len(model.support_base_nodes)
    gy, gz = prepare(load_elcentro(), 0.2), prepare(load_elcentro(), 0.2 * 2 / 3)
    x = model.node_x[model.support_base_nodes]
    motion = SupportMotion([[gy] * n, [gz] * n], np.full((2, n), 0.05), x)
    a = crossing(ModelBridge(model, p.n_spans), motion, p.x_bridge + 5.0)
    b = crossing(RigidMovingRail(p.n_spans), motion, p.x_bridge + 5.0)
    ay, az = b.cars[:, 0, 0], b.cars[:, 1, 0]
    assert np.max(np.abs(ay)) > 0.02 and np.max(np.abs(az)) > 0.02   # felt (0 without motion)
    e_ay = np.max(np.abs(a.cars[:, 0, 0] - ay)) / np.max(np.abs(ay))
    e_az = np.max(np.abs(a.cars[:, 1, 0] - az)) / np.max(np.abs(az))
    dQ = np.max(np.abs(a.wheels[:, 3] - b.wheels[:, 3])) / np.max(np.abs(b.wheels[:, 3]))
    dY = np.max(np.abs(a.wheels[:, 4] - b.wheels[:, 4])) / np.max(np.abs(b.wheels[:, 4]))
    print(f"stiff vs rigid: car ay {e_ay:.2e}, az {e_az:.2e}, Q {dQ:.2e}, Yf {dY:.2e}")
    assert max(e_ay, e_az, dQ, dY) < 1e-3, (e_ay, e_az, dQ, dY)


# ---------------------------------------------------------------- indices, scenario keys

class _Ex:
    def __init__(self, Q, Yf, cars):
        self.wheels = np.zeros((5, len(Q)))
        self.wheels[3], self.wheels[4] = Q, Yf
        self.cars = np.array(cars, dtype=float)
        self.n_steps = 3

    def time(self, n):
        return 0.1 * n


def test_safety_recorder_flags_first_exceedance():
    rec = SafetyRecorder(AftershockSpec(), every=1)
    ex = _Ex([5e4, 5e4], [0.0, 0.0], [[0.0], [0.0]])
    rec.start(ex)
    rec.observe(ex, 0)
    ex.wheels[3], ex.wheels[4] = [3e4, 5e4], [2.5e4, 1e4]       # Q/P 0.833 (wheel 1), ΔP/P 0.4
    ex.cars[:] = [[0.5], [1.4]]
    rec.observe(ex, 1)
    ex.wheels[3] = [1.0e4, -1.0]                                # ΔP/P 0.8 and contact loss
    rec.observe(ex, 2)
    assert rec.first["qp"][:2] == (0.1, 1) and rec.first["qp"][2] == pytest.approx(25 / 30)
    assert rec.first["car_az"][:2] == (0.1, 1) and rec.first["car_ay"] is None
    assert rec.first["dpp"][:2] == (0.2, 1) and rec.first["dpp"][2] == pytest.approx(0.8)
    assert rec.peak_dpp[1] == pytest.approx(1.0 + 2e-5) and rec.peak_qp[1] == pytest.approx(0.2)


def test_aftershock_scenario_keys_and_errors(tmp_path):
    s = scenario_from_dict({"bridge": {"track": "slab"}, "aftershock": {"pga_g": 0.1, "wave_speed": 800.0}})
    assert s.aftershock.active and s.aftershock.excitation == "multiple"
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict({"bridge": {"track": "slab"}, "aftershock": {
            "pga_g": 0.1, "start": -1.0, "record": "file", "qp_limit": 0}})
    msg = str(e.value)
    for text in ("before the run starts", "needs path", "qp_limit"):
        assert text in msg, msg
    # the train starts 100 m before the bridge: the motion may arrive before it enters
    ok = scenario_from_dict({"bridge": {"track": "slab"}, "vehicle": {"x_front": -100.0},
                             "aftershock": {"pga_g": 0.1, "start": -1.0, "wave_speed": -650.0}})
    from master.excitation.ground_motion import support_motion_for
    sm = support_motion_for(ok)
    assert sm.n == ok.bridge.n_spans + 1
    t_arr = 100.0 / ok.vehicle.speed - 1.0
    # the wave runs in −x: the last abutment first, the first abutment 162.5/650 s later
    assert np.allclose(sm.starts[:, -1], t_arr) and np.allclose(sm.starts[:, 0], t_arr + 0.25)
    uni = scenario_from_dict({"bridge": {"track": "slab"}, "aftershock": {"pga_g": 0.1, "excitation": "uniform",
                                                                          "vertical_ratio": 0.0}})
    sm = support_motion_for(uni)
    assert sm.n == 1 and np.all(sm.at(5.0)[:, 1] == 0) and np.any(sm.at(5.0)[:, 0] != 0)


@pytest.mark.fmu
def test_bridge_fmu_support_motion_equals_the_model(fmus, tmp_path):
    """The FMU's support inputs drive the same model: FMU == in-process to round-off; an FMU
    run without support_motion keeps its plain outputs."""
    from master.fmi.contract import check_bridge
    from master.fmi.instance import FmuInstance
    from master.fmi.slaves import FmuBridge
    iface = check_bridge(fmus["bridge"])
    params = dict(n_spans=2, span_length=32.5, pier_height=14.0, bridge_start=13.0, track="slab",
                  support_motion="multiple", config="")
    cfg_model = small_bridge()
    cfg_model.enable_support_motion("multiple")
    motion = elcentro_supports(cfg_model, 0.2, 400.0)
    cfg = tmp_path / "bridge.toml"
    cfg.write_text("[track]\napproach_length = 13.0\n")
    params["config"] = str(cfg)
    with FmuInstance(iface) as f:
        f.instantiate()
        b = FmuBridge(f, params, 2)
        b.init_begin(0.0, 2)
        x, z = np.full(2, -1e3), np.zeros(2)
        b.set_support(motion.at(0.0))
        b.set_inputs(x, z, z)
        b.init_end()
        fmu_hist = []
        for n in range(400):
            b.set_support(motion.at((n + 1) * H))
            b.set_inputs(x, z, z)
            b.do_step(n * H, H)
            fmu_hist.append(b.get_outputs()[1].copy())
    ref = drive(cfg_model, motion, 400)
    got = np.array(fmu_hist)
    assert np.allclose(got[:, 0, :2], ref["mid_y"], rtol=0, atol=1e-12 * np.max(np.abs(ref["mid_y"])) + 1e-15)
    assert np.allclose(got[:, 1, :2], ref["mid_z"], rtol=0, atol=1e-12 * np.max(np.abs(ref["mid_z"])) + 1e-15)


def test_safety_recorder_leaves_out_wheels_near_the_track_end():
    from types import SimpleNamespace
    rec = SafetyRecorder(AftershockSpec(), every=1)
    ex = _Ex([5e4, 5e4], [0.0, 0.0], [[0.0], [0.0]])
    ex.bridge = SimpleNamespace(track=(0.0, 100.0))
    rec.start(ex)
    ex.wheels[0] = [50.0, 96.0]                        # wheel 2 within END_MARGIN of the end
    ex.wheels[3] = [4e4, 1e4]
    rec.observe(ex, 1)
    assert rec.peak_dpp[0] == pytest.approx(0.2) and np.isnan(rec.peak_dpp[1])
    assert rec.first["dpp"] is None


@pytest.mark.slow   # ~15 s alone, ~30 s on a busy machine
def test_aftershock_map_runs_points_once_and_resumes(tmp_path, logs):
    """One point of the small scenario through ``ttbi aftershock-map``'s function: the map
    files are written, and a second call reads the saved point instead of rerunning it."""
    from master.studies.aftershock_map import aftershock_map
    from master.paths import ROOT
    from master.scenario.load import load_scenario
    scn = load_scenario(ROOT / "scenarios" / "aftershock_small.toml")
    scn = replace(scn, run=replace(scn.run, free_vibration=0.0))
    res = aftershock_map(scn, [250.0], [0.1], tmp_path)
    pt = res["points"][0]
    assert pt["ok"] and 0 < pt["max_qp"] < 0.8 and 0 < pt["max_dpp"] < 0.6, pt
    assert all(f.exists() for f in res["files"])
    again = aftershock_map(scn, [250.0], [0.1], tmp_path)
    assert again["points"][0] == pt and any("resumed" in s for s in logs)


@pytest.mark.fmu
def test_study_crossing_shakes_the_bridge_like_ttbi_run():
    """A study sample of an aftershock scenario runs with the support motion, as `ttbi run`."""
    from master.crossing import run
    from master.paths import ROOT
    from master.scenario.load import load_scenario
    from master.fmi.pool import POOL
    from master.uq.study import crossing
    scn = load_scenario(ROOT / "scenarios" / "aftershock_small.toml")
    ref = run(scn, progress=False).dataset
    try:
        s = crossing(scn, None)
    finally:
        POOL.close()
    np.testing.assert_allclose(s.peaks["peak_mid_y"], ref["peak_mid_y"].values, rtol=1e-12)
    np.testing.assert_allclose(s.peaks["peak_car_ay"], ref["peak_car_ay"].values, rtol=1e-12)
