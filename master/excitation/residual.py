"""Residual rail deformation of the main shock from the nonlinear bridge analysis (issue 20).

The scenario's [deformation] keys (``record`` elcentro/synthetic, ``pga_g``, ``seed``) give one
ground motion, applied uniformly at every support in y (or delayed support by support with
``wave_speed``; ``n_motions`` > 1: the median member of a synthetic ensemble): El Centro 1940
N–S scaled to the PGA (``master.excitation.seismic.load_elcentro``) or the first seeded Kanai–Tajimi/Clough–Penzien
sample of ``SeedSequence(seed)`` (``SyntheticMotion``; the pier-oscillator model gives every pier
its own sample, a uniform excitation needs one). ``bridge_fmu.seismic.residual_rails`` runs the
transverse slab-track model (parameters: the scenario's ``SlabParams`` and
``bridge_fmu/seismic_params.toml``) and returns the rails' residual y (z = 0: transverse model)
straight from the model, no second mapping. Results are cached per (bridge parameters, seismic
parameters, motion, PGA): in a dict keyed by their sha256 and as ``<hash>.npz`` under the user's
cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``, ``ttbi/residual/``; ``TTBI_NO_DISK_CACHE=1``
turns the disk cache off). The vertical planar model (``residual_planar``, run by ``ttbi
residual``) has no mechanism that leaves a vertical offset (no friction or yielding vertically; a
bearing that lifts off sits down again): z = 0 here.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from bridge_fmu.seismic import (SeismicParams, hermite_on_grid, params_key, rail_nodes,
                                residual_rails, seismic_params)
from master.excitation.ground_motion import baseline_corrected, wave_delays
from master.excitation.seismic import GroundMotion, SyntheticMotion, load_elcentro

_MEMO: dict = {}
COLUMNS = ("y_left", "z_left", "y_right", "z_right")


def ground_motion(record: str, pga_g: float, seed: int = 1, member: int = 0) -> GroundMotion:
    """The uniform main-shock motion (m/s²) of [deformation] record / pga_g / seed; ``member``
    k of a synthetic ensemble is the k-th child of ``SeedSequence(seed)`` (member 0 is the
    single motion of n_motions = 1)."""
    if record == "elcentro":
        return load_elcentro(pga_g)
    if record == "synthetic":
        ss = np.random.SeedSequence(seed).spawn(member + 1)[member]
        return SyntheticMotion().sample(np.random.default_rng(ss), pga_g)
    raise ValueError(f"record {record!r}: expected 'elcentro' or 'synthetic'")


def cache_dir() -> Path | None:
    if os.environ.get("TTBI_NO_DISK_CACHE"):
        return None
    root = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(root) / "ttbi" / "residual"


def _load(path: Path):
    try:
        with np.load(path, allow_pickle=False) as z:
            nodes = {k: z[k] for k in ("x", "y_left", "th_left", "y_right", "th_right")}
            return nodes, json.loads(str(z["summary"]))
    except (OSError, KeyError, ValueError):
        return None


def _save(path: Path, nodes: dict, summary: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, summary=json.dumps(summary), **nodes)
        os.replace(tmp, path)
    except OSError:
        pass


def summary_of(res, gm: GroundMotion, pga_g: float) -> dict:
    """The JSON-able summary of a ``bridge_fmu.seismic.SeismicResidual``."""
    return {"pga_g": pga_g, "record": gm.name, "cpu_s": res.cpu_s,
            "energy_error": res.energy.error,
            "groups": [g.as_row() | {"x_yielded": g.x_yielded} for g in res.groups]}


def support_input(params, gm: GroundMotion, wave_speed: float):
    """(support_acc (n_spans + 1, nt) m/s², delays (n_spans + 1,) s) of the wave-passage input
    of ``gm`` (baseline-corrected) at the bridge's support lines; None for wave_speed = 0."""
    if not wave_speed:
        return None
    x = params.x_bridge + params.span_length * np.arange(params.n_spans + 1)
    acc = baseline_corrected(gm).acc
    return np.tile(acc, (x.size, 1)), wave_delays(x, wave_speed)


def _key(params, sp, gm, pga_g, wave_speed):
    extra = (wave_speed,) if wave_speed else ()     # uniform: the keys of earlier versions
    return params_key(params, sp, np.asarray(gm.acc, dtype=float), gm.dt, pga_g, *extra)


