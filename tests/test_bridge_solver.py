"""The bridge's sparse solver (issue 23): QDLDL equals SuperLU to round-off; SuperLU is the
fallback when the qdldl package is absent; the model matrices carry no explicit zeros.

Small models (one slab-track span with short approaches, two bare-girder spans), no FMU.
"""

import numpy as np
import pytest
import scipy.sparse

import bridge_fmu.newmark as newmark
from bridge_fmu.girder import GirderBridge, GirderParams
from bridge_fmu.newmark import NewmarkAverageAcceleration, spd_solver
from bridge_fmu.slab import SlabParams, SlabTrackBridge

SMALL = dict(n_spans=1, pier_height=5.0, approach_length=6.5)
H = 1e-3


def _slab(solver="auto"):
    return SlabTrackBridge(SlabParams().replace(**SMALL), 4, solver=solver)


def _crossing(m, n_steps=40):
    """Static state, then n_steps Newmark steps of four wheels moving at 50 m/s; the final
    displacements (n_dof,) and the rail response under the wheels."""
    x = m.x0 + 3.0 + np.array([0.0, 0.0, 2.5, 2.5])
    Fy, Fz = np.full(4, 2e3), np.full(4, -7e4)
    m.static_solve(x, Fy, Fz)
    m.prepare(H)
    for k in range(n_steps):
        m.step(H, x + 50.0 * H * (k + 1), Fy * np.cos(k), Fz)
    return m.get_state()[0], np.array(m.rail_response(x + 50.0 * H * n_steps))


def _effective(m):
    return (m.K + 4 / H**2 * m.M + 2 / H * m.C).tocsc()


def test_no_explicit_zeros_in_the_model_matrices():
    m = _slab()
    for A in (m.K, m.M, m.C):
        assert A.nnz > 0 and np.count_nonzero(A.data == 0.0) == 0
    integ = m._integrator
    for A in (integ.K, integ.M, integ.C):
        assert np.count_nonzero(A.data == 0.0) == 0


def test_qdldl_solve_equals_superlu_to_round_off():
    pytest.importorskip("qdldl")
    m = _slab()
    A = _effective(m)
    b = np.random.default_rng(1).standard_normal((A.shape[0], 3))
    for j in range(3):
        xq = spd_solver(A, solver="qdldl")(b[:, j])
        xs = spd_solver(A, solver="superlu")(b[:, j])
        assert np.linalg.norm(A @ xq - b[:, j]) <= 1e-12 * np.linalg.norm(b[:, j])
        np.testing.assert_allclose(xq, xs, rtol=0, atol=1e-12 * np.abs(xs).max())


def test_auto_picks_qdldl_when_installed():
    qdldl = pytest.importorskip("qdldl")
    A = _effective(_slab())
    b = np.ones(A.shape[0])
    np.testing.assert_array_equal(spd_solver(A)(b), qdldl.Solver(A).solve(b))


def test_slab_crossing_with_qdldl_equals_superlu_to_round_off():
    pytest.importorskip("qdldl")
    uq, rq = _crossing(_slab("qdldl"))
    us, rs = _crossing(_slab("superlu"))
    np.testing.assert_allclose(uq, us, rtol=0, atol=1e-10 * np.abs(us).max())
    np.testing.assert_allclose(rq, rs, rtol=0, atol=1e-10 * np.abs(rs).max())


def test_fallback_to_superlu_when_qdldl_is_absent(monkeypatch):
    monkeypatch.setattr(newmark, "qdldl", None)
    m = _slab()                            # solver "auto": SuperLU
    A = _effective(m)
    b = np.random.default_rng(2).standard_normal(A.shape[0])
    x = spd_solver(A)(b)
    assert np.linalg.norm(A @ x - b) <= 1e-12 * np.linalg.norm(b)
    u, r = _crossing(m)
    monkeypatch.undo()
    us, rs = _crossing(_slab("superlu"))
    np.testing.assert_array_equal(u, us)   # the same SuperLU path, bit for bit
    np.testing.assert_array_equal(r, rs)


def test_asking_for_qdldl_without_the_package_says_how_to_install(monkeypatch):
    monkeypatch.setattr(newmark, "qdldl", None)
    with pytest.raises(ImportError, match="pip install qdldl"):
        spd_solver(scipy.sparse.identity(3, format="csc"), solver="qdldl")
    with pytest.raises(ValueError, match="solver"):
        NewmarkAverageAcceleration(scipy.sparse.identity(3), scipy.sparse.identity(3),
                                   solver="cholmod")


def test_girder_model_without_qdldl(monkeypatch):
    """The bare-girder model (quick start) runs on SuperLU too, and agrees with the default."""
    p = GirderParams(n_spans=2)
    x = np.array([5.0, 5.0])

    def run():
        b = GirderBridge(p, 2)
        b.static_solve(x, np.zeros(2), np.full(2, -7e4))
        for k in range(20):
            b.step(H, x + 50.0 * H * (k + 1), np.zeros(2), np.full(2, -7e4))
        return b.get_state()[0]

    u_default = run()
    monkeypatch.setattr(newmark, "qdldl", None)
    u_superlu = run()
    np.testing.assert_allclose(u_default, u_superlu, rtol=0, atol=1e-10 * np.abs(u_superlu).max())
