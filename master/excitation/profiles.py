"""Deterministic track irregularity profiles and their evaluation at the wheels.

A profile gives, for each rail, the alignment ``y`` and vertical profile ``z`` (m) as a
function of the track coordinate ``x`` (m); positive means the rail is shifted to +y /
raised (DESIGN.md §2). The master evaluates it at every active wheel each macro step
and passes the values and their time derivatives (speed × slope) to the vehicle.

Outside the range a profile is defined on, the irregularity is zero (a wheel there
runs on the nominal track), reached linearly over one grid spacing; this is
documented in the README scenario reference.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True, eq=False)
class GridProfile:
    """Track irregularity on a uniform grid.

    ``x0`` (m) is the first grid point, ``dx`` (m) the spacing; ``y_left``, ``z_left``,
    ``y_right``, ``z_right`` are arrays of shape (n,) in m: alignment and vertical
    profile of each rail, positive = rail shifted to +y / raised. Between grid points
    the profile is linear (so its slope is piecewise constant); beyond each end it
    returns linearly to zero over one grid spacing and is zero farther out.
    """

    x0: float
    dx: float
    y_left: np.ndarray
    z_left: np.ndarray
    y_right: np.ndarray
    z_right: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.y_left)
        if not (self.dx > 0):
            raise ValueError(f"GridProfile: dx must be > 0, got {self.dx}")
        for name in ("y_left", "z_left", "y_right", "z_right"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (n,):
                raise ValueError(f"GridProfile: {name} has shape {arr.shape}, expected ({n},)")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"GridProfile: {name} contains non-finite values")
            object.__setattr__(self, name, arr)
        if n < 2:
            raise ValueError("GridProfile: needs at least 2 grid points")
        # Stack as (4, n): rows y_left, z_left, y_right, z_right, padded with two zero
        # columns each side so that out-of-range wheels read zero with one gather.
        table = np.zeros((4, n + 4))
        table[:, 2:-2] = [self.y_left, self.z_left, self.y_right, self.z_right]
        object.__setattr__(self, "_table", table)
        object.__setattr__(self, "_flat", table.ravel())
        object.__setattr__(self, "_buffers", {})
        object.__setattr__(self, "_is_zero", not np.any(table))

    @property
    def n(self) -> int:
        return len(self.y_left)

    @property
    def x(self) -> np.ndarray:
        """Grid coordinates (m), shape (n,)."""
        return self.x0 + self.dx * np.arange(self.n)

    @classmethod
    def zero(cls) -> "GridProfile":
        z = np.zeros(2)
        return cls(0.0, 1.0, z, z, z, z)

    @classmethod
    def from_function(cls, fun, x_start: float, x_end: float, dx: float) -> "GridProfile":
        """Sample ``fun(x) -> (y_left, z_left, y_right, z_right)`` on a grid."""
        n = int(round((x_end - x_start) / dx)) + 1
        x = x_start + dx * np.arange(n)
        yl, zl, yr, zr = (np.broadcast_to(np.asarray(a, float), x.shape) for a in fun(x))
        return cls(x_start, dx, yl.copy(), zl.copy(), yr.copy(), zr.copy())

    def __add__(self, other: "GridProfile") -> "GridProfile":
        """Sum of two profiles on the same grid (e.g. random part + creep + seismic)."""
        if (other.n, other.x0, other.dx) != (self.n, self.x0, self.dx):
            raise ValueError("GridProfile: can only add profiles on the same grid")
        return GridProfile(self.x0, self.dx, self.y_left + other.y_left,
                           self.z_left + other.z_left, self.y_right + other.y_right,
                           self.z_right + other.z_right)

    def evaluate(self, x: np.ndarray, speed: float, out: np.ndarray | None = None) -> np.ndarray:
        """Irregularity at wheels.

        ``x``: wheel positions (m), shape (n_wheels,), slot order (index 2a = left wheel
        of axle a, 2a+1 = right wheel). ``speed``: m/s. Returns an array (4, n_wheels):
        rows irr_y, irr_z, irr_vy, irr_vz (m, m/s), with velocities = speed × slope.
        Writes into ``out`` if given.
        """
        nw = x.shape[0]
        if out is None:
            out = np.empty((4, nw))
        if self._is_zero:
            out[:] = 0.0
            return out
        buf = self._buffers.get(nw)
        if buf is None:  # per wheel count: flat-table offsets of each wheel's rail rows
            w = self.n + 4  # row stride of the padded table
            base = np.where(np.arange(nw) % 2 == 0, 0, 2 * w)
            # gather rows: y at i, z at i, y at i+1, z at i+1
            offs = np.stack([base, base + w, base + 1, base + w + 1]).astype(np.intp)
            buf = self._buffers[nw] = (offs, np.empty((4, nw), dtype=np.intp), np.empty(nw),
                                       np.empty(nw))
        offs, idx, s, i = buf
        # grid coordinate shifted by the two leading zero columns: ≥ 0 after the clip, so
        # truncation is the floor; far-away wheels land in the zero padding
        np.multiply(x, 1.0 / self.dx, out=s)
        s += 2.0 - self.x0 / self.dx
        np.clip(s, 0.0, self.n + 2.5, out=s)
        j = s.astype(np.intp)
        s -= j                                    # fractional position in the interval
        np.add(offs, j, out=idx)
        g = self._flat.take(idx)                  # (4, nw): y0, z0, y1, z1
        d = np.subtract(g[2:], g[:2], out=out[2:])
        np.multiply(d, s, out=out[:2])
        out[:2] += g[:2]
        d *= speed / self.dx
        return out


def bump_profile(x_center: float, length: float, depth: float, dx: float = 0.01,
                 direction: str = "z") -> GridProfile:
    """A cosine bump (depth > 0 raises the rail) of the given length on both rails.

    r(x) = depth·(1 − cos(2π(x − x_center + length/2)/length))/2 on
    [x_center − length/2, x_center + length/2]; ``direction`` "z" (vertical) or "y".
    """
    if length <= 0:
        raise ValueError(f"bump length must be > 0, got {length}")
    x_start = x_center - length / 2

    def fun(x):
        r = depth * 0.5 * (1.0 - np.cos(2 * np.pi * (x - x_start) / length))
        zero = np.zeros_like(x)
        return (r, zero, r, zero) if direction == "y" else (zero, r, zero, r)

    return GridProfile.from_function(fun, x_start, x_start + length, min(dx, length / 20))


def harmonic_profile(wavelength: float, amplitude: float, x_start: float, x_end: float,
                     dx: float | None = None, direction: str = "z") -> GridProfile:
    """r(x) = amplitude·sin(2π(x − x_start)/wavelength) on both rails over [x_start, x_end]."""
    if wavelength <= 0:
        raise ValueError(f"wavelength must be > 0, got {wavelength}")
    dx = dx or wavelength / 200

    def fun(x):
        r = amplitude * np.sin(2 * np.pi * (x - x_start) / wavelength)
        zero = np.zeros_like(x)
        return (r, zero, r, zero) if direction == "y" else (zero, r, zero, r)

    return GridProfile.from_function(fun, x_start, x_end, dx)


def ramp_profile(x_start: float, length: float, height: float, dx: float = 0.01,
                 x_end: float | None = None, direction: str = "z") -> GridProfile:
    """A linear ramp from 0 to ``height`` over [x_start, x_start + length], then constant
    to ``x_end`` (default: 10 lengths later), both rails."""
    if length <= 0:
        raise ValueError(f"ramp length must be > 0, got {length}")
    x_end = x_start + 10 * length if x_end is None else x_end

    def fun(x):
        r = height * np.clip((x - x_start) / length, 0.0, 1.0)
        zero = np.zeros_like(x)
        return (r, zero, r, zero) if direction == "y" else (zero, r, zero, r)

    return GridProfile.from_function(fun, x_start, x_end, min(dx, length / 20))


def read_profile_csv(path: str | Path) -> GridProfile:
    """Read a profile file with header ``x,irr_y,irr_z`` (both rails alike) or
    ``x,y_left,z_left,y_right,z_right`` (m). ``x`` must be uniformly spaced and increasing.
    Raises ValueError naming the file and the line of the first problem found."""
    path = Path(path)
    with path.open(newline="") as f:
        rows = list(csv.reader(line for line in f if not line.lstrip().startswith("#")))
    if not rows:
        raise ValueError(f"{path}: empty profile file")
    header = [h.strip() for h in rows[0]]
    both = ["x", "irr_y", "irr_z"]
    sides = ["x", "y_left", "z_left", "y_right", "z_right"]
    if header not in (both, sides):
        raise ValueError(f"{path}: header must be {','.join(both)} or {','.join(sides)}, got {','.join(header)}")
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
    except ValueError as exc:
        raise ValueError(f"{path}: non-numeric value ({exc})") from None
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != len(header):
        raise ValueError(f"{path}: needs at least 2 rows of {len(header)} columns")
    x = data[:, 0]
    dxs = np.diff(x)
    if np.any(dxs <= 0):
        bad = int(np.argmax(dxs <= 0)) + 3
        raise ValueError(f"{path}: x must increase (line {bad})")
    dx = float(np.mean(dxs))
    if np.max(np.abs(dxs - dx)) > 1e-6 * max(dx, 1e-12) + 1e-9:
        raise ValueError(f"{path}: x must be uniformly spaced (spacing varies from {dxs.min()} to {dxs.max()} m)")
    if header == both:
        return GridProfile(float(x[0]), dx, data[:, 1], data[:, 2], data[:, 1], data[:, 2])
    return GridProfile(float(x[0]), dx, data[:, 1], data[:, 2], data[:, 3], data[:, 4])


class WheelIrregularity:
    """The irregularity at every wheel for macro step n, from known kinematics.

    Wheels move at the contract's constant speed, x_k(n) = x_k(0) + v·h·n, so the
    values for a block of ``chunk`` future steps are evaluated in one vectorised call
    and each macro step only reads a column: about 1 µs per step for 64 wheels instead
    of a dozen numpy calls (the profile is linear between grid points either way, so
    the values are the same as ``profile.evaluate`` at x_k(n) to round-off).
    """

    def __init__(self, profile: GridProfile, x0: np.ndarray, speed: float, h: float, chunk: int = 512):
        self.profile, self.x0, self.speed, self.h = profile, np.asarray(x0, float), float(speed), float(h)
        self.chunk = int(chunk)
        self._c0 = None
        self._block = None

    def at(self, n: int) -> np.ndarray:
        """(4, nw): irr_y, irr_z, irr_vy, irr_vz at step n (a view; do not modify)."""
        c0 = self._c0
        if c0 is None or not (c0 <= n < c0 + self.chunk):
            c0 = self._c0 = n
            steps = (c0 + np.arange(self.chunk)) * (self.speed * self.h)
            x = (steps[:, None] + self.x0[None, :]).ravel()      # (chunk·nw,), wheel-minor
            self._block = self.profile.evaluate(x, self.speed).reshape(4, self.chunk, -1)
        return self._block[:, n - c0, :]
