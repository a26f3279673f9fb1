"""A track irregularity read by the vehicle FMU itself, for masters that cannot supply
the irregularity inputs (an external FMI or SSP master).

Vehicle ``config``: ``[track] profile = "file.csv"`` (relative to the config file), a CSV
``x,irr_y,irr_z`` (both rails alike) or ``x,y_left,z_left,y_right,z_right`` (m, uniform
x). The FMU adds it, at each wheel and with speed × slope as rate, to whatever the
master puts on the ``wheel[k].irr_*`` inputs. Same interpolation as the master's
``master.excitation.profiles.GridProfile`` (linear, back to zero over one grid spacing beyond each
end); it is repeated here because the FMU ships only this package.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


class TrackProfile:
    """Irregularity of both rails on a uniform grid; ``evaluate`` at the wheels."""

    def __init__(self, path: str | Path):
        path = Path(path)
        try:
            with path.open(newline="") as f:
                rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
        except OSError as exc:
            raise ValueError(f"[track] profile {path}: {exc.strerror}") from None
        header = [h.strip() for h in rows[0]] if rows else []
        if header not in (["x", "irr_y", "irr_z"], ["x", "y_left", "z_left", "y_right", "z_right"]):
            raise ValueError(f"[track] profile {path}: header must be x,irr_y,irr_z or "
                             f"x,y_left,z_left,y_right,z_right, got {','.join(header)}")
        try:
            data = np.array([[float(v) for v in r] for r in rows[1:]], dtype=float)
        except ValueError as exc:
            raise ValueError(f"[track] profile {path}: non-numeric value ({exc})") from None
        if data.ndim != 2 or len(data) < 2 or not np.all(np.isfinite(data)):
            raise ValueError(f"[track] profile {path}: needs at least 2 finite rows")
        dxs = np.diff(data[:, 0])
        self.dx = float(np.mean(dxs))
        if not (self.dx > 0) or np.max(np.abs(dxs - self.dx)) > 1e-6 * self.dx + 1e-9:
            raise ValueError(f"[track] profile {path}: x must increase uniformly")
        cols = data[:, [1, 2, 1, 2]] if data.shape[1] == 3 else data[:, 1:]
        self.x0, self.n = float(data[0, 0]), len(data)
        table = np.zeros((4, self.n + 4))   # two zero columns each side
        table[:, 2:-2] = cols.T
        self._flat = table.ravel()

    def evaluate(self, x: np.ndarray, speed: float) -> np.ndarray:
        """(4, nw): irr_y, irr_z, irr_vy, irr_vz at wheel positions x (nw,), even index =
        left wheel."""
        nw = x.shape[0]
        w = self.n + 4
        base = np.where(np.arange(nw) % 2 == 0, 0, 2 * w)
        offs = np.stack([base, base + w, base + 1, base + w + 1])
        s = np.clip(x * (1.0 / self.dx) + (2.0 - self.x0 / self.dx), 0.0, self.n + 2.5)
        j = s.astype(np.intp)
        s -= j
        g = self._flat.take(offs + j)
        out = np.empty((4, nw))
        out[2:] = g[2:] - g[:2]
        out[:2] = g[:2] + s * out[2:]
        out[2:] *= speed / self.dx
        return out
