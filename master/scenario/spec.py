"""The scenario's data model: frozen dataclasses, one per TOML section, and the allowed
values of every enumerated key. Units are SI; ``speed_kmh`` is the one key in km/h and
says so in its name. Defaults are set here and nowhere else (``docs/scenario-reference.md``
is generated from these fields: every field is made by :func:`key`, which puts its unit,
meaning and allowed values into the field's metadata). Parsing and checking:
:mod:`master.scenario.load`.
"""
from __future__ import annotations

from dataclasses import MISSING, asdict, dataclass, field


def key(default=MISSING, *, unit: str = "", doc: str, default_factory=MISSING,
        values: tuple | None = None):
    """A scenario key: ``dataclasses.field`` with the key's documentation in its metadata.

    unit : SI unit of the value ("" for dimensionless numbers, strings and flags).
    doc : what the key means, with the source of its default.
    values : the allowed values of an enumerated key (of a list key: of its items), or None.
    """
    return field(default=default, default_factory=default_factory,
                 metadata={"unit": unit, "doc": doc, "values": values})


COUPLINGS = ("gauss-seidel", "gauss-seidel-bridge-first", "gauss-seidel-extrapolated", "jacobi",
             "jacobi-extrapolated", "fixed-point", "aitken", "iqn-ils")
VEHICLE_TYPES = ("moving_loads", "sprung_mass", "ice3_3d")
IRREGULARITY_TYPES = ("none", "bump", "ramp", "harmonic", "file", "random", "kle")
RANDOM_COMPONENTS = ("vertical", "alignment", "cross_level", "gauge")
RANDOM_METHODS = ("fft", "series")
# the spectra of master/excitation/spectra.py (a test ties the two lists)
SPECTRA = ("german_low", "german_high", "china_hsr") + tuple(f"fra_{i}" for i in range(1, 7))
# allowed values of keys whose field metadata names them (master.scenario.load checks them all)
COUPLING_PREDICTORS = (0, 1, 2)
COUPLING_JACOBIANS = ("auto", "wheel", "flexibility", "none")
# the built-in trains of vehicle_fmu/trains.py (names are case-insensitive there)
TRAINS = ("ice3",) + tuple(f"hslm-a{i}" for i in range(1, 11))
TRACKS = ("none", "slab")
DIRECTIONS = ("z", "y")


@dataclass(frozen=True)
class RunSpec:
    name: str = key("scenario", doc="run name: the output folder `./out/<name>/`")
    macro_step: float = key(1e-3, unit="s", doc="co-simulation macro step h")
    output_interval: float = key(
        5e-3, unit="s",
        doc="recording interval, a whole multiple of `macro_step` (peaks are taken at every step)")
    free_vibration: float = key(
        1.0, unit="s", doc="simulated time after the last wheel has left the bridge")
    coupling: str = key(
        "iqn-ils", values=COUPLINGS,
        doc="coupling scheme. Implicit (need FMU state, `canGetAndSetFMUstate`): `iqn-ils`, "
            "`aitken`, `fixed-point`; explicit: `gauss-seidel` (vehicle first), "
            "`gauss-seidel-bridge-first`, `gauss-seidel-extrapolated`, `jacobi`, "
            "`jacobi-extrapolated`. The default is the cheapest scheme within 0.1 % on both "
            "tracks (docs: coupling.md)")
    allow_contact_loss: bool = key(
        False, doc="if false, a negative wheel–rail normal force stops the run (`ice3_3d` "
                   "reports contact loss as Q = 0 and counts it)")
    t0: float = key(0.0, unit="s", doc="start time")
    coupling_tol: float = key(
        1e-8, unit="m",
        doc="implicit schemes: converged when the rail residual (displacement change) is below "
            "it (the 3D train's inner contact iteration floors it near 1e-9 m)")
    coupling_max_iter: int = key(
        50, doc="sweeps per macro step before an implicit scheme gives up and stops the run")
    coupling_reuse: int = key(
        0, doc="IQN-ILS: past macro steps whose residual differences are reused, IQN-ILS(q) "
               "(docs: coupling.md)")
    coupling_predictor: int = key(
        1, values=COUPLING_PREDICTORS,
        doc="implicit schemes: order of the polynomial extrapolation of the rail state that "
            "starts each macro step's iterations (0 = last value); 1 cut sweeps per step "
            "6.66 → 6.00 on the 8-car paper case, 2 gave no further gain (docs: coupling.md)")
    coupling_jacobian: str = key(
        "auto", values=COUPLING_JACOBIANS,
        doc="IQN-ILS: model of the coupling Jacobian outside the quasi-Newton subspace: "
            "`wheel` (a learned 4 × 4 secant block per wheel), `flexibility` (wheelset Newton "
            "from the bridge FMU's flexibility outputs: 8-car paper case 3.49 → 2.01 sweeps "
            "per step), `none` (the identity: plain IQN-ILS); `auto` = `flexibility` for the "
            "built-in 3D vehicle (ice3_3d), `wheel` otherwise, where it already converges in "
            "2 sweeps (docs: coupling.md)")


