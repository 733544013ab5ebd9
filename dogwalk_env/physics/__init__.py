"""Fossen 6-DoF vehicle physics (NED/FRD internally; see :mod:`dogwalk_env.physics.fossen`), and the
conversions to the tank's frames (:mod:`dogwalk_env.physics.frames`)."""

from dogwalk_env.physics.actuation import MODE_VELOCITY, MODE_WRENCH, allocate
from dogwalk_env.physics.frames import (
    FLU_FROM_FRD,
    fossen_from_tank,
    fossen_from_tank_into,
    fossen_from_tank_xyz,
    tank_from_fossen,
    tank_from_fossen_into,
)
from dogwalk_env.physics.integrator import vehicle_step
from dogwalk_env.physics.vehicles import DOF_NAMES, VehicleModel, bluerov2_heavy, mallard, pack, t200_pwm, t200_thrust

__all__ = [
    "DOF_NAMES",
    "FLU_FROM_FRD",
    "MODE_VELOCITY",
    "MODE_WRENCH",
    "VehicleModel",
    "allocate",
    "bluerov2_heavy",
    "fossen_from_tank",
    "fossen_from_tank_into",
    "fossen_from_tank_xyz",
    "mallard",
    "pack",
    "t200_pwm",
    "t200_thrust",
    "tank_from_fossen",
    "tank_from_fossen_into",
    "vehicle_step",
]
