"""Scenario glue of the deterministic rail deformation of Eq. 29 (issue 7).

[deformation] keys (``master.scenario.load.DeformationSpec``) → girder creep camber per span
(``master.excitation.creep``: given ``camber`` or ``creep_model`` mc1990/mc2010) and residual lateral
pier-top displacements (``master.excitation.seismic``: ``pga_g`` with ``record`` elcentro/synthetic, or
``pier_offsets`` / ``pier_offsets_file`` given) → the slab-track mapping service
(``bridge_fmu.mapping.rail_deformation``) → both rails' y and z on the irregularity grid → added to
the scenario's [irregularity] profile by ``add_deformation`` (called from
``master.excitation.composite.make_profile``). The deformation is computed once per scenario and grid and cached.

With ``seismic_model = "nonlinear"`` (the default) the seismic part is the rails' residual of the
nonlinear bridge analysis (``master.excitation.residual``, ``bridge_fmu.seismic``; its parameters
``master.scenario.resolve.seismic_params_of``), added on the same grid; with ``seismic_model =
"pier_oscillator"`` it is the pier-top residuals of the pier oscillators, mapped as above.

The mapping uses the slab-track parameters of the scenario (``master.scenario.resolve.slab_params``)
whatever the bridge FMU's ``track``: for ``track = "none"`` (bare girders) the rail deformation of
the slab track is then applied as an irregularity, the cheap setup of the end-to-end comparison.
"""
from __future__ import annotations

import csv
from dataclasses import astuple

import numpy as np

from master.excitation.profiles import GridProfile
from master.scenario.spec import Scenario
from bridge_fmu.mapping import rail_deformation
from master.excitation.creep import GirderCreep
from master.excitation.residual import nonlinear_residual
from master.excitation.seismic import pier_residuals
from master.scenario.resolve import seismic_params_of, slab_params

DX = 0.25          # m, grid of the deformation when the scenario has no irregularity grid
_CACHE: dict = {}


def girder_creep(scn: Scenario):
    """``master.excitation.creep.GirderCreep`` of the scenario (girder values of [bridge], ages/RH of
    [deformation])."""
    d, b = scn.deformation, scn.bridge
    return GirderCreep(span=b.span_length, E=b.girder_E, I=b.girder_Iy, A=b.girder_A,
                       rho=b.girder_rho, rh=d.relative_humidity, cement=d.cement_class,
                       age_prestress=d.age_prestress, age_track=d.age_track,
                       age_service=d.age_service)


def camber_of(scn: Scenario):
    """Mid-span creep camber (m, + up): one value for every span, or (n_spans,)."""
    d = scn.deformation
    if d.camber_per_span:
        return np.asarray(d.camber_per_span, dtype=float)
    if d.creep_model == "none":
        return float(d.camber)
    return float(girder_creep(scn).creep_camber(d.creep_model))


def read_pier_offsets_csv(path, n_spans: int) -> np.ndarray:
    """CSV with a header and columns pier (1..n_spans−1), y (m) [, z (m)] → (n_spans+1, 2)."""
    out = np.zeros((n_spans + 1, 2))
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    for r in rows[1:]:
        i = int(float(r[0]))
        if not 1 <= i <= n_spans - 1:
            raise ValueError(f"{path}: pier {i}: expected 1..{n_spans - 1}")
        out[i, 0] = float(r[1])
        if len(r) > 2 and r[2].strip():
            out[i, 1] = float(r[2])
    return out


def seismic_of(scn: Scenario, params=None):
    """(pier_offsets (n_spans+1, 2) in m, SeismicResult or None): the residual (y, z) of every
    support line (abutments 0) from [deformation]; zeros with the nonlinear model (its residual
    is the rails' own, ``rail_deformation_for``)."""
    d, n = scn.deformation, scn.bridge.n_spans
    offs = np.zeros((n + 1, 2))
    if d.uses_nonlinear:
        return offs, None
    if d.pier_offsets:
        offs[1:-1, 0] = d.pier_offsets
        return offs, None
    if d.pier_offsets_file:
        return read_pier_offsets_csv(d.pier_offsets_file, n), None
    if not d.pga_g:
        return offs, None
    res = pier_residuals(params if params is not None else slab_params(scn), d.pga_g, record=d.record,
                         seed=d.seed, n_motions=d.n_motions, strength_cov=d.strength_cov)
    offs[1:-1, 0] = d.seismic_scale * res.residual
    return offs, res


