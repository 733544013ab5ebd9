"""Thrust allocation and the onboard velocity autopilot's pieces (compiled).

A vehicle is described by the flat array of :func:`dogwalk_env.physics.vehicles.pack`. The fixed-step
integrator that applies them, substep by substep, is :mod:`dogwalk_env.physics.integrator`.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.physics.vehicles import MAX_THRUSTERS, OFFSETS

#: Control modes of :func:`dogwalk_env.physics.integrator.vehicle_step`.
MODE_VELOCITY: Final[int] = 0
MODE_WRENCH: Final[int] = 1
#: Velocity mode without a DVL (the "honest" preset's AUV): surge and sway thrust is the feed-forward
#: of the vehicle's own steady drag model at the commanded speed, D(nu_d) nu_d + g, with no velocity
#: feedback; heave (pressure depth rate), roll, pitch and yaw (IMU) keep MODE_VELOCITY's loops.
MODE_VELOCITY_NO_DVL: Final[int] = 2
#: Physics.mode of the "honest" preset in velocity control: the ASV in MODE_VELOCITY_ESTIMATE, the AUV
#: in MODE_VELOCITY_NO_DVL (engine.tank.physics_step_into); MODE_VELOCITY_HONEST_DVL the same with the
#: AUV in MODE_VELOCITY_DVL (``EnvConfig.dvl``).
MODE_VELOCITY_HONEST: Final[int] = 3
#: Velocity mode on the onboard estimate (the "honest" ASV): surge, sway and yaw rate close on the
#: estimate the sense step leaves in the state row (ROW_EST: the LiDAR localisation's filtered velocity),
#: held over the control step's substeps, with the drag model's feed-forward at the commanded velocity.
MODE_VELOCITY_ESTIMATE: Final[int] = 4
#: MODE_VELOCITY_ESTIMATE for surge and sway only (the "honest" AUV with a DVL: ROW_EST holds the last
#: DVL reading); heave, roll, pitch and yaw keep the pressure and IMU loops of MODE_VELOCITY.
MODE_VELOCITY_DVL: Final[int] = 5
MODE_VELOCITY_HONEST_DVL: Final[int] = 6

#: Layout of a vehicle's state row (the input and output of integrator.vehicle_step_into; the tank's
#: state rows, dogwalk_env.layout, are these rows): eta, nu, thrust per thruster (padded to
#: MAX_THRUSTERS), autopilot integral, then the onboard estimate (ROW_EST: surge, sway, yaw rate in FRD,
#: and the DVL's ping phase in [0, 1)). Only the "honest" preset writes ROW_EST (engine.tank.sense_into)
#: and only the estimate modes read it; the ideal preset leaves it at 0.
ROW_ETA, ROW_NU, ROW_THRUST = 0, 6, 12
ROW_INTEGRAL: Final[int] = 12 + MAX_THRUSTERS
ROW_EST: Final[int] = ROW_INTEGRAL + 6
ROW_SIZE: Final[int] = ROW_EST + 4

_T_PINV = OFFSETS["T_PINV"]
_F_MIN = OFFSETS["F_MIN"]
_F_MAX = OFFSETS["F_MAX"]
_CURVE, _F_DEAD = OFFSETS["CURVE"], OFFSETS["F_DEAD"]
_F_EXP_POS, _F_EXP_NEG = OFFSETS["F_EXP_POS"], OFFSETS["F_EXP_NEG"]
_HEAVE_P = OFFSETS["HEAVE_P"]
_NT = MAX_THRUSTERS

#: Bound on the autopilot's integrated velocity error (m or rad), an anti-windup clamp.
INTEGRAL_LIMIT: Final[float] = 0.5
#: The velocity autopilot's attitude envelope: roll and pitch stay within +-ATTITUDE_LIMIT (rad), as
#: ArduSub's ANGLE_MAX bounds a BlueROV2's attitude; ENVELOPE_GAIN (1/s) sets how the allowed Euler
#: rate shrinks towards the limit (rate <= gain * (limit - angle)).
ATTITUDE_LIMIT: Final[float] = math.radians(60.0)
ENVELOPE_GAIN: Final[float] = 2.0


@nb.njit(cache=True)
def attitude_envelope(
    p_d: float, q_d: float, phi: float, theta: float, sphi: float, cphi: float, sth: float, cth: float, q: float,
    r: float,
) -> tuple[float, float]:
    """Roll and pitch rate setpoints (body p, q; rad/s) limited so that the Euler rates of Fossen 2021,
    eq. 2.29 (phi_dot = p + (q sin phi + r cos phi) tan theta, theta_dot = q cos phi - r sin phi) keep
    roll and pitch inside +-ATTITUDE_LIMIT: |angle_dot| <= ENVELOPE_GAIN (ATTITUDE_LIMIT -+ angle).

    Without it a sustained roll or pitch rate command drives the zyx Euler angles into their singularity
    at +-90 deg pitch (a PhysicsError). The setpoints come back unchanged (the same bits) wherever the
    limits do not bind, i.e. in every ordinary manoeuvre; the cheap test below, in multiplications
    only, says so for most states without forming the limits.
    """
    k, lim = ENVELOPE_GAIN, ATTITUDE_LIMIT
    a_phi = abs(cth) * (k * (lim - abs(phi)) - abs(p_d))
    a_th = k * (lim - abs(theta)) - abs(q_d) * cphi
    if cphi > 0.0 and a_phi > (abs(q) + abs(r)) * abs(sth) and a_th > abs(r * sphi):
        return p_d, q_d
    coupling = (q * sphi + r * cphi) * (sth / cth)
    p_d = min(max(p_d, -k * (lim + phi) - coupling), k * (lim - phi) - coupling)
    if cphi > 0.0:  # always inside the roll envelope
        q_d = min(max(q_d, (-k * (lim + theta) + r * sphi) / cphi), (k * (lim - theta) + r * sphi) / cphi)
    return p_d, q_d


@nb.njit(cache=True)
def allocate_into(p: np.ndarray, tau: np.ndarray, out: np.ndarray) -> None:
    """Write the thrust per thruster for a body wrench into ``out``: least-norm f = T^+ tau, scaled
    down as a whole when a thruster would exceed its limit (keeps the wrench direction), then clipped."""
    scale = 1.0
    for i in range(_NT):
        acc = 0.0
        for j in range(6):
            acc += p[_T_PINV + 6 * i + j] * tau[j]
        out[i] = acc
        if acc > 0.0 and p[_F_MAX + i] > 0.0:
            scale = max(scale, acc / p[_F_MAX + i])
        elif acc < 0.0 and p[_F_MIN + i] < 0.0:
            scale = max(scale, acc / p[_F_MIN + i])
    for i in range(_NT):
        out[i] = min(max(out[i] / scale, p[_F_MIN + i]), p[_F_MAX + i])


@nb.njit(cache=True)
def allocate(p: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Thrust per thruster (N) for a body wrench (see :func:`allocate_into`)."""
    out = np.empty(_NT)
    allocate_into(p, tau, out)
    return out


