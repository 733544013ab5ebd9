"""The substeps of a vehicle with any (dense) mass matrix, in array form (compiled).

:func:`dogwalk_env.physics.integrator.substeps_row` runs it for a non-diagonal M; the diagonal and
planar loops there are scalar forms of the same equations and must agree with it bit for bit.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from dogwalk_env.physics.actuation import (
    INTEGRAL_LIMIT,
    MODE_VELOCITY,
    MODE_VELOCITY_ESTIMATE,
    MODE_VELOCITY_NO_DVL,
    MODE_WRENCH,
    ROW_ETA,
    ROW_EST,
    ROW_INTEGRAL,
    ROW_NU,
    ROW_THRUST,
    allocate_into,
    attitude_envelope,
    heave_from_pressure,
    thruster_output,
)
from dogwalk_env.physics.fossen import (
    acceleration_cs_into,
    coriolis_sym_into,
    gvect_cs_into,
    kinematics_cs_into,
    relative_velocity_cs_into,
)
from dogwalk_env.physics.vehicles import MAX_THRUSTERS, OFFSETS

_M, _M_INV, _D_LIN, _D_QUAD = OFFSETS["M"], OFFSETS["M_INV"], OFFSETS["D_LIN"], OFFSETS["D_QUAD"]
_WB, _R_G, _R_B, _MASK = OFFSETS["WB"], OFFSETS["R_G"], OFFSETS["R_B"], OFFSETS["MASK"]
_KV, _KI, _VMAX, _WMAX = OFFSETS["KV"], OFFSETS["KI"], OFFSETS["VMAX"], OFFSETS["WMAX"]
_T_THR, _T, _M_SYM = OFFSETS["T_THR"], OFFSETS["T"], OFFSETS["M_SYM"]
_NT = MAX_THRUSTERS


@nb.njit(cache=True)
def substeps_dense(
    p: np.ndarray, st: np.ndarray, command: np.ndarray, mode: int, n_substeps: int, dt: float,
    current_ned: np.ndarray,
) -> None:
    """The substeps for any M, in place on the state row ``st`` (array form of the equations).

    In velocity mode the autopilot reads ``nu`` (MODE_VELOCITY); the onboard modes (actuation) read the
    estimate in ``st[ROW_EST:]`` or, without a DVL, nothing for surge and sway (feed-forward only); with
    ``heave_from_pressure`` their heave is w solved from the pressure depth's rate (integrator._substeps_diagonal)."""
    eta = st[ROW_ETA:ROW_NU]
    nu = st[ROW_NU:ROW_THRUST]
    thrust = st[ROW_THRUST:ROW_INTEGRAL]
    integral = st[ROW_INTEGRAL:ROW_EST]
    m = p[_M : _M + 36].reshape((6, 6))
    # C(nu) needs only 0.5 (M + M^T) (fossen.symmetric_part), packed once per vehicle.
    m_sym = p[_M_SYM : _M_SYM + 36].reshape((6, 6))
    m_inv = p[_M_INV : _M_INV + 36].reshape((6, 6))
    d_lin = p[_D_LIN : _D_LIN + 6]
    d_quad = p[_D_QUAD : _D_QUAD + 6]
    weight = p[_WB]
    buoyancy = p[_WB + 1]
    r_g = p[_R_G : _R_G + 3]
    r_b = p[_R_B : _R_B + 3]
    mask = p[_MASK : _MASK + 6]
    lag = dt / p[_T_THR]
    mem = np.empty(72 + _NT)
    buf = mem[0:72].reshape((12, 6))
    tau_cmd, acc_d, ff, tau, nu_r, nu_dot, eta_dot, g = buf[0], buf[1], buf[2], buf[3], buf[4], buf[5], buf[6], buf[7]
    work = buf[8:10]
    nu_ap, nu_ff = buf[10], buf[11]  # the velocity the autopilot reads, and the one its drag model takes
    f_cmd = mem[72 : 72 + _NT]
    onboard = mode != MODE_VELOCITY and mode != MODE_WRENCH
    no_dvl = mode == MODE_VELOCITY_NO_DVL
    pressure = heave_from_pressure(p, mode)
    zd = st[ROW_EST + 2] if pressure else 0.0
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
        if mode != MODE_WRENCH:
            # Model-based velocity autopilot (onboard; it knows its own model but not the current):
            # tau = M (Kv e + Ki int e) + C(nu) nu + D(nu) nu + g(eta), e = nu_d - nu. MODE_VELOCITY reads
            # the true nu; the onboard modes (actuation, MODE_VELOCITY_*) read what the robot measures:
            # surge and sway (and the yaw rate in MODE_VELOCITY_ESTIMATE) from the held estimate, or
            # without a DVL the commanded speed as the robot's belief and no feedback; their drag at the
            # commanded speed.
            for i in range(6):
                nu_ap[i] = nu[i]
                nu_ff[i] = nu[i]
            if onboard:
                for i in (0, 1, 5):
                    if i == 5 and mode != MODE_VELOCITY_ESTIMATE:
                        continue
                    nu_ff[i] = command[i] * p[_VMAX + i]
                    nu_ap[i] = nu_ff[i] if no_dvl else st[ROW_EST + (2 if i == 5 else i)]
                if pressure:
                    nu_ap[2] = (zd + nu_ap[0] * sth - nu_ap[1] * (cth * sphi)) / (cth * cphi)  # as the diagonal loop
                    nu_ff[2] = nu_ap[2]
            p_d, q_d = attitude_envelope(command[3] * p[_VMAX + 3], command[4] * p[_VMAX + 4], eta[3], eta[4], sphi,
                                         cphi, sth, cth, nu_ap[4], nu_ap[5])
            for i in range(6):
                acc_d[i] = 0.0
                if p[_VMAX + i] > 0.0 and not (no_dvl and i < 2):
                    nu_d = p_d if i == 3 else (q_d if i == 4 else command[i] * p[_VMAX + i])
                    err = nu_d - nu_ap[i]
                    integral[i] = min(max(integral[i] + err * dt, -INTEGRAL_LIMIT), INTEGRAL_LIMIT)
                    acc_d[i] = p[_KV + i] * err + p[_KI + i] * integral[i]
            coriolis_sym_into(m_sym, nu_ap, ff)
            gvect_cs_into(weight, buoyancy, sth, cth, sphi, cphi, r_g, r_b, g)
            for i in range(6):
                acc = ff[i] + (d_lin[i] + d_quad[i] * abs(nu_ff[i])) * nu_ff[i] + g[i]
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
            thrust[i] += lag * (thruster_output(p, i, f_cmd[i]) - thrust[i])  # first-order thruster lag
            for j in range(6):
                tau[j] += p[_T + _NT * j + i] * thrust[i]
        relative_velocity_cs_into(cphi, sphi, cth, sth, cpsi, spsi, nu, current_ned, nu_r)
        acceleration_cs_into(m_sym, m_inv, d_lin, d_quad, weight, buoyancy, r_g, r_b, sth, cth, sphi, cphi, nu_r,
                             tau, work, nu_dot)
        for i in range(6):
            nu[i] = (nu[i] + dt * nu_dot[i]) * mask[i]
        kinematics_cs_into(cphi, sphi, cth, sth, cpsi, spsi, nu, eta_dot)
        z_old = eta[2]
        for i in range(6):
            eta[i] += dt * eta_dot[i] * mask[i]
        if pressure:
            zd = (eta[2] - z_old) / dt
    if pressure:
        st[ROW_EST + 2] = zd
