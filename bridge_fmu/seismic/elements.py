"""Hysteretic spring elements of the nonlinear seismic analysis (issue 20).

Every element group is a batch of n one-dimensional springs between two DOFs ``a`` and ``b``
(index ``-1`` = the moving ground; the analysis is in displacements relative to the ground),
deformation d = u[a] − u[b], force f on ``a`` (−f on ``b``). Common interface:

* ``trial(d) -> (f, kt)``: force and consistent tangent for a trial deformation (n,), from the
  committed state; the trial state is kept for ``commit``;
* ``commit()``: the last trial becomes the committed state; the exact plastic work of the
  increment (the path in d is linear within a step) is added to ``dissipated``;
* ``stored()``: elastic energy stored in the elements (J, (n,)); ``yielded`` (n,) bool: has
  slipped or yielded at least once; ``plastic`` (n,) the current plastic slip (m).

Types
  * ``Bilinear(k, fy, r)``: kinematic hardening as the parallel model of an elastic spring r·k
    and an elastic–perfectly-plastic spring (1 − r)·k of strength (1 − r)·fy (exact return
    mapping). r = 0: elastic–perfectly plastic; with fy = μN and k the stick stiffness it is the
    (regularised) Coulomb friction element: ``Coulomb(k_stick, mu, normal)``.
  * ``GapBilinear(k, fy, r, gap)``: a lateral stopper / shear key: nothing while |d| < gap, then
    on each side a compression-only spring k with linear hardening after fy (tangent r·k); the
    crush p of a side is permanent (its gap opens to gap + p).
Only numpy.
"""
from __future__ import annotations

import numpy as np


class ElementGroup:
    """Base class: the DOFs and the bookkeeping shared by all element types."""

    kind = "element"

    def __init__(self, name: str, a, b, x=None):
        self.name = name
        self.a = np.asarray(a, dtype=np.intp)
        self.b = np.asarray(b, dtype=np.intp)
        self.n = self.a.size
        self.x = np.zeros(self.n) if x is None else np.asarray(x, dtype=float)
        self.dissipated = np.zeros(self.n)
        self.yielded = np.zeros(self.n, dtype=bool)
        self.peak = np.zeros(self.n)           # max |d| seen (m)
        self._d = np.zeros(self.n)

    @property
    def d_committed(self) -> np.ndarray:
        """The deformation of the last trial / commit (m)."""
        return self._d

    def deformation(self, u_ext: np.ndarray) -> np.ndarray:
        """d = u[a] − u[b]; ``u_ext`` has one extra trailing 0 (the ground, index −1)."""
        return u_ext[self.a] - u_ext[self.b]

    def initial_stiffness(self) -> np.ndarray:
        raise NotImplementedError

    def _commit_common(self, plastic_work: np.ndarray, slipped: np.ndarray) -> None:
        self.dissipated += plastic_work
        self.yielded |= slipped
        self.peak = np.maximum(self.peak, np.abs(self._d))


class Bilinear(ElementGroup):
    """Bilinear spring with kinematic hardening (parallel model); r = 0: elastic–perfectly
    plastic. k (N/m), fy (N, may be inf), r (−): arrays (n,) or scalars."""

    kind = "bilinear"

    def __init__(self, name, a, b, k, fy, r=0.0, x=None):
        super().__init__(name, a, b, x)
        self.k = np.broadcast_to(np.asarray(k, dtype=float), (self.n,)).copy()
        self.fy = np.broadcast_to(np.asarray(fy, dtype=float), (self.n,)).copy()
        self.r = np.broadcast_to(np.asarray(r, dtype=float), (self.n,)).copy()
        self.ke = (1.0 - self.r) * self.k            # EPP branch stiffness
        self.fe_y = (1.0 - self.r) * self.fy         # EPP branch strength
        self.fep = np.zeros(self.n)                  # committed EPP branch force
        self.dn = np.zeros(self.n)                   # committed deformation
        self._fep = np.zeros(self.n)
        self._work = np.zeros(self.n)
        self._slip = np.zeros(self.n, dtype=bool)

    def initial_stiffness(self):
        return self.k

    def trial(self, d):
        f_tr = self.fep + self.ke * (d - self.dn)
        over = np.abs(f_tr) > self.fe_y
        fep = np.where(over, np.sign(f_tr) * self.fe_y, f_tr)
        slip = np.zeros(self.n)
        np.divide(np.abs(f_tr) - self.fe_y, self.ke, out=slip, where=over)
        self._d, self._fep, self._slip = d, fep, over
        self._work = np.where(over, self.fe_y * slip, 0.0)
        kt = self.r * self.k + np.where(over, 0.0, self.ke)
        return self.r * self.k * d + fep, kt

    def commit(self):
        self.fep, self.dn = self._fep.copy(), self._d.copy()
        self._commit_common(self._work, self._slip)
        self._work = np.zeros(self.n)
        self._slip = np.zeros(self.n, dtype=bool)

    def stored(self):
        e = 0.5 * self.r * self.k * self.dn ** 2
        return e + np.where(self.ke > 0, 0.5 * self.fep ** 2 / np.where(self.ke > 0, self.ke, 1.0),
                            0.0)

    @property
    def plastic(self):
        """Plastic deformation of the EPP branch (m): d − f_ep/k_e."""
        return self.dn - self.fep / np.where(self.ke > 0, self.ke, np.inf)

    @property
    def force(self):
        return self.r * self.k * self.dn + self.fep

    @property
    def strength(self):
        return self.fy


