"""The fixed-step integrator of one vehicle (compiled): one control step as ``n_substeps`` physics steps.

One call of :func:`vehicle_step` (or :func:`substeps_row` on a state row in place) advances a vehicle,
described by the flat array of :func:`dogwalk_env.physics.vehicles.pack`, with its thrusters allocated
and its autopilot run per substep (:mod:`dogwalk_env.physics.actuation`).

Integrator: semi-implicit (symplectic) Euler, ``nu_{k+1} = nu_k + dt nu_dot(eta_k, nu_k)`` then
``eta_{k+1} = eta_k + dt J(eta_k) nu_{k+1}``, as PythonVehicleSimulator's ``mainLoop``. It is first
order and costs one model evaluation per step (RK4 costs four). Stability needs ``dt * lambda < 2``
for the fastest damping rate lambda; the stiffest mode here is the MallARD yaw (about 20 1/s at
1.9 rad/s, docs/model.md M2) and the BlueROV2 heave (about 12 1/s at 1 m/s), so the default
``dt = 0.01 s`` keeps ``dt * lambda <= 0.2`` with a wide margin. The step-halving test bounds its error.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from dogwalk_env.physics.actuation import (
    MODE_VELOCITY,
    MODE_VELOCITY_ESTIMATE,
    MODE_VELOCITY_NO_DVL,
    MODE_WRENCH,
    ROW_ETA,
    ROW_EST,
    ROW_INTEGRAL,
    ROW_NU,
    ROW_SIZE,
    ROW_THRUST,
    allocation_scale,
    attitude_envelope,
    autopilot_dof,
    autopilot_rate,
    heave_from_pressure,
    scaled_thrust,
    thruster_output,
)
from dogwalk_env.physics.dense import substeps_dense
from dogwalk_env.physics.fossen import coriolis_terms, current_in_body, gvect_cs, kinematics_cs
from dogwalk_env.physics.vehicles import MAX_THRUSTERS, OFFSETS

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
_M_SYM = OFFSETS["M_SYM"]
_N_THR = OFFSETS["N_THR"]
_DIAG = OFFSETS["DIAG"]
_PLANAR = OFFSETS["PLANAR"]
_T_PINV_COLS = OFFSETS["T_PINV_COLS"]
_T_COLS = OFFSETS["T_COLS"]
_NT = MAX_THRUSTERS

#: The state row's layout (ROW_*, defined in actuation with the modes that read it) is re-exported here.
__all__ = ["ROW_ETA", "ROW_EST", "ROW_INTEGRAL", "ROW_NU", "ROW_SIZE", "ROW_THRUST", "substeps_row", "vehicle_step",
           "vehicle_step_into"]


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
        New (eta, nu, thrust, integral), views of one fresh array; the inputs are not modified.
    """
    out = np.empty(ROW_SIZE)
    vehicle_step_into(p, eta, nu, thrust, integral, command, mode, n_substeps, dt, current_ned, out,
                      np.empty(_NT))
    return (out[ROW_ETA:ROW_NU], out[ROW_NU:ROW_THRUST], out[ROW_THRUST:ROW_INTEGRAL],
            out[ROW_INTEGRAL:ROW_EST])


@nb.njit(cache=True)
def vehicle_step_into(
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
    out: np.ndarray,
    work: np.ndarray,
) -> None:
    """:func:`vehicle_step` writing the new state into the row ``out`` (layout ROW_*).

    ``work`` is scratch of MAX_THRUSTERS floats; neither may share memory with the inputs. A diagonal M
    (both vehicles here: CG at the CO, diagonal added mass) runs the scalar loop
    :func:`_substeps_diagonal`, which allocates nothing, and a planar craft at rest in heave, roll and
    pitch (zero roll, pitch and heave/roll/pitch rates) with no vertical current its 3-DoF reduction
    :func:`_substeps_planar`; any other M runs the
    dense loop. All give the same results bit for bit (tests/dogwalk_env/test_batched.py compares them).
    """
    for i in range(6):
        out[ROW_ETA + i] = eta[i]
        out[ROW_NU + i] = nu[i]
        out[ROW_INTEGRAL + i] = integral[i]
    for i in range(_NT):
        out[ROW_THRUST + i] = thrust[i]
    for i in range(ROW_EST, ROW_SIZE):  # no onboard estimate: the estimate modes read zeros
        out[i] = 0.0
    substeps_row(p, out, command, mode, n_substeps, dt, current_ned[0], current_ned[1], current_ned[2], work)


