"""Seismic ground motion at the bridge supports during a crossing (issue 10: aftershock).

Builds, from the ``[aftershock]`` scenario keys (``master.scenario.spec.AftershockSpec``), the lateral (y) and
vertical (z) ground displacement, velocity and acceleration of every support line (abutment 0,
piers 1..n−1, abutment n) as functions of time, :class:`SupportMotion`; the master hands them to
the bridge FMU's support inputs every macro step (``master.cosim.exchange.Exchange``).

Sources of the motion (the loaders and the filtered-noise synthesis are those of
``master.excitation.seismic``):

* ``record = "elcentro"``: the shipped El Centro 1940 N–S record (``seismic.load_elcentro``);
* ``record = "file"``: a user record, PEER NGA ``.AT2`` (acceleration in g, NPTS/DT header) or a
  CSV with a header and columns time (s), acceleration (g) on a uniform step;
* ``record = "synthetic"``: seeded Kanai–Tajimi × Clough–Penzien filtered noise with the
  Jennings envelope (``seismic.SyntheticMotion``); with ``excitation = "multiple"`` each support
  gets its own motion, correlated by a lagged-coherency model: Harichandran & Vanmarcke (1986,
  J. Eng. Mech. 112(2) 154–174), fit to SMART-1 event 20,
  ρ(ξ, ω) = A e^(−2ξ(1−A+αA)/(αθ)) + (1−A) e^(−2ξ(1−A+αA)/θ), θ(ω) = k [1 + (ω/ω0)^b]^(−1/2),
  A = 0.736, α = 0.147, k = 5210 m, ω0 = 6.85 rad/s, b = 2.78 (the values quoted by Zerva,
  *Spatial Variation of Seismic Ground Motions*, CRC 2009, §3; not re-checked against the
  original paper); or Luco & Wong (1986, EESD 14, 891–908) γ = exp(−(a ω ξ)²) with
  a = α/v_s = ``luco_wong_alpha`` s/m (default 2.5e-4 s/m: assumed, the middle of the
  2–3e-4 s/m range used in bridge studies; no primary value found). The support motions are
  drawn by the spectral method with the Cholesky factor of the coherency matrix per frequency
  (Deodatis 1996, Prob. Eng. Mech. 11, 149–167): the white-noise Fourier coefficients of the
  supports are mixed by L(ω), L Lᵀ = Γ(ω), then filtered, enveloped and scaled one by one.

Wave passage: support s starts ``|x_s − x_first|/|wave_speed|`` later than the first support
reached (``wave_speed`` > 0: the wave runs in +x, < 0 in −x, 0: no delay). Identical motions
(``coherency = "full"``) with zero delay are the uniform excitation.

Vertical component: ``vertical_ratio`` × the horizontal PGA (default 2/3, Newmark & Hall,
*Earthquake Spectra and Design*, EERI 1982). From a record: ``path_z`` if given, else the
horizontal record itself scaled (same history; assumed for want of a vertical El Centro
component in ``master/data``); synthetic: an independent seeded sample with the same filter
(assumed).

Processing: each acceleration history is taken as piecewise linear between samples and
integrated exactly; a linear baseline a_c(τ) = c0 + c1 τ is removed so that the ground ends at
rest at its initial position (u(T) = v(T) = 0; a simple form of the baseline corrections
discussed by Boore 2001, BSSA 91(5) 1199–1211), then it is scaled to its PGA. Before its start
and after its end a support is at rest; (u, v, a) are exactly consistent at any time.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from master.excitation.seismic import G, GroundMotion, SyntheticMotion, load_elcentro
from master.scenario.spec import COHERENCY

_AT2_HEADER = re.compile(r"NPTS\s*=\s*(\d+)\s*,?\s*DT\s*=\s*([0-9.eE+-]+)", re.I)
_AT2_OLD = re.compile(r"^\s*(\d+)\s+([0-9.eE+-]+)")
HV_PARAMS = {"A": 0.736, "alpha": 0.147, "k": 5210.0, "omega0": 6.85, "b": 2.78}


def read_record(path) -> GroundMotion:
    """A ground acceleration record (m/s²) from a PEER NGA ``.AT2`` file (units of g) or a CSV
    with a header and columns time (s), acceleration (g) on a uniform step."""
    path = Path(path)
    text = path.read_text()
    if path.suffix.lower() == ".at2":
        lines = text.splitlines()
        if len(lines) < 5:
            raise ValueError(f"{path}: not a PEER .AT2 file (expected 4 header lines)")
        m = _AT2_HEADER.search(lines[3]) or _AT2_OLD.match(lines[3])
        if not m:
            raise ValueError(f"{path}: line 4 should give NPTS and DT, got {lines[3]!r}")
        npts, dt = int(m.group(1)), float(m.group(2))
        acc = np.array(" ".join(lines[4:]).split(), dtype=float)
        if acc.size < npts:
            raise ValueError(f"{path}: NPTS = {npts} but {acc.size} values")
        return GroundMotion(dt, acc[:npts] * G, path.name)
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, comments="#")
    if data.shape[1] < 2 or data.shape[0] < 3:
        raise ValueError(f"{path}: expected columns time (s), acceleration (g) and >= 3 rows")
    t, acc = data[:, 0], data[:, 1]
    dts = np.diff(t)
    dt = float(np.mean(dts))
    if not (dt > 0 and np.allclose(dts, dt, rtol=1e-6, atol=1e-9)):
        raise ValueError(f"{path}: the time column must be on a uniform increasing step")
    return GroundMotion(dt, acc * G, path.name)


# ----------------------------------------------------------------------------- coherency

def harichandran_vanmarcke(xi, omega, A=HV_PARAMS["A"], alpha=HV_PARAMS["alpha"],
                           k=HV_PARAMS["k"], omega0=HV_PARAMS["omega0"], b=HV_PARAMS["b"]):
    """Lagged coherency ρ(ξ, ω) of Harichandran & Vanmarcke (1986); ξ separation (m), ω rad/s
    (broadcast)."""
    xi, omega = np.asarray(xi, dtype=float), np.asarray(omega, dtype=float)
    theta = k / np.sqrt(1.0 + (omega / omega0) ** b)
    c = 2.0 * np.abs(xi) * (1.0 - A + alpha * A)
    return A * np.exp(-c / (alpha * theta)) + (1.0 - A) * np.exp(-c / theta)


def luco_wong(xi, omega, a=2.5e-4):
    """Coherency exp(−(a ω ξ)²) of Luco & Wong (1986); a = α/v_s (s/m), ξ (m), ω (rad/s)."""
    return np.exp(-(a * np.asarray(omega, dtype=float) * np.asarray(xi, dtype=float)) ** 2)


def coherent_synthetic(positions, rng: np.random.Generator, pga_g: float, coherency: str = "full",
                       synthetic: SyntheticMotion = SyntheticMotion(),
                       luco_wong_alpha: float = 2.5e-4) -> list[GroundMotion]:
    """One filtered-noise motion per position (m, (n,)), mutually coherent per ``coherency``
    ("full": the same motion everywhere), each scaled to ``pga_g`` (g)."""
    x = np.asarray(positions, dtype=float)
    if coherency == "full":
        gm = synthetic.sample(rng, pga_g)
        return [gm] * x.size
    n_t = int(round(synthetic.duration / synthetic.dt)) + 1
    nfft = 2 * n_t
    w = 2 * np.pi * np.fft.rfftfreq(nfft, synthetic.dt)
    Z = np.fft.rfft(rng.standard_normal((x.size, n_t)), nfft, axis=1)   # (n, nf) independent
    d = np.abs(x[:, None] - x[None, :])
    if coherency == "harichandran_vanmarcke":
        gam = harichandran_vanmarcke(d[None], w[:, None, None])
    elif coherency == "luco_wong":
        gam = luco_wong(d[None], w[:, None, None], luco_wong_alpha)
    else:
        raise ValueError(f"coherency {coherency!r}: expected one of {', '.join(COHERENCY)}")
    L = np.linalg.cholesky(gam + 1e-10 * np.eye(x.size))                # (nf, n, n)
    X = np.einsum("fij,jf->if", L, Z) * synthetic.filter_gain(w)
    t = synthetic.dt * np.arange(n_t)
    acc = np.fft.irfft(X, nfft, axis=1)[:, :n_t] * synthetic.envelope(t)
    return [GroundMotion(synthetic.dt, a, f"synthetic ({coherency})").scaled(pga_g) for a in acc]


# ----------------------------------------------------------------------------- processing

def _integrate(dt: float, a: np.ndarray):
    """Exact v, u at the samples of a piecewise-linear acceleration from rest."""
    v = np.concatenate([[0.0], np.cumsum(0.5 * dt * (a[1:] + a[:-1]))])
    du = dt * v[:-1] + dt * dt * (a[:-1] / 3.0 + a[1:] / 6.0)
    return v, np.concatenate([[0.0], np.cumsum(du)])


def baseline_corrected(gm: GroundMotion) -> GroundMotion:
    """``gm`` minus the linear acceleration c0 + c1 τ that brings it to rest where it started:
    v(T) = u(T) = 0 (exact for piecewise-linear acceleration)."""
    T = gm.dt * (gm.acc.size - 1)
    v, u = _integrate(gm.dt, gm.acc)
    # v(T) − c0 T − c1 T²/2 = 0,  u(T) − c0 T²/2 − c1 T³/6 = 0
    c0, c1 = np.linalg.solve([[T, T * T / 2], [T * T / 2, T ** 3 / 6]], [v[-1], u[-1]])
    tau = gm.dt * np.arange(gm.acc.size)
    return GroundMotion(gm.dt, gm.acc - c0 - c1 * tau, gm.name)


class SupportMotion:
    """Ground motion of n supports in y and z: ``at(t)`` -> (3, 2, n) rows (u, v, a) in m,
    m/s, m/s², columns (y, z), supports in x order.

    motions[c][s]: GroundMotion of component c (0 = y, 1 = z) at support s, or None (at rest);
    starts (2, n): absolute time (s) at which each starts. Each is taken as processed (see
    ``prepare``).
    """

    def __init__(self, motions, starts, positions=None, name: str = ""):
        self.n = len(motions[0])
        self.positions = None if positions is None else np.asarray(positions, dtype=float)
        self.name = name
        self.starts = np.asarray(starts, dtype=float).reshape(2, self.n)
        self._tab = []
        for c in range(2):
            for s in range(self.n):
                gm = motions[c][s]
                if gm is None:
                    self._tab.append(None)
                    continue
                v, u = _integrate(gm.dt, gm.acc)
                self._tab.append((gm.dt, gm.acc, v, u))
        self._t = None
        self._out = np.zeros((3, 2, self.n))

    def at(self, t: float) -> np.ndarray:
        """(u, v, a) of every support at time t (s), (3, 2, n); the last result is cached
        (the implicit coupling asks for the same t every sweep). Returns an internal array."""
        if t == self._t:
            return self._out
        out = self._out
        out[:] = 0.0
        for i, tab in enumerate(self._tab):
            if tab is None:
                continue
            c, s = divmod(i, self.n)
            dt, a, v, u = tab
            tau = t - self.starts[c, s]
            if tau <= 0.0:
                continue
            k = int(tau // dt)
            if k >= a.size - 1:
                out[0, c, s] = u[-1]
                out[1, c, s] = v[-1]
                continue
            r = tau - k * dt
            da = (a[k + 1] - a[k]) / dt
            out[2, c, s] = a[k] + da * r
            out[1, c, s] = v[k] + a[k] * r + 0.5 * da * r * r
            out[0, c, s] = u[k] + v[k] * r + 0.5 * a[k] * r * r + da * r ** 3 / 6.0
        self._t = t
        return out

    def history(self, t) -> np.ndarray:
        """``at`` over the times t (m,): (m, 3, 2, n)."""
        return np.array([self.at(float(ti)).copy() for ti in np.asarray(t)])

    def duration(self) -> float:
        """Time (s) from the first start until the last support is at rest again."""
        ends = [self.starts.ravel()[i] + tab[0] * (tab[1].size - 1)
                for i, tab in enumerate(self._tab) if tab is not None]
        return (max(ends) - float(self.starts.min())) if ends else 0.0


def prepare(gm: GroundMotion, pga_g: float) -> GroundMotion | None:
    """Baseline-corrected and scaled to ``pga_g`` (g); None for a zero PGA."""
    if pga_g == 0:
        return None
    return baseline_corrected(gm).scaled(pga_g)


def support_positions(bridge) -> np.ndarray:
    """x (m) of the support lines 0..n_spans of a BridgeSpec."""
    return bridge.bridge_start + bridge.span_length * np.arange(bridge.n_spans + 1)


def wave_delays(x, wave_speed: float) -> np.ndarray:
    """Arrival delay (s) of each support after the first one the wave reaches, (n,)."""
    x = np.asarray(x, dtype=float)
    if wave_speed == 0:
        return np.zeros(x.size)
    ref = x.min() if wave_speed > 0 else x.max()
    return np.abs(x - ref) / abs(wave_speed)


def support_motion_for(scn) -> SupportMotion:
    """The scenario's [aftershock] as a SupportMotion: one support (uniform) or every support
    line of the bridge (multiple), on the master's time axis (t = 0 at the run's t0 grid)."""
    a, b, v = scn.aftershock, scn.bridge, scn.vehicle
    x = support_positions(b)
    t_arrival = (b.bridge_start - scn.x_front) / v.speed + a.start
    n = 1 if a.excitation == "uniform" else x.size
    pga = (a.pga_g, a.pga_g * a.vertical_ratio)
    if a.record == "synthetic":
        ss = np.random.SeedSequence(a.seed).spawn(2)
        motions = [coherent_synthetic(x[:n], np.random.default_rng(ss[c]), 1.0, a.coherency,
                                      luco_wong_alpha=a.luco_wong_alpha) for c in range(2)]
        motions = [[prepare(gm, pga[c]) for gm in motions[c]] for c in range(2)]
    else:
        if a.record == "elcentro":
            rec_y = rec_z = load_elcentro()
        else:
            rec_y = read_record(a.path)
            rec_z = read_record(a.path_z) if a.path_z else rec_y
        gy, gz = prepare(rec_y, pga[0]), prepare(rec_z, pga[1])
        motions = [[gy] * n, [gz] * n]
    starts = t_arrival + np.broadcast_to(wave_delays(x[:n], a.wave_speed), (2, n))
    return SupportMotion(motions, starts, x[:n], name=a.record)


__all__ = ["SupportMotion", "baseline_corrected", "coherent_synthetic", "harichandran_vanmarcke",
           "luco_wong", "prepare", "read_record", "support_motion_for", "support_positions",
           "wave_delays"]
