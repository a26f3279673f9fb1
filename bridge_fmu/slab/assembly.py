"""Assembly of the slab-track bridge (steps 2–4): elements → assemble → constrain → damp.

``assemble(p, mesh)`` adds every element to an ``Assembler`` (COO triplets over the full node
DOFs, 6 per node), in a fixed order — rails, slab, base plate, girders, piers, fasteners, CA
mortar, base-plate–girder connection, bearings, the second track's mass — which fixes the
summation order of the duplicates and so the matrices bit for bit. ``constrain(mesh, asm)`` removes the DOFs of the
ground and pier-base nodes; ``rayleigh(p)`` and ``damping(...)`` give the damping matrix.
Units SI (N/m, N s/m, kg). Only numpy/scipy (shipped inside the FMU).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse

from bridge_fmu.beam import beam_consistent_mass, beam_stiffness
from bridge_fmu.slab.mesh import DOF, UX, UY, UZ, SlabMesh
from bridge_fmu.slab.params import SlabParams

# reference frequency of the hysteretic layer dampers: c = loss_factor · k / ω_ref
LAYER_DAMPING_HZ = 30.0


# ============================================================================ element helpers
def rect_torsion_constant(a: float, b: float) -> float:
    """St-Venant constant of a solid a × b rectangle (m⁴), a >= b (Roark, series approximation)."""
    a, b = max(a, b), min(a, b)
    return a * b**3 * (1.0 / 3.0 - 0.21 * b / a * (1.0 - b**4 / (12.0 * a**4)))


def skew(r: np.ndarray) -> np.ndarray:
    """(n, 3) -> (n, 3, 3) cross-product matrices: skew(r) @ w = r × w."""
    s = np.zeros(r.shape[:-1] + (3, 3))
    s[..., 0, 1], s[..., 0, 2] = -r[..., 2], r[..., 1]
    s[..., 1, 0], s[..., 1, 2] = r[..., 2], -r[..., 0]
    s[..., 2, 0], s[..., 2, 1] = -r[..., 1], r[..., 0]
    return s


def rect_beam(E, nu, rho, b, t, le, extra_mass=0.0):
    """(Ke, Me), each (12, 12), of a solid b × t (m) rectangular beam element of length le (m):
    E (Pa), nu, rho (kg/m³) and extra_mass (kg/m) spread over the section."""
    A, Iy, Iz = b * t, b * t**3 / 12.0, t * b**3 / 12.0
    G = E / (2.0 * (1.0 + nu))
    rho_eff = rho + extra_mass / A
    return (beam_stiffness(E, G, A, Iy, Iz, rect_torsion_constant(b, t), le),
            beam_consistent_mass(rho_eff, A, Iy, Iz, le))


class Assembler:
    """COO triplets of K, M, C (and the Rayleigh part K_s, M_s) over global node DOFs."""

    def __init__(self):
        self.parts = {name: ([], [], []) for name in ("K", "M", "C", "Ks", "Ms")}

    def add(self, name, dofs: np.ndarray, mats: np.ndarray):
        """dofs (n, m), mats (n, m, m) or (m, m)."""
        n, m = dofs.shape
        mats = np.broadcast_to(mats, (n, m, m))
        r, c, v = self.parts[name]
        r.append(np.repeat(dofs, m, axis=1).ravel())
        c.append(np.tile(dofs, (1, m)).ravel())
        v.append(mats.reshape(n, -1).ravel())

    def beams(self, n1, n2, Ke, Me, structural=False, R=None):
        """Elements between nodes n1[i] and n2[i] (arrays), local matrices Ke, Me (12, 12);
        R (3, 3): rows = local axes in global coordinates (default identity)."""
        if R is not None:
            T = np.kron(np.eye(4), R)
            Ke, Me = T.T @ Ke @ T, T.T @ Me @ T
        dofs = np.hstack([n1[:, None] * DOF + np.arange(6), n2[:, None] * DOF + np.arange(6)])
        self.add("K", dofs, Ke)
        self.add("M", dofs, Me)
        if structural:
            self.add("Ks", dofs, Ke)
            self.add("Ms", dofs, Me)

    def springs(self, na, ra, nb, rb, k, c=None, krot=None, crot=None):
        """Spring–dampers between point ra of node na[i] and rb of node nb[i] (offsets (n, 3),
        m). k, c: (n, 3) translational (global x, y, z), krot, crot: (n, 3) rotational."""
        n = len(na)
        Ta = np.zeros((n, 6, 6))
        Ta[:, :3, :3] = np.eye(3)
        Ta[:, :3, 3:] = -skew(np.broadcast_to(ra, (n, 3)))
        Ta[:, 3:, 3:] = np.eye(3)
        Tb = np.zeros((n, 6, 6))
        Tb[:, :3, :3] = np.eye(3)
        Tb[:, :3, 3:] = -skew(np.broadcast_to(rb, (n, 3)))
        Tb[:, 3:, 3:] = np.eye(3)
        T = np.concatenate([Ta, -Tb], axis=2)                       # (n, 6, 12)
        dofs = np.hstack([na[:, None] * DOF + np.arange(6), nb[:, None] * DOF + np.arange(6)])
        zeros = np.zeros((n, 3))
        for name, tr, rot in (("K", k, krot), ("C", c, crot)):
            if tr is None and rot is None:
                continue
            d = np.hstack([np.broadcast_to(zeros if tr is None else tr, (n, 3)),
                           np.broadcast_to(zeros if rot is None else rot, (n, 3))])
            self.add(name, dofs, np.einsum("nki,nk,nkj->nij", T, d, T))

    def layer(self, na, ra, nb, rb, kxyz, width, eta, trib):
        """A distributed layer lumped to node pairs: kxyz = (kx, ky, kz) per m² (N/m³) over
        ``width`` (m) and tributary lengths trib (n,) (m); a rotational spring about x from kz
        across the width (and about z from kx); dampers c = eta k / ω_ref (N s/m)."""
        kx, ky, kz = kxyz
        om_ref = 2.0 * math.pi * LAYER_DAMPING_HZ
        k = np.outer(trib * width, [kx, ky, kz])
        krot = np.outer(trib * width**3 / 12.0, [kz, 0.0, kx])
        c = k * (eta / om_ref)
        crot = krot * (eta / om_ref)
        self.springs(na, ra, nb, rb, k, c, krot, crot)

    def matrix(self, name, ndof):
        """The summed (ndof, ndof) CSR matrix of one part."""
        r, c, v = self.parts[name]
        if not r:
            return scipy.sparse.csr_matrix((ndof, ndof))
        A = scipy.sparse.coo_matrix((np.concatenate(v), (np.concatenate(r), np.concatenate(c))),
                                    shape=(ndof, ndof)).tocsr()
        A.eliminate_zeros()     # the element matrices' zeros (issue 23: 245 710 in K, 204 810 in M)
        return A


# ============================================================================ step 2: elements
def add_rails(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> None:
    """Both rails (60E1 beams), continuous over the whole modelled track."""
    le = mesh.element_length
    G_r = p.rail_E / (2.0 * (1.0 + p.rail_nu))
    Ke = beam_stiffness(p.rail_E, G_r, p.rail_A, p.rail_Iy, p.rail_Iz, p.rail_J, le)
    Me = beam_consistent_mass(p.rail_mass / p.rail_A, p.rail_A, p.rail_Iy, p.rail_Iz, le)
    for r in range(2):
        asm.beams(mesh.rail[r, :-1], mesh.rail[r, 1:], Ke, Me)


def add_slab_and_base(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> None:
    """Track slab and base plate beams on the track axis, each carrying half the CA mortar
    mass; CRTS II: continuous over the girder joints."""
    m_ca = 0.5 * p.mortar_density * p.slab_width * p.mortar_thickness     # kg/m each side
    for nodes, args in (
            (mesh.slab, (p.slab_E, p.slab_nu, p.slab_rho, p.slab_width, p.slab_thickness)),
            (mesh.base, (p.base_E, p.base_nu, p.base_rho, p.base_width, p.base_thickness))):
        Ke_l, Me_l = rect_beam(*args, mesh.element_length, m_ca)
        asm.beams(nodes[:-1], nodes[1:], Ke_l, Me_l)


def add_girders(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> None:
    """One simply supported girder beam chain per span (Rayleigh-damped: structural)."""
    le = mesh.element_length
    Kg = beam_stiffness(p.E, p.G, p.A, p.Iy, p.Iz, p.J, le)
    Mg = beam_consistent_mass(p.rho, p.A, p.Iy, p.Iz, le)
    g = mesh.girder
    asm.beams(g[:, :-1].ravel(), g[:, 1:].ravel(), Kg, Mg, structural=True)


def add_piers(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> None:
    """Piers as vertical solid rectangular beams, top → base (Rayleigh-damped: structural)."""
    if not mesh.has_piers:
        return
    hp = p.pier_height / p.pier_elements
    # right-handed local axes of a pier element (top → base):
    # x' = (0, 0, −1), y' = (0, 1, 0), z' = x' × y' = (1, 0, 0).
    R = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    # local Iy' (bending in x'–z' = global z–x plane): longitudinal bending, ∝ depth³.
    Ap = p.pier_depth * p.pier_width
    Iyl = p.pier_width * p.pier_depth**3 / 12.0
    Izl = p.pier_depth * p.pier_width**3 / 12.0
    Gp = p.pier_E / (2.0 * (1.0 + p.pier_nu))
    Kp = beam_stiffness(p.pier_E, Gp, Ap, Iyl, Izl,
                        rect_torsion_constant(p.pier_width, p.pier_depth), hp)
    Mp = beam_consistent_mass(p.pier_rho, Ap, Iyl, Izl, hp)
    pn = mesh.piers
    asm.beams(pn[:, :-1].ravel(), pn[:, 1:].ravel(), Kp, Mp, structural=True, R=R)


def add_fasteners(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> int:
    """Fasteners every ``fastener.spacing``: rail foot ↔ slab top (bridge) or rigid ground
    (approaches), x/y/z spring–dampers plus a roll spring k_z w²/12 of a uniform pad under the
    rail foot. Returns the number of fasteners (both rails)."""
    fast_grid = np.arange(0, mesh.n_grid + 1, p.subdivisions)
    g_b0, slab, grounds = mesh.g_b0, mesh.slab, mesh.grounds
    on_b = (fast_grid >= g_b0) & (fast_grid <= mesh.g_b1)
    kf = np.array([p.fastener_kx, p.fastener_ky, p.fastener_kz])
    cf = np.array([p.fastener_cx, p.fastener_cy, p.fastener_cz])
    foot = mesh.layer_z["rail"] - p.rail_foot_height
    b_r = p.rail_half_distance
    for r, y in ((0, b_r), (1, -b_r)):
        na_ = mesh.rail[r, fast_grid]
        nb_ = np.where(on_b, slab[np.clip(fast_grid - g_b0, 0, len(slab) - 1)],
                       np.where(fast_grid < g_b0, grounds[0], grounds[-1]))
        rb = np.zeros((len(na_), 3))
        rb[:, 1] = np.where(on_b, y, 0.0)
        rb[:, 2] = np.where(on_b, foot - mesh.layer_z["slab"], 0.0)
        ra = np.array([0.0, 0.0, -p.rail_foot_height])
        roll = np.array([p.rail_foot_width**2 / 12.0, 0.0, 0.0])
        asm.springs(na_, ra, nb_, rb, np.broadcast_to(kf, (len(na_), 3)),
                    np.broadcast_to(cf, (len(na_), 3)),
                    np.broadcast_to(p.fastener_kz * roll, (len(na_), 3)),
                    np.broadcast_to(p.fastener_cz * roll, (len(na_), 3)))
    return 2 * len(fast_grid)


def add_mortar(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> None:
    """CA mortar layer slab ↔ base plate: E/t normal, G/t shear per m², tributary lengths."""
    le = mesh.element_length
    w = np.full(len(mesh.slab), le)
    w[[0, -1]] = 0.5 * le
    Gm = p.mortar_E / (2.0 * (1.0 + p.mortar_nu))
    km_z, km_s = p.mortar_E / p.mortar_thickness, Gm / p.mortar_thickness
    asm.layer(mesh.slab, np.array([0.0, 0.0, -0.5 * p.slab_thickness]), mesh.base,
              np.array([0.0, 0.0, 0.5 * p.base_thickness + p.mortar_thickness]),
              (km_s, km_s, km_z), p.slab_width, p.mortar_loss_factor, w)


def add_connection(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> None:
    """Base plate ↔ girder top (sliding layer): each base element lies on one girder element.
    The track axis is at y = ``track_eccentricity`` from the girder axis: the layer's girder
    point is the girder top there (rigid offset), so vertical loads on the track twist the
    girder and its twist moves the track."""
    le, ne = mesh.element_length, mesh.elements_per_span
    nb_b, ng_b, tw = [], [], []
    for s in range(p.n_spans):
        idx = np.arange(ne + 1)
        t = np.full(ne + 1, le)
        t[[0, -1]] = 0.5 * le
        nb_b.append(mesh.base[s * ne + idx])
        ng_b.append(mesh.girder[s])
        tw.append(t)
    asm.layer(np.concatenate(nb_b), np.array([0.0, 0.0, -0.5 * p.base_thickness]),
              np.concatenate(ng_b), np.array([0.0, p.track_eccentricity, p.girder_top]),
              (p.connection_kx, p.connection_ky, p.connection_kz), p.base_width,
              p.connection_loss_factor, np.concatenate(tw))


def add_bearings(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> None:
    """Two bearings per girder end at y = ±half_spacing (fixed end at the span start, sliding
    at its end), soffit ↔ pier-top node + bearing height, or ↔ the ground node."""
    ends_g, ends_p, kb, ra_b, rb_b = [], [], [], [], []
    is_ground = set(mesh.grounds.tolist())
    z_bear = -p.girder_bottom
    for s in range(p.n_spans):
        for end, kx in ((0, p.bearing_kx_fixed), (-1, p.bearing_kx_sliding)):
            sup = mesh.support_nodes[s if end == 0 else s + 1]
            for y in (p.bearing_half_spacing, -p.bearing_half_spacing):
                ends_g.append(mesh.girder[s, end])
                ends_p.append(sup)
                kb.append([kx, p.bearing_ky, p.bearing_kz])
                ra_b.append([0.0, y, z_bear])
                # the two points coincide: soffit = pier-top node + bearing height
                rb_b.append([0.0, y, p.bearing_height] if sup not in is_ground
                            else [0.0, 0.0, 0.0])
    asm.springs(np.array(ends_g), np.array(ra_b), np.array(ends_p), np.array(rb_b),
                np.array(kb))


def second_track_parts(p: SlabParams, layer_z: dict) -> list[tuple[float, float, float, float]]:
    """The second track of a double-track deck (``[deck] second_track``): the loaded track's
    layers mirrored to y = −e, as (mass kg/m, y m, z m, own polar inertia about its axis
    kg m²/m) per part: both rails, the slab and the base plate (each with half the CA mortar,
    as ``add_slab_and_base``); z from ``layer_z`` (``mesh.layer_heights``)."""
    y0, b = -p.track_eccentricity, p.rail_half_distance
    half_ca = 0.5 * p.mortar_density * p.slab_width * p.mortar_thickness
    out = [(p.rail_mass, y0 + b, layer_z["rail"], 0.0),
           (p.rail_mass, y0 - b, layer_z["rail"], 0.0)]
    for name, rho, w, t in (("slab", p.slab_rho, p.slab_width, p.slab_thickness),
                            ("base", p.base_rho, p.base_width, p.base_thickness)):
        m = rho * w * t + half_ca
        out.append((m, y0, layer_z[name], m * (w * w + t * t) / 12.0))
    return out


def add_deck_mass(asm: Assembler, p: SlabParams, mesh: SlabMesh) -> None:
    """``[deck] second_track``: the second track's mass rigidly on the girder nodes (lumped
    with the tributary lengths; a point mass m at offset r moves by u + θ × r, so it adds
    m Tᵀ T, T = [I, −skew(r)], and its own polar inertia on θx). Part of the structural
    (Rayleigh) mass, as the girder's. Nothing without it."""
    if not p.deck_second_track:
        return
    M6 = np.zeros((6, 6))
    for m, y, z, ixx in second_track_parts(p, mesh.layer_z):
        T = np.hstack([np.eye(3), -skew(np.array([0.0, y, z]))])          # (3, 6)
        M6 += m * T.T @ T
        M6[3, 3] += ixx
    le, ne = mesh.element_length, mesh.elements_per_span
    trib = np.full(ne + 1, le)
    trib[[0, -1]] = 0.5 * le
    nodes = mesh.girder.ravel()
    dofs = nodes[:, None] * DOF + np.arange(6)
    mats = np.tile(trib, p.n_spans)[:, None, None] * M6
    asm.add("M", dofs, mats)
    asm.add("Ms", dofs, mats)


