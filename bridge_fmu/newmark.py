"""Newmark average-acceleration integrator (γ = 1/2, β = 1/4) for ``M a + C v + K u = f(t)``.

Implicit, unconditionally stable, second-order accurate, no numerical damping (the trapezoidal
rule). The effective matrix ``K + 4/h² M + 2/h C`` is factorised once per step size h and
reused for every step with that h: sparse matrices by ``spd_solver`` (QDLDL's sparse LDLᵀ with
its AMD ordering when the ``qdldl`` package is installed, else SuperLU), dense ones by
``scipy.linalg.cho_factor``.

Sparse solver choice (issue 23, the paper bridge's effective matrix, 15 042 DOFs, 97 262
non-zeros, CPU ms per solve on a 2-core AMD EPYC): QDLDL 0.66, SuperLU MMD_AT_PLUS_A 1.34,
NATURAL 1.93, COLAMD 1.95, MMD_ATA 2.23, RCM + NATURAL 2.95, banded Cholesky (natural
numbering, bandwidth 64) 1.15, after RCM (bandwidth 76) 1.76 (``tests/bench_crossing.py
--solvers``). QDLDL installs from manylinux wheels; SuperLU stays the fallback.

Call order: construct → ``initialize(f0, u0, v0)`` (or ``set_state``) → ``prepare(h)`` (optional,
``step`` prepares on first use) → ``step(f_next)`` repeatedly. Only numpy/scipy (shipped in the FMU)
and, optionally, qdldl.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

try:        # optional dependency: the faster sparse LDLᵀ (pip install qdldl)
    import qdldl
except ImportError:         # SuperLU (scipy) is the fallback
    qdldl = None

SOLVERS = ("auto", "qdldl", "superlu")


def spd_solver(A, *, permc_spec: str = "MMD_AT_PLUS_A", solver: str = "auto"):
    """A function ``b -> A⁻¹ b`` for a sparse symmetric positive definite A (n, n).

    solver: "qdldl" (QDLDL's LDLᵀ with its built-in AMD ordering; no pivoting, stable for
    SPD matrices), "superlu" (scipy's SuperLU with the column ordering ``permc_spec`` and
    diagonal pivots, symmetric mode), or "auto": QDLDL when the package is installed, else
    SuperLU. Explicit zeros of A are dropped first (they only cost time). Both are exact up
    to round-off (``tests/test_bridge_solver.py``).
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver={solver!r}: expected one of {list(SOLVERS)}")
    if solver == "qdldl" and qdldl is None:
        raise ImportError("solver='qdldl' needs the qdldl package (pip install qdldl)")
    A = scipy.sparse.csc_matrix(A, dtype=float, copy=True)
    A.eliminate_zeros()
    A.sort_indices()
    if solver != "superlu" and qdldl is not None:
        return qdldl.Solver(A).solve
    return scipy.sparse.linalg.splu(A, permc_spec=permc_spec, diag_pivot_thresh=0.0,
                                    options={"SymmetricMode": True}).solve


def _sparse(A):
    """CSR float copy of A without explicit zeros (they only cost time in products)."""
    A = scipy.sparse.csr_matrix(A, dtype=float, copy=True)
    A.eliminate_zeros()
    return A


