"""Coupling algorithms: explicit (Gauss–Seidel, Jacobi, with or without extrapolation) and
implicit (fixed point, Aitken, IQN-ILS with FMU-state rollback).

Roles (STYLE.md habit 1): an algorithm only steps the slaves and transfers values through
the :class:`~master.cosim.exchange.Exchange`; it never records or writes. Its ``step(ex, n)``
advances the coupled system from t_n to t_{n+1}.
"""
from __future__ import annotations

import logging

import numpy as np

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
    linearised Hertz stiffness changes slowly with the wheel load.
    """

    STEP = 1e-6          # m: forward-difference step of rail_y, rail_z (2/h that of the velocities)

    def __init__(self, refresh: int = 20):
        self.refresh = refresh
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
        t, h, nw = ex.time(n), ex.h, r0.shape[1]

        def forces(r):
            ex.vehicle.set_state(state)
            ex.rail = r
            ex.to_vehicle(n + 1)
            ex.vehicle.do_step(t, h)
            self.evaluations += 1
            return ex.vehicle.get_outputs()[0][1:3].copy()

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

    def inverse(self, flex: np.ndarray):
        """x ↦ D x (x (4, nw)) from the bridge's flexibility (16, nw), or None without K."""
        if self.K is None or flex is None or flex.shape[1] != self.K.shape[0]:
            return None
        nw = flex.shape[1]
        na = nw // 2
        own = flex[:8].T.reshape(nw, 4, 2)            # d r_i / d F_i
        par = flex[8:].T.reshape(nw, 4, 2)            # d r_i / d F_partner
        C = np.empty((na, 8, 4))                      # rows (r_l, r_r), columns (F_l, F_r)
        C[:, :4, :2], C[:, :4, 2:] = own[0::2], par[0::2]
        C[:, 4:, :2], C[:, 4:, 2:] = par[1::2], own[1::2]
        K = np.empty((na, 4, 8))                      # rows (F_l, F_r), columns (r_l, r_r)
        K[:, :2, :4], K[:, :2, 4:] = self.K[0::2, :, :4], self.K[0::2, :, 4:]
        K[:, 2:, :4], K[:, 2:, 4:] = self.K[1::2, :, 4:], self.K[1::2, :, :4]
        D = np.linalg.inv(np.eye(8) - C @ K)

        def apply(x):
            y = np.einsum("aij,aj->ai", D, x.T.reshape(na, 8))
            return y.reshape(nw, 4).T
        return apply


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
        self.newton = WheelsetNewton()   # jacobian = "flexibility"
        self._flex = None                # the bridge's flexibility for this step, or None
        self._fallback_noted = False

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

    def step(self, ex: Exchange, n: int) -> None:
        sv, sb = ex.vehicle.get_state(), ex.bridge.get_state()
        if n == 0:
            self._hist = []
            self._sxy = self._sxx = self._dcache = None
            self.newton.reset()
        self._hist = [ex.rail.copy()] + self._hist[: self.predictor]
        guess = self._predict()
        if self.jacobian == "flexibility" and self.accelerator == "iqn-ils":
            self._prepare_flexibility(ex, n, sv, guess)
        V, W = [], []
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
                if Vs:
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
            r_prev, rt_prev = res, rt
        else:
            raise CouplingError(ex.time(n + 1), None, "rail displacement",
                                f"implicit coupling ({self.accelerator}) did not converge in "
                                f"{self.max_iter} sweeps (residual {size:.3g} m)")
        self.iterations += it
        self.max_sweeps = max(self.max_sweeps, it)
        if self.jacobian != "none" and V and (self.jacobian == "wheel" or self._flex is None):
            self._learn(V, W, res.shape)
        if self.reuse and V:
            self._past = [(V, W)] + self._past[: self.reuse - 1]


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