@nb.njit(cache=True)
def substeps_row(
    p: np.ndarray, st: np.ndarray, command: np.ndarray, mode: int, n_substeps: int, dt: float, cx: float, cy: float,
    cz: float, work: np.ndarray,
) -> None:
    """The substeps of :func:`vehicle_step_into` in place on a state row ``st`` (layout ROW_*), with the
    current (cx, cy, cz) in NED; picks the planar, diagonal or dense loop."""
    at_rest = (st[ROW_ETA + 3] == 0.0 and st[ROW_ETA + 4] == 0.0 and st[ROW_NU + 2] == 0.0 and st[ROW_NU + 3] == 0.0
               and st[ROW_NU + 4] == 0.0)
    if p[_PLANAR] > 0.5 and at_rest and cz == 0.0:
        _substeps_planar(p, st, command, mode, n_substeps, dt, cx, cy, cz, work)
    elif p[_DIAG] > 0.5:
        _substeps_diagonal(p, st, command, mode, n_substeps, dt, cx, cy, cz, work)
    else:
        substeps_dense(p, st, command, mode, n_substeps, dt, np.array([cx, cy, cz]))


@nb.njit(cache=True)
def _relative_velocity(
    n0: float, n1: float, n2: float, still: bool, cphi: float, sphi: float, cth: float, sth: float, cpsi: float,
    spsi: float, cx: float, cy: float, cz: float,
) -> tuple[float, float, float]:
    """The linear part of nu_r = nu - [R^T v_c, 0] (eq. 10.3); nu itself in still water."""
    if still:
        return n0, n1, n2
    cu, cv, cw = current_in_body(cphi, sphi, cth, sth, cpsi, spsi, cx, cy, cz)
    return n0 - cu, n1 - cv, n2 - cw