@dataclass(frozen=True)
class VehicleSpec:
    fmu: str = key("", doc="path of an external vehicle FMU; \"\" = the built `fmus/vehicle.fmu`")
    vehicle_type: str = key("sprung_mass", values=VEHICLE_TYPES,
                            doc="vehicle model of the built FMU")
    train: str = key("ice3", values=TRAINS,
                     doc="built-in train: the paper's ICE-3 or HSLM-A1 … A10 of EN 1991-2 Annex E")
    n_cars: int = key(8, doc="cars of the ICE-3 (power cars at both ends, trailers between)")
    speed: float = key(
        200 / 3.6, unit="m/s",
        doc="constant speed (default 200 km/h); give it in km/h as `speed_kmh` instead "
            "(not both)")
    x_front: float | None = key(
        None, unit="m", doc="x of the front axle at t0; unset = at the first abutment "
                            "(`bridge.bridge_start`)")
    config: str = key("", doc="TOML of further vehicle parameters (`[sprung_mass]`, "
                              "`[moving_loads]`, `[ice3_3d]`, `[track]`; see the user guide)")
    parameters: dict = key(default_factory=dict,
                           doc="further FMU parameters by name (for external FMUs)")


@dataclass(frozen=True)
class BridgeSpec:
    fmu: str = key(
        "", doc="path of an external bridge FMU; \"\" = the built `fmus/bridge.fmu`. An external "
                "FMU keeps its own parameters: the keys below that the file leaves out take the "
                "FMU's start values, and it is handed only those that differ from them (docs: "
                "interface.md, what a `[bridge] fmu` section passes)")
    n_spans: int = key(5, doc="simply supported spans, paper §3")
    span_length: float = key(32.5, unit="m", doc="span length, paper §3")
    pier_height: float = key(
        14.0, unit="m", doc="pier height, paper §3 (ignored by bare girders: rigid supports)")
    bridge_start: float = key(0.0, unit="m", doc="x of the first abutment")
    track: str = key(
        "none", values=TRACKS,
        doc="`none`: bare girders on rigid supports; `slab`: CRTS II slab track, piers and "
            "approach track (the bridge FMU's own default is `slab`)")
    girder_E: float = key(3.45e10, unit="Pa", doc="girder Young's modulus, paper Table 5")
    girder_A: float = key(8.705, unit="m²", doc="girder cross-section area, paper Table 5")
    girder_Iy: float = key(10.811, unit="m⁴",
                           doc="girder second moment, vertical bending, paper Table 5")
    girder_Iz: float = key(80.945, unit="m⁴",
                           doc="girder second moment, lateral bending, paper Table 5")
    girder_rho: float = key(2650.0, unit="kg/m³", doc="girder density, paper Table 5")
    damping_ratio: float = key(
        0.03, doc="structural damping ratio, paper Table 5; Rayleigh, fitted at the first "
                  "vertical and first lateral bending mode")
    track_eccentricity: float = key(
        2.5, unit="m",
        doc="offset of the loaded track's axis from the girder axis (+ = left), paper Table 4 e "
            "(a double-track deck, the train on one track): the wheels' vertical loads twist "
            "the girder; the span monitors `mid_*` stay the girder axis, `track_mid_*` give the "
            "girder under the track; 0 = the track on the axis. A bridge config's `[track] "
            "eccentricity` overrides it. Our bridge FMU's parameter `track_eccentricity` (an "
            "extension: an external bridge FMU that does not declare it is not given it)")
    config: str = key(
        "", doc="TOML of further bridge parameters: bare girders a `[girder]` table "
                "(`elements_per_span` 32, `J` 19.3 m⁴, `nu` 0.3, `wheel_half_gauge` 0.748 m); "
                "slab track any key of `bridge_fmu/slab_params.toml`, each default listed "
                "there with its source")
    parameters: dict = key(default_factory=dict,
                           doc="further FMU parameters by name (for external FMUs)")

    @property
    def bridge_end(self) -> float:
        return self.bridge_start + self.n_spans * self.span_length


