"""The transverse (lateral y) nonlinear model of the slab-track bridge (issue 20).

Nodes on the x grid of the slab-track model (element length ``fastener.spacing /
track.subdivisions`` = 0.65 m, ``bridge_fmu.slab``), every layer a planar Euler–Bernoulli beam in
the x–y plane (DOFs u_y, θ_z per node; the lateral block of ``bridge_fmu.beam`` and of
``bridge_fmu.slab.assembly.rect_beam``, consistent mass):

* two rails (60E1, I_z) over the bridge and ``analysis.approach_length`` of approach track at
  each end (rails on fasteners on the rigid, moving ground there);
* the track slab and the base plate (continuous over the girder joints, CRTS II), ending at the
  abutments;
* one girder per span (Table 5, I_z), free to rotate in plan at its bearings;
* one lateral DOF per pier top (the pier a cantilever 3EI/H³ with 33/140 of its mass at the top).

Springs (element groups of ``elements.py``; d = upper − lower):

=================  ====================  ===========================================
group              connects              law
=================  ====================  ===========================================
fastener           rail ↔ slab/ground    bilinear (k_y of slab_params, lateral_yield)
ca_mortar          slab ↔ base           linear (G/t · width per m), in K_lin
sliding_layer      base ↔ girder         Coulomb μ·N (weight of the track above)
stopper            base ↔ girder         gap + bilinear (side blocks every spacing)
bearing_guided     girder end ↔ pier     bilinear (k_y of slab_params, guide_strength)
bearing_sliding    girder end ↔ pier     Coulomb μ·R/2 (half the end reaction)
shear_key          girder end ↔ pier     gap + bilinear (pier-cap seismic stopper)
pier               pier top ↔ ground     bilinear, yield moment of the pier section
=================  ====================  ===========================================

Abutments: the bearings and shear keys of the end girders act on the ground. Damping:
Rayleigh (``analysis.damping_ratio`` at ``rayleigh_f1``/``f2``) on the mass and the linear
stiffness (beams, mortar), the fastener dampers c_y of slab_params, a pier dashpot
2 ζ_p √(k m) (k_pier, the span mass); the sliding and yielding interfaces dissipate by
hysteresis only (no stiffness-proportional damping on a stick stiffness). Not modelled: the
vertical and longitudinal directions, girder torsion and the eccentric track (e = 2.5 m), pier
top rotation, P-Δ, soil–structure interaction, degradation (no Takeda law yet).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse

from bridge_fmu.beam import LATERAL, beam_consistent_mass, beam_stiffness
from bridge_fmu.seismic.elements import Bilinear, Coulomb, GapBilinear
from bridge_fmu.slab.assembly import rect_beam

G = 9.81
GROUP_NAMES = ("fastener", "sliding_layer", "stopper", "bearing_guided", "bearing_sliding",
               "shear_key", "pier")
GROUP_LABELS = {"fastener": "fasteners (lateral)", "sliding_layer": "sliding layer (friction)",
                "stopper": "lateral stoppers (base plate)", "bearing_guided": "guided bearings",
                "bearing_sliding": "sliding bearings (friction)",
                "shear_key": "shear keys (pier cap)", "pier": "piers"}


@dataclass
class TransverseModel:
    """Matrices on the free DOFs (CSR (n, n)), ι (n,), element-group specs, node maps.

    rail_dofs (2, n_r): u_y DOF of each rail node (θ_z = +1); rail_x (n_r,) their x (m);
    girder_dofs (n_spans, ne + 1), slab_dofs, base_dofs (n_b,), pier_dofs (n_piers,)."""
    K: scipy.sparse.csr_matrix
    M: scipy.sparse.csr_matrix
    C: scipy.sparse.csr_matrix
    iota: np.ndarray
    specs: list
    rail_dofs: np.ndarray
    rail_x: np.ndarray
    slab_dofs: np.ndarray
    base_dofs: np.ndarray
    girder_dofs: np.ndarray
    pier_dofs: np.ndarray
    element_length: float
    info: dict = field(default_factory=dict)

    @property
    def n_dof(self) -> int:
        return self.K.shape[0]

    def new_groups(self):
        """Fresh element groups (virgin state) from the specs."""
        return [cls(name, **kw) for cls, name, kw in self.specs]


class _Triplets:
    def __init__(self):
        self.r, self.c, self.v = [], [], []

    def add(self, dofs, mats):
        dofs = np.atleast_2d(dofs)
        n, m = dofs.shape
        if n == 0:
            return
        mats = np.broadcast_to(mats, (n, m, m))
        self.r.append(np.repeat(dofs, m, axis=1).ravel())
        self.c.append(np.tile(dofs, (1, m)).ravel())
        self.v.append(mats.reshape(n, -1).ravel())

    def spring(self, a, b, k):
        k = np.broadcast_to(np.asarray(k, dtype=float), np.shape(a))
        self.add(np.stack([a, b], axis=1), k[:, None, None] * np.array([[1.0, -1.0], [-1.0, 1.0]]))

    def matrix(self, n):
        if not self.r:
            return scipy.sparse.csr_matrix((n, n))
        return scipy.sparse.coo_matrix((np.concatenate(self.v), (np.concatenate(self.r),
                                                                 np.concatenate(self.c))),
                                       shape=(n, n)).tocsr()


def _numbering(p, na, ne):
    """DOF numbers of every layer, nodes sorted by (grid index, layer, span)."""
    ns = p.n_spans
    n_grid = 2 * na + ns * ne
    keys = []                                    # (grid, layer, sub, ndof, tag)
    for r in range(2):
        keys += [(g, r, 0, 2, ("rail", r, g)) for g in range(n_grid + 1)]
    for g in range(na, na + ns * ne + 1):
        keys += [(g, 2, 0, 2, ("slab", g)), (g, 3, 0, 2, ("base", g))]
    for s in range(ns):
        keys += [(na + s * ne + i, 4, s, 2, ("girder", s, i)) for i in range(ne + 1)]
    has_piers = p.pier_height > 0 and ns > 1
    if has_piers:
        keys += [(na + s * ne, 5, 0, 1, ("pier", s)) for s in range(1, ns)]
    keys.sort(key=lambda k: k[:3])
    dof, nxt = {}, 0
    for k in keys:
        dof[k[4]] = nxt
        nxt += k[3]
    rail = np.array([[dof[("rail", r, g)] for g in range(n_grid + 1)] for r in range(2)])
    slab = np.array([dof[("slab", g)] for g in range(na, na + ns * ne + 1)])
    base = np.array([dof[("base", g)] for g in range(na, na + ns * ne + 1)])
    girder = np.array([[dof[("girder", s, i)] for i in range(ne + 1)] for s in range(ns)])
    piers = np.array([dof[("pier", s)] for s in range(1, ns)] if has_piers else [], dtype=int)
    return nxt, rail, slab, base, girder, piers


def _lateral(Ke, Me):
    return Ke[np.ix_(LATERAL, LATERAL)], Me[np.ix_(LATERAL, LATERAL)]


def _beam_chain(K, M, dofs, Ke, Me):
    """Beam elements between consecutive nodes (u_y DOFs ``dofs``; θ_z = dof + 1)."""
    el = np.stack([dofs[:-1], dofs[:-1] + 1, dofs[1:], dofs[1:] + 1], axis=1)
    K.add(el, Ke)
    M.add(el, Me)


def _beams(p, mesh, K, M):
    le = mesh["le"]
    Gr = p.rail_E / (2 * (1 + p.rail_nu))
    Ke, Me = _lateral(beam_stiffness(p.rail_E, Gr, p.rail_A, p.rail_Iy, p.rail_Iz, p.rail_J, le),
                      beam_consistent_mass(p.rail_mass / p.rail_A, p.rail_A, p.rail_Iy,
                                           p.rail_Iz, le))
    for r in range(2):
        _beam_chain(K, M, mesh["rail"][r], Ke, Me)
    m_ca = 0.5 * p.mortar_density * p.slab_width * p.mortar_thickness
    for dofs, args in ((mesh["slab"], (p.slab_E, p.slab_nu, p.slab_rho, p.slab_width,
                                       p.slab_thickness)),
                       (mesh["base"], (p.base_E, p.base_nu, p.base_rho, p.base_width,
                                       p.base_thickness))):
        _beam_chain(K, M, dofs, *_lateral(*rect_beam(*args, le, m_ca)))
    Ke, Me = _lateral(beam_stiffness(p.E, p.G, p.A, p.Iy, p.Iz, p.J, le),
                      beam_consistent_mass(p.rho, p.A, p.Iy, p.Iz, le))
    for s in range(p.n_spans):
        _beam_chain(K, M, mesh["girder"][s], Ke, Me)


def _tributary(n, le):
    t = np.full(n, le)
    t[[0, -1]] = 0.5 * le
    return t


def _mortar(p, mesh, K, C, eta_om):
    """CA mortar (linear): shear G/t over the slab width, and the in-plane rotation spring."""
    trib = _tributary(len(mesh["slab"]), mesh["le"])
    ks = p.mortar_E / (2 * (1 + p.mortar_nu)) / p.mortar_thickness
    k = ks * p.slab_width * trib
    krot = ks * trib * p.slab_width ** 3 / 12.0
    for A, f in ((K, 1.0), (C, eta_om * p.mortar_loss_factor)):
        A.spring(mesh["slab"], mesh["base"], f * k)
        A.spring(mesh["slab"] + 1, mesh["base"] + 1, f * krot)


def _track_weight_per_m(p):
    """Weight (N/m) of rails, slab, mortar and base plate: the sliding layer's normal force."""
    return G * p.track_mass()


