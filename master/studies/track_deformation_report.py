"""``ttbi track-deformation``: the scenario's rail deformation from creep camber and residual
pier-top displacements (CSV + plot), creep and seismic sweeps like the paper's Figs. 5 and 4,
and a JSON summary."""
from __future__ import annotations

import csv
import json
import logging
from pathlib import Path

import numpy as np

from bridge_fmu.mapping import rail_deformation
from master.excitation.creep import MODELS
from master.excitation.seismic import pier_residuals
from master.excitation.track_deformation import camber_of, girder_creep, seismic_of
from master.results.bridge_plots import track_deformation_report
from master.scenario.resolve import slab_params
from master.scenario.spec import Scenario

log = logging.getLogger(__name__)


def _plot_sweep(curves, x, comp, path, title, bridge):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(10, 4))
    for label, r in curves:
        ax.plot(x, 1e3 * r[f"{comp}_left"], label=label)
    for xb in (bridge.bridge_start, bridge.bridge_end):
        ax.axvline(xb, color="k", lw=0.8)
    ax.set_xlim(bridge.bridge_start - 30, bridge.bridge_end + 30)
    ax.set_xlabel("x along the track (m)")
    ax.set_ylabel({"z": "vertical rail deformation (mm)", "y": "lateral rail deformation (mm)"}[comp])
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _write_sweep(curves, path, comp):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["x (m)"] + [f"{label} {comp}_left (m)" for label, _ in curves])
        for i, x in enumerate(curves[0][1]["x"]):
            w.writerow([f"{x:.4f}"] + [f"{r[f'{comp}_left'][i]:.9e}" for _, r in curves])


def report(scn: Scenario, out_dir, *, camber=None, pier_offsets=None) -> list[Path]:
    """``ttbi track-deformation``: the scenario's rail deformation (CSV + plot), a creep sweep
    like the paper's Fig. 5 (vertical, camber 2–10 mm and the scenario's), a seismic sweep like
    its Fig. 4 (lateral, 0.1–0.4 g with the scenario's record and seed) and a JSON summary.
    ``camber`` (m) / ``pier_offsets`` ((n_spans+1, 2) m) override the scenario's keys."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    params = slab_params(scn)
    d = scn.deformation
    a = camber_of(scn) if camber is None else float(camber)
    if pier_offsets is None:
        offs, seis = seismic_of(scn, params)
    else:
        offs, seis = np.asarray(pier_offsets, float), None
    csv_path, png_path, res = track_deformation_report(
        params, girder_camber=a, pier_offsets=offs, out_dir=out, camber_shape=d.camber_shape,
        name="rail_deformation")
    files = [csv_path, png_path]
    summary = {"scenario": scn.path, "camber_m": np.asarray(a, float).tolist(),
               "pier_offsets_y_m": offs[:, 0].tolist(),
               "max_rail_z_m": float(np.max(np.abs(res["z_left"]))),
               "max_rail_y_m": float(np.max(np.abs(res["y_left"])))}
    g = girder_creep(scn)
    summary["creep"] = {"h0_mm": g.h0_mm, "fcm_MPa": g.fcm, "prestress_N": g.prestress_force,
                        "prestress_camber_m": g.prestress_camber(),
                        "self_weight_deflection_m": g.self_weight_deflection(),
                        "elastic_camber_m": g.elastic_camber(),
                        **{f"{m}_phi_track": float(g.phi(m, g.age_track)) for m in MODELS},
                        **{f"{m}_phi_service": float(g.phi(m, g.age_service)) for m in MODELS},
                        **{f"{m}_creep_camber_m": float(g.creep_camber(m)) for m in MODELS}}
    if seis is not None:
        summary["seismic"] = seis.summary()
        summary["seismic"]["samples_m"] = seis.samples.tolist()
    x = res["x"]
    unit = rail_deformation(params, girder_camber=1.0, x_grid=x, camber_shape=d.camber_shape)
    a_max = float(np.max(a))  # the sweep adds the scenario's (largest) camber to 2–10 mm
    amps = sorted({0.002, 0.004, 0.006, 0.008, 0.010, round(a_max, 6)} - {0.0})
    curves = [(f"camber {1e3 * v:.1f} mm", {"x": x, "z_left": v * unit["z_left"]}) for v in amps]
    _plot_sweep(curves, x, "z", out / "creep_sweep.png",
                "Vertical rail deformation for creep cambers (cf. paper Fig. 5)", scn.bridge)
    _write_sweep(curves, out / "creep_sweep.csv", "z")
    files += [out / "creep_sweep.png", out / "creep_sweep.csv"]
    if params.pier_height > 0:
        curves, sweep = [], {}
        for pga in (0.1, 0.2, 0.3, 0.4):
            r = pier_residuals(params, pga, record=d.record, seed=d.seed, n_motions=1,
                               strength_cov=d.strength_cov)
            o = np.zeros((scn.bridge.n_spans + 1, 2))
            o[1:-1, 0] = r.residual
            sweep[f"{pga:.1f}"] = r.residual.tolist()
            curves.append((f"{pga:.1f} g", rail_deformation(params, pier_offsets=o, x_grid=x)))
        summary["seismic_sweep_residual_m"] = sweep
        _plot_sweep(curves, x, "y", out / "seismic_sweep.png",
                    f"Lateral rail deformation after the earthquake ({d.record}, seed {d.seed}; "
                    f"cf. paper Fig. 4)", scn.bridge)
        _write_sweep(curves, out / "seismic_sweep.csv", "y")
        files += [out / "seismic_sweep.png", out / "seismic_sweep.csv"]
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    files.append(out / "summary.json")
    return files
