"""The reduced approach track ``[track] approach_full_length`` (issue 23, "a smaller bridge where
it is not needed"): beyond a distance d from each abutment the rails' longitudinal DOF (ux) is
fixed; the default (inf) is the full model.

Why only ux: the approaches are already rails on fasteners on rigid ground (no slab layers),
one node per fastener bay, and the wheel interface (``_locate``, ``RailFlexibility``) needs
that uniform rail grid; of the six rail DOFs the wheel uses four (uy, uz, θy, θz), and θx
carries the rail roll: fixing it stiffens the rail laterally by 27 % under a wheel (measured),
so it stays. ux is loaded by no wheel (no longitudinal forces are modelled) and only couples to
θy through the fasteners' kx at the rail foot (offset h = 80.9 mm).

Tolerances follow from that coupling. Fixing ux adds at most the rotational foundation
kx h² / s to the rail, a relative stiffening of about kx h² β² / kz = 3.7e-3 (β = 1.38 1/m, the
Winkler wavenumber of the rail on its fasteners) if ux were free; in the full model the rail's
axial stiffness already holds ux nearly fixed (kx / s against E A β²: 0.9 %), so the static
deflection under a wheel changes by ~3.7e-3 × 0.9 % = 3e-5 (measured 2.3e-5): tolerance 1e-4.
The lateral motion does not couple to ux on rigid ground (foot offset along z only): 1e-8.
Near the bridge the rails anchor the track longitudinally (axial decay length
sqrt(E A s / kx) = 7.6 m): with d = 0 the girder's static mid-span deflection changes by
1.7e-4, with d = 10 m by 1.6e-5, with d = 30 m by 8e-8 (measured).

Cost, measured (tests/bench_slab_approach.py, 2-core EPYC shared with a study, CPU ms min of
15 interleaved rounds): DOFs 15 042 → 13 994 (d = 30 m) / 13 810 (d = 0); bare solve 0.324 →
0.303 / 0.300 ms; model step (64 wheels) 0.618 → 0.586 / 0.571 ms. The approach rails are a
fill-free chain (11 % of the LDLᵀ factor's non-zeros for 49 % of the DOFs), so even removing
both approaches entirely would save only ~15 % of a solve.

Paper 3.1 crossing (``ttbi run scenarios/paper_3_1.toml --set irregularity.type=none --set
deformation.pga_g=0``, bridge config ``[track] approach_full_length = d``), all 52 rows of
peaks.csv against the full model: d = 0 within 7.4e-3 (girder mid-span accelerations; wheel
loads 1.5e-5), d = 10 m within 5.4e-4, d = 30 m within 1.6e-5; the KLE track (scenario
default): d = 0 within 7.8e-3, d = 30 m within 1.6e-5. CPU s (user + sys, on the machine
loaded by a study): smooth track full 39.8 / 38.0 / 34.8, d = 30 m 35.9 / 32.0 / 32.4 (3
alternating pairs); KLE full 50.5, d = 30 m 50.9: the saving is within the noise.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from bridge_fmu.flexibility import RailFlexibility
from bridge_fmu.slab import DOF, UX, SlabParams, SlabParamsError, SlabTrackBridge, build_mesh
from bridge_fmu.slab.assembly import assemble, constrain

P = SlabParams()
X_ABUT = P.x_bridge                      # m, first abutment
X_MID3 = X_ABUT + 2.5 * P.span_length    # m, mid-span of span 3


@pytest.fixture(scope="module")
def models():
    """The full model and the reduced ones (d = 0, 30 m), two wheel slots (one wheelset)."""
    return {d: SlabTrackBridge(P.replace(approach_full_length=d), 2)
            for d in (math.inf, 0.0, 30.0)}


def _static(m, x, fy, fz):
    """Rail (ry, rz) (m) under the left wheel and the girder's mid-span 3 uz (m) under a
    static wheelset at x (m), wheel forces fy, fz (N)."""
    xx = np.array([x, x])
    u = m.static_displacement(m.load_vector(xx, np.full(2, fy), np.full(2, fz)))
    m._integrator.set_state((u, 0 * u, 0 * u))
    ry, rz, _, _ = m.rail_response(xx)
    return ry[0], rz[0], m.monitors()["mid_z"][2]


def test_default_is_the_full_model():
    """inf (the default) and any d >= approach_length fix nothing: the same matrices."""
    assert P.approach_full_length == math.inf
    sys_full = constrain(build_mesh(P), assemble(P, build_mesh(P))[0])
    q = P.replace(approach_full_length=P.approach_length)
    mesh = build_mesh(q)
    sys_q = constrain(mesh, assemble(q, mesh)[0])
    assert sys_full.n_dof == sys_q.n_dof == 15042
    assert (sys_full.K != sys_q.K).nnz == 0 and (sys_full.M != sys_q.M).nnz == 0


def test_dof_count(models):
    """d = 0: the ux of every approach rail node but the abutment ones (2 rails x 2 x 308);
    d = 30 m: the nodes more than 30 m out (308 - 46 per approach)."""
    na = round(P.approach_length / P.fastener_spacing)
    n_full = models[math.inf].n_dof
    assert models[0.0].n_dof == n_full - 4 * na
    assert models[30.0].n_dof == n_full - 4 * (na - int(30.0 / P.fastener_spacing))
    m = models[30.0]
    far = m.mesh.far_approach
    assert (m.dof(m.rail_nodes[:, far], UX) == m.n_dof).all()          # fixed
    assert (m.dof(m.rail_nodes[:, ~far], UX) < m.n_dof).all()          # free


@pytest.mark.parametrize("x", [100.1, X_ABUT - 5.0, X_ABUT - 0.3])
def test_static_wheel_on_the_reduced_approach(models, x):
    """A static wheelset (80 kN vertical, 10 kN lateral per wheel) on the approach. On the
    reduced part (farther than d from the abutment): vertical rail deflection within 1e-4 of
    the full model; lateral within 1e-8 far from the bridge (no coupling to ux on rigid
    ground), within 1e-4 next to the abutment (the bridge couples them: 2e-5 measured at
    0.3 m). Inside the kept length (d = 30 m) both within 1e-6 (1.5e-8 measured)."""
    ry0, rz0, _ = _static(models[math.inf], x, 1.0e4, -8.0e4)
    for d in (0.0, 30.0):
        ry, rz, _ = _static(models[d], x, 1.0e4, -8.0e4)
        if X_ABUT - x > d:                               # on the reduced approach
            assert rz == pytest.approx(rz0, rel=1e-4)
            assert abs(rz / rz0 - 1.0) > 1e-6            # the reduction did act here
            assert ry == pytest.approx(ry0, rel=1e-8 if X_ABUT - x > 50.0 else 1e-4)
        else:
            assert rz == pytest.approx(rz0, rel=1e-6)
            assert ry == pytest.approx(ry0, rel=1e-6)


def test_static_bridge_deflection_converges_with_d(models):
    """Girder mid-span 3 under a wheelset there: d = 0 within 1e-3 (the rails' axial anchoring
    at the abutments, 1.7e-4 measured), d = 30 m within 1e-6 (8e-8 measured)."""
    w0 = _static(models[math.inf], X_MID3, 0.0, -8.0e4)[2]
    assert w0 < 0.0
    err = {d: abs(_static(models[d], X_MID3, 0.0, -8.0e4)[2] / w0 - 1.0) for d in (0.0, 30.0)}
    assert err[0.0] < 1e-3 and err[30.0] < 1e-6 and err[30.0] < err[0.0]


def test_flexibility_on_the_reduced_approach(models):
    """RailFlexibility's per-wheel compliance on the far approach and on the bridge: as the full
    model's within the static tolerance (1e-4 of the largest entry)."""
    x = np.array([100.1, 100.1])
    xb = np.array([X_MID3, X_MID3])
    h = 1e-3
    out = {}
    for d in (math.inf, 0.0):
        f = RailFlexibility(models[d])
        out[d] = (f.blocks(x, np.full(2, 55.0), h), f.blocks(xb, np.full(2, 55.0), h))
    for a, b in zip(out[math.inf], out[0.0]):
        assert np.isfinite(b).all()
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-4 * np.abs(a).max())


def test_key_is_validated_and_read_from_a_config():
    """The [track] key from a bridge config; negative or NaN lengths are refused."""
    q = SlabParams.resolve({}, {"track": {"approach_full_length": 12.5}})
    assert q.approach_full_length == 12.5 and q.problems() == []
    for bad in (-1.0, float("nan"), "far"):
        with pytest.raises(SlabParamsError, match="approach_full_length"):
            SlabTrackBridge(P.replace(approach_full_length=bad), 2)
    assert DOF == 6
