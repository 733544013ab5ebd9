"""Thrust allocation, the onboard velocity autopilot and the fixed-step integrator (compiled).

A vehicle is described by the flat array of :func:`dogwalk_env.physics.vehicles.pack`. One call of
:func:`vehicle_step` advances it by one control step made of ``n_substeps`` physics steps.

Integrator: semi-implicit (symplectic) Euler, ``nu_{k+1} = nu_k + dt nu_dot(eta_k, nu_k)`` then
``eta_{k+1} = eta_k + dt J(eta_k) nu_{k+1}``, as PythonVehicleSimulator's ``mainLoop``. It is first
order and costs one model evaluation per step (RK4 costs four). Stability needs ``dt * lambda < 2``
for the fastest damping rate lambda; the stiffest mode here is the MallARD yaw (about 20 1/s at
1.9 rad/s, MODEL_FACTS 2) and the BlueROV2 heave (about 12 1/s at 1 m/s), so the default
``dt = 0.01 s`` keeps ``dt * lambda <= 0.2`` with a wide margin. The step-halving test bounds its error.
"""

from __future__ import annotations

from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.physics.fossen import (
    acceleration_cs_into,
    coriolis_sym_into,
    gvect_cs_into,
    kinematics_cs_into,
    relative_velocity_cs_into,
)
from dogwalk_env.physics.vehicles import MAX_THRUSTERS, OFFSETS

#: Control modes of :func:`vehicle_step`.
MODE_VELOCITY: Final[int] = 0
MODE_WRENCH: Final[int] = 1

_M = OFFSETS["M"]
_M_INV = OFFSETS["M_INV"]
_D_LIN = OFFSETS["D_LIN"]
_D_QUAD = OFFSETS["D_QUAD"]
_WB = OFFSETS["WB"]
_R_G = OFFSETS["R_G"]
_R_B = OFFSETS["R_B"]
_MASK = OFFSETS["MASK"]
_KV = OFFSETS["KV"]
_KI = OFFSETS["KI"]
_VMAX = OFFSETS["VMAX"]
_WMAX = OFFSETS["WMAX"]
_T_THR = OFFSETS["T_THR"]
_T = OFFSETS["T"]
_T_PINV = OFFSETS["T_PINV"]
_F_MIN = OFFSETS["F_MIN"]
_F_MAX = OFFSETS["F_MAX"]
_NT = MAX_THRUSTERS

# vehicle_step's one work array: eta, nu, thrust, integral (returned), then scratch: 10 vectors of 6,
# f_cmd (_NT) and the symmetric part of M (36).
_SCRATCH = 18 + _NT
_SYM = _SCRATCH + 60 + _NT
_MEM_SIZE = _SYM + 36

