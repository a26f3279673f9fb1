"""``SeismicParams``: strengths, gaps and friction of the nonlinear seismic analysis.

Defaults in ``bridge_fmu/seismic_params.toml`` (sources there), read once at import. Field names
are ``<table>_<key>``; ``SeismicParams.from_toml(overrides, **fields)`` applies a nested TOML
dict, then fields. ``key()`` gives a stable hash of the values (cache key). Only the stdlib.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from pathlib import Path

PIER_HYSTERESIS = ("bilinear", "takeda")
SEISMIC_PARAMS_FILE = Path(__file__).resolve().parent.parent / "seismic_params.toml"
_DEFAULTS = tomllib.loads(SEISMIC_PARAMS_FILE.read_text())


def _fields():
    out = []
    for table, sub in _DEFAULTS.items():
        for k, v in sub.items():
            typ = (str if isinstance(v, str) else bool if isinstance(v, bool) else
                   int if isinstance(v, int) and not isinstance(v, bool) else float)
            out.append((f"{table}_{k}", typ, dataclasses.field(default=typ(v))))
    return out


SeismicParams = dataclasses.make_dataclass("SeismicParams", _fields(), frozen=True)
SeismicParams.__doc__ = ("Parameters of the nonlinear seismic analysis (SI); defaults and sources: "
                         "bridge_fmu/seismic_params.toml; fields <table>_<key>.")


def seismic_params(overrides: dict | None = None, **fields) -> "SeismicParams":
    """Defaults < ``overrides`` (nested TOML dict, tables as in the defaults file) < fields."""
    values = {}
    names = {f.name for f in dataclasses.fields(SeismicParams)}
    for table, sub in (overrides or {}).items():
        for k, v in sub.items():
            values[f"{table}_{k}"] = v
    values.update(fields)
    bad = sorted(set(values) - names)
    if bad:
        raise ValueError(f"seismic parameters: unknown {bad}; expected some of {sorted(names)}")
    types = {f.name: f.type for f in dataclasses.fields(SeismicParams)}
    for k, v in values.items():   # a float field takes an int; nothing else converts
        ok = (isinstance(v, types[k]) if types[k] is not float else
              isinstance(v, (int, float)) and not isinstance(v, bool))
        if not ok:
            raise ValueError(f"seismic parameters: {k} = {v!r}: expected {types[k].__name__}")
        if types[k] is float:
            values[k] = float(v)
    out = SeismicParams(**values)
    if out.pier_hysteresis not in PIER_HYSTERESIS:
        raise ValueError(f"seismic parameters: pier.hysteresis = {out.pier_hysteresis!r}; "
                         f"expected one of {PIER_HYSTERESIS}")
    return out


def params_key(*objs) -> str:
    """A stable sha256 of dataclass instances / arrays / numbers (the cache key)."""
    h = hashlib.sha256()
    for o in objs:
        if dataclasses.is_dataclass(o):
            h.update(json.dumps(dataclasses.asdict(o), sort_keys=True, default=str).encode())
        elif hasattr(o, "tobytes"):
            h.update(o.tobytes())
        else:
            h.update(repr(o).encode())
    return h.hexdigest()


__all__ = ["PIER_HYSTERESIS", "SEISMIC_PARAMS_FILE", "SeismicParams", "params_key", "seismic_params"]
