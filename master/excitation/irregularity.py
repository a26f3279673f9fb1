"""Random track irregularity of a scenario.

Glue between the scenario's ``[irregularity] type = "random"`` keys and the spectra,
samples and KLE of ``master.excitation.spectra``, ``master.excitation.random_track`` and ``master.excitation.kle``.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from master.excitation.profiles import GridProfile
from master.excitation.random_track import Band, random_profile
from master.scenario.spec import Scenario
from master.excitation.spectra import get_spectrum
from master.excitation.kle import irregularity_field


def _extent(scn: Scenario) -> tuple[float, float]:
    s = scn.irregularity
    x0 = scn.bridge.bridge_start - s.margin
    return x0, scn.bridge.bridge_end + s.margin - x0


def random_track_profile(scn: Scenario) -> GridProfile:
    """One seeded random track over [bridge_start − margin, bridge_end + margin] (m)."""
    s = scn.irregularity
    x0, length = _extent(scn)
    spectra = {c: get_spectrum(s.spectrum, c) for c in s.components}
    rng = np.random.default_rng(s.seed)
    return random_profile(spectra, rng, length=length, dx=s.dx,
                          band=Band(s.lambda_min, s.lambda_max), method=s.method, x0=x0)


@lru_cache(maxsize=4)
def _field(spec, x0: float, length: float):
    spectra = {c: get_spectrum(spec.spectrum, c) for c in spec.components}
    return irregularity_field(spectra, length=length, dx=spec.dx,
                              band=Band(spec.lambda_min, spec.lambda_max), n_terms=spec.n_terms,
                              lam_split=spec.lambda_split or None, x0=x0)


def random_field(scn: Scenario):
    """The scenario's random field ξ → GridProfile (``master.excitation.kle.IrregularityField``) over
    [bridge_start − margin, bridge_end + margin]; cached, since the KLE costs seconds."""
    x0, length = _extent(scn)
    spec = scn.irregularity
    key = (spec.spectrum, tuple(spec.components), spec.lambda_min, spec.lambda_max, spec.dx,
           spec.n_terms, spec.lambda_split)
    return _field(_FieldKey(key, spec), x0, length)


class _FieldKey:
    """Hashable wrapper: the spec's list field is not hashable itself."""

    def __init__(self, key, spec):
        self.key, self.spec = key, spec

    def __hash__(self):
        return hash(self.key)

    def __eq__(self, other):
        return self.key == other.key

    def __getattr__(self, name):
        return getattr(self.spec, name)


def kle_profile(scn: Scenario, xi: np.ndarray | None = None, field=None) -> GridProfile:
    """The KLE track for the standard normal vector ``xi`` (dim,), or for ξ drawn from
    the scenario's seed; ``field`` (this scenario's ``random_field``, e.g. computed once
    by a study and shipped to its workers) avoids recomputing it."""
    field = random_field(scn) if field is None else field
    if xi is None:
        xi = np.random.default_rng(scn.irregularity.seed).standard_normal(field.dim)
    return field.irregularity(np.asarray(xi, dtype=float))
