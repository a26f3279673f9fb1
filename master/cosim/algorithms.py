"""Coupling algorithms: explicit (Gauss–Seidel, Jacobi, with or without extrapolation) and
implicit (fixed point, Aitken, IQN-ILS with FMU-state rollback).

Roles (STYLE.md habit 1): an algorithm only steps the slaves and transfers values through
the :class:`~master.cosim.exchange.Exchange`; it never records or writes. Its ``step(ex, n)``
advances the coupled system from t_n to t_{n+1}.
"""
from __future__ import annotations

import logging

import numpy as np

from master.cosim import newton_kernels as kernels
from master.cosim.exchange import Exchange
from master.errors import CouplingError, TtbiError

log = logging.getLogger(__name__)

class _Extrapolating:
    """Rail state handed to the vehicle in an explicit scheme: the latest value (order
    0, constant extrapolation) or its linear extrapolation to t_{n+1} from the last two
    macro steps (order 1)."""

    def __init__(self, extrapolation: int = 0):
        if extrapolation not in (0, 1):
            raise TtbiError(f"extrapolation order must be 0 or 1, got {extrapolation}")
        self.extrapolation = extrapolation
        self._prev = None

    def _predict(self, ex: Exchange) -> None:
        if self.extrapolation == 0:
            return
        cur = ex.rail.copy()
        if self._prev is not None:
            ex.rail = 2.0 * cur - self._prev
        self._prev = cur


class GaussSeidel(_Extrapolating):
    """Sequential (staggered) coupling: one slave steps with the other's latest values.

    ``vehicle_first`` (default): the vehicle steps with the rail state of t_n (or its
    extrapolation to t_{n+1}), the bridge then with the forces of t_{n+1}. First order
    in h with constant extrapolation.
    """

    name = "gauss-seidel"

    def __init__(self, vehicle_first: bool = True, extrapolation: int = 0):
        super().__init__(extrapolation)
        self.vehicle_first = vehicle_first

    def step(self, ex: Exchange, n: int) -> None:
        t, h = ex.time(n), ex.h
        if self.vehicle_first:
            self._predict(ex)
            ex.to_vehicle(n + 1)
            ex.vehicle.do_step(t, h)
            ex.read_vehicle()
            ex.to_bridge(n + 1)
            ex.bridge.do_step(t, h)
            ex.read_bridge()
        else:
            ex.to_bridge(n + 1)
            ex.bridge.do_step(t, h)
            ex.read_bridge()
            ex.to_vehicle(n + 1)
            ex.vehicle.do_step(t, h)
            ex.read_vehicle()


class Jacobi(_Extrapolating):
    """Parallel coupling: both slaves step with the other's values of t_n. First order."""

    name = "jacobi"

    def step(self, ex: Exchange, n: int) -> None:
        t, h = ex.time(n), ex.h
        self._predict(ex)
        ex.to_vehicle(n + 1)
        ex.to_bridge(n + 1)
        ex.vehicle.do_step(t, h)
        ex.bridge.do_step(t, h)
        ex.read_vehicle()
        ex.read_bridge()


JACOBIANS = ("wheel", "flexibility", "none")   # IQN-ILS models of the Jacobian outside its subspace


