"""Coupling-error study: explicit and implicit schemes against the converged coupling.

For each macro step h, the reference is the implicit IQN-ILS coupling at that h with a
tight tolerance (converged, it is the monolithic solution of the same discretisation);
every scheme's error is the relative error of its peaks (mid-span displacement and
acceleration, car-body acceleration, minimum wheel load) against it. Reported with the
wall time, the sweeps of the implicit schemes, and failures (instability, contact
loss). ``ttbi coupling-study SCENARIO`` writes a CSV and a plot.
"""
from __future__ import annotations

import logging

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from master.crossing import run
from master.scenario.spec import Scenario

log = logging.getLogger(__name__)

SCHEMES = ("gauss-seidel", "gauss-seidel-extrapolated", "jacobi", "jacobi-extrapolated",
           "aitken", "iqn-ils")
PEAKS = (("peak_mid_z", "max"), ("peak_mid_az", "max"), ("peak_car_az", "max"), ("wheel_Q_min", "min"))


def _peaks(ds) -> dict:
    return {name: float(getattr(ds[name], how)()) for name, how in PEAKS if name in ds}


def coupling_study(scn: Scenario, steps=(2e-3, 1e-3, 5e-4), schemes=SCHEMES,
                   ref_tol: float | None = None) -> list[dict]:
    """Rows (scheme, h, ok, error message, wall s, sweeps, relative peak errors).
    ``ref_tol`` (m): the reference's rail residual; default the scenario's
    ``coupling_tol`` (the 3D vehicle's inner contact iteration limits it to ~1e-9 m)."""
    ref_tol = scn.run.coupling_tol if ref_tol is None else ref_tol
    rows = []
    for h in steps:
        base = replace(scn, run=replace(scn.run, macro_step=h, output_interval=h))
        ref = run(replace(base, run=replace(base.run, coupling="iqn-ils", coupling_tol=ref_tol)),
                  progress=False)
        if not ref.ok:
            log.info(f"h = {h:g} s: the reference did not run: {ref.error}")
            continue
        rp = _peaks(ref.dataset)
        for scheme in schemes:
            res = run(replace(base, run=replace(base.run, coupling=scheme)), progress=False)
            row = {"scheme": scheme, "h": h, "ok": res.ok, "error": "" if res.ok else str(res.error).split("\n")[0],
                   "wall_s": res.wall_time, "sweeps": res.dataset.attrs.get("coupling_iterations", "")}
            p = _peaks(res.dataset) if res.ok else {}
            for name in rp:
                row[name] = abs(p[name] / rp[name] - 1.0) if name in p and rp[name] else math.nan
            rows.append(row)
            errs = ", ".join(f"{k} {row[k]:.2e}" for k in rp)
            log.info(f"h = {h:g} s  {scheme:26s} {'ok ' if res.ok else 'FAILED'} {res.wall_time:6.1f} s  {errs}"
                + ("" if res.ok else f"  ({row['error'][:80]})"))
    return rows


def write_study(rows: list[dict], out_dir: str | Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    keys = ["scheme", "h", "ok", "wall_s", "sweeps"] + [n for n, _ in PEAKS if rows and n in rows[0]] + ["error"]
    csv = out / "coupling_study.csv"
    with csv.open("w") as f:
        f.write(",".join(keys) + "\n")
        for r in rows:
            f.write(",".join(str(r.get(k, "")).replace(",", ";") for k in keys) + "\n")
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, name in zip(axes, ("peak_mid_z", "peak_mid_az")):
        for scheme in dict.fromkeys(r["scheme"] for r in rows):
            pts = [(r["h"], r.get(name, math.nan)) for r in rows if r["scheme"] == scheme and r["ok"]]
            if pts:
                h, e = np.array(pts).T
                ax.loglog(h, np.maximum(e, 1e-16), "o-", label=scheme)
        ax.axhline(1e-3, color="r", ls="--", lw=0.8)
        ax.set_xlabel("macro step h (s)")
        ax.set_ylabel(f"relative error of {name}")
        ax.grid(alpha=0.3, which="both")
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=7)
    fig.tight_layout()
    png = out / "coupling_study.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [csv, png]