@dataclass(frozen=True)
class IrregularitySpec:
    type: str = key(
        "none", values=IRREGULARITY_TYPES,
        doc="`bump` (cosine), `ramp`, `harmonic`, `file` (a CSV profile), `random` (one "
            "random-phase sample of a spectrum), `kle` (the KLE random field at a standard "
            "normal ξ drawn from `seed`)")
    direction: str = key("z", values=DIRECTIONS,
                         doc="bump/ramp/harmonic: `z` vertical profile, `y` lateral (alignment)")
    x_center: float = key(0.0, unit="m", doc="bump centre")
    x_start: float = key(0.0, unit="m", doc="ramp / harmonic start")
    x_end: float = key(0.0, unit="m", doc="harmonic end")
    length: float = key(1.0, unit="m", doc="bump / ramp length")
    depth: float = key(0.0, unit="m", doc="bump depth or ramp height, > 0 raises the rail")
    wavelength: float = key(10.0, unit="m", doc="harmonic wavelength")
    amplitude: float = key(0.0, unit="m", doc="harmonic amplitude")
    path: str = key(
        "", doc="file: CSV `x,irr_y,irr_z` or `x,y_left,z_left,y_right,z_right` on a uniform x "
                "grid (relative to the scenario file)")
    spectrum: str = key(
        "german_low", values=SPECTRA,
        doc="random/kle: the spectrum (paper §2.6; DESIGN.md §5 band): German low (the paper's "
            "Table 2) / high interference, Chinese TB/T 3352-2014 (`china_hsr`), FRA classes 1–6")
    components: list = key(
        default_factory=lambda: ["vertical", "alignment"], values=RANDOM_COMPONENTS,
        doc="random/kle: the irregularity components sampled (default the paper's case: "
            "vertical and alignment, shared by both rails)")
    lambda_min: float = key(
        2.0943951023931953, unit="m",
        doc="random/kle: shortest wavelength, = 2π/3: the paper's Ω_n = 3 rad/m")
    lambda_max: float = key(
        1000.0, unit="m",
        doc="random/kle: longest wavelength, the paper's record length (instead of its Ω1 = 0)")
    dx: float = key(0.2, unit="m", doc="random/kle: grid spacing, paper §2.6.2")
    margin: float = key(
        500.0, unit="m", doc="random/kle: profile before the first abutment and after the last")
    seed: int = key(1, doc="random: the phases; kle: the standard normal ξ")
    method: str = key("fft", values=RANDOM_METHODS,
                      doc="random: sampling method (same statistics)")
    n_terms: int = key(
        130, doc="kle: KLE terms per component, paper §2.6.2 (analytic-covariance KLE, "
                 "ξ → profile)")
    lambda_split: float = key(
        0.0, unit="m",
        doc="kle: > 0 keeps the waves shorter than it as independent Gaussian series variables "
            "(KLE above, series below); 0 = off")


STUDY_METHODS = ("npem", "mcs")
DIMENSION_REDUCTIONS = ("univariate", "bivariate", "linear")


