"""Natural modes of the slab-track model, classified by where their kinetic energy sits.

Pure functions returning the data (``mode_report``: rows of (frequency Hz, type)); writing them
to a file is the master's job (``master/results/bridge_plots.py``).
"""

from __future__ import annotations

import numpy as np

from bridge_fmu.slab.mesh import BASE, DOF, GIRDER, PIER, RX, RY, RZ, UX, UY, UZ
from bridge_fmu.slab.model import SlabTrackBridge

MODE_COLUMNS = ("mode", "f_Hz", "type")     # columns of a mode table (mode is 1-based)


def classify_modes(model: SlabTrackBridge, phi: np.ndarray) -> list[str]:
    """Mode type per column of phi (n_dof, m): the DOF group holding most kinetic energy:
    'vertical' (girder uz, θy), 'lateral' (girder uy, θz), 'torsion' (girder θx),
    'longitudinal' (girder ux), 'pier', 'track' (rails, slab, base plate)."""
    n = model.n_dof
    layer = np.full(n, -1)
    comp = np.full(n, -1)
    full = model.free_dofs
    layer[:] = model.node_layer[full // DOF]
    comp[:] = full % DOF
    groups = {
        "vertical": (layer == GIRDER) & np.isin(comp, [UZ, RY]),
        "lateral": (layer == GIRDER) & np.isin(comp, [UY, RZ]),
        "torsion": (layer == GIRDER) & (comp == RX),
        "longitudinal": (layer == GIRDER) & (comp == UX),
        "pier": layer == PIER,
        "track": layer <= BASE,
    }
    Mphi = model.M @ phi
    energy = phi * Mphi                                  # per-DOF kinetic-energy share
    out = []
    for j in range(phi.shape[1]):
        shares = {k: float(energy[m, j].sum()) for k, m in groups.items()}
        out.append(max(shares, key=shares.get))
    return out


def mode_report(model: SlabTrackBridge, n: int = 20) -> list[tuple[float, str]]:
    """First n modes of the whole model: list of (frequency Hz, type) (see classify_modes)."""
    f, phi = model.modes(n)
    return list(zip(f.tolist(), classify_modes(model, phi)))


__all__ = ["MODE_COLUMNS", "classify_modes", "mode_report"]
