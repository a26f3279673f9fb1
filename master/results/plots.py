"""PNG plots of a crossing: span mid-span responses, wheel forces, car-body accelerations."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no screen on servers and CI
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

CAR_BODY_LIMIT = 1.3  # m/s², car-body acceleration limit quoted by the paper (§3.2)


def _title(ds):
    """The scenario file and the run's status (``ok``, ``suspect: ...``, ``failed: ...``;
    long reasons cut at 110 characters)."""
    status = " ".join(str(ds.attrs.get("status", "")).split())
    status = status if len(status) <= 110 else status[:109] + "…"
    return f"{ds.attrs.get('scenario_file', '')}\nstatus: {status}"


def plot_spans(ds: xr.Dataset, out: Path) -> list[Path]:
    files = []
    t = ds["time"].values
    for kind, (d, a) in {"vertical": ("mid_z", "mid_az"), "lateral": ("mid_y", "mid_ay")}.items():
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
        for i in range(ds.sizes["span"]):
            ax1.plot(t, 1e3 * ds[d][:, i], lw=0.9, label=f"span {i + 1}")
            ax2.plot(t, ds[a][:, i], lw=0.7, label=f"span {i + 1}")
        ax1.set_ylabel(f"{kind} mid-span displacement (mm)")
        ax2.set_ylabel(f"{kind} mid-span acceleration (m/s²)")
        ax2.set_xlabel("time (s)")
        ax1.legend(ncol=5, fontsize=8)
        ax1.grid(alpha=0.3)
        ax2.grid(alpha=0.3)
        files.append(_save(fig, ds, out / f"spans_{kind}.png"))
    return files


def _save(fig, ds: xr.Dataset, path: Path) -> Path:
    """The figure titled with the run's scenario and status, written to ``path`` and closed."""
    fig.suptitle(_title(ds), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_wheels(ds: xr.Dataset, out: Path) -> Path:
    t = ds["time"].values
    nw = ds.sizes["wheel"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    show = sorted({0, 1, nw // 2 - 2 if nw > 4 else 0, nw - 2, nw - 1})
    for k in show:
        ax1.plot(t, -1e-3 * ds["wheel_Fz"][:, k], lw=0.8, label=f"wheel {k + 1}")
        ax2.plot(t, 1e-3 * ds["wheel_Fy"][:, k], lw=0.8, label=f"wheel {k + 1}")
    ax1.set_ylabel("vertical wheel load −Fz (kN)")
    ax2.set_ylabel("lateral force Fy (kN)")
    ax2.set_xlabel("time (s)")
    ax1.legend(ncol=5, fontsize=8)
    ax1.grid(alpha=0.3)
    ax2.grid(alpha=0.3)
    return _save(fig, ds, out / "wheel_forces.png")


def plot_cars(ds: xr.Dataset, out: Path) -> Path:
    t = ds["time"].values
    nc = ds.sizes["car"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for i in sorted({0, nc // 2, nc - 1}):
        ax1.plot(t, ds["car_az"][:, i], lw=0.8, label=f"car {i + 1}")
        ax2.plot(t, ds["car_ay"][:, i], lw=0.8, label=f"car {i + 1}")
    for ax in (ax1, ax2):
        for s in (1, -1):
            ax.axhline(s * CAR_BODY_LIMIT, color="r", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
    ax1.set_ylabel("car-body vertical acc. (m/s²)")
    ax2.set_ylabel("car-body lateral acc. (m/s²)")
    ax2.set_xlabel("time (s)")
    ax1.legend(ncol=3, fontsize=8, title=f"limit ±{CAR_BODY_LIMIT} m/s²", title_fontsize=8)
    return _save(fig, ds, out / "car_body.png")


def plot_all(ds: xr.Dataset, out: str | Path) -> list[Path]:
    out = Path(out)
    if ds.sizes.get("time", 0) < 2:
        return []
    files = plot_spans(ds, out)
    files.append(plot_wheels(ds, out))
    if np.any(ds["car_az"].values) or np.any(ds["car_ay"].values):
        files.append(plot_cars(ds, out))
    return files