@dataclass(frozen=True)
class StudySpec:
    """``ttbi study``: NPEM or Monte Carlo over the KLE variables ξ (paper §2.9, §3.1)."""
    method: str = key(
        "npem", values=STUDY_METHODS,
        doc="`npem` (Gauss–Hermite points with dimension reduction, the corrected formulas of "
            "DESIGN.md §5) or `mcs` (Monte Carlo: Welford statistics, stored peaks, standard "
            "errors, quantiles)")
    order: int = key(3, doc="NPEM Gauss–Hermite points per variable (paper Table 3)")
    dimension_reduction: str = key(
        "univariate", values=DIMENSION_REDUCTIONS,
        doc="NPEM: `univariate` (2n + 1 runs for order 3), `bivariate` (adds the pairwise "
            "interactions) or `linear` (n + 1 runs, first order)")
    samples: int = key(1000, doc="MCS samples (the issue's minimum; the paper used 5000)")
    seed: int = key(2026, doc="MCS: seed of the ξ samples (independent of the [irregularity] seed)")


SWEEP_STATISTICS = ("npem", "mcs", "cv", "centre")
SWEEP_CONTROLS = ("linear", "npem")
# sections whose numeric keys a sweep may vary; vehicle.speed_kmh is accepted as an alias
SWEEP_SECTIONS = ("run", "vehicle", "bridge", "irregularity", "deformation")


@dataclass(frozen=True)
class SweepSpec:
    """``ttbi sweep``: the paper's parameter studies (§3.2-3.4, Figs. 9-11). Every
    combination of ``x_values`` and ``curve_values`` is one point; at each point the
    statistic of the car-body and mid-span accelerations is taken."""
    x: str = key(
        "", doc="`\"section.key\"` on the abscissa, e.g. `\"deformation.pga_g\"`: any numeric key "
                "of [run], [vehicle] (also `speed_kmh`), [bridge], [irregularity], [deformation]; "
                "\"\" = no sweep")
    x_values: list = key(default_factory=list, doc="the abscissa's values")
    curves: str = key("", doc="optional second `\"section.key\"`, one curve per value")
    curve_values: list = key(default_factory=list, doc="the curves' values")
    statistic: str = key(
        "npem", values=SWEEP_STATISTICS,
        doc="`npem`: max |μ ± 3σ| of a [study]-configured NPEM study at every point (the "
            "paper); `mcs`: the same from a Monte Carlo study of [study] samples per point "
            "(unbiased, its standard error set by the samples; affordable where 2n + 1 NPEM "
            "runs per point are not); `cv`: the mcs statistic with a control variate, the "
            "surrogate of one study per curve at the scenario's own value of x (shared by "
            "sweeps with the same control point), see `control`; `centre`: one crossing at "
            "ξ = 0 (creep + seismic deformation, no random part): the NPEM centre point, "
            "1/(2n + 1) of the cost")
    control: str = key(
        "linear", values=SWEEP_CONTROLS,
        doc="the cv statistic's control study: `linear` (n + 1 runs, the first-order "
            "surrogate, as well correlated as the NPEM's on the paper case, docs: "
            "user-guide.md) or `npem` ([study] order, 2n + 1 runs)")
    car: int = key(1, doc="car whose body accelerations are reported (paper: the first)")
    span: int = key(3, doc="span whose mid-span accelerations are reported (paper: the third)")

    @property
    def active(self) -> bool:
        return bool(self.x)


CREEP_MODELS = ("none", "mc1990", "mc2010")
SEISMIC_RECORDS = ("elcentro", "synthetic")
# the cement types of the creep models (master/excitation/creep.py CEMENT_ALPHA) and the camber
# shapes of bridge_fmu/mapping.py CAMBER_SHAPES
CEMENT_CLASSES = ("S", "N", "R")
CAMBER_SHAPES = ("parabolic", "sine")
SEISMIC_MODELS = ("nonlinear", "pier_oscillator")


