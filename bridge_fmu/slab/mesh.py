"""Nodes of the slab-track bridge (step 1 of the assembly): one uniform x grid, all layers.

The grid has element length ``le = fastener.spacing / track.subdivisions`` (m) and
``n_grid = 2 na + n_spans ne`` rail elements (na per approach, ne per span). Every node has 6
DOFs (``UX … RZ``, ``beam.py`` order); node ids are sorted by (grid index, layer, sub-order),
which keeps the band of K narrow. Only numpy (shipped inside the FMU).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bridge_fmu.slab.params import SlabParams

DOF = 6
UX, UY, UZ, RX, RY, RZ = range(6)

# Layer tags of the nodes (also the node order at one x: keeps the band narrow).
RAIL_L, RAIL_R, SLAB, BASE, GIRDER, PIER, GROUND = range(7)
LAYER_NAMES = ("rail", "rail", "slab", "base", "girder", "pier", "ground")


@dataclass
class SlabMesh:
    """Node numbering of the slab-track model (all arrays of int node ids unless noted).

    rail (2, n_grid + 1): left, right rail; slab, base (n_spans ne + 1,): slab and base plate
    over the bridge; girder (n_spans, ne + 1); piers (n_piers, pier_elements + 1), top → base
    (n_piers = n_spans − 1, or 0 without piers); grounds (n_spans + 1,): one rigid node per
    support line. node_layer (n_nodes,) layer tag, node_x (n_nodes,) x (m). support_nodes,
    support_base_nodes: lists of n_spans + 1 node ids (pier top or ground; pier base or
    ground). layer_z: z (m) of each layer axis above the girder axis. far_approach
    (n_grid + 1,) bool: the grid nodes farther than ``track.approach_full_length`` from the
    nearer abutment, whose rail ux is fixed (``far_approach_grid``; None or all False: none).
    """

    element_length: float      # m
    n_approach: int            # rail elements per approach (na)
    elements_per_span: int     # ne
    n_grid: int                # rail elements over the whole track
    g_b0: int                  # grid index of the first abutment
    g_b1: int                  # grid index of the last abutment
    has_piers: bool
    rail: np.ndarray
    slab: np.ndarray
    base: np.ndarray
    girder: np.ndarray
    piers: np.ndarray
    grounds: np.ndarray
    node_layer: np.ndarray
    node_x: np.ndarray
    support_nodes: list
    support_base_nodes: list
    layer_z: dict
    far_approach: np.ndarray | None = None   # (n_grid + 1,) bool, see the class docstring

    @property
    def n_nodes(self) -> int:
        return self.node_layer.size

    @property
    def ndof_full(self) -> int:
        """DOFs before the constraints: 6 n_nodes."""
        return self.n_nodes * DOF


class _NodeKeys:
    """Collects (grid index, layer, sub-order) keys; ``new`` returns the provisional ids."""

    def __init__(self):
        self.keys: list[tuple[int, int, int]] = []

    def new(self, grid, layer, sub_order=0) -> np.ndarray:
        grid = np.atleast_1d(grid)
        i0 = len(self.keys)
        for g in grid:
            self.keys.append((int(g), layer, sub_order))
        return np.arange(i0, i0 + len(grid))

    def permutation(self) -> np.ndarray:
        """(n_nodes,) provisional id → sorted id."""
        keys = self.keys
        order = sorted(range(len(keys)), key=lambda i: keys[i])
        perm = np.empty(len(keys), dtype=np.intp)
        perm[order] = np.arange(len(keys))
        return perm


def _layer_nodes(p: SlabParams, keys: _NodeKeys, n_grid: int, na: int, ne: int):
    """Provisional node ids of every layer: (rail, slab, base, girder, piers, grounds)."""
    g_b0, g_b1 = na, na + p.n_spans * ne
    grid_all = np.arange(n_grid + 1)
    rail = np.vstack([keys.new(grid_all, RAIL_L), keys.new(grid_all, RAIL_R)])
    grid_b = np.arange(g_b0, g_b1 + 1)
    slab = keys.new(grid_b, SLAB)
    base = keys.new(grid_b, BASE)
    girder = np.vstack([keys.new(g_b0 + s * ne + np.arange(ne + 1), GIRDER, s)
                        for s in range(p.n_spans)])
    npe = p.pier_elements
    piers = (np.vstack([np.concatenate([keys.new(g_b0 + s * ne, PIER, 10 + j)
                                        for j in range(npe + 1)])
                        for s in range(1, p.n_spans)]) if _has_piers(p)
             else np.zeros((0, npe + 1), dtype=int))                 # top → base
    # one rigid ground node per support line s = 0..n_spans (fully constrained, so their
    # place in the node order leaves the free DOFs' order unchanged); the entry approach
    # sits on ground 0, the exit approach on ground n_spans: support motion moves them
    grounds = keys.new(g_b0 + ne * np.arange(p.n_spans + 1), GROUND, 99)
    return rail, slab, base, girder, piers, grounds


def _has_piers(p: SlabParams) -> bool:
    return p.pier_height > 0.0 and p.n_spans > 1


def layer_heights(p: SlabParams) -> dict[str, float]:
    """z (m) of the girder, base-plate, slab and rail axes (girder axis = 0)."""
    z_base = p.girder_top + 0.5 * p.base_thickness
    z_slab = p.girder_top + p.base_thickness + p.mortar_thickness + 0.5 * p.slab_thickness
    z_slab_top = z_slab + 0.5 * p.slab_thickness
    return {"girder": 0.0, "base": z_base, "slab": z_slab,
            "rail": z_slab_top + p.rail_axis_height}


def far_approach_grid(n_grid: int, g_b0: int, g_b1: int, le: float,
                      full_length: float) -> np.ndarray:
    """(n_grid + 1,) bool: the grid nodes of the approaches farther than ``full_length`` (m)
    from the nearer abutment (grid indices g_b0, g_b1; element length le, m); none for inf."""
    g = np.arange(n_grid + 1)
    dist = np.maximum(g_b0 - g, g - g_b1) * le          # m, > 0 on the approaches only
    return dist > full_length + 1e-9 * le


def build_mesh(p: SlabParams) -> SlabMesh:
    """Step 1, nodes: every node of the model on the uniform grid, sorted for a narrow band."""
    le = p.element_length
    na = int(round(p.approach_length / le))
    ne = int(round(p.span_length / le))
    n_grid = 2 * na + p.n_spans * ne                       # rail elements
    gx = p.x_track[0] + le * np.arange(n_grid + 1)
    keys = _NodeKeys()
    layers = _layer_nodes(p, keys, n_grid, na, ne)
    perm = keys.permutation()
    rail, slab, base, girder, piers, grounds = (perm[a] for a in layers)
    node_layer = np.empty(len(keys.keys), dtype=int)
    node_layer[perm] = [k[1] for k in keys.keys]
    node_x = np.empty(len(keys.keys))
    node_x[perm] = [gx[k[0]] for k in keys.keys]
    has_piers = _has_piers(p)
    support_nodes, support_base_nodes = [], []
    for s in range(p.n_spans + 1):
        pier = has_piers and 0 < s < p.n_spans
        support_nodes.append(int(piers[s - 1, 0] if pier else grounds[s]))
        support_base_nodes.append(int(piers[s - 1, -1] if pier else grounds[s]))
    return SlabMesh(le, na, ne, n_grid, na, na + p.n_spans * ne, has_piers, rail, slab, base,
                    girder, piers, grounds, node_layer, node_x, support_nodes,
                    support_base_nodes, layer_heights(p),
                    far_approach_grid(n_grid, na, na + p.n_spans * ne, le,
                                      p.approach_full_length))


__all__ = ["BASE", "DOF", "GIRDER", "GROUND", "LAYER_NAMES", "PIER", "RAIL_L", "RAIL_R", "RX",
           "RY", "RZ", "SLAB", "SlabMesh", "UX", "UY", "UZ", "build_mesh", "far_approach_grid",
           "layer_heights"]
