"""3D multi-car ICE-3 train (paper §2.2) with Hertz and creep wheel–rail contact (issue 4).

Degrees of freedom (per car, 31)
--------------------------------
car body and two bogies: y, z, roll θ, pitch φ, yaw ψ (5 each); four wheelsets: y, z, roll, yaw.

* The paper's Table 1 has the longitudinal x of every body and no wheelset z. The wheelset vertical
  displacement z is ADDED because the Hertz normal force needs the wheel–rail relative
  displacement (compression) — the paper's "closely attached" wheelset has no such DOF.
* The longitudinal DOFs x are DROPPED: the train runs at constant speed, the cars have no
  couplers in the paper's model, and x only couples to the other DOFs through the longitudinal
  springs' lever arms (pitch–x). Consequence: the longitudinal springs act as if the bodies were
  held at their nominal x; in particular the rigid pitch of a whole car stretches the
  longitudinal springs (bodies at different heights), so the suspension stiffness has 4
  (not 5) rigid-body modes per car: y, z, roll, yaw.
* Wheelset spin Ω = v/r0 is a constant (no pitch DOF of the wheelset, as in the paper).

DOF order in a car: body 0–4, front bogie 5–9, rear bogie 10–14, wheelset w (front to rear) at
15 + 4w … 18 + 4w. Global arrays are (n_cars, 31), car 0 in front.

Geometry (z up; paper Table 4)
------------------------------
Heights: wheelset centre (axle) 0; bogie CG h3 above it (tractor -0.05 m, trailer 0.10 m);
secondary suspension h2 = 0.30 m above the bogie CG; body CG h1 = 0.8 m above the secondary
suspension. Bogie centres at x = ±Lc (front +), wheelsets at ±Lt from their bogie centre.
Springs (one per side s = ±1, each a 3D spring–damper split into three axial elements):
secondary x at y = ±b3, y and z at y = ±b1 (body x = ±Lc, bogie x = 0); primary x at y = ±b4, y and
z at ±b2 (bogie x = ±Lt, wheelset centre). Values in Table 4 are per spring (as Eqs. 8–12 imply:
4 k2z per car, 2 k1z per wheelset) in kN/m and kN·s/m, converted to SI here.

Table 4 label errors resolved: the second "c1y" is c1z = 30 kN·s/m (tractor and trailer);
k1z, k2z and c2z are vertical although labelled "lateral". J_wy (labelled "pitch") is used as the
wheelset yaw inertia J_wz: the wheelset has no pitch DOF and Eq. 5 needs J_wz.

Assembly: energy principle. For every axial element with unit direction e between point pA of
body A and pB of body B, the elongation is ``e·(u_A(pA) - u_B(pB)) = B q`` with the small-rotation
kinematics ``u(p) = t + ω × p``; K += k Bᵀ B, C += c Bᵀ B. Gravity is the load vector -m g on the
z DOFs. The matrices were checked against the legible entries of Eqs. 8–12
(tests/test_vehicle3d.py): all agree except
  - Eq. 9 (bogie, y–roll): the paper has 2·2h3 k1y only; the assembly gives 2(2h3 k1y - h2 k2y)
    (the secondary lateral spring sits h2 above the bogie CG; Eq. 11's -h2 k2y entry confirms it);
  - Eq. 10 (wheelset roll) has 2 b0² k1z and Eq. 12 (bogie roll–wheelset roll) ±2 b0 b2 k1z;
    with the primary vertical springs at ±b2 the energy gives 2 b2² k1z and -2 b2² k1z. b0 enters
    only through the contact (wheel) forces;
  - Eq. 12 (bogie yaw–wheelset y): the paper's sign (-1)^k is the opposite of the assembly's for
    wheelset 1 = front wheelset (-2 Lt k1y for the front, +2 Lt k1y for the rear wheelset).

Contact: :func:`vehicle_fmu.contact.contact_forces` (Hertz + Kalker/Shen–Hedrick–Elkins,
equivalent geometry). Coordinates are absolute, from the unloaded reference (springs unstressed,
every wheel touching the undeformed rail with zero compression); the static state is a nonlinear
solve (gravity + Hertz), so the static compression is part of the state.

Profile-based contact (issue 5): ``geometry=profile_geometry("S1002", "UIC60")`` (or
``[ice3_3d] wheel_profile / rail_profile``) uses the trace-method tables with the per-wheel Hertz
constant, ellipse and Kalker coefficients (contact module, "Profile-based contact"); r0 and b0 of
the contact become the centred wheelset's rolling radius and contact half distance from the
profiles (S1002/UIC60 1:40, 1435/1360, tape radius 0.46 m, elastic contact: 0.46003 m, 0.75040 m
(rigid 0.45991, 0.75323); LM/60 kg/m: 0.46034 m, 0.74403 m (rigid 0.46041, 0.74289)); the cars' r0 is the wheel radius at the tape circle. The linearisation
(Jq, Jv, Jr, hence ``linear_matrices``/``critical_speed``) is the same finite-difference Jacobian
of that contact function at the centred static state. The contact point is by default the
elastic equivalent one (``contact="elastic"``: Kik–Piotrowski virtual penetration 0.55 × the
Hertz approach under the trailer's static wheel load, 71.6 kN; wheelrail_geometry module doc,
"Elastic contact"); ``contact="rigid"`` keeps the rigid point and ``"two_point"`` adds the second
minimum as its own contact. Measured linear critical speeds (tractor / trailer, km/h;
tests/test_vehicle_profiles.py), elastic: LM/60 kg/m default none below 600 / none, Table 4
195.8 / 185.0; S1002/UIC60 default 335.7 / 472.4, Table 4 144.5 / 141.6; rigid: LM/60 kg/m
Table 4 224.6 / 210.7, S1002/UIC60 default 474.2 / none, Table 4 177.6 / 168.8 (the elastic
point shares the centred S1002 wheel's load between tread and flange root, 8.5 µm apart, and
nearly doubles the Δr slope at the centre: 0.39 against 0.22; LM/60 kg/m 0.20 against 0.16). With the rigid point,
S1002/UIC60 1:40 has a contact-point jump at |y| = 0.2–0.3 mm (Δr steps by 0.44 mm): a 3 mm
offset ends in a ~6.5 Hz limit cycle of 0.54 / 1.32 / 2.30 mm at 200 / 300 / 400 km/h although
the linearisation is stable up to 474 km/h; ``two_point`` does not remove it (decays at 200
km/h, 1.34 / 2.46 mm at 300 / 400 km/h with contact losses: the second minimum vanishes with a
10–23 µm gap). With the elastic point (default) the offset decays below the critical speed
(0.2 / 2.7 µm after 5 s at 200 / 300 km/h) and hunts above it (2.49 mm at 400 km/h). Step: for the profile
contact the fixed-point iteration starts from R extrapolated from the last two steps and mixes
the iterates by Anderson(1) (``step``); the static solve backtracks on the residual norm
(``_newton_static``) and can still fail when a lateral rail offset at initialization puts a
wheel at a contact-point jump.

Yaw dampers and hunting stability (documented extension of Table 4)
------------------------------------------------------------------
Table 4 lists no yaw (anti-hunting) dampers, although the ICE 3 has them between car body and
bogie frames. Pure Table 4 (``CarParams.table4``, i.e. ``c_yd = 0``) with the cone λ = 1/20 hunts
from 266.9 km/h (tractor) and 243.9 km/h (trailer): bogie hunting near the bogie's kinematic
frequency. The DEFAULT cars (``CarParams.of``) add one yaw damper per
bogie side (:data:`YAW_DAMPER`, sourced there): a longitudinal Maxwell element, damper
c_yd = 300 kN·s/m in series with k_yd = 10 MN/m, at y = ±1.35 m between body and bogie. Its force
Fd is a state (per car 4, tension positive), integrated with the trapezoidal rule like the rest
(F1 = r F0 + k_e (e1 - e0), exact discrete energy balance, see ``prepare``); it dissipates Fd²/c_yd
and stores Fd²/(2 k_yd) (:meth:`~Ice3Train3D.energy`, :meth:`~Ice3Train3D.dissipation_rate`).
The linear stability analysis (:meth:`~Ice3Train3D.state_matrix`) carries Fd as first-order
states. Measured linear critical speeds (tractor / trailer, km/h; cone; none = none below 600
km/h; tests/test_vehicle3d.py, the rest by the same ``critical_speed``, 2026-12-15), with the
cone's Kalker coefficients from the correct
Hertz ellipse (:func:`vehicle_fmu.contact.cone_ellipse`; f11 = 1.02e7 N at 71.6 kN):

* λ = 0.05 (default cone): Table 4 266.9 / 243.9; default none / none
* yaw damper without series stiffness (k_yd = 1e11), k_yd = 20 MN/m, k1x = 30 MN/m: default
  none / none (Table 4 with k1x = 30 MN/m: 251.4 / 224.5)
* c_yd = 150 kN·s/m: none / 547.3
* λ = 0.03: Table 4 344.2 / 309.5; λ = 0.04: 298.4 / 271.1; λ = 0.10: 187.2 / 173.7;
  λ = 0.20: 131.0 / 122.8; default none / none for λ = 0.03–0.10, 374.7 / 533.7 for λ = 0.20

Until 2026-12-15 the cone's Kalker coefficients were 37 % low (the ellipse was computed with
the modulus of one body instead of the combined one); with those, the default had a
low-frequency (1.0–1.5 Hz) lateral mode of bogies and wheelsets that became unstable for low
conicity (λ ≤ 0.04: 179–183 km/h), a rigid or stiff yaw damper (140–167 km/h) or a stiff primary
yaw (k1x = 30 MN/m: 142 km/h). With the correct coefficients that mode is well damped: at
200 / 300 / 400 km/h the least damped modes with wheelset participation (> 5 % of the
displacement norm in the wheelset lateral DOFs) have -0.91 / -1.54 / -2.06 1/s (trailer, 1.37 /
1.69 / 1.99 Hz) and -1.84 / -3.53 / -3.37 1/s (tractor); the least damped modes of all are
car-body modes, -0.36 (tractor, 0.52 Hz) and -0.48 1/s (trailer, 0.58 Hz), which a wheelset
offset hardly excites (tests). The low-conicity "shaking" known for high-speed profiles (LMA on
60N rail, nominal λ ≈ 0.04: Zhang, Chi et al., J. Mech. Eng. 61(24) 2025 180–189) is therefore
not reproduced by the cone model with these dampers. Published equivalent conicities of the
LM tread on 60 kg/m rail at 1:40 were NOT found with the search tool (only LMA's ≈ 0.04); the cone
λ = 1/20 stays an assumption (contact module). Not modelled: the yaw damper's blow-off (3 kN at
0.01 m/s in the source), so at larger amplitudes the real damper is weaker; flange contact.

The linear analysis itself is checked against closed forms (tests): Klingel's wavelength
2π sqrt(r0 b0/λ) of a free wheelset to 1e-4, and Wickens' critical speed of a wheelset restrained
by ky, kψ to a fixed frame (pure cone, no spin creep) within 1 % (measured ≤ 4e-4); with the
default cone's roll coupling the wheelset's kinematic wavelength is longer by
sqrt(1 + r0 σ/b0) = 1.015 (the lateral creepage contains r0 θ', and the cone's roll follows
θ = σ y/b0).

Integration
-----------
Newmark average acceleration (γ = 1/2, β = 1/4; trapezoidal rule, unconditionally stable, exact
discrete energy balance). The contact force is split into its Jacobian at the static state on the
flat rail — ``Jq``, ``Jv`` (wheelset displacements and rates: linearised Hertz stiffness ≈ 1.5e9 N/m
per wheel, linear creep damping ∝ 1/v) and ``Jr`` (rail inputs) — and a remainder R:
``M a + (C - Jv) v + (K - Jq) q = f_g + Jr r + R(q, v, r)``. The linear part is inverted once per
step size (per car; cars are uncoupled, so everything is batched over cars), R is resolved by
fixed-point iterations on the accelerations, a = a0 + S⁻¹[:, w] R, starting from the last step's
R, until R changes by less than ``tol`` (N, default 1 N). The iteration converges by a factor of
~1e-3 per iteration (measured), so one contact evaluation per step is typical (1.02 per step under
1 mm irregularities). Everything is vectorised over cars and wheels (no Python loop over cars).
Initialization: nonlinear static solve on the given rail (Newton, rail applied in 20 µm
increments) and the velocity of the quasi-static solution, so a moving rail excites no start-up
transient of the ~130 Hz, ~1 % damped wheel–rail mode.

Outputs (besides :class:`~vehicle_fmu.base.VehicleModel`'s)
---------------------------------------------------------------
``Q`` (n_wheels,) = -Fz, the VERTICAL wheel force P of railway usage (0 when contact is lost);
``Yf`` = |Fy|, the LATERAL wheel force (railway "Q"). ``QP`` = Yf/Q, the derailment coefficient
(railway Q/P; 0 where contact is lost, see ``contact_lost``). ``dPP`` = (P0 - Q)/P0, wheel unloading
rate with P0 the static wheel load. ``H`` (n_axles,) = Fy(left) + Fy(right), the lateral force
by the wheelset on the track (signed, N). ``car_ay/az`` body centre; ``car_ay_front/rear``,
``car_az_front/rear`` body accelerations on its centre line at x = ±Lc (over the bogies), CG height.
``contact_loss_count``: cumulative number of (wheel, step) pairs with zero compression.
"""

from vehicle_fmu.ice3.assembly import car_matrices, maxwell_impedance, springs, yaw_dampers
from vehicle_fmu.ice3.config import (CONTACT_MODES, ICE3_3D_KEYS, PROFILE_KEYS, build_ice3_3d,
                                     profile_geometry, resolve_profile_paths)
from vehicle_fmu.ice3.dynamics import Ice3Train3D
from vehicle_fmu.ice3.params import (BODY, BOGIE0, BOGIE1, CAR_PARAM_NAMES, GEOMETRY, NDOF, TABLE4,
                                     WS0, WS_DOFS, YAW_DAMPER, CarParams)
from vehicle_fmu.ice3.stability import LinearStability

__all__ = ["Ice3Train3D", "CarParams", "TABLE4", "GEOMETRY", "YAW_DAMPER", "CAR_PARAM_NAMES",
           "NDOF", "BODY", "BOGIE0", "BOGIE1", "WS0", "WS_DOFS", "car_matrices", "springs",
           "yaw_dampers", "maxwell_impedance", "LinearStability", "build_ice3_3d",
           "profile_geometry", "CONTACT_MODES", "ICE3_3D_KEYS", "PROFILE_KEYS",
           "resolve_profile_paths"]
