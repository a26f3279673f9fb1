"""The 3D ICE-3 step through the numba kernels of :mod:`vehicle_fmu.ice3.kernels` (issue 23).

:class:`FastStep` holds the kernels' constants and work arrays for one
:class:`~vehicle_fmu.ice3.dynamics.Ice3Train3D` and runs its step: with the equivalent
geometry the whole step is one compiled call (predictor, plain iterations, corrector,
outputs); with a profile geometry the Anderson iteration stays the model's Python loop
(``_iterate_anderson``) around the compiled remainder. :func:`fast_step` builds one, checks
on a trial step that it reproduces the numpy step (to :data:`TRIAL_RTOL`), and returns None
(with the reason in ``model.kernel``) when numba is off or missing, the model is outside the
kernels' scope (Polach, two-point contact, another geometry) or the trial step differs.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from vehicle_fmu.contact import EquivalentGeometry, contact_constants
from vehicle_fmu.jit import enabled, load_kernels
from vehicle_fmu.wheelrail_geometry import ProfileGeometry

log = logging.getLogger(__name__)

KERNELS = str(Path(__file__).with_name("kernels.py"))
# read now, while this module's folder exists (an FMU's extraction folder is removed with its
# instance, while the imported package serves the FMU's later instances: vehicle_fmu.jit)
KERNEL_SOURCE = Path(KERNELS).read_bytes()
_CREEP = {"shen_hedrick_elkins": 0, "kalker_linear": 1}   # kernels.CREEP_SHE, CREEP_LINEAR
# The trial step's allowed difference, relative to each state array's largest entry. The
# kernels repeat the numpy code's operations in its order, so +, *, /, sqrt agree bit for bit;
# numba calls the C library's cbrt, sin, cos, hypot where numpy, on a CPU with AVX-512, runs
# its own SIMD versions of them (SVML), which differ by a few ulp. One step then differs by a
# few 1e-16 of the state's scale (0 on CPUs without AVX-512, where numpy also calls the C
# library); a kernel that computes something else differs by far more than 1e-12.
TRIAL_RTOL = 1e-12
# The trial step runs its contact iteration to this change of the remainder (N) instead of
# the model's ``tol`` (1 N): with 1 N an ulp of difference can move the iteration's last
# test across the threshold, one path then stopping an iteration earlier. Seen on an
# AVX-512 CPU on the paper's random track (2026-12-25): 5 of 6 NPEM points differed by up to
# 1.1e-7 of the state's scale, and those crossings ran the numpy step (3× slower vehicle).
TRIAL_TOL, TRIAL_MAX_ITER = 1e-8, 200


def unsupported(model) -> str | None:
    """Why the kernels do not cover ``model`` (None: they do)."""
    g, creep = model.geometry, model._cp.creep_model
    if creep not in _CREEP:
        return f"creep model {creep!r}"
    if type(g) is EquivalentGeometry:
        return None
    if type(g) is ProfileGeometry and not g.two_point:
        return None
    return f"geometry {type(g).__name__}{' (two-point)' if getattr(g, 'two_point', False) else ''}"


class FastStep:
    """Constants and work arrays of the kernels for ``model`` (an Ice3Train3D; its speed,
    geometry and contact parameters are fixed at construction, its matrices are read at
    each call, so ``prepare`` needs no rebuild)."""

    def __init__(self, model, kernels):
        self.m, self.K = model, kernels
        g, p, nw, nc = model.geometry, model._cp, model.n_wheels, model.n_cars
        k = contact_constants(p, model.side, model.speed)
        self.F = np.ascontiguousarray(k.F)
        self.wc = np.ascontiguousarray(np.stack([model.side, k.sb0_v, k.sb0, k.s_r0, model.N_ref]))
        cs = dict.fromkeys(kernels.CS_FIELDS, 0.0)
        cs.update(inv_v=1.0 / model.speed, inv_r0=k.inv_r0, r0=p.r0, inv_G=k.inv_G, mu=p.mu,
                  f11=p.f11, f22=p.f22, f23=p.f23, f33=p.f33)
        if type(g) is EquivalentGeometry:
            self.gk = kernels.GEOM_CONE
            # the rows of EquivalentGeometry._rates, as evaluate() multiplies them
            cs.update(rate_dr=g.conicity, rate_delta=g.contact_angle_rate,
                      rate_dz=-g.roll_parameter, delta0=g.contact_angle)
            self.coef = np.zeros((4, 9, 1))
        else:
            self.gk = kernels.GEOM_TABLE
            coef, y0, inv_h, u_max, ng = g.hot_table()
            self.coef = np.ascontiguousarray(coef)
            cs.update(y0=y0, inv_h=inv_h, u_max=u_max, ng=float(ng))
        self.cs = np.array([cs[f] for f in kernels.CS_FIELDS], dtype=float)
        self.ck = _CREEP[p.creep_model]
        self.work = (np.zeros((9, nw)), np.zeros((3, nw)), np.zeros((3, nw)), np.zeros((4, nw)))
        self.wheel = (np.zeros(nw), np.zeros(nw), np.zeros(nw), np.zeros(nw, dtype=bool))
        self.base = np.zeros((nc, model._E.shape[1]))
        self.Rbuf = np.zeros((2, nc, 16))

    def _args(self):
        return self.gk, self.ck, self.cs, self.coef, self.F, self.wc

    def step(self, h: float, rail) -> tuple[int, float, int]:
        """One step of size h (s) on ``rail`` (4, n_wheels) (m, m/s) at the end of the step:
        the model's state and outputs advanced; returns (iterations, last change of the
        remainder (N), wheels without contact)."""
        m, K = self.m, self.K
        bq, gv = 0.25 * h * h, 0.5 * h
        if self.gk == K.GEOM_TABLE:
            return self._step_anderson(h, bq, gv, rail)
        out = (m.N, m.Fy, m.Fz, m.Q, m.Yf, m.contact_lost, m.QP, m.dPP)
        return K.step_plain(*self._args(), h, bq, gv, m.tol, m.max_iter, m.q, m.v, m.a, m.Fd,
                            m._e_yd, m._R, m._R_prev, m._yd_r[:, 0], m._yd_ke[:, 0], m._E,
                            m._e0, m._G, m._J, m._Si_w, m.Bd, rail, m._X, self.base, self.Rbuf,
                            self.work, self.wheel, out, m._neg_invP0, m.H, m._P_car,
                            m._car_acc)

    def _step_anderson(self, h, bq, gv, rail):
        m, K, nd = self.m, self.K, self.m.q.shape[1]
        K.predict(h, bq, gv, m.q, m.v, m.a, m.Fd, m._e_yd, m._yd_r[:, 0], m._yd_ke[:, 0], rail,
                  m._X, m._E, m._e0, self.base)
        R, _, it, dR = m._iterate_anderson(self.base[:, nd:], rail, self.remainder)
        K.correct(bq, gv, self.base[:, :nd], R, m._X, m._Si_w, m.Bd, m._yd_ke[:, 0], m.a, m.q,
                  m.v, m._e_yd, m.Fd, m._R, m._R_prev)
        N, Fy, Fz, lost = self.wheel
        n_lost = K.outputs(N, Fy, Fz, lost, m.N, m.Fy, m.Fz, m.Q, m.Yf, m.contact_lost, m.QP,
                           m.dPP, m._neg_invP0, m.H, m.a, m._P_car, m._car_acc)
        return it, dR, n_lost

    def remainder(self, bw, R, rail):
        """(Rn, None): the model's ``_remainder`` through the kernel (a new Rn (n_cars, 16) N
        each call; the contact result stays in the work arrays)."""
        m = self.m
        Rn = np.empty((m.n_cars, 16))
        N, Fy, Fz, lost = self.wheel
        self.K.remainder(*self._args(), bw, R, rail, m._X, m._G, m._J, Rn, N, Fy, Fz, lost,
                         self.work)
        return Rn, None


def _trial(model, step) -> tuple:
    """The model's state and outputs after one step from its current state on its rail with a
    0.1 mm vertical dip under every wheel, the contact iteration converged to ``TRIAL_TOL``
    (then restored, ``tol`` and ``max_iter`` too)."""
    saved, its = model.get_state(), model.iterations
    tol, max_iter = model.tol, model.max_iter
    model.tol, model.max_iter = TRIAL_TOL, TRIAL_MAX_ITER
    try:
        u = np.zeros((8, model.n_wheels))
        # around the rail the model stands on (its static solve's: an irregular track's), not
        # around a straight one, where a rough track's wheels would meet a step of mm (23 MN
        # of Hertz force, 200 iterations without convergence: seen on the random track)
        base = getattr(model, "_static_rail", None)
        if base is not None and base.shape == (4, model.n_wheels):
            u[:4] = base
        u[1] -= 1e-4
        step(0.0, model._h, u)
        after = model.get_state()
    finally:
        model.tol, model.max_iter = tol, max_iter
        model.set_state(saved)
        model.iterations = its
    return after


def _agree(ref, got) -> bool:
    """Equal, or float arrays within TRIAL_RTOL of ``ref``'s largest |entry| (NaN where NaN)."""
    ref, got = np.asarray(ref), np.asarray(got)
    if ref.shape != got.shape:
        return False
    if np.array_equal(ref, got, equal_nan=ref.dtype.kind == "f"):
        return True
    if ref.dtype.kind != "f" or not np.array_equal(np.isnan(ref), np.isnan(got)):
        return False
    ok = ~np.isnan(ref)
    scale = np.max(np.abs(ref[ok]), initial=0.0)
    return bool(np.all(np.abs(ref[ok] - got[ok]) <= TRIAL_RTOL * scale))


def fast_step(model) -> FastStep | None:
    """A verified :class:`FastStep` for ``model`` (after ``prepare``), or None; sets
    ``model.kernel`` to "numba" or "numpy (<reason>)"."""
    reason = unsupported(model) if enabled() else "numba off or not installed"
    kernels = load_kernels(KERNELS, KERNEL_SOURCE) if reason is None else None
    if reason is None and kernels is None:
        reason = "numba kernels not loadable"
    fast = None
    if reason is None:
        try:
            fast = FastStep(model, kernels)
            model._fast = None
            ref = _trial(model, model.step)
            model._fast = fast
            got = _trial(model, model.step)
            bad = [k for k in ref if not _agree(ref[k], got[k])]
            if bad:
                reason, fast = f"the numba step differs from the numpy step in {bad[:4]}", None
        except Exception as exc:  # noqa: BLE001 - a numba that cannot compile the kernels
            reason, fast = f"numba kernels failed: {type(exc).__name__}: {exc}", None
    model._fast = fast
    model.kernel = "numba" if fast is not None else f"numpy ({reason})"
    if reason is not None and enabled() and not reason.startswith("creep") \
            and not reason.startswith("geometry"):
        log.warning("vehicle step on numpy: %s", reason)
    return fast