@nb.njit(cache=True)
def _substeps_diagonal(
    p: np.ndarray, st: np.ndarray, command: np.ndarray, mode: int, n_substeps: int, dt: float, cx: float,
    cy: float, cz: float, f_cmd: np.ndarray,
) -> None:
    """The substeps of :func:`_substeps_dense` for a diagonal M, in place on the state row ``st``.

    eta and nu live in scalars, so no store can alias a parameter and LLVM keeps them in registers.
    Every expression is the dense loop's, with the same operations in the same order, except that
    products with an exactly-zero matrix entry are left out of sums that start from 0.0: such a product
    is +-0 for a finite operand, and adding +-0 to a sum that starts from +0.0 never changes it (IEEE 754,
    round to nearest: x + (+-0) = x for x != 0 and +0 + (+-0) = +0; such a sum is never -0). That covers
    M nu in C(nu) (eq. 3.46), M^-1 (...) (eq. 10.6), and T^+ tau and T f over the padded thrusters (their
    rows/columns are zero). The padded thrusters' lag is still applied, exactly as in the dense loop.
    """
    n_thr = int(p[_N_THR])
    # Diagonals of M, 0.5 (M + M^T) and M^-1 (entry (i, i) of a row-major 6 x 6 is at 7 i).
    m0, m1, m2, m3, m4, m5 = p[_M], p[_M + 7], p[_M + 14], p[_M + 21], p[_M + 28], p[_M + 35]
    s0, s1, s2 = p[_M_SYM], p[_M_SYM + 7], p[_M_SYM + 14]
    s3, s4, s5 = p[_M_SYM + 21], p[_M_SYM + 28], p[_M_SYM + 35]
    v0, v1, v2 = p[_M_INV], p[_M_INV + 7], p[_M_INV + 14]
    v3, v4, v5 = p[_M_INV + 21], p[_M_INV + 28], p[_M_INV + 35]
    dl0, dl1, dl2, dl3, dl4, dl5 = (p[_D_LIN], p[_D_LIN + 1], p[_D_LIN + 2], p[_D_LIN + 3], p[_D_LIN + 4],
                                    p[_D_LIN + 5])
    dq0, dq1, dq2, dq3, dq4, dq5 = (p[_D_QUAD], p[_D_QUAD + 1], p[_D_QUAD + 2], p[_D_QUAD + 3], p[_D_QUAD + 4],
                                    p[_D_QUAD + 5])
    k0, k1, k2, k3, k4, k5 = p[_MASK], p[_MASK + 1], p[_MASK + 2], p[_MASK + 3], p[_MASK + 4], p[_MASK + 5]
    w, b = p[_WB], p[_WB + 1]
    xg, yg, zg, xb, yb, zb = p[_R_G], p[_R_G + 1], p[_R_G + 2], p[_R_B], p[_R_B + 1], p[_R_B + 2]
    lag = dt / p[_T_THR]
    e0, e1, e2, e3, e4, e5 = st[0], st[1], st[2], st[3], st[4], st[5]
    n0, n1, n2, n3, n4, n5 = st[6], st[7], st[8], st[9], st[10], st[11]
    j = ROW_INTEGRAL
    i0, i1, i2, i3, i4, i5 = st[j], st[j + 1], st[j + 2], st[j + 3], st[j + 4], st[j + 5]
    # Autopilot: velocity limits, commanded velocity scale and gains per DoF.
    x0, x1, x2, x3, x4, x5 = p[_VMAX], p[_VMAX + 1], p[_VMAX + 2], p[_VMAX + 3], p[_VMAX + 4], p[_VMAX + 5]
    kv0, kv1, kv2, kv3, kv4, kv5 = p[_KV], p[_KV + 1], p[_KV + 2], p[_KV + 3], p[_KV + 4], p[_KV + 5]
    ki0, ki1, ki2, ki3, ki4, ki5 = p[_KI], p[_KI + 1], p[_KI + 2], p[_KI + 3], p[_KI + 4], p[_KI + 5]
    u0, u1, u2, u3, u4, u5 = command[0], command[1], command[2], command[3], command[4], command[5]
    velocity = mode == MODE_VELOCITY
    onboard = mode != MODE_VELOCITY and mode != MODE_WRENCH  # actuation's MODE_VELOCITY_* on onboard sensors
    no_dvl = mode == MODE_VELOCITY_NO_DVL
    est_r = mode == MODE_VELOCITY_ESTIMATE
    ud0, ud1, ud5 = u0 * x0, u1 * x1, u5 * x5
    # What the onboard loop knows of surge and sway (and the yaw rate of the estimate mode): the held
    # estimate, or without a DVL its belief, the commanded speed (read once: held over the substeps).
    uo, vo = (ud0, ud1) if no_dvl else (st[ROW_EST], st[ROW_EST + 1])
    ro_est = st[ROW_EST + 2]
    # Heave from the pressure depth's rate: the depth's change over the previous substep, held across
    # control steps in ROW_EST + 2 (0 at rest).
    pressure = heave_from_pressure(p, mode)
    zd = st[ROW_EST + 2] if pressure else 0.0
    # Commanded wrench: fixed in wrench mode, the autopilot's in velocity mode (set per substep).
    t0, t1, t2 = command[0] * p[_WMAX], command[1] * p[_WMAX + 1], command[2] * p[_WMAX + 2]
    t3, t4, t5 = command[3] * p[_WMAX + 3], command[4] * p[_WMAX + 4], command[5] * p[_WMAX + 5]
    # In still water nu_r = nu exactly, so the autopilot's C(nu) nu, D(nu) nu and g(eta) are also the
    # terms of nu_dot (the same expressions of the same values) and are reused, not recomputed.
    still = cx == 0.0 and cy == 0.0 and cz == 0.0
    reuse = still and velocity
    c0 = c1 = c2 = c3 = c4 = c5 = g0 = g1 = g2 = g3 = g4 = g5 = 0.0
    h0 = h1 = h2 = h3 = h4 = h5 = 0.0  # damping D(nu) nu per DoF
    for _ in range(n_substeps):
        # sin/cos shared within the substep; exact-zero roll/pitch (planar craft) skip the calls.
        if e3 == 0.0:
            cphi, sphi = 1.0, 0.0
        else:
            cphi, sphi = np.cos(e3), np.sin(e3)
        if e4 == 0.0:
            cth, sth = 1.0, 0.0
        else:
            cth, sth = np.cos(e4), np.sin(e4)
        cpsi, spsi = np.cos(e5), np.sin(e5)
        if velocity:
            # tau = M (Kv e + Ki int e) + C(nu) nu + D(nu) nu + g(eta), e = nu_d - nu (_substeps_dense).
            a0, i0 = autopilot_dof(x0, kv0, ki0, u0, n0, i0, dt)
            a1, i1 = autopilot_dof(x1, kv1, ki1, u1, n1, i1, dt)
            a2, i2 = autopilot_dof(x2, kv2, ki2, u2, n2, i2, dt)
            p_d, q_d = attitude_envelope(u3 * x3, u4 * x4, e3, e4, sphi, cphi, sth, cth, n4, n5)
            a3, i3 = autopilot_rate(x3, kv3, ki3, p_d, n3, i3, dt)
            a4, i4 = autopilot_rate(x4, kv4, ki4, q_d, n4, i4, dt)
            a5, i5 = autopilot_dof(x5, kv5, ki5, u5, n5, i5, dt)
            c0, c1, c2, c3, c4, c5 = coriolis_terms(0.0 + s0 * n0, 0.0 + s1 * n1, 0.0 + s2 * n2, 0.0 + s3 * n3,
                                                    0.0 + s4 * n4, 0.0 + s5 * n5, n0, n1, n2, n3, n4, n5)
            g0, g1, g2, g3, g4, g5 = gvect_cs(w, b, sth, cth, sphi, cphi, xg, yg, zg, xb, yb, zb)
            h0, h1, h2 = (dl0 + dq0 * abs(n0)) * n0, (dl1 + dq1 * abs(n1)) * n1, (dl2 + dq2 * abs(n2)) * n2
            h3, h4, h5 = (dl3 + dq3 * abs(n3)) * n3, (dl4 + dq4 * abs(n4)) * n4, (dl5 + dq5 * abs(n5)) * n5
            # M acc_d has only its diagonal term. Left-out +-0 terms can change only the sign of an exact
            # zero here, which T^+ tau (a sum from 0.0) ignores.
            t0 = (c0 + h0 + g0 + m0 * a0) * k0
            t1 = (c1 + h1 + g1 + m1 * a1) * k1
            t2 = (c2 + h2 + g2 + m2 * a2) * k2
            t3 = (c3 + h3 + g3 + m3 * a3) * k3
            t4 = (c4 + h4 + g4 + m4 * a4) * k4
            t5 = (c5 + h5 + g5 + m5 * a5) * k5
        elif onboard:
            # The same law on onboard readings only (_substeps_dense): surge and sway (and the estimate
            # mode's yaw rate) close on the held estimate, or get no feedback without a DVL; their drag
            # model is taken at the commanded velocity (feed-forward). Heave, roll, pitch and yaw read the
            # pressure depth rate and the IMU (w, p, q, r; attitude). The dynamics recompute c, h, g.
            ro = ro_est if est_r else n5
            rf = ud5 if est_r else n5
            # Heave from the pressure rate: zdot = -u sin(theta) + v cos(theta) sin(phi) + w cos(theta) cos(phi)
            # (J1's third row) solved for w with the robot's belief of u, v (docs/model.md M9).
            wo = (zd + uo * sth - vo * (cth * sphi)) / (cth * cphi) if pressure else n2
            a0 = a1 = 0.0
            if not no_dvl:
                a0, i0 = autopilot_rate(x0, kv0, ki0, ud0, uo, i0, dt)
                a1, i1 = autopilot_rate(x1, kv1, ki1, ud1, vo, i1, dt)
            a2, i2 = autopilot_dof(x2, kv2, ki2, u2, wo, i2, dt)
            p_d, q_d = attitude_envelope(u3 * x3, u4 * x4, e3, e4, sphi, cphi, sth, cth, n4, ro)
            a3, i3 = autopilot_rate(x3, kv3, ki3, p_d, n3, i3, dt)
            a4, i4 = autopilot_rate(x4, kv4, ki4, q_d, n4, i4, dt)
            a5, i5 = autopilot_rate(x5, kv5, ki5, ud5, ro, i5, dt)
            c0, c1, c2, c3, c4, c5 = coriolis_terms(0.0 + s0 * uo, 0.0 + s1 * vo, 0.0 + s2 * wo, 0.0 + s3 * n3,
                                                    0.0 + s4 * n4, 0.0 + s5 * ro, uo, vo, wo, n3, n4, ro)
            g0, g1, g2, g3, g4, g5 = gvect_cs(w, b, sth, cth, sphi, cphi, xg, yg, zg, xb, yb, zb)
            t0 = (c0 + (dl0 + dq0 * abs(ud0)) * ud0 + g0 + m0 * a0) * k0
            t1 = (c1 + (dl1 + dq1 * abs(ud1)) * ud1 + g1 + m1 * a1) * k1
            t2 = (c2 + (dl2 + dq2 * abs(wo)) * wo + g2 + m2 * a2) * k2
            t3 = (c3 + (dl3 + dq3 * abs(n3)) * n3 + g3 + m3 * a3) * k3
            t4 = (c4 + (dl4 + dq4 * abs(n4)) * n4 + g4 + m4 * a4) * k4
            t5 = (c5 + (dl5 + dq5 * abs(rf)) * rf + g5 + m5 * a5) * k5
        # Allocation f = T^+ tau, scaled as a whole into the limits, then clipped (allocate_into). Each
        # loop runs over independent thrusters (T^+ and T stored along them), so LLVM vectorises it;
        # every thruster's sum keeps its order.
        for i in range(n_thr):
            f_cmd[i] = (0.0 + p[_T_PINV_COLS + i] * t0 + p[_T_PINV_COLS + _NT + i] * t1
                        + p[_T_PINV_COLS + 2 * _NT + i] * t2 + p[_T_PINV_COLS + 3 * _NT + i] * t3
                        + p[_T_PINV_COLS + 4 * _NT + i] * t4 + p[_T_PINV_COLS + 5 * _NT + i] * t5)
        scale = 1.0
        for i in range(n_thr):
            scale = allocation_scale(scale, f_cmd[i], p[_F_MIN + i], p[_F_MAX + i])
        # First-order thruster lag and the wrench tau = T f of the actual thrust.
        for i in range(n_thr):
            k = ROW_THRUST + i
            st[k] += lag * (thruster_output(p, i, scaled_thrust(f_cmd[i], scale, p[_F_MIN + i], p[_F_MAX + i]))
                            - st[k])
        w0 = w1 = w2 = w3 = w4 = w5 = 0.0
        for i in range(n_thr):
            th = st[ROW_THRUST + i]
            c = _T_COLS + 6 * i
            w0 += p[c] * th
            w1 += p[c + 1] * th
            w2 += p[c + 2] * th
            w3 += p[c + 3] * th
            w4 += p[c + 4] * th
            w5 += p[c + 5] * th
        for i in range(n_thr, _NT):  # padded thrusters: commanded 0.0, so their thrust decays to 0
            k = ROW_THRUST + i
            st[k] += lag * (0.0 - st[k])
        # nu_r = nu - [R^T v_c, 0] (eq. 10.3) and nu_dot = M^-1 (tau - C nu_r - D nu_r - g) (eq. 10.6).
        if not reuse:
            r0, r1, r2 = _relative_velocity(n0, n1, n2, still, cphi, sphi, cth, sth, cpsi, spsi, cx, cy, cz)
            r3, r4, r5 = n3, n4, n5
            c0, c1, c2, c3, c4, c5 = coriolis_terms(0.0 + s0 * r0, 0.0 + s1 * r1, 0.0 + s2 * r2, 0.0 + s3 * r3,
                                                    0.0 + s4 * r4, 0.0 + s5 * r5, r0, r1, r2, r3, r4, r5)
            g0, g1, g2, g3, g4, g5 = gvect_cs(w, b, sth, cth, sphi, cphi, xg, yg, zg, xb, yb, zb)
            h0, h1, h2 = (dl0 + dq0 * abs(r0)) * r0, (dl1 + dq1 * abs(r1)) * r1, (dl2 + dq2 * abs(r2)) * r2
            h3, h4, h5 = (dl3 + dq3 * abs(r3)) * r3, (dl4 + dq4 * abs(r4)) * r4, (dl5 + dq5 * abs(r5)) * r5
        # Semi-implicit Euler (module docstring): nu first, then eta with the new nu.
        n0 = (n0 + dt * (0.0 + v0 * (w0 - c0 - h0 - g0))) * k0
        n1 = (n1 + dt * (0.0 + v1 * (w1 - c1 - h1 - g1))) * k1
        n2 = (n2 + dt * (0.0 + v2 * (w2 - c2 - h2 - g2))) * k2
        n3 = (n3 + dt * (0.0 + v3 * (w3 - c3 - h3 - g3))) * k3
        n4 = (n4 + dt * (0.0 + v4 * (w4 - c4 - h4 - g4))) * k4
        n5 = (n5 + dt * (0.0 + v5 * (w5 - c5 - h5 - g5))) * k5
        d0, d1, d2, d3, d4, d5 = kinematics_cs(cphi, sphi, cth, sth, cpsi, spsi, n0, n1, n2, n3, n4, n5)
        e0 += dt * d0 * k0
        e1 += dt * d1 * k1
        z_old = e2
        e2 += dt * d2 * k2
        if pressure:
            zd = (e2 - z_old) / dt
        e3 += dt * d3 * k3
        e4 += dt * d4 * k4
        e5 += dt * d5 * k5
    st[0], st[1], st[2], st[3], st[4], st[5] = e0, e1, e2, e3, e4, e5
    st[6], st[7], st[8], st[9], st[10], st[11] = n0, n1, n2, n3, n4, n5
    st[j], st[j + 1], st[j + 2], st[j + 3], st[j + 4], st[j + 5] = i0, i1, i2, i3, i4, i5
    if pressure:
        st[ROW_EST + 2] = zd


