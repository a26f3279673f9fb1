"""Post-earthquake residual lateral displacement of the pier tops (issue 7, paper §2.4).

The paper takes its seismic rail deformation (Fig. 4) from another study; here each pier is a
nonlinear single-degree-of-freedom oscillator in the lateral (y) direction under a ground motion
scaled to a peak ground acceleration, and its permanent displacement after the shaking (and a free
decay) is the pier-top offset fed to the mapping service (``bridge_fmu.mapping``).

Ground motions
  * ``"elcentro"``: the 1940 Imperial Valley (El Centro) N–S record shipped in ``master/data``
    (see its README: Chopra's digitisation, 0.02 s, PGA 0.3188 g), scaled to the PGA.
  * ``"synthetic"``: seeded filtered white noise, Kanai–Tajimi ground filter (Kanai 1957,
    Tajimi 1960) with the Clough–Penzien high-pass filter (Clough & Penzien, *Dynamics of
    Structures*, 2nd ed. 1993, §24-3): |H|² = [ωg⁴ + 4ζg²ωg²ω²]/[(ωg² − ω²)² + 4ζg²ωg²ω²] ·
    ω⁴/[(ωf² − ω²)² + 4ζf²ωf²ω²]; firm-ground values ωg = 15.6 rad/s, ζg = 0.6 (Tajimi's
    values quoted by Clough & Penzien), ωf = 0.1·ωg, ζf = ζg (Der Kiureghian & Neuenhofer 1992,
    EESD 21). Envelope of Jennings, Housner & Tsai (1968, Caltech EERL report): (t/t1)² rising,
    1 on [t1, t2], exp(−c(t − t2)) decaying; t1 = 2 s, t2 = 12 s, c = 0.25 1/s, 30 s long,
    chosen to resemble the strong-motion part of the El Centro N–S record (assumed). Each sample
    is scaled to the PGA.

Pier model (lateral, bilinear with kinematic hardening; parallel model: an elastic spring r·k and
an elastic–perfectly-plastic spring (1 − r)·k with yield force (1 − r)·Fy)
  * stiffness of a cantilever k = 3·EI/H³, I = depth·width³/12 of the [pier] section of
    ``bridge_fmu/slab_params.toml`` (3.2 m × 6.5 m, C35, H = 14 m): bending about x for y sway;
  * mass: one girder span (half of each adjacent span) ρ·A·L + the track layers on it (slab,
    mortar, base plate, rails; per m from the slab parameters) + 33/140 of the pier mass
    (Rayleigh tip-mass equivalent of a uniform cantilever);
  * yield moment at the base (simplified section analysis, assumed): tension steel
    (ρl/2)·b·h·fy on a lever arm 0.8·h plus the axial load N·0.4·h, ρl = 0.3 % (lightly
    reinforced solid HSR piers, 0.2–0.5 % typical, assumed), fy = 400 MPa (HRB400,
    GB 50010-2010); Fy = My/H;
  * post-yield stiffness ratio r = 0.05 (the range 0–0.1 of the residual-displacement studies of
    Kawashima, MacRae, Hoshikuma & Nagaya 1998, J. Struct. Eng. 124(5)); 5 % viscous damping
    (the RC value of Chopra's *Dynamics of Structures* Table 11.2.1, assumed).
  Simplifications: bearings rigid (they sit in series with the pier), no P-Δ, no stiffness or
  strength degradation, no soil–structure interaction.

Integration: Newmark average acceleration with Newton iterations on the bilinear spring (exact
return mapping; converges in ≤ 3 iterations), vectorised over a batch of oscillators, step
≤ T/20 (the record's step subdivided, ground acceleration linear in between), then ``free_decay``
seconds of zero ground motion; the residual is the displacement at the end.

Different piers: with ``"synthetic"`` every pier sees its own seeded motion (independent
samples from ``SeedSequence(seed)``, pier by pier, motion by motion); with ``"elcentro"`` every
pier sees the same record and the piers differ by a seeded lognormal scatter of their yield
strength (c.o.v. ``strength_cov``, default 10 %, assumed: scatter of concrete/steel strength and
detailing).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

G = 9.81
RECORDS = ("elcentro", "synthetic")


# ----------------------------------------------------------------------------- ground motions

@dataclass(frozen=True, eq=False)
class GroundMotion:
    """Ground acceleration ``acc`` (m/s², shape (n,)) on the grid t = k·dt (s)."""
    dt: float
    acc: np.ndarray
    name: str = ""

    @property
    def pga(self) -> float:
        return float(np.max(np.abs(self.acc)))

    def scaled(self, pga_g: float) -> "GroundMotion":
        return GroundMotion(self.dt, self.acc * (pga_g * G / self.pga), self.name)


def load_elcentro(pga_g: float | None = None) -> GroundMotion:
    """The shipped El Centro 1940 N–S record (m/s²), scaled to ``pga_g`` (g) if given."""
    text = resources.files("master.excitation").joinpath("data/elcentro_1940_ns.csv").read_text()
    rows = list(csv.reader(text.splitlines()))[1:]
    t = np.array([float(r[0]) for r in rows])
    a = np.array([float(r[1]) for r in rows]) * G
    dt = float(np.round(np.mean(np.diff(t)), 9))
    gm = GroundMotion(dt, a, "El Centro 1940 N-S")
    return gm if pga_g is None else gm.scaled(pga_g)


@dataclass(frozen=True)
class SyntheticMotion:
    """Parameters of the filtered-noise motions (module notes give the sources)."""
    omega_g: float = 15.6       # rad/s
    zeta_g: float = 0.6
    omega_f: float = 1.56       # rad/s, 0.1·ωg
    zeta_f: float = 0.6
    t1: float = 2.0             # s
    t2: float = 12.0            # s
    c: float = 0.25             # 1/s
    duration: float = 30.0      # s
    dt: float = 0.01            # s

    def envelope(self, t: np.ndarray) -> np.ndarray:
        return np.where(t < self.t1, (t / self.t1) ** 2,
                        np.where(t <= self.t2, 1.0, np.exp(-self.c * (t - self.t2))))

    def filter_gain(self, w: np.ndarray) -> np.ndarray:
        """|H_KT·H_CP|(ω), ω in rad/s."""
        wg, zg, wf, zf = self.omega_g, self.zeta_g, self.omega_f, self.zeta_f
        kt = (wg ** 4 + 4 * zg ** 2 * wg ** 2 * w ** 2) / ((wg ** 2 - w ** 2) ** 2
                                                            + 4 * zg ** 2 * wg ** 2 * w ** 2)
        cp = w ** 4 / ((wf ** 2 - w ** 2) ** 2 + 4 * zf ** 2 * wf ** 2 * w ** 2)
        return np.sqrt(kt * cp)

    def sample(self, rng: np.random.Generator, pga_g: float) -> GroundMotion:
        """One seeded motion scaled to ``pga_g`` (g)."""
        n = int(round(self.duration / self.dt)) + 1
        t = self.dt * np.arange(n)
        nfft = 2 * n                      # zero padding: no wrap-around of the filter response
        w = 2 * np.pi * np.fft.rfftfreq(nfft, self.dt)
        noise = rng.standard_normal(n)
        a = np.fft.irfft(np.fft.rfft(noise, nfft) * self.filter_gain(w), nfft)[:n]
        a *= self.envelope(t)
        return GroundMotion(self.dt, a, "synthetic").scaled(pga_g)


# ----------------------------------------------------------------------------- pier oscillator

@dataclass(frozen=True)
class PierModel:
    """Bilinear SDOF of one pier (SI): mass (kg), stiffness k (N/m), yield force Fy (N),
    post-yield ratio r (−), damping ratio ζ (−)."""
    mass: float
    stiffness: float
    yield_force: float
    hardening: float = 0.05
    damping_ratio: float = 0.05

    @property
    def period(self) -> float:
        return 2 * math.pi * math.sqrt(self.mass / self.stiffness)

    @property
    def yield_displacement(self) -> float:
        return self.yield_force / self.stiffness

    @classmethod
    def from_slab_params(cls, p, *, rho_l: float = 0.003, fy: float = 400e6,
                         hardening: float = 0.05, damping_ratio: float = 0.05) -> "PierModel":
        """Calibrate from ``bridge_fmu.slab.SlabParams`` (module notes give the formulas)."""
        H = p.pier_height
        if not H > 0:
            raise ValueError("pier model: pier height must be > 0 (rigid supports have no sway)")
        b, h = p.pier_depth, p.pier_width         # b along x, h along y (sway direction)
        k = 3.0 * p.pier_E * (b * h ** 3 / 12.0) / H ** 3
        track_per_m = (p.slab_rho * p.slab_width * p.slab_thickness
                       + p.mortar_density * p.slab_width * p.mortar_thickness
                       + p.base_rho * p.base_width * p.base_thickness + 2 * p.rail_mass)
        m_pier = p.pier_rho * b * h * H
        m_top = (p.rho * p.A + track_per_m) * p.span_length
        mass = m_top + 33.0 / 140.0 * m_pier
        N = (m_top + 0.5 * m_pier) * G            # axial load at mid-height of the pier
        my = 0.5 * rho_l * b * h * fy * 0.8 * h + N * 0.4 * h
        return cls(mass, k, my / H, hardening, damping_ratio)

    def scaled_strength(self, factor: float) -> "PierModel":
        return PierModel(self.mass, self.stiffness, self.yield_force * factor, self.hardening,
                         self.damping_ratio)


@dataclass(frozen=True, eq=False)
class BatchResponse:
    """Response of a batch of n oscillators: histories (n, nt) on t (nt,), energies (n,) in J
    at the end of the run."""
    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    fs: np.ndarray
    energy_input: np.ndarray
    energy_damping: np.ndarray
    energy_hysteretic: np.ndarray
    energy_kinetic: np.ndarray
    energy_strain: np.ndarray

    @property
    def residual(self) -> np.ndarray:
        return self.u[:, -1]

    @property
    def peak(self) -> np.ndarray:
        return np.max(np.abs(self.u), axis=1)


def simulate(models, acc: np.ndarray, dt: float, *, free_decay: float = 5.0,
             substeps: int | None = None, tol: float = 1e-10, max_iter: int = 20) -> BatchResponse:
    """Newmark average acceleration + Newton of n bilinear oscillators.

    models: sequence of n PierModel (or one, broadcast). acc: ground acceleration (m/s²), shape
    (n, nt0) or (nt0,) on the step dt (s). The record is refined by ``substeps`` (default: step
    ≤ T_min/20) with linear interpolation, then ``free_decay`` s of zero ground motion follow.
    """
    acc = np.atleast_2d(np.asarray(acc, dtype=float))
    if isinstance(models, PierModel):
        models = [models] * acc.shape[0]
    n = len(models)
    if acc.shape[0] == 1 and n > 1:
        acc = np.repeat(acc, n, axis=0)
    if acc.shape[0] != n:
        raise ValueError(f"simulate: {n} models but {acc.shape[0]} motions")
    m = np.array([q.mass for q in models])
    k = np.array([q.stiffness for q in models])
    r = np.array([q.hardening for q in models])
    fy = np.array([q.yield_force for q in models])
    c = 2 * np.array([q.damping_ratio for q in models]) * np.sqrt(k * m)
    if substeps is None:
        tmin = min(q.period for q in models)
        substeps = max(1, math.ceil(dt / (tmin / 20.0)))
    h = dt / substeps
    nt0 = acc.shape[1]
    n_decay = int(math.ceil(free_decay / h - 1e-9))
    t_rec = dt * np.arange(nt0)
    nt = (nt0 - 1) * substeps + 1 + n_decay
    t = h * np.arange(nt)
    ag = np.zeros((n, nt))
    nfine = (nt0 - 1) * substeps + 1
    for i in range(n):
        ag[i, :nfine] = np.interp(t[:nfine], t_rec, acc[i])
    kep = (1 - r) * k
    fep_y = (1 - r) * fy
    u = np.zeros((n, nt))
    v = np.zeros((n, nt))
    fs = np.zeros((n, nt))
    a_n = -ag[:, 0].copy()                 # m a0 = p0 − c v0 − fs0 with zero initial state
    fep = np.zeros(n)
    e_in = np.zeros(n)
    e_d = np.zeros(n)
    e_h = np.zeros(n)
    a1 = 4 * m / h ** 2 + 2 * c / h
    for j in range(nt - 1):
        un, vn = u[:, j], v[:, j]
        p = -m * ag[:, j + 1]
        x = un.copy()
        for _ in range(max_iter):
            f_tr = fep + kep * (x - un)
            plastic = np.abs(f_tr) > fep_y
            f_new = np.where(plastic, np.sign(f_tr) * fep_y, f_tr)
            acc_x = 4 / h ** 2 * (x - un) - 4 / h * vn - a_n
            vel_x = 2 / h * (x - un) - vn
            res = p - (m * acc_x + c * vel_x + r * k * x + f_new)
            kt = a1 + r * k + np.where(plastic, 0.0, kep)
            dx = res / kt
            x += dx
            if np.all(np.abs(dx) <= tol * (1e-3 + np.abs(x))):
                break
        f_tr = fep + kep * (x - un)
        f_new = np.clip(f_tr, -fep_y, fep_y)
        v1 = 2 / h * (x - un) - vn
        a1n = 4 / h ** 2 * (x - un) - 4 / h * vn - a_n
        du = x - un
        e_in += -m * 0.5 * (ag[:, j] + ag[:, j + 1]) * du
        e_d += c * 0.5 * (vn + v1) * du
        e_h += f_new * (du - (f_new - fep) / kep)     # plastic slip at the yield force
        fep = f_new
        u[:, j + 1], v[:, j + 1], fs[:, j + 1] = x, v1, r * k * x + fep
        a_n = a1n
    e_k = 0.5 * m * v[:, -1] ** 2
    e_s = 0.5 * r * k * u[:, -1] ** 2 + 0.5 * fep ** 2 / kep
    return BatchResponse(t, u, v, fs, e_in, e_d, e_h, e_k, e_s)


def linear_exact(period: float, zeta: float, acc: np.ndarray, dt: float) -> np.ndarray:
    """Exact relative displacement (m) of a linear damped oscillator under a ground acceleration
    linear between samples (Nigam & Jennings 1969; Chopra, *Dynamics of Structures*, §5.2)."""
    wn = 2 * math.pi / period
    wd = wn * math.sqrt(1 - zeta ** 2)
    k = wn ** 2                               # per unit mass
    e = math.exp(-zeta * wn * dt)
    s, co = math.sin(wd * dt), math.cos(wd * dt)
    z = zeta / math.sqrt(1 - zeta ** 2)
    A = e * (z * s + co)
    B = e * s / wd
    C = (2 * zeta / (wn * dt) + e * (((1 - 2 * zeta ** 2) / (wd * dt) - z) * s
                                     - (1 + 2 * zeta / (wn * dt)) * co)) / k
    D = (1 - 2 * zeta / (wn * dt) + e * ((2 * zeta ** 2 - 1) / (wd * dt) * s
                                         + 2 * zeta / (wn * dt) * co)) / k
    A2 = -e * (wn / math.sqrt(1 - zeta ** 2) * s)
    B2 = e * (co - z * s)
    C2 = (-1 / dt + e * ((wn / math.sqrt(1 - zeta ** 2) + z / dt) * s + co / dt)) / k
    D2 = (1 - e * (z * s + co)) / (k * dt)
    p = -np.asarray(acc, dtype=float)
    u = np.zeros(p.size)
    v = 0.0
    for i in range(p.size - 1):
        u[i + 1] = A * u[i] + B * v + C * p[i] + D * p[i + 1]
        v = A2 * u[i] + B2 * v + C2 * p[i] + D2 * p[i + 1]
    return u


# ----------------------------------------------------------------------------- bridge piers

@dataclass(frozen=True, eq=False)
class SeismicResult:
    """Residual pier-top displacements (m): ``residual`` (n_piers,) used for the track (motion
    0 of each pier), ``samples`` (n_piers, n_motions) all motions, ``peak`` likewise."""
    pga_g: float
    record: str
    residual: np.ndarray
    samples: np.ndarray
    peak: np.ndarray
    model: PierModel

    def summary(self) -> dict:
        s = self.samples
        return {"pga_g": self.pga_g, "record": self.record, "n_motions": s.shape[1],
                "mean_residual_m": float(np.mean(s)), "std_residual_m": float(np.std(s)),
                "mean_abs_residual_m": float(np.mean(np.abs(s))),
                "max_abs_residual_m": float(np.max(np.abs(s))),
                "mean_peak_m": float(np.mean(self.peak)),
                "pier_period_s": self.model.period,
                "yield_displacement_m": self.model.yield_displacement}


def pier_residuals(params, pga_g: float, *, record: str = "elcentro", seed: int = 1,
                   n_motions: int = 1, strength_cov: float = 0.1, free_decay: float = 5.0,
                   model: PierModel | None = None,
                   synthetic: SyntheticMotion = SyntheticMotion()) -> SeismicResult:
    """Residual lateral displacement of each of the n_spans − 1 pier tops (m, + = +y)."""
    if record not in RECORDS:
        raise ValueError(f"record {record!r}: expected one of {', '.join(RECORDS)}")
    n_piers = params.n_spans - 1
    base = model or PierModel.from_slab_params(params)
    if n_piers < 1 or pga_g == 0:
        z = np.zeros((max(n_piers, 0), max(n_motions, 1)))
        return SeismicResult(pga_g, record, z[:, 0].copy(), z, z.copy(), base)
    ss = np.random.SeedSequence(seed)
    pier_ss = ss.spawn(n_piers)
    models, motions, dt = [], [], None
    if record == "elcentro":
        gm = load_elcentro(pga_g)
        dt = gm.dt
        for i in range(n_piers):
            z = np.random.default_rng(pier_ss[i]).standard_normal()
            s = math.sqrt(math.log(1 + strength_cov ** 2))
            models.append(base.scaled_strength(math.exp(s * z - 0.5 * s * s)))
            motions.append(gm.acc)
        n_motions = 1
    else:
        dt = synthetic.dt
        for i in range(n_piers):
            for mss in pier_ss[i].spawn(n_motions):
                models.append(base)
                motions.append(synthetic.sample(np.random.default_rng(mss), pga_g).acc)
    resp = simulate(models, np.array(motions), dt, free_decay=free_decay)
    samples = resp.residual.reshape(n_piers, n_motions)
    peak = resp.peak.reshape(n_piers, n_motions)
    return SeismicResult(pga_g, record, samples[:, 0].copy(), samples, peak, base)


__all__ = ["BatchResponse", "GroundMotion", "PierModel", "RECORDS", "SeismicResult",
           "SyntheticMotion", "linear_exact", "load_elcentro", "pier_residuals", "simulate"]