class Coulomb(Bilinear):
    """Regularised Coulomb friction: stick stiffness k (N/m), slip force μ·N (N)."""

    kind = "coulomb"

    def __init__(self, name, a, b, k_stick, mu, normal, x=None):
        super().__init__(name, a, b, k_stick, np.asarray(mu, dtype=float) * np.asarray(normal),
                         0.0, x)


class GapBilinear(ElementGroup):
    """Two-sided compression-only stopper with a gap: k (N/m), fy (N), r (−), gap (m)."""

    kind = "gap"

    def __init__(self, name, a, b, k, fy, r, gap, x=None):
        super().__init__(name, a, b, x)
        bc = lambda v: np.broadcast_to(np.asarray(v, dtype=float), (self.n,)).copy()  # noqa: E731
        self.k, self.fy, self.r, self.gap = bc(k), bc(fy), bc(r), bc(gap)
        rr = np.clip(self.r, 0.0, 1.0 - 1e-12)
        self.H = rr * self.k / (1.0 - rr)            # hardening modulus on the crush p
        self.p = np.zeros((2, self.n))               # committed crush of the + and − side
        self._p = self.p.copy()
        self._work = np.zeros(self.n)
        self._slip = np.zeros(self.n, dtype=bool)

    def initial_stiffness(self):
        return np.where(self.gap > 0, 0.0, 2.0 * self.k)

    def _side(self, pen, p):
        """Force (≥ 0), tangent, new crush and plastic work of one side; pen = d − gap − p."""
        f_tr = self.k * np.maximum(pen, 0.0)
        lim = self.fy + self.H * p
        over = f_tr > lim
        dp = np.where(over, (f_tr - lim) / (self.k + self.H), 0.0)
        f = f_tr - self.k * dp
        kt = np.where(pen > 0, np.where(over, self.k * self.H / (self.k + self.H), self.k), 0.0)
        work = (self.fy + self.H * (p + 0.5 * dp)) * dp
        return f, kt, p + dp, work, over

    def trial(self, d):
        fp, kp, pp, wp, op = self._side(d - self.gap - self.p[0], self.p[0])
        fm, km, pm, wm, om = self._side(-d - self.gap - self.p[1], self.p[1])
        self._d, self._p = d, np.vstack([pp, pm])
        self._work, self._slip = wp + wm, op | om
        return fp - fm, kp + km

    def commit(self):
        self.p = self._p.copy()
        self._commit_common(self._work, self._slip)
        self._work = np.zeros(self.n)
        self._slip = np.zeros(self.n, dtype=bool)

    def stored(self):
        d = self._d
        pen = np.maximum(d - self.gap - self.p[0], 0.0) + np.maximum(-d - self.gap - self.p[1], 0.0)
        return 0.5 * self.k * pen ** 2

    @property
    def plastic(self):
        return self.p[0] - self.p[1]

    @property
    def force(self):
        d = self._d
        return (self.k * np.maximum(d - self.gap - self.p[0], 0.0)
                - self.k * np.maximum(-d - self.gap - self.p[1], 0.0))

    @property
    def strength(self):
        return self.fy


__all__ = ["Bilinear", "Coulomb", "ElementGroup", "GapBilinear"]