class WheelsetNewton:
    """The ``"flexibility"`` Jacobian model: per wheelset, the Newton inverse Jacobian of the
    sweep from the bridge's flexibility and the vehicle's stiffness (issue 23).

    A sweep is G(r) = b + C F(r): the vehicle's end-of-step forces F (2, nw) from the rail
    state r (4, nw), then the bridge, affine in F within the step (C = d r̃ / d F, the bridge
    FMU's ``flexibility()``). So ∂R/∂r = C K − I for R = G(r) − r, K = ∂F/∂r, and Newton's
    step is Δr = (I − C K)⁻¹ R: D = (I − C K)⁻¹, kept per wheelset (8 × 8 over the rail rows
    of its two wheels; the couplings between wheelsets, through the bogie or the girder, are
    left to the quasi-Newton subspace). K comes from the vehicle by forward differences
    through its FMU (rollback; one side's wheels and one rail row at a time, so the
    left–right coupling of a wheelset is kept), refreshed every ``refresh`` macro steps: the
    linearised Hertz stiffness changes slowly with the wheel load; in between, with
    ``secant_update``, a Broyden update per wheel from each step's first update keeps it
    current at no cost (8-car paper case: 2.79 → 2.59 sweeps per step alone).

    What is left once K is exact (issue 23, measured by a finite-difference interface Jacobian
    on coupling_slab): the Hertz curvature, |R₂| ≈ 350 m⁻¹ |R₁|² after one Newton step (the
    first residual is 2–30 µm on the paper bridge, so 3 sweeps there even with the exact
    Jacobian), and the bridge's coupling of the two wheelsets of a bogie (2.5 m: 2.5e-3 of the
    own compliance within 1 ms, through rail and slab; the bogie frame adds 3e-5), |R₂| ≈
    1.7e-3 |R₁|. ``FixedPoint`` removes both on the master's side (``inner``, ``cross``).
    """

    STEP = 1e-6          # m: forward-difference step of rail_y, rail_z (2/h that of the velocities)

    def __init__(self, refresh: int = 20, secant_update: bool = False):
        self.refresh = refresh
        self.secant_update = secant_update
        self.evaluations = 0          # vehicle steps spent on K
        self.reset()

    def reset(self) -> None:
        self.K = None                 # (nw, 2, 8): dF_i / d(r_i, r_partner)
        self._dead = set()            # rail rows the vehicle does not respond to
        self._age = 0

    def vehicle_jacobian(self, ex: Exchange, n: int, state, r0: np.ndarray) -> None:
        """K by forward differences of the vehicle's step n from ``state`` around the rail
        state r0 (4, nw); leaves the vehicle restored to ``state``."""
        if self.K is not None and self._age < self.refresh:
            self._age += 1
            return
        h, nw = ex.h, r0.shape[1]

        def forces(r):
            return self.forces(ex, n, state, r)

        F0 = forces(r0)
        K = np.zeros((nw, 2, 8))
        left = np.arange(nw) % 2 == 0
        first = self.K is None
        for q in range(4):
            if q in self._dead:
                continue
            d = self.STEP * (1.0 if q < 2 else 2.0 / h)
            moved = False
            for side in (left, ~left):
                r = r0.copy()
                r[q, side] += d
                dF = (forces(r) - F0) / d
                K[side, :, q] = dF[:, side].T          # own wheel
                K[~side, :, 4 + q] = dF[:, ~side].T    # the other wheel of the wheelset
                moved |= bool(np.any(dF))
            if first and not moved:
                self._dead.add(q)
        ex.vehicle.set_state(state)
        self.K, self._age = K, 1

    def forces(self, ex: Exchange, n: int, state, r: np.ndarray) -> np.ndarray:
        """The vehicle's end-of-step forces (Fy, Fz) (2, nw) (N) of step n from ``state`` with
        the rail state r (4, nw); leaves the vehicle stepped (the caller restores it)."""
        ex.vehicle.set_state(state)
        ex.rail = r
        ex.to_vehicle(n + 1)
        ex.vehicle.do_step(ex.time(n), ex.h)
        self.evaluations += 1
        return ex.vehicle.get_outputs()[0][1:3].copy()

    @staticmethod
    def bridge_response(flex: np.ndarray, dF: np.ndarray) -> np.ndarray:
        """Rail-state change (4, nw) for force changes dF (2, nw) from the per-wheelset
        flexibility (16, nw): own wheel and the other wheel of its wheelset only."""
        return kernels.bridge_response(flex, np.ascontiguousarray(dF, dtype=float))

    SECANT_MIN = 1e-7    # m: smallest rail-displacement change of a wheel that updates its K
    #                      (100 x the 3D train's contact-iteration floor, ~1e-9 m)

    def secant(self, r: list, F: list, h: float) -> None:
        """Broyden rank-1 update of each wheel's K (nw, 2, 8) from this step's vehicle steps:
        the rail states r_k (4, nw) handed to the vehicle and its forces F_k (2, nw), k in
        order. Only wheels whose rail displacement moved more than ``SECANT_MIN`` (in practice
        the first update of the step). The velocity columns are weighted by h/2 (their Newmark
        scale against the displacements); dead columns stay zero."""
        if self.K is None or not self.secant_update or len(r) < 2:
            return
        w = np.array([1.0, 1.0, h / 2, h / 2])
        w[list(self._dead)] = 0.0
        w2 = np.concatenate([w, w]) ** 2
        # per wheel: K += (y − K s) (w² s)ᵀ / (sᵀ w² s), s = (Δr own, Δr partner), y = ΔF
        kernels.secant_update(self.K, np.array(r), np.array(F), w2, self.SECANT_MIN)

    def inverse(self, flex: np.ndarray):
        """x ↦ D x (x (4, nw)) from the bridge's flexibility (16, nw), or None without K."""
        if self.K is None or flex is None or flex.shape[1] != self.K.shape[0]:
            return None
        D = kernels.wheelset_inverse(np.ascontiguousarray(flex), self.K)   # (nw/2, 8, 8)
        return lambda x: kernels.apply_wheelset(D, np.ascontiguousarray(x, dtype=float))


