"""3D multi-car ICE-3 train (paper §2.2): 31 DOF per car (car body and two bogies: y, z, roll,
pitch, yaw; four wheelsets: y, z, roll, yaw), linear suspensions assembled from the springs'
geometry, Hertz and creep wheel–rail contact on an equivalent cone or real profiles, Newmark
average acceleration with the contact remainder iterated per step.

Model notes (degrees of freedom, geometry, assembly, contact, integration, outputs, checks):
``docs/vehicle-3d.md``.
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
