"""Per-wheel flexibility of the rail within one Newmark step (issue 23, "fewer sweeps").

The bridge models are linear, so within a step t → t + h the rail state under the wheels is
affine in the wheel forces at t + h: Δu = Z ΔF with Z = K_eff⁻¹ the inverse of the Newmark
effective matrix K + 4/h² M + 2/h C (it does not depend on where the wheels are), and
Δv = (2/h) Δu (average acceleration: v₁ = 2/h (u₁ − u₀) − v₀). A wheel reads and loads the
rail through the same Hermite weights w(x) (``_W2`` of the models), so its compliance is
wᵀ Z w over the DOFs of its element; the rail velocity it sees adds the convective part
ẋ ∂r/∂x, whose compliance is w'ᵀ Z w.

``RailFlexibility(model)`` works for ``GirderBridge`` and ``SlabTrackBridge``:

* ``prepare(h)``: the entries of Z between the DOFs of neighbouring rail elements (both
  rails), probed with unit loads far apart that share one solve (the response to a unit load
  decays by 1e-13 over 40 m of slab track within one 1 ms step; ``separation``); a model
  with few DOFs to probe gets one solve per DOF (exact);
* ``next_step(x, h)``: the blocks of the step after the model's last one (wheels at x then,
  moved on at their speed);
* ``blocks(x, speed, h)``: per wheel slot (16, n_slots), rows ``FLEX_ROWS`` of
  ``bridge_fmu.interface``: d(rail_y, rail_z, rail_vy, rail_vz)/d(Fy, Fz) of the same wheel,
  then of the other wheel of its wheelset (slot k ± 1), for wheels at x moving at ``speed``.

On the slab track (one Hermite cubic per rail element, the same for every slot) a block is a
quadratic form in V = [1, ξ, ξ², ξ³] of the wheel's place ξ in its element: c = Vᵀ Q V with
Q = Lᵀ Z L per element and side, tabulated once by ``prepare`` (``_tables``), so a step's
blocks are a gather and two small products (about 40 µs for 64 slots, where gathering Z
and the weights per step took about 0.5 ms and relocated the model; issue 23). Both paths
give the same numbers to round-off (tests/test_flexibility_newton.py).

Only numpy (shipped inside the FMU). It reads the models' wheel-mapping tables (``_idx2``,
``_W2``, ``_V``, ``_row_sum``, ``_elem_dofs``) and steps their integrator from rest to solve
with K_eff (``set_state``/``step``, restored afterwards).
"""
from __future__ import annotations

from collections import deque

import numpy as np

SEPARATION = 40.0      # m between unit loads sharing a solve (slab track, 1 ms: 1e-13 leak)
EXACT_BELOW = 600      # probed DOFs up to which every DOF gets its own solve


