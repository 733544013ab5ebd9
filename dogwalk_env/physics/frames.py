"""Frame conversions between the tank's frames and Fossen's, used everywhere a vector crosses them.

The tank (world) frame is x along the length, y across, z up; the body frame is FLU (x forward, y left,
z up). Fossen's model (:mod:`dogwalk_env.physics.fossen`) uses NED (z down) and FRD (y starboard, z
down). The two are related by a rotation of pi about x: the elementwise sign map :data:`FLU_FROM_FRD`
on poses ``[x, y, z, roll, pitch, yaw]``, velocities ``[u, v, w, p, q, r]`` and wrenches alike. The
map is its own inverse, and a multiplication by +-1 is exact, so converting back and forth never
changes a bit. The kernels inline them (``inline="always"``): a compiled call costs a reference count
in and out per array it passes, more than these six products.
"""

from __future__ import annotations

from typing import Final

import numba as nb
import numpy as np

#: Sign map between the tank frame (z up, FLU body) and Fossen's NED/FRD: a rotation by pi about x.
#: It maps ``eta`` and ``nu`` (and ``tau``) elementwise in both directions; it is its own inverse.
FLU_FROM_FRD: Final[np.ndarray] = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])


@nb.njit(cache=True, inline="always")
def tank_from_fossen_into(src: np.ndarray, out: np.ndarray) -> None:
    """A 6-vector from NED/FRD (``eta``, ``nu``) to the tank frame/FLU, into ``out`` [6].

    Angles are not wrapped (a pose's caller wraps them where it needs [-pi, pi))."""
    for j in range(6):
        out[j] = src[j] * FLU_FROM_FRD[j]


@nb.njit(cache=True, inline="always")
def fossen_from_tank_into(src: np.ndarray, out: np.ndarray) -> None:
    """A 6-vector from the tank frame/FLU (a pose, a body command) to NED/FRD, into ``out`` [6]."""
    for j in range(6):
        out[j] = src[j] * FLU_FROM_FRD[j]


@nb.njit(cache=True, inline="always")
def fossen_from_tank_xyz(x: float, y: float, z: float) -> tuple[float, float, float]:
    """A translation (a position, the ocean current) from the tank frame to NED."""
    return x * FLU_FROM_FRD[0], y * FLU_FROM_FRD[1], z * FLU_FROM_FRD[2]


def fossen_from_tank(v: np.ndarray) -> np.ndarray:
    """Python side: a new float64 6-vector, tank frame/FLU to NED/FRD (e.g. a start pose as ``eta``)."""
    return np.asarray(v, dtype=np.float64) * FLU_FROM_FRD


def tank_from_fossen(v: np.ndarray) -> np.ndarray:
    """Python side: a new float64 6-vector, NED/FRD to the tank frame/FLU."""
    return np.asarray(v, dtype=np.float64) * FLU_FROM_FRD
