"""Parameters of the slab-track bridge: ``SlabParams`` and its one resolver ``SlabParams.resolve``.

Defaults live in ``bridge_fmu/slab_params.toml`` (sources there), read once at import. The
precedence everywhere (bridge FMU and master alike) is defaults < FMU / scenario parameters
(contract names, ``bridge_fmu.interface``) < the bridge config file's tables, key by key.
Only the stdlib and numpy (shipped inside the FMU).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bridge_fmu.interface import PARAMETERS, SLAB_FIELDS

PARAMS_FILE = Path(__file__).resolve().parent.parent / "slab_params.toml"


def _table_fields() -> dict[str, dict[str, str]]:
    """TOML table -> {key: dataclass field}."""
    out: dict[str, dict[str, str]] = {}
    for f in dataclasses.fields(SlabParams):
        table, key = f.metadata["toml"]
        out.setdefault(table, {})[key] = f.name
    return out


def _config_fields(config: dict) -> set[str]:
    """SlabParams field names set by a config document (unknown keys are reported later)."""
    tables = _table_fields()
    return {tables[t][k] for t, sub in config.items() if isinstance(sub, dict) and t in tables
            for k in sub if k in tables[t]}


# The defaults file, read once at import: it is the single place the defaults live.
_DEFAULTS = tomllib.loads(PARAMS_FILE.read_text())


def _f(table, key):
    return field(default=_DEFAULTS.get(table, {}).get(key), metadata={"toml": (table, key)})


@dataclass(frozen=True)
class SlabParams:
    """All parameters of the slab-track bridge (SI). Defaults: ``slab_params.toml`` (sources
    there); use ``SlabParams.resolve`` (FMU / scenario parameters and a config file) or
    ``SlabParams.from_toml`` / ``load_slab_params`` to build one. Field names of the
    girder are those of ``GirderParams``; the others are ``<table>_<key>`` of the TOML file."""

    # girder ([girder]; names as GirderParams)
    n_spans: int = _f("girder", "n_spans")
    span_length: float = _f("girder", "span_length")
    E: float = _f("girder", "E")
    A: float = _f("girder", "A")
    Iy: float = _f("girder", "Iy")
    Iz: float = _f("girder", "Iz")
    rho: float = _f("girder", "rho")
    nu: float = _f("girder", "nu")
    J: float = _f("girder", "J")
    damping_ratio: float = _f("girder", "damping_ratio")
    wheel_half_gauge: float = _f("girder", "wheel_half_gauge")
    girder_top: float = _f("girder", "top")
    girder_bottom: float = _f("girder", "bottom")
    bridge_start: float | None = _f("girder", "bridge_start")   # None: approach_length
    # track
    approach_length: float = _f("track", "approach_length")
    subdivisions: int = _f("track", "subdivisions")
    rail_half_distance: float = _f("track", "rail_half_distance")
    track_eccentricity: float = _f("track", "eccentricity")     # m, + = the track at y > 0
    approach_full_length: float = _f("track", "approach_full_length")   # m (inf: no reduction)
    # rail
    rail_E: float = _f("rail", "E")
    rail_nu: float = _f("rail", "nu")
    rail_A: float = _f("rail", "A")
    rail_Iy: float = _f("rail", "Iy")
    rail_Iz: float = _f("rail", "Iz")
    rail_J: float = _f("rail", "J")
    rail_mass: float = _f("rail", "mass")
    rail_height: float = _f("rail", "height")
    rail_foot_height: float = _f("rail", "foot_height")
    rail_axis_height: float = _f("rail", "axis_height")
    rail_foot_width: float = _f("rail", "foot_width")
    # fastener
    fastener_spacing: float = _f("fastener", "spacing")
    fastener_kx: float = _f("fastener", "kx")
    fastener_ky: float = _f("fastener", "ky")
    fastener_kz: float = _f("fastener", "kz")
    fastener_cx: float = _f("fastener", "cx")
    fastener_cy: float = _f("fastener", "cy")
    fastener_cz: float = _f("fastener", "cz")
    # slab
    slab_E: float = _f("slab", "E")
    slab_nu: float = _f("slab", "nu")
    slab_rho: float = _f("slab", "rho")
    slab_width: float = _f("slab", "width")
    slab_thickness: float = _f("slab", "thickness")
    # mortar
    mortar_thickness: float = _f("mortar", "thickness")
    mortar_E: float = _f("mortar", "E")
    mortar_nu: float = _f("mortar", "nu")
    mortar_density: float = _f("mortar", "density")
    mortar_loss_factor: float = _f("mortar", "loss_factor")
    # base plate
    base_E: float = _f("base", "E")
    base_nu: float = _f("base", "nu")
    base_rho: float = _f("base", "rho")
    base_width: float = _f("base", "width")
    base_thickness: float = _f("base", "thickness")
    # base plate - girder connection
    connection_kx: float = _f("connection", "kx")
    connection_ky: float = _f("connection", "ky")
    connection_kz: float = _f("connection", "kz")
    connection_loss_factor: float = _f("connection", "loss_factor")
    # bearings
    bearing_kz: float = _f("bearing", "kz")
    bearing_ky: float = _f("bearing", "ky")
    bearing_kx_fixed: float = _f("bearing", "kx_fixed")
    bearing_kx_sliding: float = _f("bearing", "kx_sliding")
    bearing_half_spacing: float = _f("bearing", "half_spacing")
    bearing_height: float = _f("bearing", "height")
    # deck mass beyond the girder and the loaded track
    deck_second_track: bool = _f("deck", "second_track")
    # piers
    pier_height: float = _f("pier", "height")
    pier_E: float = _f("pier", "E")
    pier_nu: float = _f("pier", "nu")
    pier_rho: float = _f("pier", "rho")
    pier_depth: float = _f("pier", "depth")
    pier_width: float = _f("pier", "width")
    pier_elements: int = _f("pier", "elements")

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_toml(cls, overrides: dict | None = None, *, source: str = "config",
                  **fields) -> "SlabParams":
        """Defaults (``slab_params.toml``), then the nested TOML dict ``overrides`` (tables
        as in the defaults file) key by key, then keyword ``fields`` (dataclass field names).
        Unknown tables/keys raise ``SlabParamsError`` listing all of them."""
        tables = _table_fields()
        values: dict[str, object] = {}
        problems: list[str] = []

        def apply(doc, where):
            for table, sub in doc.items():
                if table not in tables or not isinstance(sub, dict):
                    problems.append(f"{where}: unknown table [{table}]; expected one of "
                                    f"{sorted(tables)}")
                    continue
                for key, val in sub.items():
                    name = tables[table].get(key)
                    if name is None:
                        problems.append(f"{where}: [{table}] unknown key {key!r}; expected one "
                                        f"of {sorted(tables[table])}")
                    else:
                        values[name] = val
        apply(overrides or {}, source)
        known = {f.name for f in dataclasses.fields(cls)}
        for name, val in fields.items():
            if name not in known:
                problems.append(f"{source}: unknown parameter {name!r}")
            else:
                values[name] = val
        if problems:
            raise SlabParamsError(problems)
        return cls(**values)

    @classmethod
    def resolve(cls, parameters: dict, config: dict | None = None,
                source: str = "") -> "SlabParams":
        """The slab-track parameters of a bridge: defaults (``slab_params.toml``) < the FMU /
        scenario ``parameters`` < the bridge ``config`` file's tables, key by key.

        parameters: {contract name: value} as set on the bridge FMU (``interface.PARAMETERS``:
        n_spans, span_length (m), pier_height (m), bridge_start (m), girder_E (Pa), girder_A
        (m²), girder_Iy, girder_Iz (m⁴), girder_rho (kg/m³), damping_ratio; any subset). The
        String parameters (track, config, support_motion, interface_version) are accepted and
        ignored: ``config`` is the parsed TOML document of the bridge config file (tables as
        in ``slab_params.toml``), read by the caller. source: where ``config`` came from, for
        the messages (e.g. ``"bridge config path/to/bridge.toml"``; default "config").
        Unknown parameter names, tables or keys raise ``SlabParamsError`` listing all of them;
        the values are validated when a model is built (``problems``).
        """
        where = source or "config"
        unknown = sorted(set(parameters) - set(PARAMETERS))
        if unknown:
            raise SlabParamsError([f"{where}: unknown bridge parameter {name!r}; expected one "
                                   f"of {list(PARAMETERS)}" for name in unknown])
        cfg = config or {}
        set_by_cfg = _config_fields(cfg)
        fields = {SLAB_FIELDS[name]: val for name, val in parameters.items()
                  if name in SLAB_FIELDS and SLAB_FIELDS[name] not in set_by_cfg}
        return cls.from_toml(cfg, source=where, **fields)

    def replace(self, **changes) -> "SlabParams":
        return dataclasses.replace(self, **changes)

    # ---------------------------------------------------------------- derived
    @property
    def x_bridge(self) -> float:
        """x of the first abutment (m)."""
        return self.approach_length if self.bridge_start is None else float(self.bridge_start)

    @property
    def x_track(self) -> tuple[float, float]:
        """(start, end) x of the modelled track (m)."""
        x0 = self.x_bridge - self.approach_length
        return x0, x0 + 2.0 * self.approach_length + self.n_spans * self.span_length

    @property
    def element_length(self) -> float:
        return self.fastener_spacing / self.subdivisions

    @property
    def G(self) -> float:
        return self.E / (2.0 * (1.0 + self.nu))

    def track_mass(self) -> float:
        """Mass of the track layers per metre (kg/m): rails, slab, mortar, base plate."""
        return (2.0 * self.rail_mass + self.slab_rho * self.slab_width * self.slab_thickness
                + self.mortar_density * self.slab_width * self.mortar_thickness
                + self.base_rho * self.base_width * self.base_thickness)

    def deck_mass(self) -> float:
        """Mass per metre (kg/m) carried by the girder besides its own and the loaded
        track's: the second track's (``track_mass``) with ``[deck] second_track``, else 0."""
        return self.track_mass() if self.deck_second_track else 0.0

    @property
    def rail_top_height(self) -> float:
        """Height of the rail top (the wheel contact) above the girder axis (m): the paper's
        Table 4 h with the defaults (1.8 m)."""
        return (self.girder_top + self.base_thickness + self.mortar_thickness
                + self.slab_thickness + self.rail_axis_height
                + self.rail_height - self.rail_foot_height)


    # ---------------------------------------------------------------- validation
    def problems(self) -> list[str]:
        """Every invalid field, one message each ([] if valid): first the fields one by one,
        then (if they are all valid) the mesh they give."""
        return self._field_problems() or self._mesh_problems()

    def _field_problems(self) -> list[str]:
        """Type and range of each field."""
        out: list[str] = []
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if f.name == "bridge_start" and val is None:
                continue
            if f.name == "deck_second_track":
                if not isinstance(val, (bool, np.bool_)):
                    out.append(f"deck_second_track ([deck] second_track): expected true or "
                               f"false, got {val!r}")
                continue
            if f.name == "approach_full_length":                     # +inf allowed
                try:
                    ok = float(val) >= 0.0 and not isinstance(val, bool)
                except (TypeError, ValueError):
                    ok = False
                if not ok:
                    out.append(f"approach_full_length ([track] approach_full_length): expected "
                               f"a length >= 0 m or inf, got {val!r}")
                continue
            if f.name in ("n_spans", "subdivisions", "pier_elements"):
                if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
                    out.append(f"{f.name}: expected an integer >= 1, got {val!r}")
                continue
            try:
                ok = math.isfinite(float(val))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                out.append(f"{f.name}: expected a finite number, got {val!r}")
                continue
            if f.name in ("bridge_start", "track_eccentricity"):     # any sign
                continue
            out += _range_problem(f.name, val)
        return out

    def _mesh_problems(self) -> list[str]:
        """Whole fastener bays per span and approach, a node at mid-span, the rail foot."""
        out: list[str] = []
        le = self.element_length
        for name in ("span_length", "approach_length"):
            n = getattr(self, name) / self.fastener_spacing
            if abs(n - round(n)) > 1e-6:
                out.append(f"{name}: {getattr(self, name)} m is not a whole number of fastener "
                           f"bays of {self.fastener_spacing} m")
        n_span = self.span_length / le
        if abs(n_span - round(n_span)) < 1e-6 and round(n_span) % 2:
            out.append(f"span_length / element length = {round(n_span)} must be even "
                       "(mid-span must be a node)")
        if self.rail_axis_height < self.rail_foot_height:
            out.append("rail_axis_height: must be >= rail_foot_height (rail foot above slab top)")
        if self.rail_height < self.rail_foot_height:
            out.append("rail_height: must be >= rail_foot_height (the rail axis lies in the rail)")
        return out


# fields that may be zero (the others of _range_problem must be > 0)
_NON_NEGATIVE = ("pier_height", "approach_length", "bearing_kx_sliding", "bearing_height",
                 "wheel_half_gauge", "rail_half_distance", "mortar_density", "girder_top",
                 "girder_bottom", "rail_foot_height", "rail_axis_height", "bearing_half_spacing")


def _range_problem(name: str, val) -> list[str]:
    """The range check of one finite numeric field: [] or one message."""
    if name.endswith("nu"):
        if not -1.0 < val <= 0.5:
            return [f"{name}: expected in (-1, 0.5], got {val!r}"]
    elif name == "damping_ratio":
        if not 0.0 <= val < 1.0:
            return [f"damping_ratio: expected in [0, 1), got {val!r}"]
    elif name in _NON_NEGATIVE or name.endswith(("_cx", "_cy", "_cz", "loss_factor")):
        if val < 0.0:
            return [f"{name}: expected >= 0, got {val!r}"]
    elif not val > 0.0:
        return [f"{name}: expected > 0, got {val!r}"]
    return []


class SlabParamsError(ValueError):
    """Invalid slab-track parameters; ``problems`` lists every one of them."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("invalid slab-track bridge parameters:\n  " + "\n  ".join(self.problems))


def load_slab_params(config: dict | None = None, **fields) -> SlabParams:
    """Shorthand for ``SlabParams.from_toml(config, **fields)``."""
    return SlabParams.from_toml(config, **fields)


__all__ = ["PARAMS_FILE", "SlabParams", "SlabParamsError", "load_slab_params"]
