"""Implicit Newmark (average acceleration) with full Newton iterations on hysteretic elements.

System in displacements u relative to the (uniformly) moving ground:

    M ü + C u̇ + K_lin u + Σ_g B_gᵀ f_g(B_g u) = −M ι a_g(t)

K_lin, M, C: sparse symmetric (n, n); ι (n,): the rigid-body influence vector (1 on the y
translations); each element group g (``elements.py``) couples two DOFs. Every Newton iteration
uses the consistent tangent K_lin + Σ B_gᵀ diag(k_t) B_g (+ 4M/h² + 2C/h) in banded form and a
banded Cholesky factor (LAPACK pbtrf); the factor is reused while no element changes its tangent.
After the record, ``free_decay`` s of zero ground motion, then a static settle (Newton on
K_lin u + Σ Bᵀ f = 0 from the committed element states): the residual state.

Energy bookkeeping (relative energy, Uang & Bertero 1990): input E_I = −Σ Δuᵀ M ι (a_g,n +
a_g,n+1)/2; kinetic ½ u̇ᵀ M u̇; damping Σ Δuᵀ C (u̇_n + u̇_n+1)/2; strain ½ uᵀ K_lin u + Σ elastic
energy of the elements; hysteretic = the exact plastic work of the elements. For the average-
acceleration rule the kinetic and linear strain terms balance the input exactly; the only
discretisation error is the trapezoidal work of an element that changes state within a step.
Only numpy/scipy.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg as spla


class BandedSystem:
    """Banded (upper) storage of K_lin, M, C and the element tangent scatter indices."""

    def __init__(self, K, M, C, groups):
        n = K.shape[0]
        self.n = n
        pattern = (abs(K) + abs(M) + abs(C)).tocoo()
        bw = int(np.max(pattern.col - pattern.row)) if pattern.nnz else 0
        for g in groups:
            a, b = g.a, g.b
            ok = (a >= 0) & (b >= 0)
            if ok.any():
                bw = max(bw, int(np.max(np.abs(a[ok] - b[ok]))))
        self.bw = bw
        self.mats = {name: self._band(A) for name, A in (("K", K), ("M", M), ("C", C))}
        self.scatter = [self._element_scatter(g) for g in groups]

    def _flat(self, i, j):
        """Flat index into the (bw + 1, n) upper band of entry (i, j), i ≤ j."""
        return (self.bw + i - j) * self.n + j

    def _band(self, A) -> np.ndarray:
        A = scipy.sparse.triu(A).tocoo()
        ab = np.zeros((self.bw + 1) * self.n)
        np.add.at(ab, self._flat(A.row, A.col), A.data)
        return ab

    def _element_scatter(self, g):
        """(flat indices, element index, sign) of the tangent entries of one group."""
        idx, el, sg = [], [], []
        e = np.arange(g.n)
        for p, q, s in ((g.a, g.a, 1.0), (g.b, g.b, 1.0), (g.a, g.b, -1.0)):
            ok = (p >= 0) & (q >= 0)
            i, j = np.minimum(p[ok], q[ok]), np.maximum(p[ok], q[ok])
            idx.append(self._flat(i, j))
            el.append(e[ok])
            sg.append(np.full(ok.sum(), s))
        return np.concatenate(idx), np.concatenate(el), np.concatenate(sg)

    def factor(self, base: np.ndarray, kts) -> np.ndarray:
        """Cholesky factor (banded) of base + Σ element tangents."""
        ab = base.copy()
        for (idx, el, sg), kt in zip(self.scatter, kts):
            ab += np.bincount(idx, weights=sg * kt[el], minlength=ab.size)
        return scipy.linalg.cholesky_banded(ab.reshape(self.bw + 1, self.n), lower=False,
                                            check_finite=False)


@dataclass
class Energy:
    """Energy terms (J) at the end of the analysis and the balance error."""
    input: float = 0.0
    kinetic: float = 0.0
    damping: float = 0.0
    strain: float = 0.0
    hysteretic: float = 0.0

    @property
    def error(self) -> float:
        """|E_I − (kinetic + damping + strain + hysteretic)| / max(|E_I|, tiny)."""
        out = self.kinetic + self.damping + self.strain + self.hysteretic
        return abs(self.input - out) / max(abs(self.input), 1e-300)


@dataclass
class Analysis:
    """Result of ``run``: the residual (static) displacement u_res (n,), the displacement at the
    end of the free decay u_end, peak |u| per DOF, the energy, the recorded histories
    (``record`` DOFs and element groups every ``record_every`` steps), Newton statistics."""
    u_res: np.ndarray
    u_end: np.ndarray
    u_peak: np.ndarray
    energy: Energy
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u_hist: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    elem_hist: dict = field(default_factory=dict)
    n_steps: int = 0
    n_iter: int = 0
    n_factor: int = 0
    n_unconverged: int = 0
    cpu_s: float = 0.0


class Newmark:
    """The integrator of one system (K_lin, M, C, ι, element groups), step h (s)."""

    def __init__(self, K, M, C, iota, groups, *, tol=1e-9, max_iter=30):
        self.K, self.M, self.C = K.tocsr(), M.tocsr(), C.tocsr()
        self.iota = np.asarray(iota, dtype=float)
        self.groups = list(groups)
        self.band = BandedSystem(self.K, self.M, self.C, self.groups)
        self.Mi = self.M @ self.iota
        self.tol, self.max_iter = tol, max_iter
        self.n = self.K.shape[0]
        self.stats = {"iter": 0, "factor": 0, "unconverged": 0}
        self._fac = None

    def internal(self, u):
        """(F_int (n,), element tangents) for trial displacements u."""
        ue = np.append(u, 0.0)
        F = self.K @ u
        kts = []
        for g in self.groups:
            f, kt = g.trial(g.deformation(ue))
            ok_a, ok_b = g.a >= 0, g.b >= 0
            F += np.bincount(g.a[ok_a], weights=f[ok_a], minlength=self.n)
            F -= np.bincount(g.b[ok_b], weights=f[ok_b], minlength=self.n)
            kts.append(kt)
        return F, kts

    def _solve(self, base_key, base, kts, r):
        key = (base_key,) + tuple(kt.tobytes() for kt in kts)
        if self._fac is None or self._fac[0] != key:
            self._fac = (key, self.band.factor(base, kts))
            self.stats["factor"] += 1
        return scipy.linalg.cho_solve_banded((self._fac[1], False), r, check_finite=False)

    def newton(self, u0, rhs_fn, base_key, base):
        """Newton on R(u) = rhs_fn(u) − F_int(u) = 0 from u0; returns u (elements hold the
        converged trial state)."""
        u = u0.copy()
        scale = None
        for it in range(self.max_iter):
            F, kts = self.internal(u)
            r = rhs_fn(u, F)
            scale = scale or max(np.max(np.abs(F)), np.max(np.abs(r)), 1e-12)
            du = self._solve(base_key, base, kts, r)
            u += du
            self.stats["iter"] += 1
            if np.max(np.abs(du)) <= self.tol * max(1e-3, np.max(np.abs(u))):
                return u          # the elements hold the state at u − du, |du| ≤ tol (m)
        self.stats["unconverged"] += 1
        self.internal(u)
        return u

    def commit(self):
        for g in self.groups:
            g.commit()

    def element_energy(self):
        stored = sum(float(np.sum(g.stored())) for g in self.groups)
        diss = sum(float(np.sum(g.dissipated)) for g in self.groups)
        return stored, diss

    def static_settle(self, u):
        """Static equilibrium from u with the committed element states (the residual state)."""
        base = self.band.mats["K"]
        u = self.newton(u, lambda x, F: -F, "static", base)
        self.commit()
        return u


def _history_setup(integ, record, n_rec, groups):
    u_hist = np.zeros((n_rec, len(record)))
    eh = {g.name: (np.zeros((n_rec, g.n), dtype=np.float32), np.zeros((n_rec, g.n), dtype=np.float32))
          for g in groups}
    return u_hist, eh


def run(K, M, C, iota, groups, acc, dt, *, substeps=1, free_decay=0.0, tol=1e-9, max_iter=30,
        record=(), record_every=0, settle=True) -> Analysis:
    """Newmark average acceleration + Newton, ground acceleration ``acc`` (m/s², (nt,)) on the
    step dt (s), refined ``substeps`` times (linear in between), then ``free_decay`` s of zero
    ground motion and (``settle``) the static settle. ``record``: DOFs whose histories are kept,
    with every element group's (d, f), every ``record_every`` steps (0: none)."""
    t0 = time.process_time()
    integ = Newmark(K, M, C, iota, groups, tol=tol, max_iter=max_iter)
    h = dt / substeps
    acc = np.asarray(acc, dtype=float)
    nfine = (acc.size - 1) * substeps + 1
    nt = nfine + int(math.ceil(free_decay / h - 1e-9))
    t = h * np.arange(nt)
    ag = np.zeros(nt)
    ag[:nfine] = np.interp(t[:nfine], dt * np.arange(acc.size), acc)
    n = integ.n
    u, v, a = np.zeros(n), np.zeros(n), -iota * ag[0]
    c_m, c_c = 4.0 / h ** 2, 2.0 / h
    base = integ.band.mats["K"] + c_m * integ.band.mats["M"] + c_c * integ.band.mats["C"]
    en = Energy()
    u_peak = np.zeros(n)
    rec = record_every > 0
    n_rec = (nt - 1) // record_every + 1 if rec else 0
    u_hist, eh = _history_setup(integ, list(record), n_rec, groups) if rec else (None, {})
    Mm, Cm = integ.M, integ.C
    for j in range(nt - 1):
        p = -integ.Mi * ag[j + 1]
        un, vn, an = u, v, a

        def rhs(x, F, un=un, vn=vn, an=an, p=p):
            acc_x = c_m * (x - un) - 4.0 / h * vn - an
            vel_x = c_c * (x - un) - vn
            return p - Mm @ acc_x - Cm @ vel_x - F

        u = integ.newton(un, rhs, "dyn", base)
        integ.commit()
        v = c_c * (u - un) - vn
        a = c_m * (u - un) - 4.0 / h * vn - an
        du = u - un
        en.input += -float(du @ integ.Mi) * 0.5 * (ag[j] + ag[j + 1])
        en.damping += float(du @ (Cm @ (0.5 * (vn + v))))
        np.maximum(u_peak, np.abs(u), out=u_peak)
        if rec and (j + 1) % record_every == 0:
            k = (j + 1) // record_every
            u_hist[k] = u[list(record)]
            for g in groups:
                eh[g.name][0][k] = g.d_committed
                eh[g.name][1][k] = g.force
    u_end = u.copy()
    en.kinetic = 0.5 * float(v @ (Mm @ v))
    stored, diss = integ.element_energy()
    en.strain = 0.5 * float(u @ (integ.K @ u)) + stored
    en.hysteretic = diss
    u_res = integ.static_settle(u) if settle else u
    st = integ.stats
    return Analysis(u_res, u_end, u_peak, en, t[::record_every] if rec else np.zeros(0),
                    u_hist if rec else np.zeros((0, 0)), eh, nt - 1, st["iter"], st["factor"],
                    st["unconverged"], time.process_time() - t0)