@nb.njit(cache=True)
def _substeps_planar(
    p: np.ndarray, st: np.ndarray, command: np.ndarray, mode: int, n_substeps: int, dt: float, cx: float,
    cy: float, cz: float, f_cmd: np.ndarray,
) -> None:
    """:func:`_substeps_diagonal` for a planar craft (surge, sway, yaw; pack's PLANAR conditions) with
    roll = pitch = 0, zero heave, roll and pitch rates and no vertical current.

    Then heave, roll and pitch stay exactly at rest, so their equations reduce to constants: sin = 0 and
    cos = 1 of roll and pitch (the diagonal loop's exact-zero branch), and every term of their forces
    tau - C nu_r - D nu_r - g is +-0 (no thruster, restoring or current force in them; C(nu_r) there
    multiplies their own zero velocities), so nu_dot = 0.0 + M^-1 (+-0) = +0 and their velocity update is
    (nu + dt * 0.0) * mask, as in the full loop. The surge, sway and yaw rows are the diagonal loop's
    expressions; heave/roll/pitch products left out of them are +-0 terms of sums from 0.0 (T^+ tau_cmd)
    or only set the sign of an exact zero that a sum from 0.0 then absorbs.
    """
    n_thr = int(p[_N_THR])
    m0, m1, m5 = p[_M], p[_M + 7], p[_M + 35]
    s0, s1, s2 = p[_M_SYM], p[_M_SYM + 7], p[_M_SYM + 14]
    s3, s4, s5 = p[_M_SYM + 21], p[_M_SYM + 28], p[_M_SYM + 35]
    v0, v1, v5 = p[_M_INV], p[_M_INV + 7], p[_M_INV + 35]
    dl0, dl1, dl5 = p[_D_LIN], p[_D_LIN + 1], p[_D_LIN + 5]
    dq0, dq1, dq5 = p[_D_QUAD], p[_D_QUAD + 1], p[_D_QUAD + 5]
    k0, k1, k2, k3, k4, k5 = p[_MASK], p[_MASK + 1], p[_MASK + 2], p[_MASK + 3], p[_MASK + 4], p[_MASK + 5]
    w, b = p[_WB], p[_WB + 1]
    xg, yg, zg, xb, yb, zb = p[_R_G], p[_R_G + 1], p[_R_G + 2], p[_R_B], p[_R_B + 1], p[_R_B + 2]
    lag = dt / p[_T_THR]
    e0, e1, e2, e3, e4, e5 = st[0], st[1], st[2], st[3], st[4], st[5]
    n0, n1, n2, n3, n4, n5 = st[6], st[7], st[8], st[9], st[10], st[11]
    j = ROW_INTEGRAL
    i0, i1, i5 = st[j], st[j + 1], st[j + 5]
    x0, x1, x5 = p[_VMAX], p[_VMAX + 1], p[_VMAX + 5]
    kv0, kv1, kv5 = p[_KV], p[_KV + 1], p[_KV + 5]
    ki0, ki1, ki5 = p[_KI], p[_KI + 1], p[_KI + 5]
    u0, u1, u5 = command[0], command[1], command[5]
    velocity = mode == MODE_VELOCITY
    onboard = mode != MODE_VELOCITY and mode != MODE_WRENCH
    no_dvl = mode == MODE_VELOCITY_NO_DVL
    est_r = mode == MODE_VELOCITY_ESTIMATE
    ud0, ud1, ud5 = u0 * x0, u1 * x1, u5 * x5
    uo, vo = (ud0, ud1) if no_dvl else (st[ROW_EST], st[ROW_EST + 1])  # _substeps_diagonal
    ro_est = st[ROW_EST + 2]
    t0, t1, t5 = command[0] * p[_WMAX], command[1] * p[_WMAX + 1], command[5] * p[_WMAX + 5]
    cphi, sphi, cth, sth = 1.0, 0.0, 1.0, 0.0  # roll = pitch = 0 throughout (they only gain +-0)
    zero_rate = dt * 0.0  # dt * nu_dot of heave, roll and pitch (nu_dot = +0)
    still = cx == 0.0 and cy == 0.0 and cz == 0.0  # then nu_r = nu: reuse the autopilot's terms
    reuse = still and velocity
    c0 = c1 = c5 = g0 = g1 = g5 = h0 = h1 = h5 = 0.0
    for _ in range(n_substeps):
        cpsi, spsi = np.cos(e5), np.sin(e5)
        if velocity:
            a0, i0 = autopilot_dof(x0, kv0, ki0, u0, n0, i0, dt)
            a1, i1 = autopilot_dof(x1, kv1, ki1, u1, n1, i1, dt)
            a5, i5 = autopilot_dof(x5, kv5, ki5, u5, n5, i5, dt)
            c0, c1, _, _, _, c5 = coriolis_terms(0.0 + s0 * n0, 0.0 + s1 * n1, 0.0 + s2 * n2, 0.0 + s3 * n3,
                                                 0.0 + s4 * n4, 0.0 + s5 * n5, n0, n1, n2, n3, n4, n5)
            g0, g1, _, _, _, g5 = gvect_cs(w, b, sth, cth, sphi, cphi, xg, yg, zg, xb, yb, zb)
            h0, h1, h5 = (dl0 + dq0 * abs(n0)) * n0, (dl1 + dq1 * abs(n1)) * n1, (dl5 + dq5 * abs(n5)) * n5
            t0 = (c0 + h0 + g0 + m0 * a0) * k0
            t1 = (c1 + h1 + g1 + m1 * a1) * k1
            t5 = (c5 + h5 + g5 + m5 * a5) * k5
        elif onboard:  # _substeps_diagonal's onboard law; heave, roll and pitch rates are exactly 0 here
            ro = ro_est if est_r else n5
            rf = ud5 if est_r else n5
            a0 = a1 = 0.0
            if not no_dvl:
                a0, i0 = autopilot_rate(x0, kv0, ki0, ud0, uo, i0, dt)
                a1, i1 = autopilot_rate(x1, kv1, ki1, ud1, vo, i1, dt)
            a5, i5 = autopilot_rate(x5, kv5, ki5, ud5, ro, i5, dt)
            c0, c1, _, _, _, c5 = coriolis_terms(0.0 + s0 * uo, 0.0 + s1 * vo, 0.0 + s2 * n2, 0.0 + s3 * n3,
                                                 0.0 + s4 * n4, 0.0 + s5 * ro, uo, vo, n2, n3, n4, ro)
            g0, g1, _, _, _, g5 = gvect_cs(w, b, sth, cth, sphi, cphi, xg, yg, zg, xb, yb, zb)
            t0 = (c0 + (dl0 + dq0 * abs(ud0)) * ud0 + g0 + m0 * a0) * k0
            t1 = (c1 + (dl1 + dq1 * abs(ud1)) * ud1 + g1 + m1 * a1) * k1
            t5 = (c5 + (dl5 + dq5 * abs(rf)) * rf + g5 + m5 * a5) * k5
        scale = 1.0
        for i in range(n_thr):
            r = _T_PINV + 6 * i
            a = 0.0 + p[r] * t0 + p[r + 1] * t1 + p[r + 5] * t5
            f_cmd[i] = a
            scale = allocation_scale(scale, a, p[_F_MIN + i], p[_F_MAX + i])
        w0 = w1 = w5 = 0.0
        for i in range(n_thr):
            f = thruster_output(p, i, scaled_thrust(f_cmd[i], scale, p[_F_MIN + i], p[_F_MAX + i]))
            k = ROW_THRUST + i
            st[k] += lag * (f - st[k])
            th = st[k]
            w0 += p[_T + i] * th
            w1 += p[_T + _NT + i] * th
            w5 += p[_T + 5 * _NT + i] * th
        for i in range(n_thr, _NT):
            k = ROW_THRUST + i
            st[k] += lag * (0.0 - st[k])
        if not reuse:
            r0, r1, r2 = _relative_velocity(n0, n1, n2, still, cphi, sphi, cth, sth, cpsi, spsi, cx, cy, cz)
            r3, r4, r5 = n3, n4, n5
            c0, c1, _, _, _, c5 = coriolis_terms(0.0 + s0 * r0, 0.0 + s1 * r1, 0.0 + s2 * r2, 0.0 + s3 * r3,
                                                 0.0 + s4 * r4, 0.0 + s5 * r5, r0, r1, r2, r3, r4, r5)
            g0, g1, _, _, _, g5 = gvect_cs(w, b, sth, cth, sphi, cphi, xg, yg, zg, xb, yb, zb)
            h0, h1, h5 = (dl0 + dq0 * abs(r0)) * r0, (dl1 + dq1 * abs(r1)) * r1, (dl5 + dq5 * abs(r5)) * r5
        n0 = (n0 + dt * (0.0 + v0 * (w0 - c0 - h0 - g0))) * k0
        n1 = (n1 + dt * (0.0 + v1 * (w1 - c1 - h1 - g1))) * k1
        n2 = (n2 + zero_rate) * k2
        n3 = (n3 + zero_rate) * k3
        n4 = (n4 + zero_rate) * k4
        n5 = (n5 + dt * (0.0 + v5 * (w5 - c5 - h5 - g5))) * k5
        d0, d1, d2, d3, d4, d5 = kinematics_cs(cphi, sphi, cth, sth, cpsi, spsi, n0, n1, n2, n3, n4, n5)
        e0 += dt * d0 * k0
        e1 += dt * d1 * k1
        e2 += dt * d2 * k2
        e3 += dt * d3 * k3
        e4 += dt * d4 * k4
        e5 += dt * d5 * k5
    st[0], st[1], st[2], st[3], st[4], st[5] = e0, e1, e2, e3, e4, e5
    st[6], st[7], st[8], st[9], st[10], st[11] = n0, n1, n2, n3, n4, n5
    st[j], st[j + 1], st[j + 5] = i0, i1, i5
