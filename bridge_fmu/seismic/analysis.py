"""The main-shock analysis of the transverse model and its residual rail deformation (issue 20).

``residual_rails(p, sp, acc, dt, x_grid)``: build ``model.build_model(p, sp)``, integrate the
ground acceleration ``acc`` (m/s², uniform support excitation, y) with ``solver.run`` (record,
free decay, static settle) and return the rails' residual lateral displacement on ``x_grid``
(Hermite interpolation of the rail's u_y, θ_z; 0 outside the modelled rails, where the track
lies on the rigid ground), the parts that slipped or yielded, the energy balance and the CPU
time. The transverse model gives no vertical residual: z_left = z_right = 0.
Only numpy/scipy.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bridge_fmu.beam import hermite
from bridge_fmu.seismic.model import GROUP_LABELS, TransverseModel, build_model
from bridge_fmu.seismic.solver import Analysis, Energy, run


@dataclass
class GroupSummary:
    """What one element group did: counts, the largest plastic slip and force ratio."""
    name: str
    label: str
    n: int
    n_yielded: int
    max_plastic: float          # m, max |plastic slip| at the residual state
    max_peak: float             # m, max |deformation| during the shaking
    max_force_ratio: float      # max |f| / strength at the residual state (0 for inf strength)
    dissipated: float           # J
    x_yielded: list = field(default_factory=list)

    def as_row(self) -> dict:
        return {"part": self.name, "label": self.label, "n": self.n, "n_yielded": self.n_yielded,
                "max_plastic_mm": 1e3 * self.max_plastic, "max_peak_mm": 1e3 * self.max_peak,
                "dissipated_kJ": 1e-3 * self.dissipated}


@dataclass
class SeismicResidual:
    """Residual rail deformation (m) on ``x`` (both rails, y and z), the group summaries, the
    energy balance, CPU time and the raw analysis (histories if requested)."""
    x: np.ndarray
    y_left: np.ndarray
    z_left: np.ndarray
    y_right: np.ndarray
    z_right: np.ndarray
    groups: list
    energy: Energy
    cpu_s: float
    analysis: Analysis
    model: TransverseModel
    element_groups: list = field(default_factory=list)

    def yielded_parts(self) -> list[str]:
        return [g.name for g in self.groups if g.n_yielded]


def hermite_on_grid(x_nodes, y, theta, x_grid) -> np.ndarray:
    """Cubic Hermite interpolation of nodal u_y (m) and θ_z (rad) on equally spaced x_nodes
    (m) at x_grid (m); 0 outside the nodes."""
    x_nodes = np.asarray(x_nodes, dtype=float)
    x_grid = np.asarray(x_grid, dtype=float)
    le = float(x_nodes[1] - x_nodes[0])
    s = (x_grid - x_nodes[0]) / le
    inside = (s >= -1e-9) & (s <= len(x_nodes) - 1 + 1e-9)
    e = np.clip(np.floor(s).astype(int), 0, len(x_nodes) - 2)
    N = hermite(np.clip(s - e, 0.0, 1.0), le)[0]
    vals = np.stack([y[e], theta[e], y[e + 1], theta[e + 1]], axis=-1)
    return np.where(inside, np.sum(N * vals, axis=-1), 0.0)


def rail_nodes(model: TransverseModel, u: np.ndarray) -> dict:
    """The rails' nodal residual: x (m), y_left, th_left, y_right, th_right (m, rad)."""
    d = model.rail_dofs
    return {"x": model.rail_x.copy(), "y_left": u[d[0]], "th_left": u[d[0] + 1],
            "y_right": u[d[1]], "th_right": u[d[1] + 1]}


def rail_shape(model: TransverseModel, u: np.ndarray, x_grid) -> tuple[np.ndarray, np.ndarray]:
    """(y_left, y_right) (m) of displacement vector u on x_grid: cubic Hermite on each rail
    element, 0 outside the modelled rails."""
    r = rail_nodes(model, u)
    return (hermite_on_grid(r["x"], r["y_left"], r["th_left"], x_grid),
            hermite_on_grid(r["x"], r["y_right"], r["th_right"], x_grid))


def summarize(groups) -> list[GroupSummary]:
    out = []
    for g in groups:
        fy = g.strength
        ratio = np.where(np.isfinite(fy) & (fy > 0), np.abs(g.force) / np.where(fy > 0, fy, 1), 0)
        yl = g.yielded
        out.append(GroupSummary(g.name, GROUP_LABELS.get(g.name, g.name), g.n, int(yl.sum()),
                                float(np.max(np.abs(g.plastic), initial=0.0)),
                                float(np.max(g.peak, initial=0.0)),
                                float(np.max(ratio, initial=0.0)), float(np.sum(g.dissipated)),
                                sorted(set(np.round(g.x[yl], 2).tolist()))))
    return out


def residual_rails(p, sp, acc, dt: float, x_grid=None, *, elastic: bool = False,
                   substeps: int | None = None, free_decay: float | None = None,
                   record_every: int = 0) -> SeismicResidual:
    """Residual rail deformation after the ground acceleration ``acc`` (m/s², (nt,), step dt
    s) of the slab-track bridge ``p`` (``SlabParams``) with strengths ``sp``
    (``SeismicParams``), on ``x_grid`` (m; default the rail nodes). ``record_every`` > 0 keeps
    the element (d, f) histories (hysteresis loops) every that many steps."""
    model = build_model(p, sp, elastic=elastic)
    groups = model.new_groups()
    ana = run(model.K, model.M, model.C, model.iota, groups, acc, dt,
              substeps=substeps or sp.analysis_substeps,
              free_decay=sp.analysis_free_decay if free_decay is None else free_decay,
              tol=sp.analysis_newton_tol, max_iter=sp.analysis_max_iter,
              record=np.concatenate([model.girder_dofs[:, model.girder_dofs.shape[1] // 2], model.pier_dofs]).astype(int),
              record_every=record_every)
    x = model.rail_x if x_grid is None else np.asarray(x_grid, dtype=float)
    yl, yr = rail_shape(model, ana.u_res, x)
    z = np.zeros_like(x)
    return SeismicResidual(x, yl, z.copy(), yr, z.copy(), summarize(groups), ana.energy,
                           ana.cpu_s, ana, model, groups)


__all__ = ["GroupSummary", "SeismicResidual", "hermite_on_grid", "rail_nodes", "rail_shape",
           "residual_rails", "summarize"]