class NewmarkAverageAcceleration:
    """Average-acceleration Newmark stepper; state is ``(u, v, a)``, each shape (n,).

    M, K: (n, n) symmetric, dense ndarray or scipy.sparse; M positive definite, K positive
    semi-definite. C: same kind, or None for no damping. Arrays are float64.
    """

    def __init__(self, M, K, C=None, *, permc_spec: str = "COLAMD", pad: int = 0,
                 solver: str = "auto"):
        # solver, permc_spec: the sparse solver of ``spd_solver`` and SuperLU's column ordering
        # (used when SuperLU solves). pad: extra always-zero entries after each of u, v, a in
        # ``state_buffer`` (a caller can point gather indices of constrained DOFs at them).
        if solver not in SOLVERS:
            raise ValueError(f"solver={solver!r}: expected one of {list(SOLVERS)}")
        self.permc_spec = permc_spec
        self.solver = solver
        self.sparse = scipy.sparse.issparse(M) or scipy.sparse.issparse(K)
        if self.sparse:
            self.M, self.K = _sparse(M), _sparse(K)
            self.C = None if C is None else _sparse(C)
        else:
            self.M = np.asarray(M, dtype=float)
            self.K = np.asarray(K, dtype=float)
            self.C = None if C is None else np.asarray(C, dtype=float)
        n = self.M.shape[0]
        if self.M.shape != (n, n) or self.K.shape != (n, n) or (
                self.C is not None and self.C.shape != (n, n)):
            raise ValueError(f"M, K, C must all be square of the same size; got {self.M.shape}, "
                             f"{self.K.shape}, {None if self.C is None else self.C.shape}")
        self.n = n
        self.pad = int(pad)
        # State rows u, v, a (+ zero padding), contiguous: one flat buffer to compare (the
        # effective-load cache) and to gather the rail state from.
        self.state_buffer = np.zeros((3, n + self.pad))
        self._state_flat = self.state_buffer.reshape(-1)
        self.u, self.v, self.a = (self.state_buffer[i, :n] for i in range(3))
        self._h = None
        self._solve = None
        self._B = None
        self._c2 = 0.0
        self._w = np.zeros(n)
        self._t = np.zeros(n)
        # B @ state of the last step start, and that state: an implicitly coupled master
        # restores the same state for every sweep of a macro step, so the product (a
        # quarter of the step's cost on the slab track) is reused, bit for bit
        self._rhs_state = None
        self._rhs_base = None

    # ---------------------------------------------------------------- set-up
    @property
    def h(self) -> float | None:
        """The step size the effective matrix is factorised for (s), or None."""
        return self._h

    def prepare(self, h: float) -> None:
        """Factorise ``K + 4/h² M + 2/h C`` for step size h (s); no-op if h is unchanged."""
        if h == self._h:             # the hot path: nothing to do
            return
        h = float(h)
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step size must be positive and finite, got {h!r}")
        c0, c1, c2 = 4.0 / h**2, 4.0 / h, 2.0 / h
        Keff = self.K + c0 * self.M
        if self.C is not None:
            Keff = Keff + c2 * self.C
        if self.sparse:
            # Keff is symmetric positive definite: no pivoting needed.
            self._solve = spd_solver(Keff, permc_spec=self.permc_spec, solver=self.solver)
        else:
            cf = scipy.linalg.cho_factor(Keff)
            self._solve = lambda b, _cf=cf: scipy.linalg.cho_solve(_cf, b, check_finite=False)
        # Effective load M (c0 u + c1 v + a) + C (c2 u + v) = [M C] @ [w1; w2]: one product
        # with the non-zeros of M and C once (slab track: 118 806 where the operator on
        # [u; v; a] held 265 414; 0.13 against 0.23 ms per step, issue 23)
        blocks = [self.M] if self.C is None else [self.M, self.C]
        if self.sparse:
            self._B = scipy.sparse.hstack(blocks).tocsr()
            self._B.eliminate_zeros()    # structural non-zeros only
        else:
            self._B = np.hstack(blocks)
        self._wv = np.zeros(len(blocks) * self.n)   # [w1; w2]
        self._coef = (c0, c1, c2)
        self._h, self._c2 = h, c2
        self._rhs_state = None

    def initialize(self, f0, u0=None, v0=None) -> None:
        """Set u0, v0 (default zero) and the consistent ``a0`` from ``M a0 = f0 − C v0 − K u0``."""
        u0 = np.zeros(self.n) if u0 is None else np.asarray(u0, dtype=float)
        v0 = np.zeros(self.n) if v0 is None else np.asarray(v0, dtype=float)
        r = np.asarray(f0, dtype=float) - self.K @ u0
        if self.C is not None:
            r = r - self.C @ v0
        if self.sparse:
            a0 = spd_solver(self.M, permc_spec=self.permc_spec, solver=self.solver)(r)
        else:
            a0 = scipy.linalg.cho_solve(scipy.linalg.cho_factor(self.M), r)
        self.set_state((u0, v0, a0))

    # ---------------------------------------------------------------- state
    def get_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of (u, v, a)."""
        return self.u.copy(), self.v.copy(), self.a.copy()

    def set_state(self, state) -> None:
        """Set (u, v, a) from a tuple of three arrays of shape (n,) (copied)."""
        u, v, a = state
        for name, arr in (("u", u), ("v", v), ("a", a)):
            if np.shape(arr) != (self.n,):
                raise ValueError(f"state {name} must have shape ({self.n},), got {np.shape(arr)}")
        self.u[:] = u
        self.v[:] = v
        self.a[:] = a

    # ---------------------------------------------------------------- hot loop
    def _effective_load(self) -> np.ndarray:
        """M (c0 u + c1 v + a) + C (c2 u + v) of the current state, (n,)."""
        c0, c1, c2 = self._coef
        n, wv = self.n, self._wv
        w1 = wv[:n]
        np.multiply(self.u, c0, out=w1)
        w1 += c1 * self.v
        w1 += self.a
        if self.C is not None:
            w2 = wv[n:]
            np.multiply(self.u, c2, out=w2)
            w2 += self.v
        return self._B @ wv

    def step(self, f_next, h: float | None = None) -> np.ndarray:
        """Advance (u, v, a) from t to t+h under the load ``f_next`` = f(t+h), shape (n,).

        h defaults to the prepared step size. Returns the new u (the internal array, not a copy).
        """
        if h is not None:
            self.prepare(h)
        elif self._h is None:
            raise RuntimeError("call prepare(h) before step() or pass h")
        # With c = 2/h (so 4/h² = c², 4/h = 2c) the average-acceleration update is
        #   Keff u1 = f1 + M (c² u0 + 2c v0 + a0) + C (c u0 + v0) = f1 + B [u0; v0; a0]
        #   v1 = c (u1 − u0) − v0,   a1 = c (v1 − v0) − a0,
        # algebraically the textbook a1 = 4/h² (u1 − u0) − 4/h v0 − a0, v1 = v0 + h/2 (a0 + a1).
        c = self._c2
        u, v, a, w, t = self.u, self.v, self.a, self._w, self._t
        flat = self._state_flat
        if self._rhs_state is not None and np.array_equal(flat, self._rhs_state):
            rhs = self._rhs_base.copy()
        else:
            rhs = self._effective_load()
            self._rhs_state, self._rhs_base = flat.copy(), rhs.copy()
        rhs += f_next
        u1 = self._solve(rhs)
        np.subtract(u1, u, out=w)
        w *= c                       # w = c (u1 − u0) = v1 + v0
        u[:] = u1
        np.multiply(v, -2.0, out=t)
        t += w                       # t = v1 − v0
        v += t
        t *= c
        np.subtract(t, a, out=a)     # a1 = c (v1 − v0) − a0
        return u


class WheelStateMixin:
    """Moving wheels on a bridge model integrated by ``NewmarkAverageAcceleration``: the
    state (u, v, a) plus the wheel positions and speeds at the state's time (the speeds
    give the convective rail velocity), and the rail response under the wheels. Shared by
    the bare-girder and the slab-track models, so that a step redone after a restore is
    bit-identical in both. Needs ``self._integrator``, ``self._x_state``,
    ``self._wheel_speed``, ``self.n_dof``, the wheel gather ``self._ensure_located``,
    ``self._uv_flat``, ``self._idx2``, ``self._W2``, ``self._row_sum`` (4, rows) and
    ``self.rail_slope``."""

    def _advance_wheels(self, x, h: float) -> None:
        """Wheel speeds (m/s) from the positions before and after a step of h (s)."""
        np.subtract(x, self._x_state, out=self._wheel_speed)
        self._wheel_speed *= 1.0 / h
        self._x_state[:] = x

    def rail_response(self, x):
        """Rail motion at each wheel's contact point: ``(ry, rz, rvy, rvz)``, each (n_slots,).

        Displacements (m) by the transpose of the load mapping. The velocities (m/s) are
        those the moving contact point sees, d/dt r(x_k(t), t) = ∂r/∂t + ẋ_k ∂r/∂x,
        consistent with the irregularity's speed × slope: the convective part matters for
        the vehicle's dampers (at 200 km/h about a fifth of ∂r/∂t under a static load).
        ẋ_k is the wheel speed of the last step (0 after ``static_solve``). Zero for wheels
        off the modelled track (rigid rail).
        """
        self._ensure_located(x)
        g = self._uv_flat.take(self._idx2)              # u rows, then v rows
        g *= self._W2
        ry, rz, rvy, rvz = self._row_sum @ g
        if self._wheel_speed.any():
            sy, sz = self.rail_slope(x)
            rvy += self._wheel_speed * sy
            rvz += self._wheel_speed * sz
        return ry, rz, rvy, rvz

    # Models with seismic support motion (slab.SlabTrackBridge) also have ``_support``
    # (None when off), the ground state ``_ground`` (3, n_in) and ``_update_total()``.
    def get_state(self) -> tuple:
        """Copies of the reduced (u, v, a), each (n_dof,), then the wheel positions and
        speeds (n_slots,) at the state's time; with support motion also the ground motion
        (3, n_in) at that time (the total response is rebuilt from it)."""
        s = self._integrator.get_state() + (self._x_state.copy(), self._wheel_speed.copy())
        if getattr(self, "_support", None) is not None:
            s += (self._ground.copy(),)
        return s

    def set_state(self, state) -> None:
        """Restore a state from get_state() (copied)."""
        self._integrator.set_state(state[:3])
        if len(state) > 3:
            self._x_state[:] = state[3]
            self._wheel_speed[:] = state[4]
        if getattr(self, "_support", None) is not None:
            self._ground[:] = state[5] if len(state) > 5 else 0.0
            self._update_total()

    def reset(self) -> None:
        """Zero state (unloaded bridge at rest, ground at rest); keeps the factorisations."""
        z = np.zeros(self.n_dof)
        self._integrator.set_state((z, z, z))
        self._x_state[:] = 0.0
        self._wheel_speed[:] = 0.0
        if getattr(self, "_support", None) is not None:
            self._ground[:] = 0.0
            self._update_total()