@nb.njit(cache=True)
def autopilot_dof(
    vmax: float, kv: float, ki: float, command: float, nu: float, integral: float, dt: float
) -> tuple[float, float]:
    """(desired acceleration Kv e + Ki int e, new integral) of one DoF, e = command VMAX - nu (0 if VMAX = 0)."""
    return autopilot_rate(vmax, kv, ki, command * vmax, nu, integral, dt)


@nb.njit(cache=True)
def autopilot_rate(
    vmax: float, kv: float, ki: float, nu_d: float, nu: float, integral: float, dt: float
) -> tuple[float, float]:
    """:func:`autopilot_dof` for a given velocity setpoint ``nu_d`` (0 if VMAX = 0)."""
    if vmax > 0.0:
        err = nu_d - nu
        integral = min(max(integral + err * dt, -INTEGRAL_LIMIT), INTEGRAL_LIMIT)
        return kv * err + ki * integral, integral
    return 0.0, integral


@nb.njit(cache=True)
def scaled_thrust(a: float, scale: float, f_min: float, f_max: float) -> float:
    """min(max(a / scale, f_min), f_max) (allocate_into); a / 1.0 = a exactly, so that division is skipped."""
    return min(max(a if scale == 1.0 else a / scale, f_min), f_max)


@nb.njit(cache=True)
def allocation_scale(scale: float, a: float, f_min: float, f_max: float) -> float:
    """allocate_into's scale update max(scale, a / limit). With scale >= 1 and a within the limit,
    a / limit <= 1 <= scale (division is correctly rounded, limit / limit = 1), so it is skipped."""
    if a > 0.0 and f_max > 0.0:
        if a > f_max:
            scale = max(scale, a / f_max)
    elif a < 0.0 and f_min < 0.0:
        if a < f_min:
            scale = max(scale, a / f_min)
    return scale


@nb.njit(cache=True)
def thruster_output(p: np.ndarray, i: int, f: float) -> float:
    """The thrust thruster ``i`` settles at for the allocated demand ``f`` (N, within its limits): ``f``
    itself (the autopilot inverts the thruster's curve), or, with a curve (vehicles.pack "CURVE"), the
    T200-like response to a command linear in the demand: limit * ((|u| - dead) / (1 - dead))^k,
    u = f / limit, 0 inside the deadband (docs/model.md M1.6)."""
    if p[_CURVE] == 0.0 or f == 0.0:
        return f
    if f > 0.0:
        limit, k = p[_F_MAX + i], p[_F_EXP_POS + i]
    else:
        limit, k = -p[_F_MIN + i], p[_F_EXP_NEG + i]
    dead = p[_F_DEAD]
    x = (abs(f) / limit - dead) / (1.0 - dead)
    if x <= 0.0:
        return 0.0
    return math.copysign(limit * x**k, f)


@nb.njit(cache=True)
def heave_from_pressure(p: np.ndarray, mode: int) -> bool:
    """Whether ``mode``'s heave loop reads the pressure depth's rate (VehicleModel.heave_from_pressure):
    only the AUV's onboard modes, MODE_VELOCITY_NO_DVL and MODE_VELOCITY_DVL. The rate over the previous
    substep is held in ROW_EST + 2, the yaw-rate slot of MODE_VELOCITY_ESTIMATE, which is left out."""
    return (mode == MODE_VELOCITY_NO_DVL or mode == MODE_VELOCITY_DVL) and p[_HEAVE_P] > 0.5

