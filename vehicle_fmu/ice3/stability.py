"""Linear stability of the 3D ICE-3 (package doc, "Yaw dampers and hunting stability").

:class:`LinearStability` is a mixin of :class:`~vehicle_fmu.ice3.dynamics.Ice3Train3D`: it
linearises one car about the static state (suspension matrices ``M, K, C`` (n_cars, 31, 31),
contact Jacobians ``Jq, Jv`` (n_cars, 16, 16), yaw-damper rows ``Bd`` (n_cars, 4, 31) and
constants ``_c_yd, _k_yd`` (n_cars,) of the train) and finds its critical speed.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_fmu.ice3.assembly import maxwell_impedance
from vehicle_fmu.ice3.params import NDOF, WS0


class LinearStability:
    """Linearised car of a train (mixin; the train provides ``speed``, ``M, K, C``, ``Jq, Jv``,
    ``Bd``, ``_c_yd``, ``_k_yd``)."""

    def linear_matrices(self, car: int = 0, speed: float | None = None,
                        omega: float | None = None):
        """Linearised matrices of one car about the static state: M, C - Jv, K - Jq (31×31).

        ``speed`` rescales the creep damping (linear creepages' rate terms are ∝ 1/v). The yaw
        dampers (Maxwell elements) are frequency dependent: with ``omega`` (rad/s) they are
        added as their equivalent parallel stiffness and damping at ω
        (:func:`maxwell_impedance`), for a frequency response; without, they are left out (use
        :meth:`state_matrix` for eigenvalues).
        """
        scale = 1.0 if speed is None else self.speed / speed
        Kt = self.K[car].copy()
        Ct = self.C[car].copy()
        Kt[WS0:, WS0:] -= self.Jq[car]
        Ct[WS0:, WS0:] -= scale * self.Jv[car]
        if omega is not None and self._c_yd[car] > 0:
            ke, ce = maxwell_impedance(self._c_yd[car], self._k_yd[car], omega)
            BB = self.Bd[car].T @ self.Bd[car]
            Kt += ke * BB
            Ct += ce * BB
        return self.M[car].copy(), Ct, Kt

    def state_matrix(self, speed: float, car: int = 0) -> np.ndarray:
        """First-order matrix A of the linearised car, d/dt [q, v, Fd] = A [q, v, Fd].

        Shape (62 + n_d)²; n_d = 4 yaw-damper forces (Maxwell: dFd/dt = k_yd (Bd v - Fd/c_yd)),
        0 for a car without yaw dampers.
        """
        M, C, K = self.linear_matrices(car, speed)
        Mi = np.diag(1.0 / np.diag(M))
        nd = 4 if self._c_yd[car] > 0 else 0
        Bd = self.Bd[car][:nd]
        A = np.zeros((2 * NDOF + nd, 2 * NDOF + nd))
        A[:NDOF, NDOF:2 * NDOF] = np.eye(NDOF)
        A[NDOF:2 * NDOF, :NDOF] = -Mi @ K
        A[NDOF:2 * NDOF, NDOF:2 * NDOF] = -Mi @ C
        if nd:
            A[NDOF:2 * NDOF, 2 * NDOF:] = -Mi @ Bd.T
            A[2 * NDOF:, NDOF:2 * NDOF] = self._k_yd[car] * Bd
            A[2 * NDOF:, 2 * NDOF:] = -(self._k_yd[car] / self._c_yd[car]) * np.eye(nd)
        return A

    def max_real_eigenvalue(self, speed: float, car: int = 0) -> float:
        """Largest real part (1/s) of the linearised car's eigenvalues at ``speed`` (m/s)."""
        return float(np.max(np.linalg.eigvals(self.state_matrix(speed, car)).real))

    def critical_speed(self, lo: float = 10.0, hi: float = 250.0, car: int = 0,
                       rtol: float = 1e-3, n_scan: int = 48) -> float:
        """Linear critical speed (m/s): the lowest speed in [lo, hi] with an eigenvalue of
        non-negative real part.

        Scans ``n_scan`` equal steps first (instability need not persist above its onset), then
        bisects the first unstable interval to ``rtol``. Returns ``inf`` if stable at every scan
        point; raises if unstable already at ``lo``.
        """
        if self.max_real_eigenvalue(lo, car) >= 0:
            raise ValueError(f"unstable already at {lo} m/s")
        grid = np.linspace(lo, hi, n_scan + 1)
        for a, b in zip(grid[:-1], grid[1:]):
            if self.max_real_eigenvalue(b, car) >= 0:
                lo, hi = a, b
                break
        else:
            return math.inf
        while hi - lo > rtol * hi:
            mid = 0.5 * (lo + hi)
            if self.max_real_eigenvalue(mid, car) < 0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)


__all__ = ["LinearStability"]