def _fastener_specs(p, sp, mesh, C):
    rail, slab, na, ne, ns = mesh["rail"], mesh["slab"], mesh["na"], mesh["ne"], p.n_spans
    grid = np.arange(0, rail.shape[1], p.subdivisions)
    on_b = (grid >= na) & (grid <= na + ns * ne)
    lower = np.where(on_b, slab[np.clip(grid - na, 0, len(slab) - 1)], -1)
    a = np.concatenate([rail[0, grid], rail[1, grid]])
    b = np.concatenate([lower, lower])
    x = np.concatenate([mesh["x"][grid]] * 2)
    ok = b >= 0
    C.spring(a[ok], b[ok], p.fastener_cy)
    C.add(a[~ok][:, None], np.full((int((~ok).sum()), 1, 1), p.fastener_cy))   # to the ground
    return (Bilinear, "fastener", dict(a=a, b=b, k=p.fastener_ky, fy=sp.fastener_lateral_yield,
                                        r=sp.fastener_lateral_hardening, x=x))


def _deck_specs(p, sp, mesh):
    """Sliding layer and lateral stoppers (base plate ↔ girder)."""
    le, ne, w = mesh["le"], mesh["ne"], _track_weight_per_m(p)
    a, b, trib, x = [], [], [], []
    for s in range(p.n_spans):
        a.append(mesh["base"][s * ne + np.arange(ne + 1)])
        b.append(mesh["girder"][s])
        trib.append(_tributary(ne + 1, le))
        x.append(mesh["xb"] + s * p.span_length + le * np.arange(ne + 1))
    a, b, trib, x = map(np.concatenate, (a, b, trib, x))
    slide = (Coulomb, "sliding_layer", dict(a=a, b=b, k_stick=sp.sliding_layer_k_stick
                                            * p.base_width * trib, mu=sp.sliding_layer_mu,
                                            normal=w * trib, x=x))
    n_st = max(1, int(round(p.span_length / sp.stopper_spacing)))
    idx = np.clip(np.round((np.arange(n_st) + 0.5) * ne / n_st).astype(int), 0, ne)
    sa = np.concatenate([mesh["base"][s * ne + idx] for s in range(p.n_spans)])
    sb = np.concatenate([mesh["girder"][s][idx] for s in range(p.n_spans)])
    sx = np.concatenate([mesh["xb"] + s * p.span_length + le * idx for s in range(p.n_spans)])
    stop = (GapBilinear, "stopper", dict(a=sa, b=sb, k=sp.stopper_k, fy=sp.stopper_yield_force,
                                         r=sp.stopper_hardening, gap=sp.stopper_gap, x=sx))
    return [slide, stop]


