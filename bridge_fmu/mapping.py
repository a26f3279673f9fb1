"""Static mapping of bridge deformation to rail deformation (the paper's "mapping relationship").

An imposed girder deformation — a creep camber per span and/or rigid-body displacements of the
girder ends from residual (permanent) pier-top and bearing displacements — is applied to ALL
girder DOFs of the slab-track model (``slab.SlabTrackBridge``); the track layers (rails, slab,
base plate, approach track) are then solved statically, ``K_tt u_t = −K_tg u_g``. The track's
reaction on the girder is neglected (the girder is orders of magnitude stiffer than the track:
EI 3.7e11 vs 6e7 N·m²), which is the usual one-way mapping. The result is the rail's deformed shape
r(x) for both rails, y and z, on a given grid: the deterministic part of the track irregularity.

Pre-processing service of the native model (DESIGN.md §1): the master may import it. Pure: it
returns arrays and tables; the plot and the CSV/PNG report are in
``master/results/bridge_plots.py``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg

from bridge_fmu.slab.mesh import BASE, DOF, GIRDER, RX, RY, RZ, UY, UZ
from bridge_fmu.slab.model import SlabTrackBridge
from bridge_fmu.slab.params import SlabParams

CAMBER_SHAPES = ("parabolic", "sine")


def _camber(xi: np.ndarray, shape: str):
    """Unit camber shape on a span and its derivative d/dξ; 1 at mid-span, 0 at the ends."""
    if shape == "parabolic":
        return 4.0 * xi * (1.0 - xi), 4.0 - 8.0 * xi
    if shape == "sine":
        return np.sin(np.pi * xi), np.pi * np.cos(np.pi * xi)
    raise ValueError(f"camber_shape={shape!r}: expected one of {CAMBER_SHAPES}")


def _as_array(value, shape, name):
    if value is None:
        return np.zeros(shape)
    arr = np.asarray(value, dtype=float)
    try:
        arr = np.broadcast_to(arr, shape).copy()
    except ValueError:
        raise ValueError(f"{name}: expected shape {shape} (or broadcastable), got "
                         f"{np.shape(value)}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: values must be finite")
    return arr


def girder_displacement(model: SlabTrackBridge, girder_camber=None, pier_offsets=None,
                        bearing_offsets=None, camber_shape: str = "parabolic") -> np.ndarray:
    """Full-DOF vector (n_nodes·6,) of the imposed girder deformation (other layers 0).

    girder_camber: per-span mid-span amplitude (m, + upward), scalar or (n_spans,).
    pier_offsets: residual (y, z) displacement of each support line (m), (n_spans + 1, 2):
        row 0 the first abutment, rows 1..n−1 the pier tops, row n the last abutment.
    bearing_offsets: additional (y, z) displacement of each girder end on its bearings (m),
        (n_spans, 2, 2) = (span, start/end, (y, z)).
    Each span moves as a rigid body between its end displacements plus the camber.
    """
    p = model.params
    ns, ne = p.n_spans, model.elements_per_span
    a = _as_array(girder_camber, (ns,), "girder_camber")
    sup = _as_array(pier_offsets, (ns + 1, 2), "pier_offsets")
    brg = _as_array(bearing_offsets, (ns, 2, 2), "bearing_offsets")
    xi = np.arange(ne + 1) / ne
    c, dc = _camber(xi, camber_shape)
    u = np.zeros(model.node_layer.size * DOF)
    L = p.span_length
    for s in range(ns):
        end0 = sup[s] + brg[s, 0]
        end1 = sup[s + 1] + brg[s, 1]
        y = end0[0] + (end1[0] - end0[0]) * xi
        z = end0[1] + (end1[1] - end0[1]) * xi + a[s] * c
        dy = (end1[0] - end0[0]) / L * np.ones_like(xi)
        dz = (end1[1] - end0[1]) / L + a[s] * dc / L
        nodes = model.girder_nodes[s]
        u[nodes * DOF + UY] = y
        u[nodes * DOF + UZ] = z
        u[nodes * DOF + RZ] = dy          # θz = +uy'
        u[nodes * DOF + RY] = -dz         # θy = −uz'
        u[nodes * DOF + RX] = 0.0
    return u


def rail_deformation(params: SlabParams, girder_camber=None, pier_offsets=None, x_grid=None,
                     *, bearing_offsets=None, camber_shape: str = "parabolic") -> dict:
    """Rail deformation from an imposed girder camber / residual support displacements.

    params: SlabParams of the bridge and track. x_grid: (n,) track coordinates (m); default
    every 0.25 m over the modelled track. Other arguments: see ``girder_displacement``.
    Returns a dict of (n,) arrays in m: 'x', 'y_left', 'z_left', 'y_right', 'z_right' (rail
    axes; 0 outside the modelled track) and 'girder_y', 'girder_z' (imposed girder axis
    displacement under the track axis, 0 off the bridge), for comparison.
    """
    model = SlabTrackBridge(params, 2)
    if x_grid is None:
        x_grid = np.arange(model.x0, model.x_end + 1e-9, 0.25)
    x_grid = np.asarray(x_grid, dtype=float)
    if x_grid.ndim != 1 or not np.all(np.isfinite(x_grid)):
        raise ValueError("x_grid: expected a 1-D array of finite x (m)")
    u_full = girder_displacement(model, girder_camber, pier_offsets, bearing_offsets,
                                 camber_shape)
    # reduced system: track DOFs unknown, girder DOFs imposed, piers decoupled (ignored)
    red = model.free_dofs
    layer = model.node_layer[red // DOF]
    track = np.flatnonzero(layer <= BASE)        # rails, slab, base plate
    girder = np.flatnonzero(layer == GIRDER)
    K = model.K.tocsr()
    Ktt = K[track][:, track].tocsc()
    Ktg = K[track][:, girder]
    ug = u_full[red[girder]]
    ut = scipy.sparse.linalg.spsolve(Ktt, -(Ktg @ ug))
    u = np.zeros(model.n_dof)
    u[track] = ut
    u[girder] = ug
    out = {"x": x_grid}
    # rail axes by the model's own (Hermite) interpolation, two wheel slots per point
    keys = ("y_left", "z_left", "y_right", "z_right")
    res = {k: np.empty(x_grid.size) for k in keys}
    model.set_state((u, np.zeros(model.n_dof), np.zeros(model.n_dof)))
    for i, x in enumerate(x_grid):
        ry, rz, _, _ = model.rail_response(np.array([x, x]))
        res["y_left"][i], res["z_left"][i] = ry[0], rz[0]
        res["y_right"][i], res["z_right"][i] = ry[1], rz[1]
    out.update(res)
    # girder axis (linear between nodes is enough for a reference curve)
    gx = model.node_x[model.girder_nodes].ravel()
    gy = u_full[model.girder_nodes.ravel() * DOF + UY]
    gz = u_full[model.girder_nodes.ravel() * DOF + UZ]
    on = (x_grid >= gx.min()) & (x_grid <= gx.max())
    out["girder_y"] = np.where(on, np.interp(x_grid, gx, gy), 0.0)
    out["girder_z"] = np.where(on, np.interp(x_grid, gx, gz), 0.0)
    return out


RAIL_DEFORMATION_COLUMNS = ("x", "y_left", "z_left", "y_right", "z_right", "girder_y", "girder_z")


def rail_deformation_table(result: dict) -> tuple[list[str], np.ndarray]:
    """A ``rail_deformation`` result as a table: (header, rows) with the header
    ``["x (m)", "y_left (m)", …]`` (``RAIL_DEFORMATION_COLUMNS``, all in m) and rows (n, 7)
    float, one per grid point (what ``master.results.bridge_plots`` writes as CSV)."""
    header = [f"{c} (m)" for c in RAIL_DEFORMATION_COLUMNS]
    return header, np.column_stack([np.asarray(result[c], dtype=float)
                                    for c in RAIL_DEFORMATION_COLUMNS])


__all__ = ["CAMBER_SHAPES", "RAIL_DEFORMATION_COLUMNS", "girder_displacement", "rail_deformation",
           "rail_deformation_table"]