def linear_newmark(K, M, C, iota, acc, dt, *, substeps=1):
    """Reference: plain linear Newmark average acceleration (sparse LU, no elements) of the same
    matrices; returns u (nt, n)."""
    h = dt / substeps
    acc = np.asarray(acc, dtype=float)
    nt = (acc.size - 1) * substeps + 1
    t = h * np.arange(nt)
    ag = np.interp(t, dt * np.arange(acc.size), acc)
    n = K.shape[0]
    lu = spla.splu((K + 4.0 / h ** 2 * M + 2.0 / h * C).tocsc())
    Mi = M @ iota
    u, v, a = np.zeros(n), np.zeros(n), -iota * ag[0]
    out = np.zeros((nt, n))
    for j in range(nt - 1):
        rhs = -Mi * ag[j + 1] + M @ (4.0 / h ** 2 * u + 4.0 / h * v + a) + C @ (2.0 / h * u + v)
        u1 = lu.solve(rhs)
        v1 = 2.0 / h * (u1 - u) - v
        a = 4.0 / h ** 2 * (u1 - u) - 4.0 / h * v - a
        u, v = u1, v1
        out[j + 1] = u
    return out


__all__ = ["Analysis", "BandedSystem", "Energy", "Newmark", "linear_newmark", "run"]
