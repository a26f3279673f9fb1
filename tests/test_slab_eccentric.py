"""The eccentric track (issue 20; DESIGN.md §4: paper Table 4 e = 2.5 m, h = 1.8 m).

The loaded track's axis lies at y = e from the girder axis: the slab-track model connects its
base plate to the girder top there through rigid offsets, the bare-girder model puts the wheels
at y = e ± b0, so vertical wheel loads twist the girder (a 3D beam with St-Venant torsion GJ,
J = 19.29 m⁴ of the idealised box, torsional mass ρ(Iy + Iz) of the Table 5 section). References:

* e = 0 is the model before the eccentric track, checked against numbers of that model
  (commit af28079) with every parameter pinned;
* static twist of a simply supported girder with fork supports under a mid-span torque T,
  θ_mid = T L / (4 G J), and the rotation M / (2 k s²) of a bearing pair (k at ±s) under a
  support torque M;
* torsional frequency f = (1 / 2L) √(GJ / (ρ I_p)) of the girder alone, and the coupled
  vertical–lateral–torsion sine mode with the track mass and a second track rigidly on the
  girder (3 × 3 eigenproblem, as ``test_slab_model``);
* mirror symmetry: e → −e (left rail ↔ right rail, Fy → −Fy) mirrors the response (y and θx
  change sign, z equal);
* the rail top at the paper's h = 1.8 m above the girder axis with the default layers;
* the scenario key ``bridge.track_eccentricity`` reaches both models, the optional FMU parameter
  is given only to an FMU that declares it, and the new span monitors reach the dataset.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.linalg

from bridge_fmu.girder import RX, GirderBridge, GirderParams
from bridge_fmu.slab import SlabParams, SlabParamsError, SlabTrackBridge, mode_report
from bridge_fmu.slab.assembly import second_track_parts
from master.fmi.contract import (BRIDGE_TRACK_SPAN_OUTPUTS, declared_parameters,
                                 offered_span_outputs)
from master.reference import reference_run
from master.results.dataset import peaks_table
from master.scenario.load import scenario_from_dict
from master.scenario.resolve import bridge_parameters, girder_params, slab_params

DEFAULT = SlabParams()

# Every SlabParams field of the model before issue 20 (commit af28079; its defaults, 2 spans,
# 13 m approaches; track on the axis, girder top 1.10 m): rail_height and deck_second_track
# are new and do not enter the model with these values.
BEFORE = dict(
    n_spans=2, span_length=32.5, E=3.45e10, A=8.705, Iy=10.811, Iz=80.945, rho=2650.0, nu=0.3,
    J=19.2932, damping_ratio=0.03, wheel_half_gauge=0.748, girder_top=1.10, girder_bottom=1.95,
    bridge_start=None, approach_length=13.0, subdivisions=1, rail_half_distance=0.748,
    track_eccentricity=0.0, rail_E=2.1e11, rail_nu=0.3, rail_A=7.67e-3, rail_Iy=3.0383e-5,
    rail_Iz=5.123e-6, rail_J=2.425e-6, rail_mass=60.21, rail_height=0.172,
    rail_foot_height=0.0809, rail_axis_height=0.1179, rail_foot_width=0.15,
    fastener_spacing=0.65, fastener_kx=1.8e7, fastener_ky=1.5e7, fastener_kz=6.0e7,
    fastener_cx=5.0e4, fastener_cy=5.0e4, fastener_cz=4.77e4, slab_E=3.55e10, slab_nu=0.2,
    slab_rho=2500.0, slab_width=2.55, slab_thickness=0.2, mortar_thickness=0.03,
    mortar_E=4.46e9, mortar_nu=0.25, mortar_density=1950.0, mortar_loss_factor=0.2,
    base_E=3.0e10, base_nu=0.2, base_rho=2500.0, base_width=2.95, base_thickness=0.19,
    connection_kx=5.0e6, connection_ky=1.0e10, connection_kz=7.12e10,
    connection_loss_factor=0.2, bearing_kz=3.0e9, bearing_ky=2.0e9, bearing_kx_fixed=2.0e9,
    bearing_kx_sliding=0.0, bearing_half_spacing=2.2, bearing_height=0.25,
    deck_second_track=False, pier_height=14.0, pier_E=3.25e10, pier_nu=0.2, pier_rho=2500.0,
    pier_depth=3.2, pier_width=6.5, pier_elements=4)

# Light, flexible track layers: the wheel load reaches the girder at the wheel's x (as
# test_slab_model.test_light_flexible_track_tends_to_the_bare_girder)
LIGHT = dict(rail_mass=1e-3, rail_Iy=3e-9, rail_Iz=5e-10, rail_J=2e-10, slab_rho=1e-3,
             base_rho=1e-3, mortar_density=0.0, slab_E=3.55e6, base_E=3.0e6)


def one_span(**kw) -> SlabParams:
    """One span on rigid supports, bearings at the girder axis level (girder_bottom 0) and
    very stiff: fork supports."""
    base = dict(n_spans=1, pier_height=0.0, approach_length=6.5, bearing_kz=1e12,
                bearing_ky=1e12, bearing_kx_fixed=1e7, girder_bottom=0.0)
    base.update(kw)
    return DEFAULT.replace(**base)


def _before_run(m, x, Fy, Fz):
    """Static state, then 20 steps of 1 ms with the wheels moving 55 m/s."""
    m.static_solve(x, Fy, Fz)
    static = [a.copy() for a in m.rail_response(x)]
    m.prepare(1e-3)
    for i in range(20):
        m.step(1e-3, x + 0.055 * (i + 1), Fy, Fz)
    return static, [a.copy() for a in m.rail_response(x + 1.1)], m.monitors()


# ----------------------------------------------------------------------------- e = 0
def test_track_on_the_axis_is_the_model_before_issue_20():
    """e = 0 with the parameters of the model before issue 20 reproduces its numbers (static
    rail response under two wheel pairs with lateral forces, then 20 moving steps; slab track
    and bare girders of 6 elements per span): the static response to 1e-12 of each quantity's
    scale (measured: bit for bit, and K, M, C bit-identical), the moving steps to 1e-10 (the
    effective load is summed as [M C] @ [w1; w2] since issue 23, not as one operator on
    [u; v; a]: measured 6.5e-12 relative after 20 steps, the round-off of the 4/h² M u term
    that the step's solution is a small difference of), velocities and accelerations, which
    are 2/h and 4/h² times displacement differences, to 1e-9."""
    m = SlabTrackBridge(SlabParams(**BEFORE), 4)
    x = np.array([13.0 + 16.25, 13.0 + 16.25, 40.0, 40.0])
    Fy, Fz = np.array([5e3, 3e3, 0.0, 0.0]), np.array([-70e3, -60e3, -50e3, -50e3])
    static, moved, mon = _before_run(m, x, Fy, Fz)
    ref_static_y = [2.2973901144401202e-04, 1.4063936226036306e-04, 5.733342601565399e-06,
                    5.731992198909228e-06]
    ref_static_z = [-8.660751781143086e-04, -7.900899472389505e-04, -5.587924113456279e-04,
                    -5.576117903057516e-04]
    ref_moved_z = [-8.619701160446206e-04, -7.86423248359103e-04, -5.321378841090066e-04,
                   -5.309963232378842e-04]
    ref_moved_vz = [-1.7332556437754624e-03, -1.4638573257534215e-03, 2.6932327548658116e-03,
                    2.6882347745044947e-03]
    np.testing.assert_allclose(static[0], ref_static_y, rtol=0, atol=1e-12 * 2.3e-4)
    np.testing.assert_allclose(static[1], ref_static_z, rtol=0, atol=1e-12 * 8.7e-4)
    np.testing.assert_allclose(moved[1], ref_moved_z, rtol=0, atol=1e-10 * 8.7e-4)
    np.testing.assert_allclose(moved[3], ref_moved_vz, rtol=0, atol=1e-9 * 2.7e-3)  # 2/h Δu
    assert mon["mid_z"][0] == pytest.approx(-3.442993347233012e-04, rel=1e-10)
    assert mon["mid_y"][0] == pytest.approx(4.90001168801831e-06, rel=1e-10)
    assert mon["mid_az"][0] == pytest.approx(0.017312780489168317, rel=1e-9)
    assert mon["pier_top_y"][0] == pytest.approx(2.1696087219550167e-06, rel=1e-10)
    # the new monitors: under the track = the axis (e = 0), up to the twist's lateral part
    assert np.array_equal(mon["track_mid_z"], mon["mid_z"])
    np.testing.assert_allclose(mon["track_mid_y"], mon["mid_y"] - 1.10 * mon["mid_rx"],
                               rtol=1e-15)
    g = GirderBridge(GirderParams(track_eccentricity=0.0, elements_per_span=6), 4)
    xg = np.array([16.25, 16.25, 10.0, 10.0])
    _, moved_g, mon_g = _before_run(g, xg, np.zeros(4), Fz)
    ref_g = [-4.01475957522283e-04, -4.011570287346725e-04, -3.599340881731893e-04,
             -3.5970625170063055e-04]
    np.testing.assert_allclose(moved_g[1], ref_g, rtol=0, atol=1e-10 * 4e-4)
    assert mon_g["mid_z"][0] == pytest.approx(-4.0529581669688245e-04, rel=1e-10)
    assert mon_g["mid_az"][0] == pytest.approx(-0.013900737162687513, rel=1e-9)


# ----------------------------------------------------------------------------- statics
def test_eccentric_wheel_twists_the_girder_as_the_closed_form():
    """One wheel (left rail, y = e + b0) at mid-span of one span. Light, flexible track: the
    load reaches the girder at mid-span, so its twist relative to the supports is
    T L / (4 G J), T = −P (e + b0), within 0.1 % (measured −0.025 %: the track's own torsion
    and bending carry the rest). With the default bearings (3e9 N/m at ±2.2 m) the girder ends
    rotate by the bearing pair's M / (2 k s²), M = T / 2, within 0.1 % (measured −0.002 %).
    With the default (heavy) track the load spreads along the track: the twist is smaller by
    < 6 % (measured −4.1 %)."""
    P = 100e3
    for kw, tol, what in ((dict(LIGHT, bearing_kz=1e14), 1e-3, "light"),
                          (dict(LIGHT, bearing_kz=DEFAULT.bearing_kz), 1e-3, "bearings"),
                          ({}, 0.06, "heavy")):
        p = one_span(**kw)
        m = SlabTrackBridge(p, 2)
        x = np.array([p.x_bridge + 0.5 * p.span_length, 0.0])
        m.static_solve(x, np.zeros(2), np.array([-P, 0.0]))
        th = m.field(m._integrator.u, m.girder_nodes[0], RX)
        T = -P * (p.track_eccentricity + p.rail_half_distance)
        ref = T * p.span_length / (4.0 * p.G * p.J)
        rel = th[len(th) // 2] - 0.5 * (th[0] + th[-1])
        assert rel == pytest.approx(ref, rel=tol), (what, rel, ref)
        assert m.monitors()["mid_rx"][0] == th[len(th) // 2]
        if what == "bearings":
            s = p.bearing_half_spacing
            for end in (th[0], th[-1]):
                assert end == pytest.approx(0.5 * T / (2.0 * p.bearing_kz * s * s), rel=1e-3)


def test_bare_girder_pair_on_the_eccentric_track():
    """Bare girders: a wheel pair at mid-span on the track at y = e makes the torque −P e, so
    θ = −P e L / (4 G J) and the rails (y = e ± b0) sit at w + θ y; nodally exact (1e-9)."""
    p = GirderParams(n_spans=1)
    m = GirderBridge(p, 2)
    P = 170e3
    x = np.full(2, 0.5 * p.span_length)
    m.static_solve(x, np.zeros(2), np.full(2, -P / 2))
    mon = m.monitors()
    w = -P * p.span_length**3 / (48.0 * p.E * p.Iy)
    theta = -P * p.track_eccentricity * p.span_length / (4.0 * p.G * p.J)
    assert mon["mid_z"][0] == pytest.approx(w, rel=1e-9)
    assert mon["mid_rx"][0] == pytest.approx(theta, rel=1e-9)
    assert mon["track_mid_z"][0] == pytest.approx(w + theta * p.track_eccentricity, rel=1e-9)
    y = p.track_eccentricity + np.array([1.0, -1.0]) * p.wheel_half_gauge
    np.testing.assert_allclose(m.rail_response(x)[1], w + theta * y, rtol=1e-9)


def test_rail_top_is_the_paper_height_above_the_girder_axis():
    """Paper Table 4: h = 1.8 m from the rail to the bridge centre; the default girder top
    follows from it (slab_params.toml [girder] top)."""
    assert DEFAULT.rail_top_height == pytest.approx(1.8, abs=1e-9)
    assert DEFAULT.track_eccentricity == 2.5
    assert GirderParams().track_eccentricity == DEFAULT.track_eccentricity


# ----------------------------------------------------------------------------- dynamics
def test_torsional_frequency_of_the_girder_alone():
    """Light track on the girder axis, fork supports at the axis level: the first torsion
    mode is f = (1 / 2L) √(GJ / (ρ (Iy + Iz))) within 0.5 % (measured −0.14 %; 15.76 Hz)."""
    m = SlabTrackBridge(one_span(track_eccentricity=0.0, **LIGHT), 2)
    p = m.params
    ref = math.sqrt(p.G * p.J / (p.rho * (p.Iy + p.Iz))) / (2.0 * p.span_length)
    f = next(f for f, kind in mode_report(m, 12) if kind == "torsion")
    assert f == pytest.approx(ref, rel=5e-3), (f, ref)


def test_coupled_modes_with_both_tracks_rigidly_on_the_girder():
    """e = 2.5 m and [deck] second_track: the loaded track at +e (on its layers) and the second
    one at −e (rigid mass). Sine mode (uz, uy, θx): 3×3 eigenproblem [EIy k⁴, EIz k⁴, GJ k²]
    vs [[m, 0, S_y], [0, m, −S_z], [S_y, −S_z, I_p]] over all parts at (y_i, z_i), each mode
    within 2 % (measured vertical +0.43 %, lateral +0.14 %, torsion +0.54 %; I_p = 2.95e5
    kg m²/m against the girder's ρ(Iy + Iz) = 2.43e5). The second track adds exactly its mass
    per metre over the girder (translation, 1e-12)."""
    p = one_span(deck_second_track=True)
    m = SlabTrackBridge(p, 2)
    mg, L, e, b = p.rho * p.A, p.span_length, p.track_eccentricity, p.rail_half_distance
    z = m.layer_z
    half_ca = 0.5 * p.mortar_density * p.slab_width * p.mortar_thickness
    ms = p.slab_rho * p.slab_width * p.slab_thickness + half_ca
    mb = p.base_rho * p.base_width * p.base_thickness + half_ca
    parts = ([(p.rail_mass, e + s * b, z["rail"], 0.0) for s in (1, -1)]
             + [(ms, e, z["slab"], ms * (p.slab_width**2 + p.slab_thickness**2) / 12),
                (mb, e, z["base"], mb * (p.base_width**2 + p.base_thickness**2) / 12)]
             + second_track_parts(p, z))
    mt = sum(q[0] for q in parts)
    Sy = sum(q[0] * q[1] for q in parts)
    Sz = sum(q[0] * q[2] for q in parts)
    Ip = p.rho * (p.Iy + p.Iz) + sum(q[0] * (q[1] ** 2 + q[2] ** 2) + q[3] for q in parts)
    Mc = np.array([[mg + mt, 0.0, Sy], [0.0, mg + mt, -Sz], [Sy, -Sz, Ip]])
    k = math.pi / L
    lam, vec = scipy.linalg.eigh(np.diag([p.E * p.Iy * k**4, p.E * p.Iz * k**4,
                                          p.G * p.J * k**2]), Mc)
    names = ("vertical", "lateral", "torsion")
    ref = {names[int(np.argmax(vec[:, j] * (Mc @ vec[:, j])))]: math.sqrt(lam[j]) / (2 * math.pi)
           for j in range(3)}
    got = {}
    for f, kind in mode_report(m, 12):
        got.setdefault(kind, f)
    for kind in names:
        assert got[kind] == pytest.approx(ref[kind], rel=0.02), (kind, got[kind], ref)
    # the second track's mass: uniform vertical translation of the girder nodes
    plain = SlabTrackBridge(one_span(), 2)
    iz = m.dof(m.girder_nodes[0], 2)
    iz = iz[iz < m.n_dof]
    ones = np.zeros(m.n_dof)
    ones[iz] = 1.0
    added = ones @ (m.M @ ones) - ones @ (plain.M @ ones)
    n_free = iz.size     # the end nodes' uz are free (on bearings): whole span, half at ends
    assert n_free == m.elements_per_span + 1
    assert added == pytest.approx(p.track_mass() * p.span_length, rel=1e-12)


def test_mirror_track_mirrors_the_response():
    """e → −e with the loads mirrored (left ↔ right rail, Fy → −Fy): after the static state
    and 30 moving steps, z and the rails' z swap sides unchanged, y and θx change sign, to
    1e-9 of the largest displacement (velocity, acceleration, twist) of the same kind: two
    different matrices, so round-off (measured up to 2e-10 of it, in the small lateral
    displacements)."""
    x0 = DEFAULT.replace(n_spans=2, approach_length=13.0).x_bridge + 10.0
    x = np.array([x0, x0, x0 - 2.5, x0 - 2.5])
    Fy = np.array([6e3, 2e3, -1e3, 0.0])
    Fz = np.array([-80e3, -60e3, -70e3, -65e3])
    swap = np.array([1, 0, 3, 2])
    out = []
    for e, fy, fz in ((2.5, Fy, Fz), (-2.5, -Fy[swap], Fz[swap])):
        m = SlabTrackBridge(DEFAULT.replace(n_spans=2, approach_length=13.0,
                                            track_eccentricity=e), 4)
        m.static_solve(x, fy, fz)
        m.prepare(1e-3)
        for i in range(30):
            m.step(1e-3, x + 0.055 * (i + 1), fy, fz)
        out.append((np.vstack(m.rail_response(x + 1.65)), m.monitors()))
    (ra, ma), (rb, mb) = out
    for row, sign in ((0, -1.0), (1, 1.0), (2, -1.0), (3, 1.0)):     # ry, rz, rvy, rvz
        scale = np.abs(ra[row // 2 * 2: row // 2 * 2 + 2]).max()
        np.testing.assert_allclose(ra[row], sign * rb[row][swap], rtol=0, atol=1e-9 * scale)
    kinds = {"m": ("mid_z", "track_mid_z", "rail_mid_z", "mid_y", "track_mid_y", "pier_top_y"),
             "m/s2": ("mid_az", "mid_ay"), "rad": ("mid_rx",)}
    odd = ("mid_y", "mid_ay", "mid_rx", "track_mid_y", "pier_top_y")
    for names in kinds.values():
        scale = max(np.abs(ma[n]).max() for n in names)
        for name in names:
            sign = -1.0 if name in odd else 1.0
            np.testing.assert_allclose(ma[name], sign * mb[name], rtol=0, atol=1e-9 * scale,
                                       err_msg=name)
    assert abs(ma["mid_rx"][0]) > 1e-6 and abs(ma["track_mid_z"][0]) > abs(ma["mid_z"][0])


# ----------------------------------------------------------------------------- plumbing
def test_bad_deck_and_eccentricity_values_are_reported():
    with pytest.raises(SlabParamsError) as err:
        SlabTrackBridge(DEFAULT.replace(deck_second_track="yes", track_eccentricity=math.nan), 2)
    assert "second_track" in str(err.value) and "track_eccentricity" in str(err.value)
    assert GirderParams(track_eccentricity=math.inf).problems() != []
    assert DEFAULT.replace(track_eccentricity=-2.5).problems() == []     # either side


def test_scenario_key_reaches_both_models_and_only_fmus_that_declare_it(tmp_path):
    """bridge.track_eccentricity → both models (a config's [track] eccentricity wins for the
    slab track); the optional FMU parameter is dropped for an FMU without it, as are the
    eccentric-track span outputs it does not offer."""
    cfg = tmp_path / "b.toml"
    cfg.write_text("[track]\neccentricity = -1.0\n")
    scn = scenario_from_dict({"bridge": {"track": "slab", "track_eccentricity": 1.5}},
                             tmp_path / "s.toml")
    assert bridge_parameters(scn)["track_eccentricity"] == 1.5
    assert slab_params(scn).track_eccentricity == 1.5
    assert girder_params(scn).track_eccentricity == 1.5
    scn_cfg = scenario_from_dict({"bridge": {"track": "slab", "track_eccentricity": 1.5,
                                             "config": str(cfg)}}, tmp_path / "s.toml")
    assert slab_params(scn_cfg).track_eccentricity == -1.0
    names = {"girder_E": "Real", **{f"span[{k}].{n}": "Real" for k in (1, 2)
                                    for n in ("mid_rx", "track_mid_z")}}
    iface = SimpleNamespace(vr=dict.fromkeys(names, 0), types=names,
                            has=lambda n: n in names)
    assert declared_parameters(iface, {"girder_E": 1.0, "track_eccentricity": 2.5}) == \
        {"girder_E": 1.0}
    assert offered_span_outputs(iface, 2) == ("mid_rx", "track_mid_z")
    assert offered_span_outputs(iface, 3) == ()


def test_track_monitors_are_recorded_in_the_dataset(tmp_path):
    """A bare-girder crossing in process (moving loads): the eccentric-track monitors are
    histories and peaks of the dataset and rows of the peaks table; under the track the
    girder deflects more than at its axis."""
    scn = scenario_from_dict({
        "run": {"name": "ecc", "macro_step": 2e-3, "output_interval": 2e-3,
                "free_vibration": 0.0},
        "vehicle": {"vehicle_type": "moving_loads", "n_cars": 1, "speed_kmh": 200.0,
                    "x_front": 0.0},
        "bridge": {"n_spans": 1, "track": "none"}}, tmp_path / "ecc.toml")
    ds = reference_run(scn, "gauss-seidel")
    for name in BRIDGE_TRACK_SPAN_OUTPUTS:
        assert ds[name].dims == ("time", "span") and f"peak_{name}" in ds, name
    assert float(ds["peak_track_mid_z"][0]) > float(ds["peak_mid_z"][0]) > 0.0
    rows = {(q, where) for q, where, _, _ in peaks_table(ds)}
    assert ("peak_track_mid_z", "span 1") in rows and ("peak_mid_rx", "span 1") in rows
    assert ds["mid_rx"].attrs["units"] == "rad"
