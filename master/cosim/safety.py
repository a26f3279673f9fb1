"""Running safety during an aftershock (issue 10): safety indices, first exceedance, maps.

:class:`SafetyRecorder` is an observer of the time loop (it watches, never steps): at every
macro step it computes per wheel the derailment coefficient Q/P = Yf/Q (lateral over vertical
wheel–rail force, the railway "Q/P"; 0 while a wheel has lost contact, as in the vehicle FMU)
and the wheel unloading rate ΔP/P = (P0 − Q)/P0 (P0 the static wheel load of the same wheel
at t0; ≥ 1 when contact is lost; wheels within END_MARGIN of the end of the modelled track
are left out), takes the car-body accelerations, and notes the time and the
wheel (car) of the first exceedance of each limit. Values are instantaneous (no duration
filter): conservative against codes that count an exceedance only when it lasts.

Limits (defaults of ``[aftershock]``, see ``master.excitation.ground_motion.AftershockSpec``):
  * Q/P ≤ 0.8 and ΔP/P ≤ 0.6: TB 10621-2014 (Code for Design of High-speed Railway, the
    running-safety limits of the train–bridge dynamic analysis); GB 5599-85 (the vehicle
    test standard) allows Q/P ≤ 1.2 / 1.0 and ΔP/P ≤ 0.65 / 0.6 (permissible / safety);
  * car-body accelerations |az| ≤ 1.3 m/s² (the paper's §3.2 limit, also TB 10621-2014) and
    |ay| ≤ 1.0 m/s² (TB 10621-2014).
These values are as quoted in the train–bridge literature; the code texts were not available
to re-check them (they are scenario keys).
"""
from __future__ import annotations

import numpy as np
import xarray as xr

CRITERIA = ("qp", "dpp", "car_az", "car_ay")
# m: wheels this close to the end of the modelled track (bridge FMU extension track_x_end) are
# not evaluated: the rail's free end there is a model boundary (measured on aftershock_small
# without ground motion: ΔP/P 0.21 in the last 10 ms, 0.01 before); the rail's characteristic
# length (k/4EI)^(-1/4) is 0.72 m, so 5 m is ~7 of them
END_MARGIN = 5.0
LABELS = {"qp": "derailment coefficient Q/P", "dpp": "wheel unloading rate ΔP/P",
          "car_az": "car-body vertical acceleration (m/s²)",
          "car_ay": "car-body lateral acceleration (m/s²)"}