class RailFlexibility:
    """Compliance of the rail under each wheel within one step of a bridge model."""

    def __init__(self, model, separation: float = SEPARATION):
        self.model = model
        self.separation = float(separation)
        self.m = model._row_sum.shape[1] // 2                 # u rows of the wheel gather
        rs = model._row_sum[:, : self.m]
        self._lat, self._vert = rs[0] > 0, rs[1] > 0          # (m,) rows of ry and of rz
        self._girder = not hasattr(model, "_coef")
        self._h = None
        self._keys = self._vals = None
        self._cache_idx = None
        self.solves = 0

    # ------------------------------------------------------------------ probing
    def _columns(self):
        """u-row DOFs of every element column (m, ncol) and the column's x (ncol,) (m)."""
        model = self.model
        E = np.asarray(model._elem_dofs[: self.m])
        ncol = E.shape[1]
        if self._girder:
            left = np.append(model._left, -1)
            x = np.where(left >= 0, model.node_x[np.maximum(left, 0)], np.nan)[:ncol]
        else:
            per = ncol // 2
            x = model.x0 + (np.arange(ncol) % per) * model.element_length
            x[per - 1::per] = np.nan                           # the dummy columns
        return E, x

    def _pairs(self, E, xc):
        """Probed DOFs q, their x, and the (read p, probe q) pairs: p in any column within one
        element length of a column holding q (either rail)."""
        n = self.model.n_dof
        le = self.model.element_length
        ok = np.isfinite(xc)
        cols = np.flatnonzero(ok)
        q_all = E[:, cols].ravel()
        x_all = np.repeat(xc[cols][None, :], self.m, axis=0).ravel()
        keep = q_all < n
        q_all, x_all = q_all[keep], x_all[keep]
        order = np.lexsort((x_all, q_all))
        q_all, x_all = q_all[order], x_all[order]
        first = np.r_[True, q_all[1:] != q_all[:-1]]
        probes, px = q_all[first], x_all[first]                 # x = leftmost column holding q
        # columns sorted by x; the read set of q: columns with x in [px - le, px + 2 le]
        cs = cols[np.argsort(xc[cols], kind="stable")]
        xs = xc[cs]
        lo = np.searchsorted(xs, px - 1.01 * le)
        hi = np.searchsorted(xs, px + 2.01 * le)
        P, Q = [], []
        for q, a, b in zip(probes, lo, hi):
            p = np.unique(E[:, cs[a:b]])
            p = p[p < n]
            P.append(p)
            Q.append(np.full(p.size, q))
        return probes, px, np.concatenate(P), np.concatenate(Q)

    def _colours(self, probes, px):
        """Colour of each probe: probes of one colour lie ``separation`` apart (or every probe
        its own colour for a small model)."""
        if probes.size <= EXACT_BELOW:
            return np.arange(probes.size)
        order = np.argsort(px, kind="stable")
        colour = np.empty(probes.size, dtype=np.intp)
        free = deque()                  # (x of its last probe, colour), oldest first
        n_col = 0
        for i in order:                 # in increasing x: the oldest colour frees first
            if free and px[i] - free[0][0] >= self.separation:
                c = free.popleft()[1]
            else:
                c, n_col = n_col, n_col + 1
            colour[i] = c
            free.append((px[i], c))
        return colour

    def prepare(self, h: float) -> None:
        """Probe Z = K_eff⁻¹ for step size h (s) between neighbouring rail DOFs; cached per h."""
        if h == self._h:
            return
        model = self.model
        model.prepare(h)
        integ = model._integrator
        n = model.n_dof
        probes, px, P, Q = self._pairs(*self._columns())
        colour = self._colours(probes, px)
        col_of = np.full(n, -1, dtype=np.intp)
        col_of[probes] = colour
        pc = col_of[Q]
        order = np.argsort(pc, kind="stable")
        P, Q, pc = P[order], Q[order], pc[order]
        bounds = np.searchsorted(pc, np.arange(colour.max() + 2))
        saved = integ.get_state()
        z = np.zeros(n)
        vals = np.empty(P.size)
        F = np.zeros(n)
        for c in range(colour.max() + 1):
            F[:] = 0.0
            F[probes[colour == c]] = 1.0
            integ.set_state((z, z, z))
            u = integ.step(F, h)
            vals[bounds[c]: bounds[c + 1]] = u[P[bounds[c]: bounds[c + 1]]]
        integ.set_state(saved)
        self.solves = int(colour.max() + 1)
        keys = P.astype(np.int64) * (n + 1) + Q
        o = np.argsort(keys)
        self._keys, self._vals = keys[o], vals[o]
        self._h = h
        self._cache_idx = None
        self._Q = None if self._girder else self._tables()

    def _tables(self) -> np.ndarray:
        """Slab track: per element column c (both rails and their dummy columns, as
        ``_elem_dofs``) the quadratic forms Q[c, s, i, j] (4 × 4) with c_ij = Vᵀ Q V the
        compliance of rail row i (y, z) under force j (Fy, Fz) of the own (s = 0) or the
        partner wheel (s = 1: the same element of the other rail), stored (ncol, 32, 4): rows
        (s, i, j, a), columns b."""
        model = self.model
        E = np.asarray(model._elem_dofs[: self.m])
        ncol = E.shape[1]
        other = (np.arange(ncol) + ncol // 2) % ncol
        a, b = E.T, E[:, other].T                                   # (ncol, m) own, partner
        Z = np.stack([self._lookup(a[:, :, None], a[:, None, :]),
                      self._lookup(a[:, :, None], b[:, None, :])], axis=1)   # (ncol, 2, m, m)
        L = np.stack([model._coef * self._lat[:, None], model._coef * self._vert[:, None]])
        Q = np.einsum("ipa,cspq,jqb->csijab", L, Z, L)
        return np.ascontiguousarray(Q.reshape(ncol, 32, 4))          # rows (s, i, j, a), columns b

    def _lookup(self, p, q):
        """Z[p, q] for index arrays (0 where not probed, e.g. the dummy DOF n)."""
        keys = p.astype(np.int64) * (self.model.n_dof + 1) + q
        i = np.minimum(np.searchsorted(self._keys, keys), self._keys.size - 1)
        return np.where(self._keys[i] == keys, self._vals[i], 0.0)

    # ------------------------------------------------------------------ per step
    def _slope_weights(self, W):
        """d/dx of the u-row weights (m, n_slots) at the located positions (1/m)."""
        model = self.model
        xi = model._V[1]
        D = np.vstack([np.zeros_like(xi), np.ones_like(xi), 2.0 * xi, 3.0 * xi * xi])
        D /= model.element_length
        if not self._girder:
            return model._coef @ D
        S = model._shape_coef[: self.m] @ D
        S[9] = model.wheel_y / model.element_length           # torsion: y (1 − ξ), y ξ
        S[8] = -S[9]
        return S

    def _z_blocks(self, idx, partner):
        """Z between the own DOFs (m, ns) and those of the own / partner element, (ns, m, m)
        each; recomputed only for slots whose elements changed."""
        m, ns = idx.shape
        key = np.vstack([idx, idx[:, partner]])
        if self._cache_idx is None:
            self._cache_idx = np.full_like(key, -1)
            self._Zo = np.zeros((ns, m, m))
            self._Zp = np.zeros((ns, m, m))
        ch = np.flatnonzero((key != self._cache_idx).any(axis=0))
        if ch.size:
            a = idx[:, ch].T                                    # (k, m) own
            b = idx[:, partner[ch]].T                           # (k, m) partner
            self._Zo[ch] = self._lookup(a[:, :, None], a[:, None, :])
            self._Zp[ch] = self._lookup(a[:, :, None], b[:, None, :])
            self._cache_idx[:, ch] = key[:, ch]
        return self._Zo, self._Zp

    def blocks(self, x, speed, h: float) -> np.ndarray:
        """Flexibility of the step of size h (s) with the wheels at x (n_slots,) (m) moving at
        ``speed`` (n_slots,) (m/s): (16, n_slots), rows ``interface.FLEX_ROWS`` (m/N, m/(N s)).
        Leaves the model located at x (the general path; the slab track's tabulated path does
        not touch the model)."""
        self.prepare(h)
        x = np.asarray(x, dtype=float)
        if self._Q is not None:
            out = self._tabulated(x, speed, h)
            if out is not None:
                return out
        model = self.model
        model._ensure_located(x)
        m = self.m
        idx = model._idx2[:m]
        W = model._W2[:m]
        S = self._slope_weights(W)
        ns = W.shape[1]
        partner = np.arange(ns) ^ 1
        partner[partner >= ns] = ns - 1
        Zo, Zp = self._z_blocks(idx, partner)
        ly, lz = self._lat[None, :], self._vert[None, :]
        Wt, St = W.T[:, None, :], S.T[:, None, :]                # (ns, 1, m)
        A = np.concatenate([Wt * ly, Wt * lz], axis=1)          # (ns, 2, m): load / read rows
        Sl = np.concatenate([St * ly, St * lz], axis=1)         # slope read rows
        out = np.empty((16, ns))
        c2 = 2.0 / h
        v = np.asarray(speed, dtype=float).reshape(-1, 1, 1) if np.ndim(speed) else speed
        # batched matrix products per slot (np.matmul: a few µs, where the equivalent einsums
        # took about 50 µs each on 64 slots)
        for Z, L, o in ((Zo, A, 0), (Zp, A[partner], 8)):
            ZL = Z @ L.transpose(0, 2, 1)                       # (ns, m, 2 forces)
            c = A @ ZL                                          # (ns, 2 rail rows, 2 forces)
            cs = Sl @ ZL
            out[o: o + 4] = c.reshape(ns, 4).T
            out[o + 4: o + 8] = (c2 * c + v * cs).reshape(ns, 4).T
        return out

    def _tabulated(self, x, speed, h: float):
        """``blocks`` from the tables of ``_tables``, or None where they do not apply (the two
        wheels of a wheelset at different x, an odd number of slots)."""
        model = self.model
        ns = x.size
        if ns % 2 or not np.array_equal(x[0::2], x[1::2]):
            return None
        le = model.element_length
        col, xi, _ = model.wheel_columns(x)                         # as the model locates
        V = np.stack([np.ones(ns), xi, xi * xi, xi * xi * xi], axis=1)            # (ns, 4)
        D = np.stack([np.zeros(ns), np.ones(ns), 2.0 * xi, 3.0 * xi * xi], axis=1) / le
        QV = (self._Q[col] @ V[:, :, None]).reshape(ns, 8, 4)       # Q V, (s, i, j) = 8 forms
        c = (QV @ V[:, :, None])[:, :, 0]                           # (ns, 8): own (4), partner (4)
        cs = (QV @ D[:, :, None])[:, :, 0]
        v = np.asarray(speed, dtype=float)[:, None] if np.ndim(speed) else speed
        cv = (2.0 / h) * c + v * cs
        out = np.empty((16, ns))
        out[0:4], out[4:8] = c[:, :4].T, cv[:, :4].T
        out[8:12], out[12:16] = c[:, 4:].T, cv[:, 4:].T
        return out

    def next_step(self, x, h: float) -> np.ndarray:
        """``blocks`` of the step after the model's last one (same h, each wheel moved on at
        the speed of that step: the contract's constant speed), (16, n_slots)."""
        speed = self.model._wheel_speed
        return self.blocks(np.asarray(x, dtype=float) + speed * h, speed, h)


__all__ = ["EXACT_BELOW", "SEPARATION", "RailFlexibility"]
