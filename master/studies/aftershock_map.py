"""Aftershock maps (``ttbi aftershock-map``): one crossing per speed × aftershock PGA.

:func:`aftershock_map` runs one crossing per (speed, PGA) point, saves each point as JSON as
soon as it is done (resumable: finished points are not rerun), and writes the maps of the
maximum Q/P and ΔP/P over speed × PGA (CSV, NetCDF, PNG) — ``ttbi aftershock-map``.
"""
from __future__ import annotations

import logging

import json
import math
import os
import time as _time
from dataclasses import replace
from pathlib import Path

import numpy as np
import xarray as xr

from master.crossing import run
from master.results.safety import summary

log = logging.getLogger(__name__)


def _point_scenario(scn, speed_kmh: float, pga_g: float, n_cars: int | None):
    v = replace(scn.vehicle, speed=speed_kmh / 3.6, **({} if n_cars is None else {"n_cars": n_cars}))
    a = replace(scn.aftershock, pga_g=float(pga_g), safety_indices=True)
    name = f"{scn.run.name}_v{speed_kmh:g}_pga{pga_g:g}"
    return replace(scn, vehicle=v, aftershock=a, run=replace(scn.run, name=name))


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)             # atomic: a killed run never leaves half a point


def aftershock_map(scn, speeds_kmh, pgas_g, out_dir, *, n_cars: int | None = None,
                   resume: bool = True) -> dict:
    """Max Q/P, ΔP/P and car-body accelerations over speed (km/h) × aftershock PGA (g).

    One crossing per point (``master.crossing.run`` of the scenario with [vehicle] speed and
    [aftershock] pga_g replaced; ``n_cars`` overrides [vehicle] n_cars). Each point is
    written to ``<out>/points/<name>.json`` when done; with ``resume`` existing points are
    read instead of rerun. Returns {"points": [...], "files": [...]}.
    """
    out = Path(out_dir)
    (out / "points").mkdir(parents=True, exist_ok=True)
    grid = [(float(v), float(a)) for v in speeds_kmh for a in pgas_g]
    points, t_all = [], _time.perf_counter()
    for i, (v, a) in enumerate(grid, 1):
        ps = _point_scenario(scn, v, a, n_cars)
        f = out / "points" / f"{ps.run.name}.json"
        if resume and f.exists():
            pt = json.loads(f.read_text())
            log.info(f"[{i}/{len(grid)}] {v:g} km/h, {a:g} g: done before (resumed)")
        else:
            log.info(f"[{i}/{len(grid)}] {v:g} km/h, {a:g} g: running ...")
            res = run(ps, progress=False)
            pt = {"speed_kmh": v, "pga_g": a, "ok": res.ok, "wall_time_s": res.wall_time,
                  "error": None if res.ok else str(res.error)}
            if "peak_qp" in res.dataset:
                pt.update(summary(res.dataset))
            _write_json(f, pt)
        points.append(pt)
        if "max_qp" in pt:
            log.info(f"    max Q/P {pt['max_qp']:.4f}, max ΔP/P {pt['max_dpp']:.4f}, car az "
                f"{pt['max_car_az']:.3f}, ay {pt['max_car_ay']:.3f} m/s² ({pt['wall_time_s']:.1f} s)"
                + ("" if pt["ok"] else f"; stopped early: {pt['error']}"))
    files = _write_maps(points, speeds_kmh, pgas_g, out)
    log.info(f"{len(grid)} points in {_time.perf_counter() - t_all:.1f} s; wrote " + ", ".join(map(str, files)))
    return {"points": points, "files": files}


def _write_maps(points, speeds, pgas, out: Path) -> list[Path]:
    speeds, pgas = [float(v) for v in speeds], [float(a) for a in pgas]
    keys = ("max_qp", "max_dpp", "max_car_az", "max_car_ay")
    arr = {k: np.full((len(speeds), len(pgas)), np.nan) for k in keys}
    for p in points:
        i, j = speeds.index(p["speed_kmh"]), pgas.index(p["pga_g"])
        for k in keys:
            arr[k][i, j] = p.get(k, math.nan)
    ds = xr.Dataset({k: (("speed_kmh", "pga_g"), arr[k]) for k in keys},
                    coords={"speed_kmh": speeds, "pga_g": pgas})
    nc, csv = out / "map.nc", out / "map.csv"
    ds.to_netcdf(nc)
    with csv.open("w") as fh:
        fh.write("speed_kmh,pga_g,ok,max_qp,max_dpp,max_car_az,max_car_ay,first_qp_time_s,"
                 "first_qp_wheel,first_dpp_time_s,first_dpp_wheel,wall_time_s\n")
        for p in points:
            fq, fd = p.get("first_qp"), p.get("first_dpp")
            fh.write(",".join(str(x) for x in (
                p["speed_kmh"], p["pga_g"], int(p["ok"]), *(f"{p.get(k, math.nan):.6g}" for k in keys),
                fq[0] if fq else "", fq[1] if fq else "", fd[0] if fd else "", fd[1] if fd else "",
                f"{p['wall_time_s']:.1f}")) + "\n")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    lim = {"max_qp": points[0].get("limit_qp", 0.8) if points else 0.8,
           "max_dpp": points[0].get("limit_dpp", 0.6) if points else 0.6}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, k, title in zip(axes, ("max_qp", "max_dpp"), ("max Q/P", "max ΔP/P")):
        im = ax.imshow(arr[k], origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(pgas)), [f"{a:g}" for a in pgas])
        ax.set_yticks(range(len(speeds)), [f"{v:g}" for v in speeds])
        ax.set_xlabel("aftershock PGA (g)")
        ax.set_ylabel("speed (km/h)")
        ax.set_title(f"{title} (limit {lim[k]:g}; * = exceeded)")
        for i in range(len(speeds)):
            for j in range(len(pgas)):
                val = arr[k][i, j]
                if math.isfinite(val):
                    ax.text(j, i, f"{val:.3f}{'*' if val > lim[k] else ''}", ha="center",
                            va="center", color="w", fontsize=9)
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    png = out / "map.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [csv, nc, png]
