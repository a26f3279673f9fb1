"""The compiled kernels of the "flexibility" coupling model (master/cosim/newton_kernels.py,
issue 23) against the linear algebra they stand for, written out with numpy."""
from __future__ import annotations

import numpy as np

from master.cosim import newton_kernels as kn

NW = 8
RNG = np.random.default_rng(7)


def _wheelset_blocks(flex, K):
    """C (na, 8, 4) and K (na, 4, 8) of each wheelset from the per-wheel rows."""
    na = flex.shape[1] // 2
    own = flex[:8].T.reshape(-1, 4, 2)
    par = flex[8:].T.reshape(-1, 4, 2)
    C = np.empty((na, 8, 4))
    C[:, :4, :2], C[:, :4, 2:] = own[0::2], par[0::2]
    C[:, 4:, :2], C[:, 4:, 2:] = par[1::2], own[1::2]
    Kw = np.empty((na, 4, 8))
    Kw[:, :2, :4], Kw[:, :2, 4:] = K[0::2, :, :4], K[0::2, :, 4:]
    Kw[:, 2:, :4], Kw[:, 2:, 4:] = K[1::2, :, 4:], K[1::2, :, :4]
    return C, Kw


def test_wheelset_inverse_and_its_product():
    flex = RNG.normal(size=(16, NW)) * 2e-9
    K = RNG.normal(size=(NW, 2, 8)) * 3e8
    C, Kw = _wheelset_blocks(flex, K)
    ref = np.linalg.inv(np.eye(8) - C @ Kw)
    D = kn.wheelset_inverse(flex, K)
    assert np.abs(D - ref).max() <= 1e-12 * np.abs(ref).max()
    x = RNG.normal(size=(4, NW))
    y = np.einsum("aij,aj->ai", ref, x.T.reshape(NW // 2, 8)).reshape(NW, 4).T
    assert np.abs(kn.apply_wheelset(D, x) - y).max() <= 1e-12 * np.abs(y).max()
    # a row that needs pivoting (zero leading entry)
    A = np.eye(3)[[1, 0, 2]] * 2.0
    np.testing.assert_allclose(kn._invert(A) @ A, np.eye(3), atol=1e-15)


def test_bridge_response_is_own_plus_partner():
    flex = RNG.normal(size=(16, NW))
    dF = RNG.normal(size=(2, NW))
    own = flex[:8].T.reshape(NW, 4, 2)
    par = flex[8:].T.reshape(NW, 4, 2)
    ref = np.einsum("wij,jw->iw", own, dF) + np.einsum("wij,jw->iw", par, dF[:, np.arange(NW) ^ 1])
    np.testing.assert_allclose(kn.bridge_response(flex, dF), ref, rtol=1e-14, atol=1e-14)


def test_cross_fit_is_the_ridge_least_squares():
    e = RNG.normal(size=(5, 4, NW))
    g = RNG.normal(size=(5, 2, NW))
    sxy, sxx = np.empty((NW, 4, 2)), np.empty((NW, 2, 2))
    kn.cross_accumulate(sxy, sxx, e, g, 0.8, True)
    kn.cross_accumulate(sxy, sxx, e, g, 0.8, False)       # 1.8 × the sums of one batch
    ref_xy = 1.8 * np.einsum("kiw,kjw->wij", e, g)
    ref_xx = 1.8 * np.einsum("kiw,kjw->wij", g, g)
    np.testing.assert_allclose(sxy, ref_xy, rtol=1e-13)
    np.testing.assert_allclose(sxx, ref_xx, rtol=1e-13)
    nb = np.arange(NW)
    nb[3] = -1
    cx = kn.cross_fit(sxy, sxx, nb, 1e-6)
    lam = 1e-6 * np.maximum(sxx[:, 0, 0], sxx[:, 1, 1]) + 1e-30
    A = sxx + lam[:, None, None] * np.eye(2)
    ref = np.linalg.solve(A, sxy.transpose(0, 2, 1)).transpose(0, 2, 1)
    ref[3] = 0.0
    np.testing.assert_allclose(cx, ref, rtol=1e-12, atol=1e-300)