def pier_properties(p, sp):
    """(k (N/m), top mass (kg), yield force (N), span mass (kg)) of one pier (lateral)."""
    H = p.pier_height
    b, h = p.pier_depth, p.pier_width
    k = 3.0 * p.pier_E * (b * h ** 3 / 12.0) / H ** 3
    m_span = (p.rho * p.A + p.track_mass()) * p.span_length
    m_pier = p.pier_rho * b * h * H
    N = (m_span + 0.5 * m_pier) * G
    my = 0.5 * sp.pier_rho_l * b * h * sp.pier_fy * 0.8 * h + N * 0.4 * h
    return k, 33.0 / 140.0 * m_pier, my / H, m_span


def _support_specs(p, sp, mesh, M, C):
    """Bearings, shear keys (girder ends ↔ pier tops / ground) and the piers."""
    ns, xb, L = p.n_spans, mesh["xb"], p.span_length
    piers = mesh["piers"]
    sup = [-1] + (list(piers) if len(piers) else [-1] * (ns - 1)) + [-1]
    a = np.array([mesh["girder"][s][e] for s in range(ns) for e in (0, -1)])
    b = np.array([sup[s + (0 if e == 0 else 1)] for s in range(ns) for e in (0, -1)])
    x = np.array([xb + (s + (0 if e == 0 else 1)) * L for s in range(ns) for e in (0, -1)])
    R_end = 0.5 * G * (p.rho * p.A + p.track_mass()) * L
    specs = [(Bilinear, "bearing_guided", dict(a=a, b=b, k=p.bearing_ky, fy=sp.bearing_guide_strength,
                                                r=sp.bearing_guide_hardening, x=x)),
             (Coulomb, "bearing_sliding", dict(a=a, b=b, k_stick=p.bearing_ky, mu=sp.bearing_mu,
                                               normal=0.5 * R_end, x=x)),
             (GapBilinear, "shear_key", dict(a=a, b=b, k=sp.shear_key_k, fy=sp.shear_key_yield_force,
                                             r=sp.shear_key_hardening, gap=sp.shear_key_gap, x=x))]
    if len(piers):
        k, m_top, fy, m_span = pier_properties(p, sp)
        M.add(piers[:, None], np.full((len(piers), 1, 1), m_top))
        c = 2 * sp.pier_damping_ratio * math.sqrt(k * (m_span + m_top))
        C.add(piers[:, None], np.full((len(piers), 1, 1), c))
        specs.append((Bilinear, "pier", dict(a=piers, b=np.full(len(piers), -1), k=k, fy=fy,
                                             r=sp.pier_hardening, x=xb + L * np.arange(1, ns))))
    return specs


