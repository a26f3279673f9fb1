"""``residual_report``: the paper's Fig. 4 from the nonlinear seismic analysis (issue 20).

For each PGA: one main-shock analysis of the transverse slab-track bridge (``bridge_fmu.seismic``,
motion from the scenario's [deformation] record/seed, wave_speed and parameters, the median member
of an ensemble with n_motions > 1, as the crossings use: ``master.excitation.residual``), with the
element histories kept for the hysteresis loops (the result also fills the residual cache the
crossings use), and one of the vertical and of the longitudinal planar model
(``residual_planar``: the same record, × ``analysis.vertical_ratio`` vertically). Writes
``residual.csv`` (pga_g, x, y_left, z_left, y_right, z_right; g, m; one row per PGA and grid
point, 0.25 m over the modelled track; y from the transverse model, z from the vertical one, the
same on both rails of that planar model), ``residual_fig4.png`` (rail lateral residual per PGA),
``residual_hysteresis.png`` (force–deformation loop of the element with the largest slip in each
transverse group that slipped or yielded, per PGA) and ``residual_parts.csv`` /
``residual_parts.md`` (which parts slipped or yielded at each PGA, in each direction; the
longitudinal residual rail displacement and stress; the vertical models' uplift demand).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from bridge_fmu.seismic import rail_shape, residual_planar, residual_rails
from master.excitation.residual import ground_motion, median_member, remember, support_input
from master.scenario.resolve import seismic_params_of, slab_params
from master.scenario.spec import Scenario

DX = 0.25
PART_COLUMNS = ("pga_g", "direction", "part", "n", "n_yielded", "max_plastic_mm", "max_peak_mm",
                "dissipated_kJ")


def _pyplot():
    import matplotlib            # heavy: only when a figure is drawn
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _analyses(scn: Scenario, pgas, record_every: int):
    params, d = slab_params(scn), scn.deformation
    sp = seismic_params_of(d)
    out = []
    for pga in pgas:
        member = 0
        if d.n_motions > 1:      # the crossings' median member (every member cached)
            member = median_member(params, d.record, pga, d.seed, d.n_motions, sp,
                                   d.wave_speed)[1]["ensemble"]["member"]
        gm = ground_motion(d.record, pga, d.seed, member)
        multi = support_input(params, gm, d.wave_speed)
        res = (residual_rails(params, sp, gm.acc, gm.dt, record_every=record_every) if multi is None
               else residual_rails(params, sp, None, gm.dt, record_every=record_every,
                                   support_acc=multi[0], delays=multi[1]))
        remember(params, gm, pga, res, sp, d.wave_speed)
        # the planar models take a uniform input (wave passage is modelled transversely only)
        planar = {c: residual_planar(params, sp, gm.acc, gm.dt, c) for c in ("x", "z")}
        out.append((pga, res, planar))
    return params, out


def _write_csv(path: Path, params, runs) -> None:
    xa, xb = params.x_track
    x = xa + DX * np.arange(int(np.floor((xb - xa) / DX + 1e-9)) + 1)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["pga_g", "x", "y_left", "z_left", "y_right", "z_right"])
        for pga, res, pl in runs:
            yl, yr = rail_shape(res.model, res.analysis.u_res, x)   # 0 off the modelled rails
            z = pl["z"].on_grid(x)
            cols = [yl, z, yr, z]
            for i, xi in enumerate(x):
                w.writerow([f"{pga:g}", f"{xi:.4f}"] + [f"{c[i]:.6e}" for c in cols])


def _plot_fig4(path: Path, params, runs) -> None:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 4))
    for pga, res, _ in runs:
        ax.plot(res.x, 1e3 * res.y_left, label=f"{pga:g} g")
    for s in range(params.n_spans + 1):
        ax.axvline(params.x_bridge + s * params.span_length, color="0.8", lw=0.8, zorder=0)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("residual rail lateral displacement (mm)")
    ax.set_title("Rail irregularity from residual structural deformation (nonlinear analysis)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_loops(path: Path, runs) -> None:
    plt = _pyplot()
    names = sorted({g.name for _, r, _ in runs for g in r.groups if g.n_yielded})
    if not names:
        names = ["bearing_guided"]
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.2), squeeze=False)
    for ax, name in zip(axes[0], names):
        for pga, res, _ in runs:
            g = next(e for e in res.element_groups if e.name == name)
            dh, fh = res.analysis.elem_hist[name]
            i = int(np.argmax(np.abs(g.plastic)))
            ax.plot(1e3 * dh[:, i], 1e-3 * fh[:, i], lw=0.7, label=f"{pga:g} g")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("deformation (mm)")
        ax.set_ylabel("force (kN)")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _write_parts(csv_path: Path, md_path: Path, runs) -> None:
    rows = [{"pga_g": pga, "direction": c} | g.as_row() for pga, res, pl in runs
            for c, groups in (("y", res.groups), ("x", pl["x"].groups),
                              ("z", pl["z"].groups)) for g in groups]
    with open(csv_path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=PART_COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    lines = ["| PGA (g) | max residual rail y (mm) | lateral: slipped / yielded (count, max slip "
             "mm) | longitudinal: rail x (mm), rail stress (MPa), slipped / yielded | vertical: "
             "max residual z (mm), bearing / sliding-layer tension over dead load |",
             "|---|---|---|---|---|"]
    for pga, res, pl in runs:
        lon, ver = pl["x"], pl["z"]
        lines.append(f"| {pga:g} | {1e3 * max(np.max(np.abs(res.y_left)), np.max(np.abs(res.y_right))):.3f} "
                     f"| {_parts(res.groups)} | {1e3 * np.max(np.abs(lon.rail)):.3f}, "
                     f"{1e-6 * np.max(np.abs(lon.rail_stress)):.2f}, {_parts(lon.groups)} "
                     f"| {1e3 * np.max(np.abs(ver.rail)):.2g}, "
                     f"{ver.demand.get('bearing', 0):.2f} / {ver.demand.get('sliding_layer', 0):.1f} |")
    md_path.write_text("\n".join(lines) + "\n")


def _parts(groups) -> str:
    return ", ".join(f"{g.name} ({g.n_yielded}/{g.n}, {1e3 * g.max_plastic:.2f})"
                     for g in groups if g.n_yielded) or "none"


def residual_report(scn: Scenario, pgas, out_dir, *, record_every: int = 8) -> list[Path]:
    """Residual rail deformation at each PGA in ``pgas`` (g) of the scenario's bridge and
    [deformation] motion; writes the files of the module notes into ``out_dir`` and returns
    their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    params, runs = _analyses(scn, [float(p) for p in pgas], record_every)
    paths = [out / "residual.csv", out / "residual_fig4.png", out / "residual_hysteresis.png",
             out / "residual_parts.csv", out / "residual_parts.md"]
    _write_csv(paths[0], params, runs)
    _plot_fig4(paths[1], params, runs)
    _plot_loops(paths[2], runs)
    _write_parts(paths[3], paths[4], runs)
    return paths


__all__ = ["residual_report"]