def assemble(p: SlabParams, mesh: SlabMesh) -> tuple[Assembler, int]:
    """Step 2, elements → assemble: every element of the model, in the fixed order of the
    module docstring. Returns (the assembler, the number of fasteners)."""
    asm = Assembler()
    add_rails(asm, p, mesh)
    add_slab_and_base(asm, p, mesh)
    add_girders(asm, p, mesh)
    add_piers(asm, p, mesh)
    n_fasteners = add_fasteners(asm, p, mesh)
    add_mortar(asm, p, mesh)
    add_connection(asm, p, mesh)
    add_bearings(asm, p, mesh)
    add_deck_mass(asm, p, mesh)
    return asm, n_fasteners


# ============================================================================ step 3: constrain
@dataclass
class ReducedSystem:
    """The matrices on the n free DOFs (CSR, (n, n) unless noted): K, M; C_layers (the track
    layers' dampers), Ks, Ms (girder and pier elements, for Rayleigh damping); K_fg, M_fg (CSC,
    (n, 2 (n_spans + 1))): couplings to the driven support DOFs, uy then uz of each support's
    base node. free_dofs (n,) full DOF indices; red (6 n_nodes,) full → reduced index, n for
    a constrained DOF."""

    free_dofs: np.ndarray
    red: np.ndarray
    K: scipy.sparse.csr_matrix
    M: scipy.sparse.csr_matrix
    C_layers: scipy.sparse.csr_matrix
    Ks: scipy.sparse.csr_matrix
    Ms: scipy.sparse.csr_matrix
    K_fg: scipy.sparse.csc_matrix
    M_fg: scipy.sparse.csc_matrix

    @property
    def n_dof(self) -> int:
        return self.free_dofs.size


