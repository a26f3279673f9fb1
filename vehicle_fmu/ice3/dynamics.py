"""Time integration of the 3D ICE-3 train on Hertz/creep contact (package doc, "Integration").

:class:`Ice3Train3D`: static solve and contact Jacobians at construction, ``initialize`` (static
equilibrium on the given rail), ``prepare`` (the linear part inverted per step size) and
``step`` (Newmark with fixed-point iterations on the contact remainder), outputs and energy.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from vehicle_fmu.base import VehicleModel
from vehicle_fmu.contact import ContactParams, EquivalentGeometry, contact_forces
from vehicle_fmu.ice3.assembly import car_matrices, yaw_dampers
from vehicle_fmu.ice3.fast import fast_step
from vehicle_fmu.ice3.params import NDOF, WS0, CarParams
from vehicle_fmu.ice3.stability import LinearStability
from vehicle_fmu.trains import ice3

# column blocks of the step's work row (Ice3Train3D.prepare)
_QP, _VP, _FH = slice(0, NDOF), slice(NDOF, 2 * NDOF), slice(2 * NDOF, 2 * NDOF + 4)
_W = 2 * NDOF + 4  # start of [q_w | v_w | r]
_RL = slice(_W + 32, _W + 64)
_XLEN = _W + 64


def _bmv(A, x):
    """Batched matvec: A (n, i, j) @ x (n, j) -> (n, i)."""
    return np.matmul(A, x[..., None])[..., 0]


class Ice3Train3D(LinearStability, VehicleModel):
    """The n-car ICE-3 of the paper as 3D multibody cars on Hertz/creep contact (package doc).

    Parameters
    ----------
    n_cars : int (>= 1); power cars (tractors) at both ends, trailers between
    speed : m/s; x_front : m
    tractor, trailer : :class:`CarParams` (default ``CarParams.of``: Table 4 + yaw dampers;
        ``CarParams.table4`` for the paper's Table 4 alone)
    geometry : contact geometry (default :class:`~vehicle_fmu.contact.EquivalentGeometry`; a
        :class:`~vehicle_fmu.wheelrail_geometry.ProfileGeometry` built with ``centred_radius=True``
        for the profile-based contact, see :func:`profile_geometry`)
    tol : fixed-point tolerance on the change of the contact remainder (N; default 1 N = 1.4e-5
        of the static wheel load: measured wheel-force difference to a 1e-6 N solution 0.12 N
        under 1 mm irregularities, one contact evaluation per step instead of two);
    max_iter : iterations per step
    creep_model : saturation law of the contact, one of
        :data:`vehicle_fmu.contact.CREEP_MODELS` ("polach" needs a profile geometry)

    Attributes besides :class:`VehicleModel`: ``q, v, a`` (n_cars, 31) state; ``M, K, C, fg``
    (n_cars, 31, 31)/(n_cars, 31) suspension matrices; ``Jq, Jv`` (n_cars, 16, 16) contact
    Jacobians at the static state; ``q_static`` (n_cars, 31); ``N`` (n_wheels,) normal forces;
    ``QP, dPP`` (n_wheels,), ``H`` (n_axles,), ``car_ay_front`` … (n_cars,); ``Fd`` (n_cars, 4)
    yaw-damper forces (N) and ``Bd`` (n_cars, 4, 31) their elongation rows; ``iterations`` of the
    last step; ``contact_lost`` (n_wheels,) bool; ``contact_loss_count``; ``unconverged_steps``;
    ``kernel``: the path ``step`` takes, "numba" (the compiled kernels of
    :mod:`vehicle_fmu.ice3.kernels`, the same numbers to round-off) or "numpy (<why>)".
    """

    _state_names = ("q", "v", "a", "N", "QP", "dPP", "H", "car_ay_front", "car_ay_rear",
                    "car_az_front", "car_az_rear", "contact_lost", "_loss_count", "_unconverged",
                    "_R", "Fd", "_e_yd", "_R_prev")

    def __init__(self, n_cars: int = 8, speed: float = 200 / 3.6, x_front: float = 0.0, *,
                 tractor: CarParams | None = None, trailer: CarParams | None = None,
                 geometry=None, tol: float = 1.0, max_iter: int = 30,
                 creep_model: str = "shen_hedrick_elkins"):
        train = ice3(n_cars)
        self.car_types = train.car_types
        self.params = {"tractor": tractor or CarParams.of("tractor"),
                       "trailer": trailer or CarParams.of("trailer")}
        pars = [self.params[t] for t in self.car_types]
        loads = np.array([4 * 2 * p.wheel_load / 4 for p in pars])  # axle load per car
        super().__init__(train.axle_offsets, np.repeat(loads, 4), train.car_of_axle,
                         train.n_cars, speed, x_front)
        self.geometry = geometry or EquivalentGeometry()
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self._init_contact(pars, creep_model)
        self._init_suspension(pars)
        self._init_state()
        self._init_linearisation()
        self.initialize(0.0, self._zero_inputs())

    def _init_contact(self, pars, creep_model: str) -> None:
        """Contact constants of the wheels: ``side`` (n_wheels,) ±1, static loads ``P0``
        (n_wheels,) N, ``contact`` {car type: ContactParams}, the shared ``_cp`` and the reference
        loads ``N_ref`` (n_wheels,) N. ``pars``: the CarParams of each car (n_cars,)."""
        self.side = np.tile([1.0, -1.0], self.n_axles)
        self.P0 = np.repeat([p.wheel_load for p in pars], 8)
        self._neg_invP0 = -1.0 / self.P0
        self.contact = {t: replace(ContactParams.ice3(self.params[t].wheel_load, r0=self.params[t].r0,
                                                      b0=self.params[t].b0), creep_model=creep_model)
                        for t in self.params}
        self._profile = hasattr(self.geometry, "evaluate_contact")
        if self._profile:
            # profile-based contact: rolling radius, contact half distance and Hertz constant of the
            # centred wheelset come from the profiles (package doc, "Profile-based contact"); the
            # Kalker f_ij of ContactParams are unused (per-wheel coefficients from the tables)
            g = self.geometry
            self.contact = {t: replace(c, r0=g.r0, b0=g.b0, G=g.G_centre) for t, c in self.contact.items()}
        # one ContactParams for all wheels (the trailer's, reference load N0): the tractor's
        # ellipse differs by its load only, which the N^(2/3)… scaling of contact_forces covers.
        self._cp = self.contact["trailer"]
        self.N_ref = np.full(self.n_wheels, self._cp.N0)

    def _init_suspension(self, pars) -> None:
        """Suspension matrices ``M, K, C`` (n_cars, 31, 31) and gravity ``fg`` (n_cars, 31);
        yaw-damper rows ``Bd`` (n_cars, 4, 31) and constants ``_c_yd`` (N·s/m), ``_k_yd`` (N/m)
        (n_cars,); the body-acceleration map ``_P_car`` (5, 6) (``Lc`` in m)."""
        nc = self.n_cars
        mats = {t: car_matrices(self.params[t]) for t in self.params}
        self.M = np.stack([mats[t][0] for t in self.car_types])
        self.K = np.stack([mats[t][1] for t in self.car_types])
        self.C = np.stack([mats[t][2] for t in self.car_types])
        self.fg = np.stack([mats[t][3] for t in self.car_types])
        # yaw dampers (Maxwell elements): rows Bd (n_cars, 4, 31), zero rows for cars without
        self.Bd = np.zeros((nc, 4, NDOF))
        self._c_yd = np.array([p.c_yd for p in pars])
        self._k_yd = np.array([p.k_yd if p.c_yd > 0 else 0.0 for p in pars])
        if np.any((self._c_yd > 0) & ~(self._k_yd > 0)):
            raise ValueError("yaw dampers (c_yd > 0) need a series stiffness k_yd > 0")
        for i, p in enumerate(pars):
            if p.c_yd > 0:
                self.Bd[i] = yaw_dampers(p)
        self.Lc = np.array([p.Lc for p in pars])
        if np.ptp(self.Lc) != 0:
            raise ValueError("tractor and trailer must share Lc (one car-acceleration map)")
        Lc = float(self.Lc[0])
        # columns: ay, az, az_front, az_rear, ay_front, ay_rear from (y, z, θ, φ, ψ)
        self._P_car = np.array([[1, 0, 0, 0, 1, 1], [0, 1, 1, 1, 0, 0], [0, 0, 0, 0, 0, 0],
                                [0, 0, -Lc, Lc, 0, 0], [0, 0, 0, 0, Lc, -Lc]], dtype=float)

    def _init_state(self) -> None:
        """Zero state ``q, v, a`` (n_cars, 31) (m, rad; per s; per s²), contact remainders
        (n_cars, 16) N, yaw-damper forces (N) and elongations (m) (n_cars, 4), the outputs:
        the float arrays in one buffer (:meth:`_state_layout`, ``VehicleModel._allocate_state``),
        the contact flags and the two counters apart."""
        for name in self._state_names:
            setattr(self, name, None)
        self._counts = np.zeros(2, dtype=np.int64)
        self._loss_count, self._unconverged = self._counts[0:1], self._counts[1:2]
        self.contact_lost = np.zeros(self.n_wheels, dtype=bool)
        self._allocate_state(self._state_layout(), unbuffered=("contact_lost", "_counts"))
        # car-body accelerations (centre y, z; front/rear over the bogies) are columns of one
        # array, filled by one small matmul per step: a[:, :5] @ self._P_car
        self.car_ay, self.car_az = self._car_acc[:, 0], self._car_acc[:, 1]
        self.car_az_front, self.car_az_rear = self._car_acc[:, 2], self._car_acc[:, 3]
        self.car_ay_front, self.car_ay_rear = self._car_acc[:, 4], self._car_acc[:, 5]
        self.iterations = 0
        self._fast = None  # the compiled step (prepare); ``kernel`` names the path in use
        self.kernel = "numpy (not prepared)"

    def _state_layout(self):
        """(name, shape) of the float state arrays in ``_state_buf``: the dynamic state, the
        remainders R (this and the last step's; profile contact extrapolates from both), the
        yaw dampers' forces Fd (N, tension positive) and elongations Bd q (m), the outputs."""
        nc, nw = self.n_cars, self.n_wheels
        return (("q", (nc, NDOF)), ("v", (nc, NDOF)), ("a", (nc, NDOF)), ("_R", (nc, 16)),
                ("_R_prev", (nc, 16)), ("Fd", (nc, 4)), ("_e_yd", (nc, 4)), ("N", (nw,)),
                ("QP", (nw,)), ("dPP", (nw,)), ("H", (self.n_axles,)), ("_car_acc", (nc, 6)),
                ("Fy", (nw,)), ("Fz", (nw,)), ("Q", (nw,)), ("Yf", (nw,)))

    def _init_linearisation(self) -> None:
        """Static state ``q_static`` (n_cars, 31) on the flat rigid rail, then the contact
        Jacobians there: ``Jq`` (N/m), ``Jv`` (N·s/m) (n_cars, 16, 16), ``Jr`` (n_cars, 16, 32)."""
        nc = self.n_cars
        zero_rail = np.zeros((4, self.n_wheels))
        self.Jq = np.zeros((nc, 16, 16))
        self.Jv = np.zeros((nc, 16, 16))
        self.q_static = self._static_solve(zero_rail, np.zeros((nc, NDOF)))
        self.Jq, self.Jv = self._contact_jacobians(self.q_static, np.zeros((nc, NDOF)), zero_rail)
        self.Jr = self._rail_jacobian(self.q_static, np.zeros((nc, NDOF)), zero_rail)

    # --- contact ---------------------------------------------------------------------------
    @property
    def contact_loss_count(self) -> int:
        return int(self._loss_count[0])

    @property
    def unconverged_steps(self) -> int:
        """Steps whose contact iterations stopped at ``max_iter`` above ``tol``."""
        return int(self._unconverged[0])

    def _ws(self, x):
        """(n_cars, 31) -> wheelset (4 dofs, n_axles) view-copy."""
        return x[:, WS0:].reshape(self.n_axles, 4).T

    def _qv(self, qvw):
        """Wheelset block (n_cars, 32) = [q_w | v_w] -> (8, n_axles) for contact_forces."""
        return qvw.reshape(self.n_cars, 2, 4, 4).transpose(1, 3, 0, 2).reshape(8, self.n_axles)

    def _contact(self, q, v, rail):
        return contact_forces(np.concatenate((self._ws(q), self._ws(v))), rail, self.speed,
                              self.geometry, self._cp, self.N_ref, self.side)

    def _gen(self, res):
        """Generalized wheelset forces (4, n_axles) -> (n_cars, 16)."""
        return res.gen.T.reshape(self.n_cars, 16)

    def _contact_jacobians(self, q, v, rail):
        """Central-difference Jacobians of the wheelset contact forces, (n_cars, 16, 16) each."""
        nc = self.n_cars
        Jq = np.zeros((nc, 16, 16))
        Jv = np.zeros((nc, 16, 16))
        steps_q = (1e-7, 1e-7, 1e-7, 1e-7)
        steps_v = (1e-5, 1e-5, 1e-5, 1e-5)
        for J, base_is_q, steps in ((Jq, True, steps_q), (Jv, False, steps_v)):
            for d in range(4):
                cols = WS0 + 4 * np.arange(4) + d  # this dof of every wheelset (axles independent)
                fp, fm = [], []
                for sgn, store in ((1.0, fp), (-1.0, fm)):
                    qq, vv = q.copy(), v.copy()
                    (qq if base_is_q else vv)[:, cols] += sgn * steps[d]
                    store.append(self._gen(self._contact(qq, vv, rail)))
                dF = (fp[0] - fm[0]) / (2 * steps[d])  # (nc, 16): derivative wrt dof d of own ws
                for w in range(4):
                    rows = slice(4 * w, 4 * w + 4)
                    J[:, rows, 4 * w + d] = dF[:, rows]
        return Jq, Jv

    def _rail_jacobian(self, q, v, rail):
        """Central-difference Jacobian of the wheelset forces wrt the rail inputs.

        Shape (n_cars, 16, 32): column 8w + 2r + s of car c is rail row r (y, z, vy, vz) under
        wheel s (0 left, 1 right) of wheelset w. Block diagonal over wheelsets.
        """
        nc = self.n_cars
        Jr = np.zeros((nc, 16, 32))
        steps = (1e-7, 1e-7, 1e-5, 1e-5)
        for r in range(4):
            for sd in range(2):
                d = []
                for sgn in (1.0, -1.0):
                    rr = rail.copy()
                    rr[r, sd::2] += sgn * steps[r]
                    d.append(self._gen(self._contact(q, v, rr)))
                dF = (d[0] - d[1]) / (2 * steps[r])
                for w in range(4):
                    Jr[:, 4 * w: 4 * w + 4, 8 * w + 2 * r + sd] = dF[:, 4 * w: 4 * w + 4]
        return Jr

    def _rail_per_car(self, rail):
        """(4, n_wheels) -> (n_cars, 32) in the column order of :meth:`_rail_jacobian`."""
        return rail.reshape(4, self.n_cars, 4, 2).transpose(1, 2, 0, 3).reshape(self.n_cars, 32)

    def _static_solve(self, rail, q0, v=None):
        """Static equilibrium K q = f_g + F_c(q, v, rail): Newton with FD contact Jacobians.

        The rail is applied in increments of at most 20 µm of vertical (and lateral) change per
        wheel from the previous solution, so that Newton on the stiff Hertz law (static
        compression ≈ 77 µm) stays in its basin.
        """
        q = q0.copy()
        v = np.zeros_like(q) if v is None else v
        rail = np.asarray(rail, dtype=float)
        prev = getattr(self, "_static_rail", None)
        if prev is None or prev.shape != rail.shape:
            prev = np.zeros_like(rail)
        span = float(np.max(np.abs(rail[:2] - prev[:2]), initial=0.0))
        n_inc = max(1, int(math.ceil(span / 20e-6)))
        q_last = None
        for inc in range(1, n_inc + 1):
            r_inc = prev + (rail - prev) * (inc / n_inc)
            # Newton starts from the linear extrapolation of the last two increments' solutions
            # (the equilibrium is smooth in the rail within an increment), which mostly meets
            # the tolerance as it is: 241 instead of 1 440 Newton iterations for the static
            # start of a paper crossing on its random track, 0.38 instead of 2.1 CPU s (issue
            # 23). The last increment takes at least one iteration, so that the solution is
            # converged beyond the tolerance as before; from the last solution if that fails.
            start = q if q_last is None else 2.0 * q - q_last
            polish = q_last is not None and inc == n_inc
            try:
                q_new = self._newton_static(r_inc, start, v, polish)
            except RuntimeError:
                if q_last is None:
                    raise
                q_new = self._newton_static(r_inc, q, v)
            q_last, q = q, q_new
        self._static_rail = rail.copy()
        self._static_q = q.copy()
        return q

    def _static_residual(self, q, v, rail):
        """Out-of-balance forces (n_cars, 31) of the static problem, and the contact result."""
        res = self._contact(q, v, rail)
        F = self.fg.copy()
        F[:, WS0:] += self._gen(res)
        return F - _bmv(self.K, q) - _bmv(self.C, v), res

    def _newton_static(self, rail, q, v, polish: bool = False):
        """Newton on the static residual from q until max |r| < 1e-7 P0; ``polish``: at
        least one iteration even if q already meets that."""
        q = q.copy()
        for it in range(200 if self._profile else 60):
            r, res = self._static_residual(q, v, rail)
            if np.max(np.abs(r)) < 1e-7 * self.P0.max() and not (polish and it == 0):
                return q
            if np.all(res.N == 0):  # unloaded start: use the Hertz stiffness at P0
                Jq = np.zeros((self.n_cars, 16, 16))
                kh = 1.5 * self.P0.max() ** (1 / 3) / self._cp.G
                for w in range(4):
                    Jq[:, 4 * w + 1, 4 * w + 1] = -2 * kh
                    Jq[:, 4 * w + 2, 4 * w + 2] = -2 * kh * self._cp.b0 ** 2
            else:
                Jq, _ = self._contact_jacobians(q, v, rail)
            T = self.K.copy()
            T[:, WS0:, WS0:] -= Jq
            try:
                dq = np.linalg.solve(T, r[..., None])[..., 0]
            except np.linalg.LinAlgError:
                # a neutral direction (e.g. a profile pair whose centred contact gives no
                # lateral gravitational stiffness): the least-norm step keeps the equilibrium
                # where it is along it instead of stopping
                dq = np.stack([np.linalg.lstsq(T[c], r[c], rcond=1e-13)[0] for c in range(len(T))])
            if self._profile and not np.all(res.N == 0):
                # profile tables: the contact angle and Δr change steeply over tenths of a mm
                # (contact-point jumps), where full Newton steps overshoot and cycle (seen):
                # backtracking on the residual norm (halving, at most 20 times)
                r0 = np.linalg.norm(r)
                for _ in range(20):
                    if np.linalg.norm(self._static_residual(q + dq, v, rail)[0]) < r0:
                        break
                    dq *= 0.5
            q += dq
        raise RuntimeError(f"static solve did not converge: residual {np.max(np.abs(r)):.3e} N")

    # --- interface -------------------------------------------------------------------------
    def initialize(self, t0, inputs):
        """Static equilibrium on the given rail, moving with it (no start-up transient).

        Positions: the nonlinear static solve on ``rail + irr``. Velocities: the rate of the
        quasi-static solution, (q_s(rail + dt·rail_v) - q_s(rail))/dt with dt = 1e-4 s (a
        wheelset at rest on a moving rail would excite the lightly damped ~130 Hz wheel–rail
        mode). Accelerations from the equations of motion.
        """
        u = self._check_inputs(inputs)
        rail = self._rail(u)
        self.t = float(t0)
        q0 = self._static_solve(rail, self._static_q)
        if np.any(rail[2:] != 0):
            dt = 1e-4
            moved = rail.copy()
            moved[:2] += dt * rail[2:]
            q1 = self._static_solve(moved, q0)
            self.v[:] = (q1 - q0) / dt
            self._static_solve(rail, q0)  # restore the cached static state (rail, q0)
        else:
            self.v[:] = 0.0
        self.q[:] = q0
        # yaw dampers: the steady force of a slow (quasi-static) motion, c_yd times the rate
        self.Fd[:] = self._c_yd[:, None] * _bmv(self.Bd, self.v)
        self._e_yd[:] = _bmv(self.Bd, self.q)
        res = self._contact(self.q, self.v, rail)
        gen = self._gen(res)
        self._R[:] = (gen - _bmv(self.Jq, self.q[:, WS0:]) - _bmv(self.Jv, self.v[:, WS0:])
                      - _bmv(self.Jr, self._rail_per_car(rail)))
        self._R_prev[:] = self._R
        F = self.fg.copy()
        F[:, WS0:] += gen
        minv = 1.0 / np.diagonal(self.M, axis1=1, axis2=2)
        F -= np.matmul(self.Fd[:, None, :], self.Bd)[:, 0]
        self.a[:] = minv * (F - _bmv(self.K, self.q) - _bmv(self.C, self.v))
        self._loss_count[0] = 0
        self._unconverged[0] = 0
        self._outputs(res)

    @staticmethod
    def _rail(u):
        """Effective rail (4, n_wheels): y, z, vy, vz = rail + irregularity."""
        return u[:4] + u[4:]  # rows rail_y, rail_z, rail_vy, rail_vz + irr_y, irr_z, irr_vy, irr_vz

    def prepare(self, h):
        super().prepare(h)
        h = self._h
        Kt = self.K.copy()
        Ct = self.C.copy()
        Kt[:, WS0:, WS0:] -= self.Jq
        Ct[:, WS0:, WS0:] -= self.Jv
        # yaw dampers, trapezoidal rule on the Maxwell law dF/dt = k (de/dt - F/c), e = Bd q:
        # F1 = r F0 + k_e (e1 - e0), k_e = 1/(1/k + h/(2c)), r = (1 - α)/(1 + α), α = h k/(2c);
        # F1 = F_h + k_e Bd q1 with the history F_h = r F0 - k_e Bd q0 (a known input per step)
        on = self._c_yd > 0
        alpha = np.where(on, 0.5 * h * self._k_yd / np.where(on, self._c_yd, 1.0), 0.0)
        self._yd_r = np.where(on, (1 - alpha) / (1 + alpha), 0.0)[:, None]
        self._yd_ke = np.where(on, self._k_yd / (1 + alpha), 0.0)[:, None]
        BdT = self.Bd.transpose(0, 2, 1)
        Kt += self._yd_ke[:, :, None] * (BdT @ self.Bd)
        S = self.M + 0.5 * h * Ct + 0.25 * h * h * Kt
        Si = np.linalg.inv(S)
        self._Kt, self._Ct = Kt, Ct
        self._Si = Si
        nc, bq, gv = self.n_cars, 0.25 * h * h, 0.5 * h
        # One work row per car, X = [q_p | v_p | F_h | q_w | v_w | r] (31, 31, 4, 16, 16, 32):
        # predictor, yaw-damper history, the wheelset state of the current iterate, the rail.
        self._X = np.zeros((nc, _XLEN))
        # a0 = S⁻¹(f_g - Kt q_p - Ct v_p - Bdᵀ F_h + Jr r) and the wheelset state it implies,
        # q_w0 = q_pw + βh² a0_w, v_w0 = v_pw + γh a0_w: ONE batched matvec E X + e0 (63 rows)
        A0 = np.zeros((nc, NDOF, _XLEN))
        A0[:, :, _QP] = -(Si @ Kt)
        A0[:, :, _VP] = -(Si @ Ct)
        A0[:, :, _FH] = -(Si @ BdT)
        A0[:, :, _RL] = Si[:, :, WS0:] @ self.Jr
        sel = np.zeros((16, _XLEN))
        sel[np.arange(16), WS0 + np.arange(16)] = 1.0  # picks q_pw; shifted by NDOF: v_pw
        E = np.concatenate((A0, sel + bq * A0[:, WS0:], np.roll(sel, NDOF, axis=1)
                            + gv * A0[:, WS0:]), axis=1)
        Si_fg = _bmv(Si, self.fg)
        self._E = E
        self._e0 = np.concatenate((Si_fg, bq * Si_fg[:, WS0:], gv * Si_fg[:, WS0:]), axis=1)
        self._Si_w = np.ascontiguousarray(Si[:, :, WS0:])  # (nc, 31, 16): a = a0 + Si_w R
        # wheelset state of a = a0 + Si_w R: [q_w | v_w] = base + G R
        self._G = np.concatenate((bq * Si[:, WS0:, WS0:], gv * Si[:, WS0:, WS0:]), axis=1)
        # remainder R = gen - Jq q_w - Jv v_w - Jr r: one batched matvec on X[:, _W:]
        self._J = np.concatenate((self.Jq, self.Jv, self.Jr), axis=2)  # (nc, 16, 64)
        self._dR = np.empty((nc, 16))
        # the same step compiled (numba, vehicle_fmu.ice3.fast), if available and verified
        # on a trial step to give these numbers (fast.TRIAL_RTOL); else None (self.kernel says why)
        fast_step(self)

    def step(self, t, h, inputs):
        """Advance from t to t + h; ``inputs`` are the values at t + h (implicit).

        Newmark predictor, a0 = S⁻¹(linear forces), then fixed-point iterations on the contact
        remainder R (package docstring): a = a0 + S⁻¹[:, w] R, R from the contact forces at the
        wheelset state of a, until R changes by less than ``tol``.
        """
        if h != self._h:
            self.prepare(h)
        h = self._h
        u = self._check_inputs(inputs)
        rail = u[:4] + u[4:]  # rows rail_y, rail_z, rail_vy, rail_vz + irregularities
        # Profile contact: the remainder changes more (steep Δr and contact angle near contact-point
        # jumps, far from the static Jacobian), and plain iterations took 5.1 per step on
        # S1002/UIC60 under 1 mm irregularities (tests/bench_vehicle3d.py); Anderson(1)
        # (secant) mixing of the last two iterates, one coefficient per car, accelerates them.
        # The equivalent geometry keeps the plain iteration (1.03 per step).
        if self._fast is not None:
            it, dR, n_lost = self._fast.step(h, rail)  # the same operations, compiled
        else:
            a0, bw = self._predict(h, rail)
            iterate = self._iterate_anderson if self._profile else self._iterate_plain
            R, res, it, dR = iterate(bw, rail)
            self._correct(h, a0, R)
            self._outputs(res)
            n_lost = int(np.count_nonzero(res.lost))
        self.iterations = it
        if dR >= self.tol:
            self._unconverged[0] += 1
        self.t = float(t) + h
        self._loss_count[0] += n_lost

    def _predict(self, h: float, rail):
        """Newmark predictor of the step h (s) on ``rail`` (4, n_wheels) (m, m/s): fills the work
        row ``_X`` (n_cars, _XLEN) with q_p, v_p, the yaw-damper history F_h (N) and the rail;
        returns a0 (n_cars, 31), the accelerations without the contact remainder, and the wheelset
        state [q_w | v_w] (n_cars, 32) it implies (``prepare``)."""
        q, v, a, X = self.q, self.v, self.a, self._X
        bq, gv = 0.25 * h * h, 0.5 * h
        qp, vp, Fh = X[:, _QP], X[:, _VP], X[:, _FH]
        np.multiply(a, bq, out=qp)
        qp += h * v
        qp += q
        np.multiply(a, gv, out=vp)
        vp += v
        np.multiply(self.Fd, self._yd_r, out=Fh)  # F_h = r F0 - k_e e0 (prepare)
        Fh -= self._yd_ke * self._e_yd
        X[:, _RL] = self._rail_per_car(rail)
        base = _bmv(self._E, X)
        base += self._e0
        return base[:, :NDOF], base[:, NDOF:]

    def _remainder(self, bw, R, rail):
        """Contact remainder g(R) (n_cars, 16) (N) at the wheelset state bw + G R (``bw``
        (n_cars, 32) from :meth:`_predict`; the state written into ``_X``), and the contact
        result there (``contact_forces``, per wheel (n_wheels,))."""
        X = self._X
        np.add(bw, _bmv(self._G, R), out=X[:, _W:_RL.start])
        res = contact_forces(self._qv(X[:, _W:_RL.start]), rail, self.speed, self.geometry,
                             self._cp, self.N_ref, self.side)
        Rn = res.gen.T.reshape(self.n_cars, 16)
        Rn -= _bmv(self._J, X[:, _W:])
        return Rn, res

    def _iterate_plain(self, bw, rail):
        """Plain fixed-point iterations R <- g(R) from the last step's remainder (n_cars, 16) N
        (nearly constant: the nonlinear part only). Returns (R, contact result, iterations,
        last change of R (N))."""
        R, dR_buf = self._R, self._dR
        for it in range(1, self.max_iter + 1):
            Rn, res = self._remainder(bw, R, rail)
            np.subtract(Rn, R, out=dR_buf)
            dR = np.abs(dR_buf, out=dR_buf).max()
            R = Rn
            if dR < self.tol:
                break
        return R, res, it, dR

    def _iterate_anderson(self, bw, rail, remainder=None):
        """Fixed-point iterations with Anderson(1) mixing per car (profile contact), from R
        (n_cars, 16) N extrapolated linearly from the last two steps. Returns as
        :meth:`_iterate_plain`. ``remainder``: g(R) as :meth:`_remainder` (default), a new
        array each call (the compiled one of ``vehicle_fmu.ice3.fast``)."""
        remainder = remainder or self._remainder
        R = 2.0 * self._R - self._R_prev
        f_prev = g_prev = None
        for it in range(1, self.max_iter + 1):
            Rn, res = remainder(bw, R, rail)
            f = Rn - R  # f = g(R) - R
            dR = np.abs(f).max()
            if dR < self.tol:
                R = Rn
                break
            R = Rn
            if it > 1:
                df = f - f_prev
                den = np.einsum("ci,ci->c", df, df)
                gam = np.einsum("ci,ci->c", f, df) / np.where(den > 0, den, 1.0)
                R = Rn - gam[:, None] * (Rn - g_prev)
            f_prev, g_prev = f, Rn
        return R, res, it, dR

    def _correct(self, h: float, a0, R) -> None:
        """Newmark corrector of the step h (s): a = a0 + S⁻¹[:, w] R (n_cars, 31), q, v from the
        predictor in ``_X``, the yaw-damper elongations (m) and forces (N) (n_cars, 4); the
        remainder R (n_cars, 16) N kept for the next step."""
        X = self._X
        bq, gv = 0.25 * h * h, 0.5 * h
        a_new = _bmv(self._Si_w, R)
        a_new += a0
        self.a[:] = a_new
        np.multiply(a_new, bq, out=self.q)
        self.q += X[:, _QP]
        np.multiply(a_new, gv, out=self.v)
        self.v += X[:, _VP]
        self._e_yd[:] = _bmv(self.Bd, self.q)
        np.multiply(self._yd_ke, self._e_yd, out=self.Fd)
        self.Fd += X[:, _FH]
        self._R_prev[:] = self._R
        self._R[:] = R

    def _outputs(self, res):
        np.copyto(self.N, res.N)
        np.copyto(self.Fy, res.Fy)
        np.copyto(self.Fz, res.Fz)
        np.negative(self.Fz, out=self.Q)
        np.abs(self.Fy, out=self.Yf)
        np.copyto(self.contact_lost, res.lost)
        # lost contact: N = 0 makes every force of the wheel 0, so Yf/max(Q, tiny) = 0
        np.divide(self.Yf, np.maximum(self.Q, 1e-300), out=self.QP)
        np.multiply(self.Q, self._neg_invP0, out=self.dPP)
        self.dPP += 1.0
        np.add(self.Fy[0::2], self.Fy[1::2], out=self.H)
        np.matmul(self.a[:, :5], self._P_car, out=self._car_acc)

    # --- analysis helpers ------------------------------------------------------------------
    def energy(self) -> float:
        """Kinetic + suspension strain + gravity potential (J), relative to the unloaded reference."""
        q, v = self.q, self.v
        T = 0.5 * np.einsum("ci,cij,cj->", v, self.M, v)
        U = 0.5 * np.einsum("ci,cij,cj->", q, self.K, q)
        k = np.where(self._k_yd > 0, self._k_yd, np.inf)[:, None]
        U_yd = 0.5 * np.sum(self.Fd ** 2 / k)  # yaw dampers' series springs
        return float(T + U + U_yd - np.sum(self.fg * q))

    def dissipation_rate(self, v, Fd=None) -> float:
        """Suspension dissipation (W): vᵀCv for velocities v (n_cars, 31), plus Σ Fd²/c_yd of
        the yaw dampers for their forces ``Fd`` (n_cars, 4) if given (at the mid-step, for the
        trapezoidal rule's exact discrete balance)."""
        D = float(np.einsum("ci,cij,cj->", v, self.C, v))
        if Fd is not None:
            c = np.where(self._c_yd > 0, self._c_yd, np.inf)[:, None]
            D += float(np.sum(np.asarray(Fd) ** 2 / c))
        return D

    def contact_generalized(self, rail=None):
        """Contact generalized forces on all DOFs (n_cars, 31) at the current state."""
        rail = np.zeros((4, self.n_wheels)) if rail is None else rail
        F = np.zeros((self.n_cars, NDOF))
        F[:, WS0:] = self._gen(self._contact(self.q, self.v, rail))
        return F


__all__ = ["Ice3Train3D"]