def _elastic(specs):
    """Every element elastic (strength ∞, gaps closed): the linear reference system."""
    out = []
    for cls, name, kw in specs:
        k = kw.get("k", kw.get("k_stick"))
        out.append((Bilinear, name, dict(a=kw["a"], b=kw["b"], k=k, fy=np.inf, r=0.0,
                                         x=kw.get("x"))))
    return out


def build_model(p, sp, *, elastic: bool = False) -> TransverseModel:
    """The transverse model of ``p`` (``bridge_fmu.slab.SlabParams``) with the strengths of
    ``sp`` (``SeismicParams``); ``elastic``: all strengths infinite, gaps closed."""
    le = p.element_length
    na = int(round(sp.analysis_approach_length / le))
    ne = int(round(p.span_length / le))
    n, rail, slab, base, girder, piers = _numbering(p, na, ne)
    xb = p.x_bridge
    x = xb - na * le + le * np.arange(rail.shape[1])
    mesh = dict(le=le, na=na, ne=ne, rail=rail, slab=slab, base=base, girder=girder,
                piers=piers, x=x, xb=xb)
    K, M, C = _Triplets(), _Triplets(), _Triplets()
    _beams(p, mesh, K, M)
    w1, w2 = 2 * math.pi * sp.analysis_rayleigh_f1, 2 * math.pi * sp.analysis_rayleigh_f2
    z = sp.analysis_damping_ratio
    alpha, beta = 2 * z * w1 * w2 / (w1 + w2), 2 * z / (w1 + w2)
    _mortar(p, mesh, K, C, 0.0)     # mortar damping: inside the Rayleigh β K term
    specs = [_fastener_specs(p, sp, mesh, C)] + _deck_specs(p, sp, mesh)
    specs += _support_specs(p, sp, mesh, M, C)
    Kl, Mm = K.matrix(n), M.matrix(n)
    Cm = (C.matrix(n) + alpha * Mm + beta * Kl).tocsr()
    iota = np.zeros(n)
    for d in (rail.ravel(), slab, base, girder.ravel()):
        iota[d] = 1.0
    iota[piers] = 1.0
    info = dict(alpha=alpha, beta=beta, n_approach=na, elements_per_span=ne)
    return TransverseModel(Kl, Mm, Cm, iota, _elastic(specs) if elastic else specs, rail, x,
                           slab, base, girder, piers, le, info)


def reference_stiffness(model: TransverseModel) -> scipy.sparse.csr_matrix:
    """K_lin + Σ Bᵀ k₀ B of the model's (elastic) elements: the linear system's stiffness."""
    T = _Triplets()
    for g in model.new_groups():
        k0 = g.initial_stiffness()
        ok = (g.a >= 0) & (g.b >= 0)
        T.spring(g.a[ok], g.b[ok], k0[ok])
        ga = ~ok & (g.a >= 0)
        T.add(g.a[ga][:, None], k0[ga][:, None, None])
    return (model.K + T.matrix(model.n_dof)).tocsr()


__all__ = ["GROUP_LABELS", "GROUP_NAMES", "TransverseModel", "build_model", "pier_properties",
           "reference_stiffness"]