class FixedPoint:
    """Implicit coupling: per macro step, vehicle-then-bridge sweeps with state rollback
    until the rail state handed to the vehicle reproduces itself.

    The interface unknown is the rail state r (4, nw) at t_{n+1} (displacements and
    velocities under the wheels). A sweep is r̃ = G(r): restore both slaves to t_n,
    step the vehicle with r, the bridge with the vehicle's forces. Converged when the
    displacement rows of the residual R = r̃ − r are below ``tol`` (m, max norm); the
    slaves are then at t_{n+1} in the state of that last sweep. ``accelerator``:

    * ``"none"``: r ← r̃ (plain fixed point; diverges for strong added-mass coupling,
      e.g. a heavy unsprung mass on a light rail);
    * ``"aitken"``: dynamic Aitken relaxation r ← r + ω R (Küttler & Wall, Comput.
      Mech. 43, 2008), ω₀ = ``omega0``;
    * ``"iqn-ils"``: interface quasi-Newton with an inverse Jacobian from least squares
      (Degroote, Bathe & Vierendeels, Comput. Struct. 87, 2009) on the differences of
      this macro step's residuals and, with ``reuse`` = q > 0, those of the last q steps
      (IQN-ILS(q)); without reused columns the first update is relaxed by ``omega0``.
      ``jacobian = "wheel"``: outside the span of those differences the update uses,
      instead of the identity (``"none"``), a model learned from the sweeps of the past
      steps: one 4 × 4 secant Jacobian per wheel (``_model``), the generalised update
      r + (W − V) α + D (R + V α), which is r̃ + W α for D = I. It does not change what
      the loop converges to, only how fast (8-car paper case, tol 1e-8 m: 5.8 → 3.05
      sweeps per step); a step whose residual grows tenfold drops the model.
      ``jacobian = "flexibility"``: the wheelset Newton model (``WheelsetNewton``) from the
      bridge's flexibility outputs; its first update is refined by ``inner`` vehicle-only
      Newton iterations on the reduced residual (the bridge affine in the forces within a
      step, the vehicle FMU's own nonlinear forces: no Hertz-curvature error) with the
      neighbouring wheelsets' coupling learned from the sweeps (``cross``). 8-car paper case
      without the random track, tol 1e-8 m: 2.79 → 2.01 sweeps per step (2 is the floor:
      the second sweep is the first that can be checked; the first residual is ≥ 1 µm).

    Converged, it gives the monolithic solution of the same discretisation (DESIGN.md
    §7) whichever accelerator is used. ``iterations`` counts sweeps, ``rollbacks``
    state restores, ``max_sweeps`` the most sweeps of one step.
    """

    name = "fixed-point"

    def __init__(self, tol: float = 1e-13, max_iter: int = 100, vehicle_first: bool = True,
                 accelerator: str = "none", omega0: float = 0.5, reuse: int = 0,
                 predictor: int = 0, jacobian: str = "none"):
        if accelerator not in ("none", "aitken", "iqn-ils"):
            raise TtbiError(f"unknown accelerator {accelerator!r}: none, aitken or iqn-ils")
        self.tol, self.max_iter, self.accelerator, self.omega0 = tol, max_iter, accelerator, omega0
        self.reuse = reuse          # IQN-ILS(q): residual differences of the last q steps too
        self.sweep = GaussSeidel(vehicle_first)
        self.iterations = self.rollbacks = self.max_sweeps = 0
        self._omega = omega0
        self._past = []             # [(V, W)] of previous macro steps, newest first
        self.predictor = predictor  # first guess: polynomial extrapolation of this order
        self._hist = []             # converged rail states r_n, r_{n-1}, ... (newest first)
        self.jacobian = jacobian    # IQN-ILS: model of the sweep's Jacobian outside the subspace
        self._sxy = self._sxx = self._dcache = None
        self.newton = WheelsetNewton(secant_update=True)   # jacobian = "flexibility"
        self._flex = None                # the bridge's flexibility for this step, or None
        self._fallback_noted = False
        # jacobian = "flexibility" (issue 23; measured on the 8-car paper case without the
        # random track, tol 1e-8 m: 2.79 sweeps per step without these, 2.01 with them):
        self.inner = 1          # vehicle-only Newton iterations refining the first update
        self.cross = True       # learn the bridge's coupling of neighbouring wheelsets
        self.subspace = True    # False: the Newton model's steps alone, no IQN-ILS (studies)
        self._nb = self._cx = self._cx_sxy = self._cx_sxx = None

    # --- the per-wheel secant model (jacobian = "wheel") ----------------------------------
    FORGET = 0.8    # weight per macro step of older secant data: the model follows the wheels
    RIDGE = 1e-2    # Tikhonov weight relative to each unknown's own variance: displacement and
    #                 velocity differences are nearly collinear (the bridge's Newmark relation),
    #                 and 1e-4 let noise in (8-car paper case: 9.7 sweeps per step; 1e-3 and
    #                 1e-2: 3.0; 1e-1: 4.2)

    def _learn(self, V, W, shape) -> None:
        """Update each wheel's secant Jacobian of the sweep, r̃_w ≈ G_w r_w (4 × 4 over its
        rail displacements and velocities), by exponentially weighted least squares on this
        step's sweep differences (Δr = W − V, Δr̃ = W)."""
        dt = np.array(W).reshape(len(W), *shape)            # (k, 4, nw): Δr̃
        dr = dt - np.array(V).reshape(len(V), *shape)       # Δr
        sxy = np.einsum("kiw,kjw->wij", dt, dr)             # (nw, 4, 4)
        sxx = np.einsum("kiw,kjw->wij", dr, dr)
        if self._sxx is None or self._sxx.shape != sxx.shape:
            self._sxy, self._sxx = sxy, sxx
        else:
            self._sxy = self.FORGET * self._sxy + sxy
            self._sxx = self.FORGET * self._sxx + sxx
        self._dcache = None

    def _model(self, shape):
        """x ↦ D x with per-wheel blocks D_w = (I − G_w)⁻¹ ≈ −(∂R/∂r)_w⁻¹ (R = G(r) − r),
        or None without a model or data. Wheel-local because the coupling is: the Hertz
        spring of a wheel against the rail's point compliance under it; what couples the
        wheels (the rail between them, the girder, the bogie) is left to the quasi-Newton
        subspace. Learned, so it holds for any FMU pair of the contract."""
        if self.jacobian == "flexibility" and self._flex is not None:
            return self.newton.inverse(self._flex)
        if self.jacobian == "none" or self._sxx is None or self._sxx.shape[0] != shape[1]:
            return None
        if self._dcache is None:
            q = shape[0]
            d = np.einsum("wii->wi", self._sxx)                     # (nw, 4) variances
            # an unknown that never moved (a vertical-only vehicle's lateral rows, ~1e-46 m²
            # against 1e-10) has no slope to learn: no model there (identity, no coupling);
            # compared with the largest variance of its kind (displacements, velocities)
            half = q // 2
            top = np.concatenate([np.full(half, d[:, :half].max()), np.full(q - half, d[:, half:].max())])
            live = d > 1e-12 * top
            m = (live[:, :, None] & live[:, None, :]).astype(float)
            A = self._sxx * m + np.einsum("wi,ij->wij", np.where(live, self.RIDGE * d, 1.0), np.eye(q))
            Gt = np.linalg.solve(A, (self._sxy * m).transpose(0, 2, 1))   # G_wᵀ (Sxx symmetric)
            self._dcache = np.linalg.inv(np.eye(q) - Gt.transpose(0, 2, 1))
        D = self._dcache
        return lambda x: np.einsum("wij,jw->iw", D, x)

    # --- the bridge's coupling between neighbouring wheelsets ("flexibility", inner > 0) ----
    NEIGHBOUR = 3.5     # m: wheelsets closer than this share a learned compliance (the ICE-3
    #                     bogie wheelbase is 2.5 m: -5.2e-12 m/N against 2.1e-9 m/N own on the
    #                     slab track within 1 ms; 17.4 m away, 1e-17; measured, issue 23)

    CROSS_FORGET = 0.8  # weight per macro step of older data of the learned compliance

    def _neighbours(self, x: np.ndarray) -> np.ndarray:
        """For each wheel, the same-side wheel of the nearest other wheelset within
        ``NEIGHBOUR`` (m) of it, or -1; x (nw,) wheel positions (m)."""
        nw = x.size
        nb = np.full(nw, -1)
        for i in range(nw):
            j = np.flatnonzero((np.arange(nw) % 2 == i % 2) & (np.arange(nw) // 2 != i // 2))
            if j.size:
                k = j[np.argmin(np.abs(x[j] - x[i]))]
                if abs(x[k] - x[i]) < self.NEIGHBOUR:
                    nb[i] = k
        return nb

    def _learn_cross(self, rts: list, Fsw: list) -> None:
        """Per wheel, least squares (forgetting ``CROSS_FORGET`` per step) of the part of the
        bridge's response the per-wheelset flexibility misses, e = Δr̃ − C ΔF (4, nw; exact:
        the bridge is affine in the forces within a step), on the force change ΔF (2,) of
        its neighbour wheel (``_neighbours``), from the full sweeps of this step."""
        nb = self._nb
        if nb is None or len(rts) < 2 or not (nb >= 0).any():
            return
        dF = np.diff(np.array(Fsw), axis=0)                               # (k, 2, nw)
        e = np.diff(np.array(rts), axis=0)                                # (k, 4, nw)
        for k in range(len(dF)):
            e[k] -= kernels.bridge_response(self._flex, dF[k])
        g = np.ascontiguousarray(dF[:, :, np.maximum(nb, 0)] * (nb >= 0))   # (k, 2, nw)
        nw = nb.size
        first = self._cx_sxx is None or self._cx_sxx.shape != (nw, 2, 2)
        if first:
            self._cx_sxy, self._cx_sxx = np.empty((nw, 4, 2)), np.empty((nw, 2, 2))
        kernels.cross_accumulate(self._cx_sxy, self._cx_sxx, e, g, self.CROSS_FORGET, first)
        # the fit (nw, 4, 2), with a small ridge (1e-6 of the larger variance): a neighbour
        # whose lateral force never changed (straight track, a vertical-only vehicle) leaves
        # a singular 2 x 2 system
        self._cx = kernels.cross_fit(self._cx_sxy, self._cx_sxx, nb, 1e-6)

    def _cross(self, dF: np.ndarray) -> np.ndarray:
        """The learned neighbour-wheelset part of the bridge's response (4, nw) to dF (2, nw)."""
        if self._cx is None or not self.cross:
            return 0.0
        g = dF[:, np.maximum(self._nb, 0)]
        return np.einsum("wij,jw->iw", self._cx, g)

    def _inner_newton(self, ex, n, sv, guess, rt, Fk, D, rs, Fs):
        """Refine the first update with ``inner`` vehicle-only Newton iterations on the
        reduced residual R̂(r) = r̃_k + C (F(r) − F_k) − r: the bridge is affine in the
        forces within the step, so R̂ is the sweep's residual but for the bridge couplings
        the per-wheelset flexibility C leaves out, while F(r) is the vehicle FMU's own
        (nonlinear: Hertz) response. Each costs one vehicle step (rollback), no bridge step.
        Appends the vehicle evaluations to ``rs``/``Fs`` (the secant update's data)."""
        for _ in range(self.inner):
            Fr = self.newton.forces(ex, n, sv, guess)
            rs.append(guess.copy())
            Fs.append(Fr)
            dF = Fr - Fk
            model = rt + self.newton.bridge_response(self._flex, dF) + self._cross(dF)   # r̃(r)
            guess = guess + D(model - guess)
        return guess

    def _prepare_flexibility(self, ex: Exchange, n: int, sv, guess) -> None:
        """This step's flexibility model: the bridge's flexibility (None before its first
        step, or from a bridge FMU without the outputs: then the learned "wheel" model, with
        a note) and, when due, the vehicle's stiffness (``WheelsetNewton``)."""
        get = getattr(ex.bridge, "flexibility", None)
        self._flex = get() if get is not None else None
        if self._flex is None:
            if n > 0 and not self._fallback_noted:
                log.info("coupling_jacobian = 'flexibility': the bridge offers no flexibility "
                         "outputs (wheel[k].c_zz ...); using the learned 'wheel' model")
                self._fallback_noted = True
            return
        self._flex = np.array(self._flex, dtype=float)
        self.newton.vehicle_jacobian(ex, n, sv, guess)

    @property
    def jacobian(self) -> str:
        return self._jacobian

    @jacobian.setter
    def jacobian(self, model: str) -> None:
        if model not in JACOBIANS:
            raise TtbiError(f"unknown coupling Jacobian model {model!r}: {' or '.join(JACOBIANS)}")
        self._jacobian = model

    @property
    def predictor(self) -> int:
        return self._predictor

    @predictor.setter
    def predictor(self, order: int) -> None:
        if order not in (0, 1, 2):
            raise TtbiError(f"predictor order must be 0, 1 or 2, got {order!r}")
        self._predictor = order

    def _predict(self) -> np.ndarray:
        """First guess of r_{n+1} from the converged r_n, r_{n-1}, r_{n-2}: the
        extrapolating polynomial of order ``predictor`` (as far as the history goes).
        The rail state along each wheel's path is smooth, so an order-k guess is off by
        O(h^{k+1}) and the quasi-Newton loop starts closer; the converged state does not
        depend on it (to the tolerance)."""
        r = self._hist
        if len(r) >= 3 and self.predictor == 2:
            return 3.0 * r[0] - 3.0 * r[1] + r[2]
        if len(r) >= 2 and self.predictor >= 1:
            return 2.0 * r[0] - r[1]
        return r[0].copy()

    def _start(self, ex: Exchange, n: int) -> None:
        """Forget the models at the first step; find the neighbouring wheelsets."""
        if n == 0:
            self._hist = []
            self._sxy = self._sxx = self._dcache = None
            self.newton.reset()
            self._nb = self._cx = self._cx_sxy = self._cx_sxx = None
        if self.jacobian == "flexibility" and (self._nb is None
                                               or self._nb.size != ex.rail.shape[1]):
            self._nb = self._neighbours(ex.x_at(n + 1))

    def _finish(self, ex: Exchange, it: int, V, W, shape, rs, Fs, rts, Fsw) -> None:
        """Counters, and what the models learn from the converged step's sweeps."""
        self.iterations += it
        self.max_sweeps = max(self.max_sweeps, it)
        if self.jacobian == "flexibility" and self._flex is not None:
            self.newton.secant(rs, Fs, ex.h)
            if self.cross:
                self._learn_cross(rts, Fsw)
        if self.jacobian != "none" and V and (self.jacobian == "wheel" or self._flex is None):
            self._learn(V, W, shape)
        if self.reuse and V:
            self._past = [(V, W)] + self._past[: self.reuse - 1]

    def step(self, ex: Exchange, n: int) -> None:
        sv, sb = ex.vehicle.get_state(), ex.bridge.get_state()
        self._start(ex, n)
        self._hist = [ex.rail.copy()] + self._hist[: self.predictor]
        guess = self._predict()
        if self.jacobian == "flexibility" and self.accelerator == "iqn-ils":
            self._prepare_flexibility(ex, n, sv, guess)
        V, W = [], []
        # what the "flexibility" models learn from this step (nothing is kept otherwise):
        learn = self.jacobian == "flexibility"
        rs, Fs = [], []                 # rail states handed to the vehicle, its forces
        rts, Fsw = [], []               # the bridge's rail states and the forces, full sweeps
        r_prev = rt_prev = None
        use_model, res0 = True, None
        for it in range(1, self.max_iter + 1):
            if it > 1:
                ex.vehicle.set_state(sv)
                ex.bridge.set_state(sb)
                self.rollbacks += 1
            ex.rail = guess
            self.sweep.step(ex, n)
            rt = ex.rail.copy()                     # r̃ = G(guess)
            if learn:
                rs.append(guess.copy())
                Fs.append(ex.bridge_forces.copy())
                rts.append(rt)
                Fsw.append(Fs[-1])
            res = rt - guess
            size = np.max(np.abs(res[:2]))
            if it > 1 and size <= self.tol:
                break
            res0 = size if res0 is None else res0
            if use_model and size > 10.0 * res0:
                use_model = False   # the learned model misleads here: plain IQN-ILS for this step
            if self.accelerator == "none":
                guess = rt
            elif self.accelerator == "aitken":
                if r_prev is not None:
                    d = (res - r_prev).ravel()
                    dd = d @ d
                    if dd > 0:
                        self._omega = -self._omega * (r_prev.ravel() @ d) / dd
                else:
                    self._omega = self.omega0
                guess = guess + self._omega * res
            else:  # iqn-ils
                if r_prev is not None:
                    V.insert(0, (res - r_prev).ravel())
                    W.insert(0, (rt - rt_prev).ravel())
                Vs = V + [c for pv, _ in self._past for c in pv]
                D = self._model(res.shape) if use_model else None
                if Vs and (self.subspace or D is None):
                    Ws = W + [c for _, pw in self._past for c in pw]
                    Va, Wa = np.array(Vs).T, np.array(Ws).T
                    alpha = np.linalg.lstsq(Va, -res.ravel(), rcond=1e-12)[0]
                    if D is None:
                        guess = rt + (Wa @ alpha).reshape(res.shape)
                    else:
                        # r + (W − V) α + D (R + V α): the least-squares Newton step in the
                        # span of the past residual differences, the wheel-block model outside
                        guess = guess + ((Wa - Va) @ alpha).reshape(res.shape) \
                            + D(res + (Va @ alpha).reshape(res.shape))
                else:
                    guess = guess + (self.omega0 * res if D is None else D(res))
                    if D is not None and self.inner and self.jacobian == "flexibility" \
                            and self._flex is not None:
                        guess = self._inner_newton(ex, n, sv, guess, rt, Fs[-1], D, rs, Fs)
            r_prev, rt_prev = res, rt
        else:
            raise CouplingError(ex.time(n + 1), None, "rail displacement",
                                f"implicit coupling ({self.accelerator}) did not converge in "
                                f"{self.max_iter} sweeps (residual {size:.3g} m)")
        self._finish(ex, it, V, W, res.shape, rs, Fs, rts, Fsw)


ALGORITHMS = {"gauss-seidel": lambda: GaussSeidel(True),
              "gauss-seidel-bridge-first": lambda: GaussSeidel(False),
              "gauss-seidel-extrapolated": lambda: GaussSeidel(True, extrapolation=1),
              "jacobi": Jacobi,
              "jacobi-extrapolated": lambda: Jacobi(extrapolation=1),
              "fixed-point": FixedPoint,
              "aitken": lambda: FixedPoint(tol=1e-12, accelerator="aitken"),
              # reuse of past steps ([run] coupling_reuse) is off by default: it helped one car
              # (sweeps per step 7.0 -> 4.5 with q = 8 on coupling_slab) but not the 8-car
              # paper case (7.0 -> 11.7), and q = 32 lost convergence
              "iqn-ils": lambda: FixedPoint(tol=1e-12, accelerator="iqn-ils", jacobian="wheel")}


def make_algorithm(name: str, tol: float | None = None, max_iter: int | None = None,
                   reuse: int | None = None, predictor: int | None = None,
                   jacobian: str | None = None):
    """The scheme called ``name``; ``tol`` (m), ``max_iter``, ``reuse`` (IQN-ILS: past
    steps whose residual differences are kept), ``predictor`` (order of the first
    guess's extrapolation) and ``jacobian`` (IQN-ILS: ``"wheel"`` or ``"none"``, see
    ``FixedPoint``) set the implicit ones."""
    try:
        alg = ALGORITHMS[name]()
    except KeyError:
        raise TtbiError(f"unknown coupling algorithm {name!r}; choose from {sorted(ALGORITHMS)}") from None
    if isinstance(alg, FixedPoint):
        alg.tol = alg.tol if tol is None else tol
        alg.max_iter = alg.max_iter if max_iter is None else max_iter
        alg.reuse = alg.reuse if reuse is None else reuse
        alg.predictor = alg.predictor if predictor is None else predictor
        alg.jacobian = alg.jacobian if jacobian is None else jacobian
    return alg