#: Bound on the autopilot's integrated velocity error (m or rad), an anti-windup clamp.
INTEGRAL_LIMIT: Final[float] = 0.5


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
def thruster_wrench(p: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Body wrench tau = T f."""
    tau = np.zeros(6)
    for j in range(6):
        for i in range(_NT):
            tau[j] += p[_T + _NT * j + i] * f[i]
    return tau


@nb.njit(cache=True)
def vehicle_step(
    p: np.ndarray,
    eta: np.ndarray,
    nu: np.ndarray,
    thrust: np.ndarray,
    integral: np.ndarray,
    command: np.ndarray,
    mode: int,
    n_substeps: int,
    dt: float,
    current_ned: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Advance one vehicle by ``n_substeps * dt`` seconds (Fossen NED/FRD frames).

    Args:
        p: Packed vehicle parameters.
        eta, nu: Pose (NED) and body velocity (FRD).
        thrust: Actual thrust of each thruster (N), padded to MAX_THRUSTERS.
        integral: Autopilot integral state per DoF.
        command: Normalised command per DoF in [-1, 1] (FRD order; unused DoFs are 0). In velocity mode
            it scales the velocity limits VMAX, in wrench mode the wrench limits WMAX.
        mode: MODE_VELOCITY or MODE_WRENCH.
        n_substeps, dt: Number and length (s) of the physics steps.
        current_ned: Ocean current velocity in NED (m/s).

    Returns:
        New (eta, nu, thrust, integral); the inputs are not modified.
    """
    # One allocation per control step: the four returned vectors (fresh, sharing no memory with the
    # inputs) and every scratch vector; the substeps allocate nothing.
    mem = np.empty(_MEM_SIZE)
    eta_in, nu_in, thrust_in, integral_in = eta, nu, thrust, integral
    eta = mem[0:6]
    nu = mem[6:12]
    thrust = mem[12 : 12 + _NT]
    integral = mem[12 + _NT : 18 + _NT]
    for i in range(6):
        eta[i] = eta_in[i]
        nu[i] = nu_in[i]
        integral[i] = integral_in[i]
    for i in range(_NT):
        thrust[i] = thrust_in[i]
    m = p[_M : _M + 36].reshape((6, 6))
    # C(nu) needs only 0.5 (M + M^T) (fossen.symmetric_part), formed once per control step.
    m_sym = mem[_SYM : _SYM + 36].reshape((6, 6))
    for i in range(6):
        for j in range(6):
            m_sym[i, j] = 0.5 * (m[i, j] + m[j, i])
    m_inv = p[_M_INV : _M_INV + 36].reshape((6, 6))
    d_lin = p[_D_LIN : _D_LIN + 6]
    d_quad = p[_D_QUAD : _D_QUAD + 6]
    weight = p[_WB]
    buoyancy = p[_WB + 1]
    r_g = p[_R_G : _R_G + 3]
    r_b = p[_R_B : _R_B + 3]
    mask = p[_MASK : _MASK + 6]
    lag = dt / p[_T_THR]
    buf = mem[_SCRATCH : _SCRATCH + 60].reshape((10, 6))
    tau_cmd, acc_d, ff, tau, nu_r, nu_dot, eta_dot, g = buf[0], buf[1], buf[2], buf[3], buf[4], buf[5], buf[6], buf[7]
    work = buf[8:10]
    f_cmd = mem[_SCRATCH + 60 : _SCRATCH + 60 + _NT]
    for _ in range(n_substeps):
        # sin/cos of the Euler angles, shared by g(eta), R^T v_c and J(eta) within the substep (eta is
        # updated only at its end). A planar craft keeps roll = pitch = 0 exactly (mask), where
        # cos = 1 and sin = 0 exactly, so those calls are skipped without changing a bit.
        phi, theta = eta[3], eta[4]
        if phi == 0.0:
            cphi, sphi = 1.0, 0.0
        else:
            cphi, sphi = np.cos(phi), np.sin(phi)
        if theta == 0.0:
            cth, sth = 1.0, 0.0
        else:
            cth, sth = np.cos(theta), np.sin(theta)
        cpsi, spsi = np.cos(eta[5]), np.sin(eta[5])
        if mode == MODE_VELOCITY:
            # Model-based velocity autopilot (onboard; it knows its own model but not the current):
            # tau = M (Kv e + Ki int e) + C(nu) nu + D(nu) nu + g(eta), e = nu_d - nu.
            for i in range(6):
                acc_d[i] = 0.0
                if p[_VMAX + i] > 0.0:
                    err = command[i] * p[_VMAX + i] - nu[i]
                    integral[i] = min(max(integral[i] + err * dt, -INTEGRAL_LIMIT), INTEGRAL_LIMIT)
                    acc_d[i] = p[_KV + i] * err + p[_KI + i] * integral[i]
            coriolis_sym_into(m_sym, nu, ff)
            gvect_cs_into(weight, buoyancy, sth, cth, sphi, cphi, r_g, r_b, g)
            for i in range(6):
                acc = ff[i] + (d_lin[i] + d_quad[i] * abs(nu[i])) * nu[i] + g[i]
                for j in range(6):
                    acc += m[i, j] * acc_d[j]
                tau_cmd[i] = acc * mask[i]
        else:
            for i in range(6):
                tau_cmd[i] = command[i] * p[_WMAX + i]
        allocate_into(p, tau_cmd, f_cmd)
        for j in range(6):
            tau[j] = 0.0
        for i in range(_NT):
            thrust[i] += lag * (f_cmd[i] - thrust[i])  # first-order thruster lag
            for j in range(6):
                tau[j] += p[_T + _NT * j + i] * thrust[i]
        relative_velocity_cs_into(cphi, sphi, cth, sth, cpsi, spsi, nu, current_ned, nu_r)
        acceleration_cs_into(m_sym, m_inv, d_lin, d_quad, weight, buoyancy, r_g, r_b, sth, cth, sphi, cphi, nu_r,
                             tau, work, nu_dot)
        for i in range(6):
            nu[i] = (nu[i] + dt * nu_dot[i]) * mask[i]
        kinematics_cs_into(cphi, sphi, cth, sth, cpsi, spsi, nu, eta_dot)
        for i in range(6):
            eta[i] += dt * eta_dot[i] * mask[i]
    return eta, nu, thrust, integral