def constrain(mesh: SlabMesh, asm: Assembler) -> ReducedSystem:
    """Step 3, constrain: the ground nodes and pier bases are fixed (all 6 DOFs); with
    ``track.approach_full_length`` < inf also the rails' ux on the far approach
    (``mesh.far_approach``): no wheel loads or reads it, no longitudinal wheel force is
    modelled, and the rail is axially rigid against its fasteners there (E A / le = 2.5e9 N/m
    against kx = 1.8e7 N/m per fastener), so ux only carries the rail-foot offset coupling of
    the fasteners' kx to the bending rotation (tests/test_slab_approach.py)."""
    ndof_full = mesh.ndof_full
    fixed = np.zeros(ndof_full, dtype=bool)
    for gn in mesh.grounds:
        fixed[gn * DOF:(gn + 1) * DOF] = True
    for pb in mesh.piers[:, -1]:
        fixed[pb * DOF:(pb + 1) * DOF] = True
    if mesh.far_approach is not None and mesh.far_approach.any():
        fixed[mesh.rail[:, mesh.far_approach].ravel() * DOF + UX] = True
    fd = np.flatnonzero(~fixed)
    n = fd.size
    red = np.full(ndof_full, n, dtype=np.intp)
    red[fd] = np.arange(n)
    sel = lambda A: A[fd][:, fd].tocsr()    # noqa: E731
    K_full, M_full = asm.matrix("K", ndof_full), asm.matrix("M", ndof_full)
    K, M = sel(K_full), sel(M_full)
    base_n = np.array(mesh.support_base_nodes)
    g_dofs = np.concatenate([base_n * DOF + UY, base_n * DOF + UZ])
    K_fg = K_full[fd][:, g_dofs].tocsc()
    M_fg = M_full[fd][:, g_dofs].tocsc()
    C_layers = sel(asm.matrix("C", ndof_full))
    Ks, Ms = sel(asm.matrix("Ks", ndof_full)), sel(asm.matrix("Ms", ndof_full))
    return ReducedSystem(fd, red, K, M, C_layers, Ks, Ms, K_fg, M_fg)


