"""The slab-track bridge model ``SlabTrackBridge`` (``track = "slab"``): API of ``GirderBridge``.

Built in named steps (``__init__``): nodes (``mesh.build_mesh``) → elements and assembly
(``assembly.assemble``) → constraints (``assembly.constrain``) → damping (``assembly.rayleigh``,
``assembly.damping``) → factorisation (the Newmark integrator) → wheel-mapping and monitor
tables. The model overview, conventions and modelling choices are in the package docstring
(``bridge_fmu/slab/__init__.py``). Only numpy/scipy and the stdlib (shipped inside the FMU).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg

from bridge_fmu.beam import LATERAL, VERTICAL, VERTICAL_SIGN
from bridge_fmu.interface import SUPPORT_MODES
from bridge_fmu.newmark import NewmarkAverageAcceleration, WheelStateMixin, spd_solver
from bridge_fmu.slab.assembly import ReducedSystem, assemble, constrain, damping, rayleigh
from bridge_fmu.slab.mesh import DOF, RX, UX, UY, UZ, SlabMesh, build_mesh
from bridge_fmu.slab.params import SlabParams, SlabParamsError


# Hermite coefficient rows for the 8 rail DOFs a wheel couples to (lateral uy1 θz1 uy2 θz2,
# vertical uz1 θy1 uz2 θy2), @ [1, ξ, ξ², ξ³] gives the weights (as girder.py).
def _shape_coef(le):
    herm = np.array([[1.0, 0.0, -3.0, 2.0],
                     [0.0, le, -2.0 * le, le],
                     [0.0, 0.0, 3.0, -2.0],
                     [0.0, 0.0, -le, le]])
    return np.vstack([herm, VERTICAL_SIGN[:, None] * herm])


_ROW_SUM = np.zeros((4, 16))
_ROW_SUM[0, :4] = _ROW_SUM[1, 4:8] = _ROW_SUM[2, 8:12] = _ROW_SUM[3, 12:] = 1.0


class SlabTrackBridge(WheelStateMixin):
    """Slab-track bridge under ``n_slots`` wheel slots; API of ``girder.GirderBridge``.

    Attributes after construction (n = ``n_dof`` free DOFs): ``mesh`` (``SlabMesh``) and its
    node arrays (``rail_nodes`` …, ``node_x`` m, ``node_layer``), ``K``, ``M``, ``C`` (n, n)
    CSR (N/m, kg, N s/m), ``free_dofs`` (n,), ``rayleigh_frequencies`` (Hz),
    ``rayleigh_coefficients`` (1/s, s), ``x0``, ``x_end`` (m): the modelled track.
    """

    _row_sum = _ROW_SUM   # (4, gather rows) -> ry, rz, rvy, rvz

    def __init__(self, params: SlabParams, n_slots: int, *, permc_spec: str = "MMD_AT_PLUS_A",
                 solver: str = "auto"):
        # solver: "auto" (QDLDL if installed, else SuperLU), "qdldl" or "superlu"; permc_spec:
        # SuperLU's ordering (MMD_AT_PLUS_A: the fastest SuperLU solves here, issue 23)
        _check(params, n_slots)
        self.params = params
        self.n_slots = int(n_slots)
        mesh = build_mesh(params)                                   # 1 nodes
        self._set_mesh(mesh)
        asm, self.n_fasteners = assemble(params, mesh)              # 2 elements → assemble
        system = constrain(mesh, asm)                               # 3 constrain
        self._set_system(system)
        self.rayleigh_frequencies, self.rayleigh_coefficients = rayleigh(params)   # 4 damp
        self.C = damping(system, *self.rayleigh_coefficients)
        self._factorise(permc_spec, solver)                         # 5 factorise
        self._wheel_tables(mesh)                                    # 6 wheel mapping
        self._monitor_tables(mesh)                                  # 7 monitors
        self._support = None         # support-motion influence (enable_support_motion)

    # ------------------------------------------------------------ construction steps
    def _set_mesh(self, mesh: SlabMesh) -> None:
        """Keep the node numbering: node arrays (int ids), node_x (m), layer_z (m), grid."""
        p = self.params
        self.mesh = mesh
        self.element_length = mesh.element_length                  # m
        self.x0, self.x_end = p.x_track                             # m
        self.elements_per_span = mesh.elements_per_span
        self.n_rail_el = mesh.n_grid
        self.ground_nodes = mesh.grounds                            # (n_spans + 1,)
        self.node_layer, self.node_x = mesh.node_layer, mesh.node_x  # (n_nodes,)
        self.rail_nodes, self.slab_nodes, self.base_nodes = mesh.rail, mesh.slab, mesh.base
        self.girder_nodes, self.pier_nodes = mesh.girder, mesh.piers
        self.layer_z = mesh.layer_z
        self.support_nodes = mesh.support_nodes            # pier-top node (or ground) 0..n_spans
        self.support_base_nodes = mesh.support_base_nodes  # driven by support motion

    def _set_system(self, system: ReducedSystem) -> None:
        """Keep the reduced matrices K, M (n, n) and the full → reduced DOF map."""
        self.free_dofs = system.free_dofs
        self.n_dof = system.n_dof
        self._red = system.red
        self.K, self.M = system.K, system.M
        # couplings of the free DOFs to the driven support DOFs (uy, uz of each support's
        # base node), ordered y of supports 0..n, then z of supports 0..n: support motion
        self._K_fg, self._M_fg = system.K_fg, system.M_fg

    def _factorise(self, permc_spec: str, solver: str) -> None:
        """Step 5: the Newmark integrator on (M, C, K); its effective matrix is factorised
        per step size in ``prepare``, K itself on the first ``static_displacement``. State
        buffer (3, n + 1): u, v, a with an always-zero pad column (constrained DOFs)."""
        self.permc_spec, self.solver = permc_spec, solver
        self._integrator = NewmarkAverageAcceleration(self.M, self.K, self.C, pad=1,
                                                      permc_spec=permc_spec, solver=solver)
        self._uv_flat = self._integrator.state_buffer[:2].reshape(-1)
        self._buf = self._integrator.state_buffer
        self._K_solve = None

    def _wheel_tables(self, mesh: SlabMesh) -> None:
        """Step 6, wheel mapping onto the rails: ``_elem_dofs`` (16, 2 (n_grid + 1)) reduced
        indices of the 8 rail DOFs of each element (u rows, then v rows; a dummy column n per
        rail for off-track wheels), the Hermite coefficients and the per-slot work arrays
        (…, n_slots)."""
        n, n_grid, ns = self.n_dof, mesh.n_grid, self.n_slots
        ridx = lambda nodes, d: self._red[nodes * DOF + d]          # noqa: E731
        rows = np.concatenate([LATERAL, VERTICAL])                  # 8 element-local DOFs
        tabs = []
        for r in range(2):
            left = mesh.rail[r, :-1]
            dofs = np.vstack([np.where(o < 6, ridx(left, o % 6), ridx(mesh.rail[r, 1:], o % 6))
                              for o in rows])                       # (8, n_grid)
            tabs.append(np.hstack([dofs, np.full((8, 1), n, dtype=np.intp)]))
        elem = np.hstack(tabs)                                      # (8, 2 (n_grid + 1))
        self._elem_dofs = np.vstack([elem, elem + (n + 1)])          # u rows, v rows
        self._rail_of_slot = (np.arange(ns) % 2) * (n_grid + 1)
        self._coef = _shape_coef(mesh.element_length)
        self._coef2 = np.vstack([self._coef, self._coef])
        self._V = np.ones((4, ns))
        self._g = np.zeros(ns)
        self._W2 = np.zeros((16, ns))
        self._idx2 = np.full((16, ns), n, dtype=np.intp)
        self._idx2[8:] = 2 * n + 1
        self._dV = np.zeros((4, ns))
        self._FW = np.zeros((8, ns))
        self._x_cached = np.full(ns, np.nan)
        self._on_track = np.zeros(ns, dtype=bool)
        self._wheel_speed = np.zeros(ns)
        self._x_state = np.zeros(ns)

    def _monitor_tables(self, mesh: SlabMesh) -> None:
        """Step 7: reduced indices (n = the always-zero pad) of the monitored DOFs, each
        (n_spans,): girder, rails and slab at mid-span, pier tops at the END of each span."""
        p, n = self.params, self.n_dof
        ridx = lambda nodes, d: self._red[nodes * DOF + d]          # noqa: E731
        ne = mesh.elements_per_span
        mid = ne // 2
        gm = mesh.girder[:, mid]
        rail_mid = mesh.g_b0 + np.arange(p.n_spans) * ne + mid
        self._mon_idx = {
            "mid_y": ridx(gm, UY), "mid_z": ridx(gm, UZ), "mid_rx": ridx(gm, RX),
            "rail_mid_z": (ridx(mesh.rail[0, rail_mid], UZ), ridx(mesh.rail[1, rail_mid], UZ)),
            "slab_mid_z": ridx(mesh.slab[np.arange(p.n_spans) * ne + mid], UZ),
        }
        tops = np.array(mesh.support_nodes[1:])     # support at the END of span i
        on_ground = np.isin(tops, mesh.grounds)
        self._pier_top = (np.where(on_ground, n, ridx(tops, UX)),
                          np.where(on_ground, n, ridx(tops, UY)))

    # ------------------------------------------------------------ modal info
    def frequencies(self, n_modes: int) -> np.ndarray:
        """Lowest n_modes natural frequencies of the undamped model (Hz), ascending."""
        return self.modes(n_modes)[0]

    def modes(self, n_modes: int):
        """(f (n_modes,) Hz ascending, shapes (n_dof, n_modes) M-normalised)."""
        n_modes = int(n_modes)
        if not 1 <= n_modes < self.n_dof - 1:
            raise ValueError(f"n_modes must be in [1, {self.n_dof - 2}], got {n_modes}")
        lam, phi = scipy.sparse.linalg.eigsh(self.K.tocsc(), k=n_modes, M=self.M.tocsc(),
                                             sigma=-1.0, which="LM")
        o = np.argsort(lam)
        return np.sqrt(np.clip(lam[o], 0.0, None)) / (2 * np.pi), phi[:, o]

    # ------------------------------------------------------------ wheel mapping
    def wheel_columns(self, x, g=None, xi=None):
        """Per slot (x (n_slots,) m): the column of ``_elem_dofs`` of its rail element (the
        rail's dummy column off the modelled track), ξ ∈ [0, 1] in that element, and whether
        it is on the track. Elements are half-open [start, end). ``g``, ``xi``: optional work
        arrays (n_slots,) to fill."""
        g = np.subtract(x, self.x0, out=g)
        g *= 1.0 / self.element_length
        e = np.floor(g)
        n_el = self.n_rail_el
        on = (e >= 0) & (e < n_el)
        np.fmax(e, -1.0, out=e)
        np.fmin(e, float(n_el), out=e)
        e[e < 0] = n_el                                   # both sides → the dummy column
        xi = np.subtract(g, np.floor(g), out=xi)
        xi[~np.isfinite(xi)] = 0.0
        np.fmax(xi, 0.0, out=xi)
        np.fmin(xi, 1.0, out=xi)
        return e.astype(np.intp) + self._rail_of_slot, xi, on

    def _locate(self, x: np.ndarray) -> None:
        """Rail element and Hermite weights of each wheel; off-track wheels → dummy index
        (no load, zero response)."""
        col, _, self._on_track = self.wheel_columns(x, self._g, self._V[1])
        self._idx2 = self._elem_dofs.take(col, axis=1)
        V = self._V
        np.multiply(V[1], V[1], out=V[2])
        np.multiply(V[2], V[1], out=V[3])
        np.matmul(self._coef2, V, out=self._W2)
        self._x_cached[:] = x

    def _ensure_located(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n_slots,):
            raise ValueError(f"x must have shape ({self.n_slots},), got {x.shape}")
        if not (x == self._x_cached).all():
            self._locate(x)
        return x

    def load_vector(self, x, Fy, Fz) -> np.ndarray:
        """Reduced nodal load vector (n_dof,) of the wheel forces at the rail axes."""
        self._ensure_located(x)
        FW, W = self._FW, self._W2
        np.multiply(W[:4], Fy, out=FW[:4])
        np.multiply(W[4:8], Fz, out=FW[4:])
        return np.bincount(self._idx2[:8].ravel(), weights=FW.ravel(),
                           minlength=self.n_dof + 1)[:self.n_dof]

    def off_track_loads(self, x, Fy, Fz) -> list[int]:
        """1-based slots with a non-zero force outside the modelled track."""
        self._ensure_located(x)
        loaded = (np.asarray(Fy) != 0.0) | (np.asarray(Fz) != 0.0)
        return (np.flatnonzero(loaded & ~self._on_track) + 1).tolist()

    # ------------------------------------------------------------ solution
    def prepare(self, h: float) -> None:
        """Factorise the Newmark effective matrix for macro step h (s); cached per h."""
        self._integrator.prepare(h)

    def static_solve(self, x, Fy, Fz, ground=None) -> None:
        """Static state K u = F, v = a = 0. Raises ValueError if a loaded wheel is off the
        modelled track (the initial train must stand on it). ``ground``: support motion at
        this time (see ``enable_support_motion``; the ground must be at rest: its
        displacement enters quasi-statically, its velocity and acceleration are ignored)."""
        if self._support is not None:
            self._set_ground(ground)
        bad = self.off_track_loads(x, Fy, Fz)
        if bad:
            raise ValueError(f"wheel slots {bad} carry a load outside the modelled track "
                             f"[{self.x0}, {self.x_end}) m at initialization; lengthen "
                             "[track] approach_length or move the train")
        F = self.load_vector(x, Fy, Fz)
        self._integrator.set_state((self.static_displacement(F), np.zeros(self.n_dof),
                                    np.zeros(self.n_dof)))
        self._wheel_speed[:] = 0.0
        self._x_state[:] = x
        self._update_total()

    def static_displacement(self, F) -> np.ndarray:
        """u = K⁻¹ F (reduced DOFs), K factorised on first use."""
        if self._K_solve is None:
            self._K_solve = spd_solver(self.K, permc_spec=self.permc_spec, solver=self.solver)
        return self._K_solve(np.asarray(F, dtype=float))

    def step(self, h: float, x, Fy, Fz, ground=None) -> None:
        """One Newmark step t → t+h; x, Fy, Fz (n_slots,) at t+h (wheel speeds from x);
        ``ground`` (3, n_support_inputs): the support motion at t+h when it is enabled."""
        self._advance_wheels(x, h)
        F = self.load_vector(x, Fy, Fz)
        if self._support is not None:
            self._set_ground(ground)
            F -= self._L @ self._ground[2]          # effective earthquake load −(M R + M_fg) ü_g
        self._integrator.step(F, h)
        self._update_total()

    # ------------------------------------------------------------ support motion
    def enable_support_motion(self, mode: str) -> None:
        """Switch the seismic support motion on ("uniform", "multiple") or off ("none").

        Formulation (relative motion with a quasi-static influence matrix; Clough & Penzien,
        *Dynamics of Structures*, 2nd ed. 1993, §26-4; Chopra, *Dynamics of Structures*,
        §9.7): the driven DOFs u_g are the lateral and vertical translations (y, z) of each
        support's base node (pier base; for abutments and rigid supports the ground node of
        that support line, which also carries the approach track next to it). The total
        free-DOF motion is u_t = u + R u_g, with the quasi-static influence matrix
        R = −K⁻¹ K_fg (K factorised once, one solve per driven DOF) and the dynamic part u
        integrated by Newmark under the wheel loads plus −(M R + M_fg) ü_g. The damping
        force of the quasi-static part, −(C R + C_fg) u̇_g, is neglected (Chopra §9.7:
        small; it would also put the mass-proportional Rayleigh term on the absolute
        velocity), so damping acts on the dynamic part only.

        * "multiple": every support its own motion; ``ground`` rows (u_g, u̇_g, ü_g), each
          (2 (n_spans+1),) = y of supports 0..n_spans, then z of supports 0..n_spans.
        * "uniform": one motion for all supports, ``ground`` (3, 2) = (y, z); R is the
          rigid-body translation ι (exact: K ι_full = 0), so "multiple" with identical
          motions gives the same result up to round-off.

        Displacements, velocities and accelerations seen through ``rail_response``,
        ``rail_slope`` and ``monitors`` are then TOTAL ones (the vehicle feels the shaking);
        ``_integrator`` holds the dynamic part. Longitudinal (x) support motion and
        foundation rotations are not modelled (they stay fixed).
        """
        if mode not in SUPPORT_MODES:
            raise ValueError(f"support_motion={mode!r}: expected one of {list(SUPPORT_MODES)}")
        n = self.n_dof
        if mode == "none":
            self._support = None
            self._buf = self._integrator.state_buffer
            self._uv_flat = self._buf[:2].reshape(-1)
            return
        R, M_fg = self._influence(mode)
        self._R = R                                   # (n, n_in)
        self._L = np.asarray(self.M @ R) + M_fg       # (n, n_in): M R + M_fg
        self._support = mode
        self._ground = np.zeros((3, R.shape[1]))
        self._tot = np.zeros((3, n + 1))              # total u, v, a (+ the zero pad)
        self._buf = self._tot
        self._uv_flat = self._tot[:2].reshape(-1)
        self._update_total()

    def _influence(self, mode: str) -> tuple[np.ndarray, np.ndarray]:
        """(R, M_fg), each (n_dof, n_in): the quasi-static influence matrix of the driven
        support DOFs (m/m) and the mass coupling of the free to the driven DOFs (kg) of a
        support-motion mode ("uniform": n_in = 2, "multiple": n_in = 2 (n_spans + 1))."""
        ns = len(self.support_base_nodes)
        if mode == "multiple":
            rhs = -self._K_fg.toarray()
            R = np.column_stack([self.static_displacement(rhs[:, j]) for j in range(2 * ns)])
            M_fg = self._M_fg.toarray()
        else:
            comp = self.free_dofs % DOF
            R = np.column_stack([(comp == UY), (comp == UZ)]).astype(float)
            M_fg = np.column_stack([self._M_fg[:, :ns].sum(axis=1).A1,
                                    self._M_fg[:, ns:].sum(axis=1).A1])
        return R, M_fg

    @property
    def support_motion(self) -> str:
        """The active support-motion mode ("none", "uniform", "multiple")."""
        return self._support or "none"

    @property
    def n_support_inputs(self) -> int:
        """Columns of ``ground``: 2 (uniform), 2 (n_spans + 1) (multiple), 0 (none)."""
        return 0 if self._support is None else self._R.shape[1]

    def _set_ground(self, ground) -> None:
        if ground is None:
            raise ValueError(f"support motion {self._support!r} is enabled: step and "
                             "static_solve need ground = (u_g, v_g, a_g)")
        g = np.asarray(ground, dtype=float)
        if g.shape != self._ground.shape or not np.isfinite(g).all():
            raise ValueError(f"ground: expected finite values of shape {self._ground.shape}, "
                             f"got shape {g.shape}")
        self._ground[:] = g

    def _update_total(self) -> None:
        """Total state = dynamic state + R (u_g, v_g, a_g) (only with support motion)."""
        if self._support is None:
            return
        n = self.n_dof
        np.matmul(self._ground, self._R.T, out=self._tot[:, :n])
        self._tot[:, :n] += self._integrator.state_buffer[:, :n]

    def rail_slope(self, x):
        """Slopes ∂ry/∂x, ∂rz/∂x of the rail under each wheel, (n_slots,)."""
        self._ensure_located(x)
        xi = self._V[1]
        D = self._dV
        D[0] = 0.0
        D[1] = 1.0
        np.multiply(xi, 2.0, out=D[2])
        np.multiply(xi, xi, out=D[3])
        D[3] *= 3.0
        D *= 1.0 / self.element_length
        g = self._uv_flat.take(self._idx2[:8]) * (self._coef @ D)
        return g[:4].sum(axis=0), g[4:].sum(axis=0)

    def monitors(self) -> dict[str, np.ndarray]:
        """Per span (n_spans,): girder axis mid-span 'mid_y', 'mid_z' (m), 'mid_ay', 'mid_az'
        (m/s²), its twist 'mid_rx' (rad, about +x); the girder top under the loaded track's
        axis, the point (y, z) = (e, girder top): 'track_mid_y' = uy − θx·top, 'track_mid_z'
        = uz + θx·e (m) and their accelerations 'track_mid_ay', 'track_mid_az' (m/s²);
        'rail_mid_z', 'rail_mid_az' (mean of both rails at mid-span); 'slab_mid_z',
        'slab_mid_az' (slab axis); 'pier_top_x', 'pier_top_y' (m) of the pier at the END of
        the span (0 for the last span: abutment, and for rigid supports)."""
        u, a = self._buf[0], self._buf[2]
        mi = self._mon_idx
        rl, rr = mi["rail_mid_z"]
        e, top = self.params.track_eccentricity, self.params.girder_top
        iy, iz, ix = mi["mid_y"], mi["mid_z"], mi["mid_rx"]
        return {"mid_y": u[iy], "mid_z": u[iz], "mid_ay": a[iy], "mid_az": a[iz],
                "mid_rx": u[ix],
                "track_mid_y": u[iy] - top * u[ix], "track_mid_z": u[iz] + e * u[ix],
                "track_mid_ay": a[iy] - top * a[ix], "track_mid_az": a[iz] + e * a[ix],
                "rail_mid_z": 0.5 * (u[rl] + u[rr]), "rail_mid_az": 0.5 * (a[rl] + a[rr]),
                "slab_mid_z": u[mi["slab_mid_z"]], "slab_mid_az": a[mi["slab_mid_z"]],
                "pier_top_x": u[self._pier_top[0]], "pier_top_y": u[self._pier_top[1]]}

    # ------------------------------------------------------------ helpers for services/tests
    def dof(self, nodes, d) -> np.ndarray:
        """Reduced DOF indices (n for constrained) of DOF d of the given global nodes."""
        return self._red[np.asarray(nodes) * DOF + d]

    def field(self, u, nodes, d) -> np.ndarray:
        """Values of DOF d at the nodes from a reduced vector u (0 where constrained)."""
        ext = np.append(u, 0.0)
        return ext[self.dof(nodes, d)]


def _check(params: SlabParams, n_slots) -> None:
    """Raise ``SlabParamsError`` listing every invalid parameter and an invalid n_slots."""
    probs = params.problems()
    if isinstance(n_slots, bool) or not isinstance(n_slots, (int, np.integer)) or n_slots < 1:
        probs.append(f"n_slots: expected an integer >= 1, got {n_slots!r}")
    if probs:
        raise SlabParamsError(probs)


__all__ = ["SlabTrackBridge"]