def _key(scn: Scenario, params, grid) -> tuple:
    d = scn.deformation
    dkey = tuple(tuple(v) if isinstance(v, list) else v for v in astuple(d))
    return dkey, params, grid


def rail_deformation_for(scn: Scenario, x_grid=None, *, camber=None, pier_offsets=None) -> dict:
    """``bridge_fmu.mapping.rail_deformation`` of the scenario's camber and pier offsets (or the
    overrides given), on ``x_grid`` (m, default every 0.25 m over the modelled track)."""
    params = slab_params(scn)
    a = camber_of(scn) if camber is None else camber
    offs = seismic_of(scn, params)[0] if pier_offsets is None else pier_offsets
    bear = None
    if scn.deformation.bearing_offsets:   # lateral only: (n_spans, start/end, (y, z))
        bear = np.zeros((scn.bridge.n_spans, 2, 2))
        bear[:, :, 0] = np.asarray(scn.deformation.bearing_offsets, dtype=float)
    r = rail_deformation(params, girder_camber=a, pier_offsets=offs, x_grid=x_grid,
                         bearing_offsets=bear, camber_shape=scn.deformation.camber_shape)
    if pier_offsets is None and scn.deformation.uses_nonlinear:
        d = scn.deformation
        nl = nonlinear_residual(params, d.record, d.pga_g, d.seed, r["x"], seismic_params_of(d),
                                d.wave_speed, d.n_motions)
        for c in ("y_left", "z_left", "y_right", "z_right"):
            r[c] = r[c] + d.seismic_scale * nl[c]
        r["seismic_summary"] = nl["summary"]
    return r


def deformation_on(scn: Scenario, x0: float, dx: float, n: int) -> GridProfile:
    """The scenario's rail deformation as a GridProfile on the grid x0 + dx·k, k < n (cached)."""
    params = slab_params(scn)
    key = _key(scn, params, (x0, dx, n))
    hit = _CACHE.get(key)
    if hit is None:
        r = rail_deformation_for(scn, x0 + dx * np.arange(n))
        hit = GridProfile(x0, dx, r["y_left"], r["z_left"], r["y_right"], r["z_right"])
        if len(_CACHE) > 8:
            _CACHE.clear()
        _CACHE[key] = hit
    return hit


def add_deformation(scn: Scenario, profile: GridProfile) -> GridProfile:
    """``profile`` + the scenario's rail deformation (Eq. 29); ``profile`` unchanged when
    [deformation] is inactive. On the profile's own grid when it covers the modelled track,
    else on a common grid (spacing min(dx, 0.25 m)) with the profile resampled linearly."""
    if not scn.deformation.active:
        return profile
    xa, xb = slab_params(scn).x_track
    px = profile.x
    # a profile whose grid covers the track keeps its grid even where it is zero (a KLE
    # track at xi = 0): the sum must not jump to another grid, since the linear
    # interpolation of the deformation between grid points is part of the excitation
    # (NPEM's centre point on the DX grid differed by 5 % in mid-span acceleration)
    if px[0] <= xa and px[-1] >= xb:
        return profile + deformation_on(scn, profile.x0, profile.dx, profile.n)
    if profile._is_zero:
        n = int(np.floor((xb - xa) / DX + 1e-9)) + 1
        return deformation_on(scn, xa, DX, n)
    dx = min(profile.dx, DX)
    x0, x1 = min(px[0], xa), max(px[-1], xb)
    n = int(np.ceil((x1 - x0) / dx - 1e-9)) + 1
    x = x0 + dx * np.arange(n)
    rs = [np.interp(x, px, getattr(profile, c), left=0.0, right=0.0)
          for c in ("y_left", "z_left", "y_right", "z_right")]
    return GridProfile(x0, dx, *rs) + deformation_on(scn, x0, dx, n)


# ----------------------------------------------------------------------------- report
