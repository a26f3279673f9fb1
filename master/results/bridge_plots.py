"""Plots and report files of the bridge model's services (kept out of the model package).

``bridge_fmu`` returns data only (``bridge_fmu.mapping.rail_deformation`` and
``rail_deformation_table``, ``bridge_fmu.slab.mode_report``); this module draws and writes it:

* ``plot_rail_deformation(result, path=None, title=...)`` → matplotlib Figure (PNG if path);
* ``write_rail_deformation_csv(result, path)`` → the CSV of a ``rail_deformation`` result;
* ``track_deformation_report(params, ...)`` → (csv_path, png_path, result): computes the rail
  deformation and writes both files (``ttbi track-deformation``);
* ``write_mode_report(model, path, n=20)`` → the mode table (mode, f_Hz, type) as CSV
  (``ttbi bridge-modes``); returns ``mode_report(model, n)``.
"""
from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bridge_fmu.mapping import rail_deformation, rail_deformation_table  # noqa: E402
from bridge_fmu.slab import MODE_COLUMNS, SlabParams, SlabTrackBridge, mode_report  # noqa: E402


def plot_rail_deformation(result: dict, path=None, title: str = "Rail deformation"):
    """Plot a ``rail_deformation`` result (vertical and lateral, both rails, and the girder);
    save to ``path`` (PNG) if given. Returns the matplotlib Figure."""
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(10, 6))
    x = result["x"]
    for ax, comp in zip(axes, ("z", "y")):
        ax.plot(x, 1e3 * result[f"girder_{comp}"], "k:", lw=1, label="girder (imposed)")
        ax.plot(x, 1e3 * result[f"{comp}_left"], label="left rail")
        ax.plot(x, 1e3 * result[f"{comp}_right"], "--", label="right rail")
        ax.set_ylabel({"z": "vertical z (mm)", "y": "lateral y (mm)"}[comp])
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best")
    axes[0].set_title(title)
    axes[1].set_xlabel("x along the track (m)")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig


def write_rail_deformation_csv(result: dict, path) -> Path:
    """Write a ``rail_deformation`` result as CSV (columns x, y_left, z_left, y_right,
    z_right, girder_y, girder_z; m, 9 significant digits). Returns the path."""
    header, rows = rail_deformation_table(result)
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow([f"{v:.9e}" for v in row])
    return path


def track_deformation_report(params: SlabParams, girder_camber=None, pier_offsets=None,
                             x_grid=None, out_dir=".", *, bearing_offsets=None,
                             camber_shape: str = "parabolic", name: str = "rail_deformation"):
    """Compute ``rail_deformation`` and write ``<name>.csv`` (columns x, y_left, z_left,
    y_right, z_right, girder_y, girder_z; m) and ``<name>.png`` into out_dir.
    Returns (csv_path, png_path, result)."""
    res = rail_deformation(params, girder_camber, pier_offsets, x_grid,
                           bearing_offsets=bearing_offsets, camber_shape=camber_shape)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = write_rail_deformation_csv(res, out / f"{name}.csv")
    png_path = out / f"{name}.png"
    fig = plot_rail_deformation(res, png_path)
    plt.close(fig)
    return csv_path, png_path, res


def write_mode_report(model: SlabTrackBridge, path, n: int = 20) -> list[tuple[float, str]]:
    """Write ``mode_report(model, n)`` as CSV (mode, f_Hz, type) to path; returns the list."""
    rep = mode_report(model, n)
    with open(path, "w") as fh:
        fh.write(",".join(MODE_COLUMNS) + "\n")
        for i, (f, kind) in enumerate(rep, 1):
            fh.write(f"{i},{f:.6f},{kind}\n")
    return rep


__all__ = ["plot_rail_deformation", "track_deformation_report", "write_mode_report",
           "write_rail_deformation_csv"]