def remember(params, gm: GroundMotion, pga_g: float, res, sp: SeismicParams | None = None,
             wave_speed: float = 0.0):
    """Put an analysis done elsewhere (e.g. with histories) into the caches."""
    sp = sp or seismic_params()
    key = _key(params, sp, gm, pga_g, wave_speed)
    hit = (rail_nodes(res.model, res.analysis.u_res), summary_of(res, gm, pga_g))
    _MEMO[key] = hit
    folder = cache_dir()
    if folder is not None:
        _save(folder / f"{key}.npz", *hit)
    return hit


def nodal_residual(params, gm: GroundMotion, pga_g: float, sp: SeismicParams | None = None,
                   wave_speed: float = 0.0):
    """(rail nodes dict, summary dict) of one analysis (uniform, or wave passage at
    ``wave_speed`` m/s), cached in memory and on disk."""
    sp = sp or seismic_params()
    key = _key(params, sp, gm, pga_g, wave_speed)
    hit = _MEMO.get(key)
    folder = cache_dir()
    if hit is None and folder is not None:
        hit = _load(folder / f"{key}.npz")
    if hit is None:
        multi = support_input(params, gm, wave_speed)
        res = (residual_rails(params, sp, gm.acc, gm.dt) if multi is None else
               residual_rails(params, sp, None, gm.dt, support_acc=multi[0], delays=multi[1]))
        hit = (rail_nodes(res.model, res.analysis.u_res), summary_of(res, gm, pga_g))
        if folder is not None:
            _save(folder / f"{key}.npz", *hit)
    if len(_MEMO) > 32:
        _MEMO.clear()
    _MEMO[key] = hit
    return hit


def _max_abs_y(nodes: dict) -> float:
    return float(max(np.abs(nodes["y_left"]).max(), np.abs(nodes["y_right"]).max()))


def median_member(params, record: str, pga_g: float, seed: int, n_motions: int,
                  sp: SeismicParams | None = None, wave_speed: float = 0.0):
    """(rail nodes, summary) of the median member of an ensemble of ``n_motions`` seeded
    synthetic motions: the member whose largest residual |y| of the rails is the median (the
    lower one for an even count). One record's residual is the net of many slips and is not
    monotone in PGA (docs/seismic.md); the median member is the ensemble's representative
    residual shape, as records are chosen for the median in performance-based earthquake
    engineering (e.g. FEMA P-58-1, 2012, §5.2.3 and Appendix E). Every member is cached."""
    runs = [nodal_residual(params, ground_motion(record, pga_g, seed, k), pga_g, sp, wave_speed)
            for k in range(n_motions)]
    peaks = np.array([_max_abs_y(nodes) for nodes, _ in runs])
    pick = int(np.argsort(peaks, kind="stable")[(n_motions - 1) // 2])
    nodes, summary = runs[pick]
    summary = dict(summary) | {"ensemble": {"n_motions": n_motions, "member": pick,
                                            "max_abs_y": peaks.tolist()}}
    return nodes, summary


def nonlinear_residual(params, record: str, pga_g: float, seed: int, x_grid,
                       sp: SeismicParams | None = None, wave_speed: float = 0.0,
                       n_motions: int = 1) -> dict:
    """The rails' residual on x_grid (m): dict of x, y_left, z_left, y_right, z_right (m) and
    the analysis ``summary`` (parts that slipped/yielded, energy error, CPU time); uniform
    input, or wave passage at ``wave_speed`` (m/s, ≠ 0); ``n_motions`` > 1 (synthetic): the
    median member of that ensemble (:func:`median_member`)."""
    x_grid = np.asarray(x_grid, dtype=float)
    out = {"x": x_grid}
    if not pga_g:
        out.update({c: np.zeros(x_grid.size) for c in COLUMNS})
        out["summary"] = {"pga_g": 0.0, "groups": []}
        return out
    if n_motions > 1:
        nodes, summary = median_member(params, record, pga_g, seed, n_motions, sp, wave_speed)
    else:
        nodes, summary = nodal_residual(params, ground_motion(record, pga_g, seed), pga_g, sp,
                                        wave_speed)
    for side in ("left", "right"):
        out[f"y_{side}"] = hermite_on_grid(nodes["x"], nodes[f"y_{side}"], nodes[f"th_{side}"],
                                           x_grid)
        out[f"z_{side}"] = np.zeros(x_grid.size)
    out["summary"] = summary
    return out


__all__ = ["COLUMNS", "cache_dir", "ground_motion", "median_member", "nodal_residual",
           "nonlinear_residual", "remember", "summary_of", "support_input"]