@dataclass(frozen=True)
class DeformationSpec:
    """[deformation]: the deterministic rail deformation of Eq. 29 (issue 7), computed by
    ``master.excitation.track_deformation`` and added to the [irregularity] profile."""
    camber: float = key(
        0.0, unit="m", doc="mid-span creep camber of every span (+ up), given directly, with "
                           "`creep_model = \"none\"` (the paper sweeps it; 8 mm in its §3.1)")
    camber_per_span: list = key(default_factory=list, unit="m",
                                doc="one mid-span camber per span instead (+ up)")
    creep_model: str = key(
        "none", values=CREEP_MODELS,
        doc="camber computed from the Table 5 prestress and self-weight: `mc1990` (CEB-FIP MC "
            "1990) or `mc2010` (fib MC 2010) (master/excitation/creep.py)")
    age_prestress: float = key(10.0, unit="d",
                               doc="concrete age at final tensioning (TB 10752, assumed)")
    age_track: float = key(70.0, unit="d",
                           doc="age at track laying (>= 60 d after tensioning, TB 10752)")
    age_service: float = key(11020.0, unit="d",
                             doc="age considered: 30 years after track laying")
    relative_humidity: float = key(55.0, unit="%", doc="ambient relative humidity, paper Table 5")
    cement_class: str = key("N", values=CEMENT_CLASSES, doc="the creep models' cement type")
    camber_shape: str = key("parabolic", values=CAMBER_SHAPES, doc="camber shape along each span")
    pga_g: float = key(
        0.0, unit="g", doc="main-shock peak ground acceleration; the residual rail deformation "
                           "comes from `seismic_model`; 0 = no seismic residual")
    record: str = key(
        "elcentro", values=SEISMIC_RECORDS,
        doc="El Centro 1940 N–S scaled to the PGA (the same record at every pier, yield "
            "strengths scattered) or seeded Kanai–Tajimi/Clough–Penzien motions (one per pier) "
            "(master/excitation/seismic.py)")
    seismic_model: str = key(
        "nonlinear", values=SEISMIC_MODELS,
        doc="residual rail deformation of the main shock: `nonlinear` (the default) = time "
            "history of the slab-track bridge with sliding/yielding bearings, shear keys, "
            "sliding layer, stoppers, fasteners and piers, lateral with roll; the rails' "
            "residual y straight from it (bridge_fmu/seismic, parameters and sources in "
            "bridge_fmu/seismic_params.toml; master/excitation/residual.py; about 1 CPU min per "
            "analysis, cached per bridge, motion and PGA; docs/seismic.md); `pier_oscillator` = "
            "bilinear pier SDOFs mapped to the rails (master/excitation/seismic.py)")
    wave_speed: float = key(
        0.0, unit="m/s",
        doc="nonlinear model: apparent speed of the main shock along the bridge (wave passage: "
            "each support line gets the motion delayed by its distance / speed, from the first "
            "abutment if > 0, from the last if < 0); 0 = the same motion at every support")
    pier_hysteresis: str = key(
        "", values=("", "bilinear", "takeda"),
        doc="nonlinear model: pier hysteresis, `bilinear` (kinematic hardening) or `takeda` "
            "(degrading unloading stiffness); \"\" = the parameter file's (bilinear)")
    seismic_params_file: str = key(
        "", doc="nonlinear model: TOML with tables as bridge_fmu/seismic_params.toml whose values "
                "replace its defaults (e.g. `[bearing] mu = 0.03`)")
    seismic_scale: float = key(
        1.0, doc="factor on the seismic residual rail deformation (either model), for what-if "
                 "studies of a larger or smaller residual than the analysis gives; 1 = as computed")
    seed: int = key(1, doc="synthetic motions / pier strength scatter")
    n_motions: int = key(
        1, doc="synthetic motions: pier oscillator = motions per pier (statistics), the track "
               "uses the first; nonlinear = an ensemble of n_motions seeded motions whose median "
               "member (by the largest residual |y| of the rails) is the track's residual")
    strength_cov: float = key(0.1, doc="elcentro: c.o.v. of the piers' yield strength scatter")
    pier_offsets: list = key(default_factory=list, unit="m",
                             doc="lateral residual displacement of each pier top, given directly")
    pier_offsets_file: str = key(
        "", doc="CSV with columns `pier, y` (m) [, `z` (m)]: the pier-top residuals, given")
    bearing_offsets: list = key(
        default_factory=list, unit="m",
        doc="lateral residual offset of each girder end on its bearings, `[[start, end], ...]` "
            "per span (added to the pier-top residuals; the seismic model keeps bearings rigid)")

    @property
    def uses_nonlinear(self) -> bool:
        """True when the seismic residual comes from the nonlinear bridge analysis
        (``seismic_model = "nonlinear"``, a PGA, no pier offsets given)."""
        return (self.seismic_model == "nonlinear" and bool(self.pga_g) and not self.pier_offsets
                and not self.pier_offsets_file)

    @property
    def active(self) -> bool:
        return bool(self.camber or self.camber_per_span or self.creep_model != "none" or self.pga_g
                    or self.pier_offsets
                    or self.pier_offsets_file or self.bearing_offsets)


