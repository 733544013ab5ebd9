"""Fossen 6-DoF vehicle physics (NED/FRD internally; see :mod:`dogwalk_env.physics.fossen`)."""

from dogwalk_env.physics.actuation import MODE_VELOCITY, MODE_WRENCH, allocate, vehicle_step
from dogwalk_env.physics.fossen import FLU_FROM_FRD
from dogwalk_env.physics.vehicles import DOF_NAMES, VehicleModel, bluerov2_heavy, mallard, pack

__all__ = [
    "DOF_NAMES",
    "FLU_FROM_FRD",
    "MODE_VELOCITY",
    "MODE_WRENCH",
    "VehicleModel",
    "allocate",
    "bluerov2_heavy",
    "mallard",
    "pack",
    "vehicle_step",
]