class SafetyRecorder:
    """Observer: Q/P and ΔP/P per wheel, car-body accelerations per car, against ``spec``'s
    limits (an AftershockSpec). Histories every ``every`` macro steps (``t`` (m,), ``qp``,
    ``dpp`` (m, nw)), peaks over every step (``peak_qp``, ``peak_dpp`` (nw,)), ``first``:
    criterion -> (time s, 1-based wheel or car, value) of the first exceedance or None.
    ``support`` (a ground_motion.SupportMotion) adds the ground motion to the results."""

    def __init__(self, spec, every: int = 1, support=None):
        self.spec, self.every, self.support = spec, int(every), support
        self.limits = {"qp": spec.qp_limit, "dpp": spec.dpp_limit, "car_az": spec.car_az_limit,
                       "car_ay": spec.car_ay_limit}
        self.started = False

    def start(self, ex) -> None:
        nw = ex.wheels.shape[1]
        m = ex.n_steps // self.every + 1
        self.P0 = ex.wheels[3].copy()                    # static wheel loads (N)
        track = getattr(getattr(ex, "bridge", None), "track", None)
        self.x_max = (track[1] - END_MARGIN) if track else np.inf
        with np.errstate(divide="ignore"):
            self._invP0 = np.where(self.P0 > 0, 1.0 / self.P0, np.nan)
        self.t = np.zeros(m)
        self.qp = np.zeros((m, nw))
        self.dpp = np.zeros((m, nw))
        self.peak_qp = np.zeros(nw)
        self.peak_dpp = np.full(nw, np.nan)              # NaN: never evaluated
        self._qp, self._dpp = np.zeros(nw), np.zeros(nw)
        self.first = dict.fromkeys(CRITERIA)
        self.count = 0
        self.started = True

    def observe(self, ex, n: int) -> None:
        Q, Yf = ex.wheels[3], ex.wheels[4]
        qp, dpp = self._qp, self._dpp
        np.divide(Yf, Q, out=qp, where=Q > 0)
        qp[Q <= 0] = 0.0
        np.multiply(Q, self._invP0, out=dpp)
        np.subtract(1.0, dpp, out=dpp)
        if self.x_max < np.inf:                        # off the evaluated track: not counted
            off = ex.wheels[0] > self.x_max
            qp[off] = 0.0
            dpp[off] = np.nan
        np.maximum(self.peak_qp, qp, out=self.peak_qp)
        np.fmax(self.peak_dpp, dpp, out=self.peak_dpp)
        if None in self.first.values():
            cars = ex.cars
            for name, val in (("qp", qp), ("dpp", dpp), ("car_ay", np.abs(cars[0])),
                              ("car_az", np.abs(cars[1]))):
                if self.first[name] is None:
                    hit = val > self.limits[name]              # NaN (not evaluated): False
                    if hit.any():
                        k = int(np.argmax(hit))
                        self.first[name] = (ex.time(n), k + 1, float(val[k]))
        if n % self.every == 0:
            i = self.count
            self.t[i] = ex.time(n)
            self.qp[i], self.dpp[i] = qp, dpp
            self.count = i + 1

    def finish(self, ex, n: int) -> None:
        if self.started:
            m = self.count
            self.t, self.qp, self.dpp = self.t[:m], self.qp[:m], self.dpp[:m]

    def add_to(self, ds: xr.Dataset) -> xr.Dataset:
        """``ds`` (a run's dataset, same record times) with the indices, limits and first
        exceedances (attributes ``first_<criterion>_time_s``/``_index``/``_value``: −1/NaN
        when the limit was never exceeded; ``exceeded_<criterion>`` 0/1)."""
        if not self.started or "time" not in ds.dims:
            return ds
        dims = ("time", "wheel")
        ds = ds.assign(
            qp=(dims, self.qp, {"units": "1", "long_name": "derailment coefficient Q/P = Yf/Q"}),
            dpp=(dims, self.dpp, {"units": "1", "long_name": "wheel unloading rate (P0 - Q)/P0"}),
            peak_qp=(("wheel",), self.peak_qp, {"units": "1", "long_name": "max Q/P over all steps"}),
            peak_dpp=(("wheel",), self.peak_dpp, {"units": "1", "long_name": "max ΔP/P over all steps"}),
            wheel_P0=(("wheel",), self.P0, {"units": "N", "long_name": "static wheel load"}))
        if self.support is not None:
            g = self.support.history(ds["time"].values)              # (m, 3, 2, ns)
            ds = ds.assign_coords(support=("support", np.arange(1, g.shape[3] + 1)))
            for q, (qi, unit) in (("u", (0, "m")), ("a", (2, "m/s2"))):
                for c, comp in enumerate("yz"):
                    ds[f"ground_{q}{comp}"] = (("time", "support"), g[:, qi, c, :],
                                               {"units": unit, "long_name": f"ground {q} {comp} "
                                                "of support line (1 = first abutment)"})
        for name in CRITERIA:
            ds.attrs[f"limit_{name}"] = self.limits[name]
            hit = self.first[name]
            ds.attrs[f"exceeded_{name}"] = int(hit is not None)
            ds.attrs[f"first_{name}_time_s"] = hit[0] if hit else -1.0
            ds.attrs[f"first_{name}_index"] = hit[1] if hit else -1
            ds.attrs[f"first_{name}_value"] = hit[2] if hit else float("nan")
        return ds