# [aftershock] (master/excitation/ground_motion.py)
RECORDS = ("elcentro", "synthetic", "file")
EXCITATIONS = ("uniform", "multiple")
COHERENCY = ("full", "harichandran_vanmarcke", "luco_wong")
# Harichandran & Vanmarcke (1986), SMART-1 event 20 (module notes)

@dataclass(frozen=True)
class AftershockSpec:
    """``[aftershock]``: ground motion at the supports while the train runs (issue 10)."""
    pga_g: float = key(0.0, unit="g",
                       doc="horizontal (lateral y) peak ground acceleration; 0 = no aftershock")
    vertical_ratio: float = key(2.0 / 3.0,
                                doc="vertical/horizontal PGA, Newmark & Hall 1982; 0 = none")
    record: str = key(
        "elcentro", values=RECORDS,
        doc="El Centro 1940, seeded synthetic motions, or a `file`; records are "
            "baseline-corrected (the ground ends at rest) and scaled to the PGA")
    path: str = key("", doc="record = \"file\": lateral record (PEER `.AT2`, or CSV t (s), a (g))")
    path_z: str = key("", doc="record = \"file\": vertical record (default: path × ratio)")
    start: float = key(
        0.0, unit="s",
        doc="arrival at the first support, after the front wheel enters the bridge")
    excitation: str = key(
        "multiple", values=EXCITATIONS,
        doc="`uniform` (one motion, rigid-body influence) or `multiple` (one per support line)")
    wave_speed: float = key(
        0.0, unit="m/s", doc="apparent wave speed along x (sign = direction); 0 = no delay")
    coherency: str = key(
        "full", values=COHERENCY,
        doc="loss of coherency between supports (synthetic motions only): Harichandran & "
            "Vanmarcke (1986, SMART-1 event 20) or Luco & Wong")
    luco_wong_alpha: float = key(2.5e-4, unit="s/m",
                                 doc="Luco & Wong a = α/v_s (assumed, module notes)")
    seed: int = key(1, doc="synthetic motions")
    # limits flagged in the results (master/studies/aftershock_map.py gives the sources)
    qp_limit: float = key(0.8, doc="limit of the derailment coefficient Q/P, TB 10621-2014")
    dpp_limit: float = key(0.6, doc="limit of the wheel unloading rate ΔP/P, GB 5599-85 / "
                                    "TB 10621-2014")
    car_az_limit: float = key(1.3, unit="m/s²",
                              doc="limit of the car-body vertical acceleration, TB 10621-2014")
    car_ay_limit: float = key(1.0, unit="m/s²",
                              doc="limit of the car-body lateral acceleration, TB 10621-2014")
    safety_indices: bool = key(False,
                               doc="record Q/P, ΔP/P and the flags also when pga_g = 0")

    @property
    def active(self) -> bool:
        """Ground motion at the supports."""
        return self.pga_g > 0

    @property
    def records_safety(self) -> bool:
        """Q/P, ΔP/P and car-body accelerations checked against the limits every step."""
        return self.active or self.safety_indices


@dataclass(frozen=True)
class Scenario:
    path: str
    run: RunSpec
    vehicle: VehicleSpec
    bridge: BridgeSpec
    irregularity: IrregularitySpec
    study: StudySpec = field(default_factory=StudySpec)
    deformation: DeformationSpec = field(default_factory=DeformationSpec)
    sweep: SweepSpec = field(default_factory=SweepSpec)
    aftershock: AftershockSpec = field(default_factory=AftershockSpec)

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def x_front(self) -> float:
        v = self.vehicle
        return self.bridge.bridge_start if v.x_front is None else v.x_front
