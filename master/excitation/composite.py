"""The composite track of a crossing (paper Eq. 29): the scenario's irregularity (a
deterministic event, a file, a random sample or the KLE field at ξ) plus the rail
deformation of ``[deformation]`` (girder creep camber, residual seismic deformation)."""
from __future__ import annotations

from master.errors import TtbiError
from master.excitation.irregularity import kle_profile, random_track_profile
from master.excitation.profiles import (GridProfile, bump_profile, harmonic_profile, ramp_profile,
                                        read_profile_csv)
from master.excitation.track_deformation import add_deformation
from master.scenario.spec import Scenario


def make_profile(scn: Scenario, xi=None, field=None) -> GridProfile:
    """The scenario's track as a GridProfile; for ``type = "kle"``, ``xi`` (the standard
    normal vector of the random field, (dim,)) overrides the seeded draw and ``field`` (the
    scenario's ``random_field``, already computed) saves recomputing it. The [deformation]
    rail deformation (creep camber, seismic residual; Eq. 29) is added to it (computed once
    per scenario and grid, ``master.excitation.track_deformation``)."""
    prof = irregularity_profile(scn, xi, field)
    if not scn.deformation.active:
        return prof
    return add_deformation(scn, prof)


def irregularity_profile(scn: Scenario, xi=None, field=None) -> GridProfile:
    """The [irregularity] part alone (no [deformation]); arguments as :func:`make_profile`."""
    s = scn.irregularity
    if xi is not None and s.type != "kle":
        raise TtbiError(f"{scn.path}: xi given but [irregularity] type is {s.type!r}, not 'kle'")
    if s.type == "none":
        return GridProfile.zero()
    if s.type == "bump":
        return bump_profile(s.x_center, s.length, s.depth, direction=s.direction)
    if s.type == "ramp":
        return ramp_profile(s.x_start, s.length, s.depth, direction=s.direction,
                            x_end=max(scn.bridge.bridge_end + 500.0, s.x_start + 10 * s.length))
    if s.type == "harmonic":
        return harmonic_profile(s.wavelength, s.amplitude, s.x_start, s.x_end, direction=s.direction)
    if s.type == "random":
        return random_track_profile(scn)
    if s.type == "kle":
        return kle_profile(scn, xi, field)
    return read_profile_csv(s.path)
