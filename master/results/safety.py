"""The running-safety results of a crossing (``master.cosim.safety.SafetyRecorder``):
summary, report lines and the ``safety.png`` plot."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from master.cosim.safety import CRITERIA, LABELS

def summary(ds: xr.Dataset) -> dict:
    """Peaks and first exceedances of a run's dataset (with SafetyRecorder results)."""
    out = {"max_qp": float(np.nanmax(ds["peak_qp"].values)),
           "max_qp_wheel": int(np.nanargmax(ds["peak_qp"].values)) + 1,
           "max_dpp": float(np.nanmax(ds["peak_dpp"].values)),
           "max_dpp_wheel": int(np.nanargmax(ds["peak_dpp"].values)) + 1,
           "max_car_az": float(ds["peak_car_az"].max()), "max_car_ay": float(ds["peak_car_ay"].max())}
    for name in CRITERIA:
        out[f"limit_{name}"] = float(ds.attrs[f"limit_{name}"])
        out[f"exceeded_{name}"] = bool(ds.attrs[f"exceeded_{name}"])
        out[f"first_{name}"] = ([float(ds.attrs[f"first_{name}_time_s"]), int(ds.attrs[f"first_{name}_index"]),
                                 float(ds.attrs[f"first_{name}_value"])] if ds.attrs[f"exceeded_{name}"]
                                else None)
    return out


def report_lines(ds: xr.Dataset) -> list[str]:
    """Human-readable lines of ``summary`` for the CLI."""
    s = summary(ds)
    lines = [f"max Q/P {s['max_qp']:.4f} (wheel {s['max_qp_wheel']}, limit {s['limit_qp']}); "
             f"max ΔP/P {s['max_dpp']:.4f} (wheel {s['max_dpp_wheel']}, limit {s['limit_dpp']})"]
    for name in CRITERIA:
        hit = s[f"first_{name}"]
        what = "car" if name.startswith("car") else "wheel"
        lines.append(f"  {LABELS[name]}: " + (f"first exceeds {s[f'limit_{name}']} at t = {hit[0]:.4f} s, "
                                              f"{what} {hit[1]} ({hit[2]:.4f})" if hit else
                                              f"within {s[f'limit_{name}']}"))
    return lines


def plot_safety(ds: xr.Dataset, out_dir) -> Path:
    """safety.png: envelopes over the wheels / cars of Q/P, ΔP/P, car-body az, ay with limits."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = ds["time"].values
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(9, 9))
    series = {"qp": ds["qp"].max("wheel"), "dpp": ds["dpp"].max("wheel"),
              "car_az": abs(ds["car_az"]).max("car"), "car_ay": abs(ds["car_ay"]).max("car")}
    for ax, name in zip(axes, CRITERIA):
        ax.plot(t, series[name].values, lw=0.8)
        ax.axhline(ds.attrs[f"limit_{name}"], color="r", ls="--", lw=1, label="limit")
        if ds.attrs[f"exceeded_{name}"]:
            ax.axvline(ds.attrs[f"first_{name}_time_s"], color="r", lw=0.6)
        ax.set_ylabel(name)
        ax.set_title(LABELS[name] + " (max over wheels / cars)", fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    path = Path(out_dir) / "safety.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
