"""The run-health monitor: an observer that measures a crossing's numerical health (issue 18).

It watches (STYLE.md habit 1) and judges nothing: ``master.results.health.assess`` turns
what it measured into the run's status. Per macro step, from what each side of the
coupling saw (``Exchange.vehicle_rail``, ``Exchange.bridge_forces``):

* the coupling's energy error: the power the vehicle delivers to the rail through the forces
  it outputs and the rail velocities it received, ``P_v = Σ F_v · v_v``, minus the power the
  bridge receives through the forces it received and its own rail velocities,
  ``P_b = Σ F_b · v_b``, integrated over time (``energy_error``, J; its largest magnitude on
  the way, ``energy_error_max``), against the work through the interface ``work_abs``
  = ∫ Σ |F_b · v_b| dt (J);
* the interface residual: the largest mismatch between the rail displacement the vehicle used
  and the one the bridge produced in the same step (``residual_max``, m, at ``residual_time``
  and ``residual_wheel``), the largest rail motion of one step (``rail_step_max``, m) and
  the largest rail displacement under a wheel (``rail_peak``, m: the scale of both);
* contact losses per wheel (normal force Q ≤ 0 while the wheel is on the modelled track):
  ``contact_losses`` (nw,) counts and ``contact_loss_steps`` (nw,) macro steps, the longest
  single loss ``longest_loss_steps`` (nw,);
* the static state after initialization: ``static_load`` (nw,) −Fz (N) and
  ``static_deflection`` (nw,) |rail_z| (m); the peak normal force ``q_peak`` (nw,) (N).
"""
from __future__ import annotations

import numpy as np


class HealthMonitor:
    """Observer of the time loop measuring the coupling's energy balance, its interface residual
    and contact losses (see the module docstring for the attributes, valid after ``start``)."""

    def __init__(self):
        self.started = False
        self.steps_done = 0

    def start(self, ex) -> None:
        nw = ex.wheels.shape[1]
        self.h = ex.h
        self.t0 = ex.t0
        self.energy_error = self.energy_error_max = self.work_abs = 0.0
        self.residual_max = self.rail_step_max = 0.0
        self.rail_peak = float(np.max(np.abs(ex.rail[:2]))) if nw else 0.0
        self.residual_time, self.residual_wheel = ex.t0, 0
        self.contact_losses = np.zeros(nw, dtype=int)
        self.contact_loss_steps = np.zeros(nw, dtype=int)
        self.longest_loss_steps = np.zeros(nw, dtype=int)
        self._run = np.zeros(nw, dtype=int)         # current loss length per wheel (steps)
        self._lost = np.zeros(nw, dtype=bool)
        self.static_load = -np.array(ex.wheels[2], dtype=float)
        self.static_deflection = np.abs(np.array(ex.rail[1], dtype=float))
        self.q_peak = np.array(ex.wheels[3], dtype=float)
        track = getattr(ex.bridge, "track", None)
        self._track = (float(track[0]), float(track[1])) if track else (-np.inf, np.inf)
        self._rail_prev = np.array(ex.rail[:2], dtype=float)
        self.started = True

    def observe(self, ex, n: int) -> None:
        if n == 0:
            return
        w, rail, vr, fb = ex.wheels, ex.rail, ex.vehicle_rail, ex.bridge_forces
        p_v = float(np.sum(w[1] * vr[2]) + np.sum(w[2] * vr[3]))
        pb_k = fb[0] * rail[2] + fb[1] * rail[3]
        self.energy_error += self.h * (p_v - float(np.sum(pb_k)))
        self.energy_error_max = max(self.energy_error_max, abs(self.energy_error))
        self.work_abs += self.h * float(np.sum(np.abs(fb[0] * rail[2]) + np.abs(fb[1] * rail[3])))
        if w.shape[1]:
            res = np.abs(vr[:2] - rail[:2])
            k = int(np.argmax(res.max(axis=0)))
            if res[:, k].max() > self.residual_max:
                self.residual_max = float(res[:, k].max())
                self.residual_time, self.residual_wheel = ex.time(n), k + 1
            self.rail_step_max = max(self.rail_step_max, float(np.max(np.abs(rail[:2] - self._rail_prev))))
            self._rail_prev[...] = rail[:2]
            self.rail_peak = max(self.rail_peak, float(np.max(np.abs(rail[:2]))))
            self._contact(w[0], w[3])
        self.steps_done = n

    def _contact(self, x, q) -> None:
        np.maximum(self.q_peak, q, out=self.q_peak)
        lost = (q <= 0.0) & (x >= self._track[0]) & (x <= self._track[1])
        self.contact_losses += lost & ~self._lost
        self.contact_loss_steps += lost
        self._run = np.where(lost, self._run + 1, 0)
        np.maximum(self.longest_loss_steps, self._run, out=self.longest_loss_steps)
        self._lost = lost

    def finish(self, ex, n: int) -> None:
        pass