# ============================================================================ step 4: damp
def rayleigh(p: SlabParams) -> tuple[tuple[float, float], tuple[float, float]]:
    """((f_v, f_l) Hz, (α 1/s, β s)): Rayleigh coefficients for ``damping_ratio`` at the
    closed-form first vertical and lateral bending frequencies of one span on rigid supports
    carrying the track mass (and the second track's, ``[deck] second_track``)."""
    mt = p.rho * p.A + p.track_mass() + p.deck_mass()
    f_v = (math.pi / p.span_length) ** 2 * math.sqrt(p.E * p.Iy / mt) / (2 * math.pi)
    f_l = (math.pi / p.span_length) ** 2 * math.sqrt(p.E * p.Iz / mt) / (2 * math.pi)
    w1, w2 = 2 * math.pi * f_v, 2 * math.pi * f_l
    z = p.damping_ratio
    alpha, beta = ((z * w1, z / w1) if w1 == w2 else
                   (2 * z * w1 * w2 / (w1 + w2), 2 * z / (w1 + w2)))
    return (f_v, f_l), (alpha, beta)


def damping(system: ReducedSystem, alpha: float, beta: float) -> scipy.sparse.csr_matrix:
    """C (n, n) = the layer dampers + α M_s + β K_s (girders and piers only)."""
    C = (system.C_layers + alpha * system.Ms + beta * system.Ks).tocsr()
    C.eliminate_zeros()
    return C


__all__ = ["Assembler", "LAYER_DAMPING_HZ", "ReducedSystem", "add_bearings", "add_connection",
           "add_deck_mass", "add_fasteners", "add_girders", "add_mortar", "add_piers",
           "add_rails", "add_slab_and_base", "assemble", "constrain", "damping", "rayleigh",
           "rect_beam", "rect_torsion_constant", "second_track_parts", "skew"]
