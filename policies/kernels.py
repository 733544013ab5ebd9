"""The controllers' logic, written once: numba kernels for the blocks and for both robots, over N tanks.

This module is the single source of truth of the dog walking controller and the VET/IBVS baseline
(paper Section V). Every block of :mod:`policies.blocks` is a scalar kernel here (scalars in, a
tuple of scalars out; ring buffers are read, and the caller writes the one slot the kernel names).
:func:`asv_act` and :func:`auv_act` compose the blocks for one robot in each of N tanks, from packed
parameters and a packed state; they return new arrays and never write their inputs.

Users: :mod:`policies.blocks` (the blocks alone), :mod:`policies.batched` (N tanks), :mod:`policies.dog_walking`
(N = 1 views). Scalar helpers and the Level 2 detector are in :mod:`.kernels_core`, D15-D16 and their kin in
:mod:`.kernels_nav` (the 500-line limit): one kernel source set, whose cache is rebuilt when any file changes
(numba's ``cache=True`` keys a function by its file only; an inlined helper could run stale code).

Observation values are float32; each is converted with ``np.float64`` as it is read (numba's
``float()`` keeps float32), so every sum and product is done in float64 exactly as the Python
reference did with ``float(obs[i])``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env._jit_cache import register_root
from dogwalk_env.layout import ASV_OBSERVATION, AUV_OBSERVATION, SONAR_SECTORS
from dogwalk_policies.config import MAX_MEMORY_POINTS
from dogwalk_policies.kernels_core import (  # noqa: F401 (re-exported: the blocks read them as K.*)
    AVOID_ACTIVE, AVOID_HOLD, AVOID_OFF, D_O_FLOOR, HEADING_DEADBAND, HULL_HALF_LENGTH, KERNEL_FILES, SONAR_X, T_O_TOL,
    ZONE_INTEGRATION, ZONE_LOST, ZONE_SAFE, clip, fresh_sample, held_repulsion, indicator_step, lambda_update,
    memory_push, memory_side, model_velocity, no_sway_toward, obstacle_repulsion, point_feed, point_memory, point_push,
    repulsion_lambda, return_memory, reverse_room, sector_centre, sector_sides, side_clearances, sign, stall_update,
    sway_barrier, wrap, zone_code)
from dogwalk_policies.kernels_nav import (C_CX, C_CY, CURRENT_SLOTS, CURRENT_WINDOW, WALL_SIDE, behind_launch, current_fit,
                                          current_offset, current_readings, current_shift, launch_guard, room_side, wall_update)

# The simulator's kernel cache (one per source version, for every clone), not numba's per-checkout __pycache__.
register_root(Path(__file__).resolve().parent, KERNEL_FILES)

# --------------------------------------------------------------------------------------------------
# Blocks (paper Section V); see policies/blocks.py for each one's documentation
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def visual_axis(error: float, safe_half: float, xi_max: float, rho: float) -> float:
    """One image axis of V u (eq. (3), docs/model.md M3): rho * Xi_max at the Omega_S edge, Xi_max beyond."""
    if abs(error) > safe_half:
        return math.copysign(xi_max, error)
    return rho * xi_max * error / safe_half


@nb.njit(cache=True)
def visual_command(x_n: float, y_n: float, detected: bool, rel_yaw: float,
                   last_surge: float, last_sway: float, has_prev: bool, prev_x: float, prev_y: float,
                   sway_sign: float, safe_x: float, safe_y: float, xi_surge: float, xi_sway: float,
                   damping: float, yaw_gain: float, yaw_max: float, dt: float, rho: float) -> tuple:
    """V u: (surge, sway, yaw, last_surge, last_sway, has_prev, prev_x, prev_y) after one sample."""
    if not detected:  # lost: hold the last translation, stop aligning
        return last_surge, last_sway, 0.0, last_surge, last_sway, False, prev_x, prev_y
    cx = visual_axis(x_n, safe_x, xi_sway, rho)
    cy = visual_axis(y_n, safe_y, xi_surge, rho)
    if damping > 0.0 and has_prev:
        vx = (x_n - prev_x) / dt
        vy = (y_n - prev_y) / dt
        # Damping only inside the safe band; Omega_I stays saturated at Xi_max (eq. (3)).
        if abs(x_n) <= safe_x:
            cx = clip(cx + damping * vx, xi_sway)
        if abs(y_n) <= safe_y:
            cy = clip(cy + damping * vy, xi_surge)
    surge = -cy  # both cameras: +y_n = aft
    sway = sway_sign * cx
    return surge, sway, clip(yaw_gain * rel_yaw, yaw_max), surge, sway, True, x_n, y_n


@nb.njit(cache=True)
def path_command(wp_fwd: float, wp_left: float, u: float, v: float, x: float, y: float, yaw: float,
                 has_seg: bool, seg_x: float, seg_y: float, wp_x: float, wp_y: float, heading_ref: float,
                 kp: float, kd: float, p_max: float, yaw_kp: float, yaw_max: float, segment: bool,
                 wp_jump: float) -> tuple:
    """P u^S: (surge, sway, yaw, has_seg, seg_x, seg_y, wp_x, wp_y, heading_ref) after one sample."""
    c, s = math.cos(yaw), math.sin(yaw)
    wx, wy = x + c * wp_fwd - s * wp_left, y + s * wp_fwd + c * wp_left
    if not has_seg:
        seg_x, seg_y = x, y
    elif math.hypot(wx - wp_x, wy - wp_y) > wp_jump:  # the planner moved on: a new segment
        seg_x, seg_y = wp_x, wp_y
    if segment:
        dx, dy = wx - seg_x, wy - seg_y
    else:
        dx, dy = wx - x, wy - y
    if math.hypot(dx, dy) > HEADING_DEADBAND:
        heading_ref = math.atan2(dy, dx)
    sx = clip(kp * wp_fwd - kd * u, p_max)
    sy = clip(kp * wp_left - kd * v, p_max)
    return sx, sy, clip(yaw_kp * wrap(heading_ref - yaw), yaw_max), True, seg_x, seg_y, wx, wy, heading_ref


@nb.njit(cache=True)
def depth_attitude_hold(depth: float, roll: float, pitch: float, depth_ref: float, depth_kp: float,
                        attitude_kp: float) -> tuple:
    """P u^U: (heave, roll, pitch) holding depth_ref (m, positive down) and roll = pitch = 0."""
    return (clip(depth_kp * (depth - depth_ref), 1.0), clip(-attitude_kp * roll, 1.0),
            clip(-attitude_kp * pitch, 1.0))


@nb.njit(cache=True)
def avoid_update(d_o: float, d_safe: float, left: int, state: int, n_hold: int, d_hold: float) -> tuple:
    """Avoidance memory: (state, steps of hold left) after one sonar reading."""
    if d_o <= d_safe:  # eq. (4) applies
        return AVOID_ACTIVE, n_hold
    if state != AVOID_OFF and d_o <= d_hold:  # engaged, the obstacle still beside the bow
        return AVOID_HOLD, n_hold
    if left > 0:  # out of the sonar's view: t_hold to get past it
        return AVOID_HOLD, left - 1
    return AVOID_OFF, left


@nb.njit(cache=True)
def weighting_update(zone: int, buf: np.ndarray, i: int, total: float, count: float, step: int, k: int,
                     weighted: bool, window: bool, eval_every: int, dt: float, t_o: float, safe_run: int,
                     n_release: int) -> tuple:
    """Eqs. (5)-(6) (docs/paper.md R6), one control step, with the hysteresis reading of the release.

    Engaged at an evaluation instant once the tag has been in Omega_I for t_o; with ``n_release > 0``
    released only at an evaluation after ``n_release`` steps in a row in Omega_S (``n_release = 0``:
    released as soon as the window integral drops below t_o, the 1 s pulses of docs/controllers.md).
    Returns (weighted, integral, i, total, count, step, k, write_index, write_value, safe_run): the
    caller stores ``write_value`` at ``buf[write_index]`` when ``write_index >= 0`` (window mode).
    """
    if zone == ZONE_INTEGRATION:
        k = 1
        safe_run = 0
    elif zone == ZONE_SAFE:
        k = 0
        safe_run += 1
    write_i = -1
    if window:
        total = total + k - buf[i]
        write_i = i
        i = (i + 1) % buf.shape[0]
    elif k:  # authors' counter: +1 per second in Omega_I (cap t_o), -1 per 0.5 s outside (docs/model.md M3)
        count = min(t_o, count + dt)
    else:
        count = max(0.0, count - 2.0 * dt)
    step += 1
    integral = total * dt if window else count
    if step % eval_every == 0:
        engage = integral >= t_o - T_O_TOL
        weighted = engage or (weighted and n_release > 0 and safe_run < n_release)
    return weighted, integral, i, total, count, step, k, write_i, float(k), safe_run


# --------------------------------------------------------------------------------------------------
# Packed parameters and states of the two controllers
# --------------------------------------------------------------------------------------------------
#: ASV parameter vector (policies.batched.asv_params packs it from DogWalkingConfig).
ASV_PARAMS: Final[tuple[str, ...]] = (
    "safe_x", "safe_y", "kp", "kd", "p_max", "path_yaw_kp", "path_yaw_max", "segment", "wp_jump",
    "xi_surge", "xi_sway", "damping", "yaw_gain", "yaw_max", "dt", "rho",
    "window", "eval_every", "t_o", "beta", "d_wall_safe", "turn_rate", "n_turn", "n_cool",
    "use_weighting", "use_level2", "n_release", "n_stall", "stall_progress",
)
(A_SAFE_X, A_SAFE_Y, A_KP, A_KD, A_PMAX, A_PYAW_KP, A_PYAW_MAX, A_SEGMENT, A_WP_JUMP,
 A_XI_SURGE, A_XI_SWAY, A_DAMPING, A_YAW_GAIN, A_YAW_MAX, A_DT, A_RHO,
 A_WINDOW, A_EVAL_EVERY, A_T_O, A_BETA, A_D_WALL, A_TURN_RATE, A_N_TURN, A_N_COOL,
 A_USE_WEIGHTING, A_USE_LEVEL2, A_N_RELEASE, A_N_STALL, A_STALL_PROGRESS) = range(len(ASV_PARAMS))
#: ASV state row: path follower, visual connection, weighting timer, Algorithm I, D17's stall count, then
#: the weighting window (n_window slots).
ASV_STATE: Final[tuple[str, ...]] = (
    "has_seg", "seg_x", "seg_y", "wp_x", "wp_y", "heading_ref",
    "v_last_surge", "v_last_sway", "v_has_prev", "v_prev_x", "v_prev_y",
    "w_i", "w_total", "w_count", "w_step", "w_k", "w_weighted",
    "t_left", "t_cool", "t_mu", "t_fired", "w_safe_run", "st_best", "st_count", "st_fired",
)
(S_HAS_SEG, S_SEG_X, S_SEG_Y, S_WP_X, S_WP_Y, S_HEADING, SA_V_SURGE, SA_V_SWAY, SA_V_HAS, SA_V_PX, SA_V_PY,
 S_W_I, S_W_TOTAL, S_W_COUNT, S_W_STEP, S_W_K, S_W_WEIGHTED,
 S_T_LEFT, S_T_COOL, S_T_MU, S_T_FIRED, S_W_SAFE_RUN, S_ST_BEST, S_ST_COUNT, S_ST_FIRED) = range(len(ASV_STATE))
ASV_BUF: Final[int] = len(ASV_STATE)
#: ASV record row: level, K_P / K_V, zone code, avoiding, window integral, mu, turns fired (Algorithm I and
#: D17), D17's yanks.
ASV_RECORD: Final[tuple[str, ...]] = ("level", "k_ratio", "zone", "avoiding", "k_integral", "mu", "turns", "stalls")
#: ASV observation fields read, in ``ix`` order (``ix[F_*]`` is the field's start in an observation row,
#: from the env's ``observation_fields``). The sizes the kernel assumes are checked against the one
#: definition of the layout, :data:`dogwalk_env.layout.ASV_OBSERVATION`, at import.
ASV_FIELDS: Final[tuple[str, ...]] = ASV_OBSERVATION.require(
    tag_pixel=2, tag_detected=1, tag_yaw=1, wall_distance=1, pose=3, velocity=3, waypoint=2)
(F_TAG, F_DET, F_TAG_YAW, F_WALL, F_POSE, F_VEL, F_WP) = range(len(ASV_FIELDS))

AUV_PARAMS: Final[tuple[str, ...]] = (
    "safe_x", "safe_y", "xi_surge", "xi_sway", "damping", "yaw_gain", "yaw_max", "dt", "rho",
    "threshold", "n_hold", "d_hold", "d_safe", "alpha", "o_x", "o_y", "hold_steps",
    "depth_ref", "depth_kp", "attitude_kp", "use_level2", "rate_window", "t_1", "min_samples", "defer_bearing",
    "side_guard", "reverse_bearing", "reverse_range",
    "mem_range", "mem_bearing", "mem_steps", "mem_front", "mem_back", "mem_side", "mem_vu", "u_scale", "v_scale", "fan_half",
    "mem_surge", "sec_range", "sec_bearing", "sec_back", "sec_memory", "sonar_hfov",
    "dr_model", "dr_m_u", "dr_m_v", "dr_dl_u", "dr_dl_v", "dr_dq_u", "dr_dq_v", "dr_lag", "pm_points",
    "push_c", "push_gain", "map", "room", "room_close", "barrier", "margin", "mem_spacing", "mem_blend", "push_pool",
    "launch", "launch_rate", "launch_close", "launch_latch", "cur_prior", "cur_floor", "cur_comp", "cur_z", "cur_walls", "sonar_beams", "lam_room", "recarry", "cur_slope",
)
(U_SAFE_X, U_SAFE_Y, U_XI_SURGE, U_XI_SWAY, U_DAMPING, U_YAW_GAIN, U_YAW_MAX, U_DT, U_RHO,
 U_THRESHOLD, U_N_HOLD, U_D_HOLD, U_D_SAFE, U_ALPHA, U_O_X, U_O_Y, U_HOLD_STEPS,
 U_DEPTH_REF, U_DEPTH_KP, U_ATT_KP, U_USE_LEVEL2, U_RATE_WINDOW, U_T_1, U_MIN_SAMPLES,
 U_DEFER_BEARING, U_SIDE_GUARD, U_REVERSE_BEARING, U_REVERSE_RANGE,
 U_MEM_RANGE, U_MEM_BEARING, U_MEM_STEPS, U_MEM_FRONT, U_MEM_BACK, U_MEM_SIDE, U_MEM_VU, U_U_SCALE, U_V_SCALE,
 U_FAN_HALF, U_MEM_SURGE, U_SEC_RANGE, U_SEC_BEARING, U_SEC_BACK, U_SEC_MEMORY, U_HFOV,
 U_DR_MODEL, U_DR_M_U, U_DR_M_V, U_DR_DL_U, U_DR_DL_V, U_DR_DQ_U, U_DR_DQ_V, U_DR_LAG,
 U_PM_POINTS, U_PUSH_C, U_PUSH_GAIN, U_MAP, U_ROOM, U_ROOM_CLOSE, U_BARRIER, U_MARGIN, U_MEM_SPACING, U_MEM_BLEND, U_PUSH_POOL,
 U_LAUNCH, U_LAUNCH_RATE, U_LAUNCH_CLOSE, U_LAUNCH_LATCH, U_CUR_PRIOR, U_CUR_FLOOR, U_CUR_COMP, U_CUR_Z, U_CUR_WALLS, U_BEAMS, U_LAM_ROOM, U_RECARRY, U_CUR_SLOPE) = range(len(AUV_PARAMS))
#: AUV state row: visual connection, lambda detector (its clock and last decoded sample), avoidance
#: memory, Level 2 record timer, the lambda the repulsion uses, then the detector's ring buffers of
#: sample time, relative yaw and validity (n1 slots each).
AUV_STATE: Final[tuple[str, ...]] = (
    "v_last_surge", "v_last_sway", "v_has_prev", "v_prev_x", "v_prev_y",
    "d_i", "lam", "d_flips", "d_last_change", "m_left", "m_state", "level2_left",
    "d_step", "d_has_last", "d_last_t", "d_last_yaw", "d_last_x", "d_last_y", "lam_o",
    "r_x", "r_y", "r_left", "last_surge", "last_sway", "l_x", "l_y", "l_left",
    "dr_u", "dr_v", "dr_fu", "dr_fv",
    *(f"pm_{side}{k}_{c}" for side in "lr" for k in range(MAX_MEMORY_POINTS) for c in "xyn"), "room",
    "launch_x", "launch_y", "launch_phi", "launch_age", "launch_off", *(f"cur_{k}" for k in CURRENT_SLOTS), *(f"cur_z{k}" for k in range(CURRENT_WINDOW)),
    *(f"wall_{k}" for k in range(2 * WALL_SIDE)))
(SU_V_SURGE, SU_V_SWAY, SU_V_HAS, SU_V_PX, SU_V_PY,
 S_D_I, S_LAM, S_D_FLIPS, S_D_LAST, S_M_LEFT, S_M_STATE, S_L2_LEFT,
 S_D_STEP, S_D_HAS_LAST, S_D_LAST_T, S_D_LAST_YAW, S_D_LAST_X, S_D_LAST_Y, S_LAM_O,
 S_R_X, S_R_Y, S_R_LEFT, S_LAST_SURGE, S_LAST_SWAY, S_L_X, S_L_Y, S_L_LEFT,
 S_DR_U, S_DR_V, S_DR_FU, S_DR_FV) = range(AUV_STATE.index("dr_fv") + 1)
S_PM: Final[int] = S_DR_FV + 1  # D9: MAX_MEMORY_POINTS x (x, y, steps left) per side, left first
S_ROOM: Final[int] = S_PM + 6 * MAX_MEMORY_POINTS  # D13: water behind the stern it has come through (m)
S_LAUNCH, S_LAUNCH_OFF = AUV_STATE.index("launch_x"), AUV_STATE.index("launch_off")  # D15's point, heading, age; latch
S_CUR: Final[int] = AUV_STATE.index("cur_psi")  # D16's current estimate
S_WALL: Final[int] = S_CUR + len(CURRENT_SLOTS) + CURRENT_WINDOW  # D21's walls, left then right
AUV_BUF: Final[int] = len(AUV_STATE)
AUV_RECORD: Final[tuple[str, ...]] = ("level", "lam", "zone", "avoiding", "d_o", "yaw_change", "hold", "lam_o")
#: AUV observation fields read, in ``ix`` order (checked against dogwalk_env.layout.AUV_OBSERVATION).
AUV_FIELDS: Final[tuple[str, ...]] = AUV_OBSERVATION.require(
    tag_pixel=2, tag_detected=1, tag_yaw=1, sonar_range=1, sonar_bearing=1, depth=1, roll=1, pitch=1)
(G_TAG, G_DET, G_TAG_YAW, G_SONAR, G_BEARING, G_DEPTH, G_ROLL, G_PITCH) = range(len(AUV_FIELDS))
#: Optional AUV fields, read by name when the env has them (``ix`` entry -1 otherwise): the IMU's
#: ``angular_rates`` (the return memory's yaw rate, D7), the camera's ``tag_age`` (s since the held
#: detection's frame) and the sonar's ``sonar_sectors`` (Round 3; SONAR_SECTORS entries).
AUV_OPTIONAL: Final[tuple[str, ...]] = ("angular_rates", "tag_age", "sonar_sectors")
G_RATES, G_AGE, G_SECTORS = len(AUV_FIELDS), len(AUV_FIELDS) + 1, len(AUV_FIELDS) + 2
AUV_OBSERVATION.require(sonar_sectors=SONAR_SECTORS)


# --------------------------------------------------------------------------------------------------
# The two controllers over N tanks
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def asv_act(obs: np.ndarray, state: np.ndarray, p: np.ndarray, ix: np.ndarray) -> tuple:
    """The walker in N tanks: u^S = K_P P u^S + K_V V u^S (eq. (2a)) plus Algorithm I.

    Args:
        obs: [N, obs_dim] float32 ASV observations. state: [N, ASV_BUF + n_window] (not written).
        p: ASV_PARAMS values. ix: start index of each of ASV_FIELDS in an observation row.

    Returns:
        (actions [N, 3] float32, new state [N, ...], records [N, len(ASV_RECORD)]).
    """
    n = obs.shape[0]
    actions = np.empty((n, 3), dtype=np.float32)
    new = state.copy()
    rec = np.empty((n, len(ASV_RECORD)))
    segment, window = p[A_SEGMENT] > 0.5, p[A_WINDOW] > 0.5
    use_weighting, use_level2 = p[A_USE_WEIGHTING] > 0.5, p[A_USE_LEVEL2] > 0.5
    for r in range(n):
        o, s, ns = obs[r], state[r], new[r]
        px, py = np.float64(o[ix[F_TAG]]), np.float64(o[ix[F_TAG] + 1])
        detected = o[ix[F_DET]] > 0.5
        zone = zone_code(px, py, detected, p[A_SAFE_X], p[A_SAFE_Y])
        iv, iw, ip = ix[F_VEL], ix[F_WP], ix[F_POSE]
        (p_surge, p_sway, p_yaw, has_seg, ns[S_SEG_X], ns[S_SEG_Y], ns[S_WP_X], ns[S_WP_Y],
         ns[S_HEADING]) = path_command(
            np.float64(o[iw]), np.float64(o[iw + 1]), np.float64(o[iv]), np.float64(o[iv + 1]), np.float64(o[ip]), np.float64(o[ip + 1]),
            np.float64(o[ip + 2]), s[S_HAS_SEG] > 0.5, s[S_SEG_X], s[S_SEG_Y], s[S_WP_X], s[S_WP_Y], s[S_HEADING],
            p[A_KP], p[A_KD], p[A_PMAX], p[A_PYAW_KP], p[A_PYAW_MAX], segment, p[A_WP_JUMP])
        ns[S_HAS_SEG] = 1.0 if has_seg else 0.0
        (v_surge, v_sway, v_yaw, ns[SA_V_SURGE], ns[SA_V_SWAY], v_has, ns[SA_V_PX], ns[SA_V_PY]) = visual_command(
            px, py, detected, np.float64(o[ix[F_TAG_YAW]]), s[SA_V_SURGE], s[SA_V_SWAY], s[SA_V_HAS] > 0.5,
            s[SA_V_PX], s[SA_V_PY], -1.0, p[A_SAFE_X], p[A_SAFE_Y], p[A_XI_SURGE], p[A_XI_SWAY], p[A_DAMPING],
            p[A_YAW_GAIN], p[A_YAW_MAX], p[A_DT], p[A_RHO])  # down camera: +x_n starboard = -sway
        ns[SA_V_HAS] = 1.0 if v_has else 0.0
        # Eq. (5): K_V = 1, K_P = beta while the weighting is in force (timer idle when unused).
        weighted = False
        integral = s[S_W_TOTAL] * p[A_DT] if window else s[S_W_COUNT]
        if use_weighting:
            (weighted, integral, w_i, ns[S_W_TOTAL], ns[S_W_COUNT], w_step, w_k, write_i, write_v,
             safe_run) = weighting_update(
                zone, s[ASV_BUF:], int(s[S_W_I]), s[S_W_TOTAL], s[S_W_COUNT], int(s[S_W_STEP]), int(s[S_W_K]),
                s[S_W_WEIGHTED] > 0.5, window, int(p[A_EVAL_EVERY]), p[A_DT], p[A_T_O], int(s[S_W_SAFE_RUN]),
                int(p[A_N_RELEASE]))
            ns[S_W_I], ns[S_W_STEP], ns[S_W_K], ns[S_W_SAFE_RUN] = w_i, w_step, w_k, safe_run
            ns[S_W_WEIGHTED] = 1.0 if weighted else 0.0
            if write_i >= 0:
                ns[ASV_BUF + write_i] = write_v
        k_p = p[A_BETA] if weighted else 1.0
        yaw = k_p * p_yaw + v_yaw
        turn, yank_mu, yanked = 0.0, 0.0, False
        stall = use_level2 and p[A_N_STALL] > 0.0
        if stall:  # D17: no progress for stall_time -> yank; restart: the first step, a new segment (below: a turn)
            restart = s[S_HAS_SEG] < 0.5 or ns[S_SEG_X] != s[S_SEG_X] or ns[S_SEG_Y] != s[S_SEG_Y]
            d_wp = math.hypot(np.float64(o[iw]), np.float64(o[iw + 1]))
            best, count = stall_update(d_wp, s[S_ST_BEST], int(s[S_ST_COUNT]), restart, p[A_STALL_PROGRESS])
            if count >= p[A_N_STALL] and detected:  # away from the side the AUV is on (+x_n: starboard -> CCW)
                yank_mu = 1.0 if px >= 0.0 else -1.0
        if use_level2:  # Algorithm I line 2 (docs/paper.md R4), and D17's yank where no wall turn is due
            turn, t_left, t_cool, ns[S_T_MU], t_fired, yanked = indicator_step(
                np.float64(o[ix[F_WALL]]), zone == ZONE_INTEGRATION, int(s[S_T_LEFT]), int(s[S_T_COOL]), s[S_T_MU],
                int(s[S_T_FIRED]), p[A_D_WALL], p[A_TURN_RATE], int(p[A_N_TURN]), int(p[A_N_COOL]), yank_mu)
            ns[S_T_LEFT], ns[S_T_COOL], ns[S_T_FIRED] = t_left, t_cool, t_fired
        if stall:  # a Level 2 turn (either kind) restarts the count, so the AUV gets stall_time on its new side
            ns[S_ST_BEST], ns[S_ST_COUNT] = (d_wp, 0) if turn != 0.0 else (best, count)
            ns[S_ST_FIRED] = s[S_ST_FIRED] + 1.0 if yanked else s[S_ST_FIRED]
        yaw += turn
        actions[r, 0] = clip(k_p * p_surge + v_surge, 1.0)
        actions[r, 1] = clip(k_p * p_sway + v_sway, 1.0)
        actions[r, 2] = clip(yaw, 1.0)
        rec[r, 0] = 2.0 if turn != 0.0 else (1.0 if weighted else 0.0)
        rec[r, 1] = k_p
        rec[r, 2] = zone
        rec[r, 3] = 1.0 if (weighted or turn != 0.0) else 0.0
        rec[r, 4] = integral
        rec[r, 5] = ns[S_T_MU]
        rec[r, 6] = ns[S_T_FIRED]
        rec[r, 7] = ns[S_ST_FIRED]
    return actions, new, rec


@nb.njit(cache=True)
def auv_act(obs: np.ndarray, state: np.ndarray, p: np.ndarray, ix: np.ndarray) -> tuple:
    """The dog in N tanks: u^U = O u^U + V u^U + P u^U (eq. (2b)), lambda from Level 2 and D22.

    Args:
        obs: [N, obs_dim] float32 AUV observations. state: [N, AUV_BUF + 3 n1] (not written).
        p: AUV_PARAMS values. ix: start index of each of AUV_FIELDS then AUV_OPTIONAL (-1: absent).

    Returns:
        (actions [N, 6] float32, new state [N, ...], records [N, len(AUV_RECORD)]).
    """
    n = obs.shape[0]
    actions = np.empty((n, 6), dtype=np.float32)
    new = state.copy()
    rec = np.empty((n, len(AUV_RECORD)))
    n1 = (state.shape[1] - AUV_BUF) // 3
    use_level2 = p[U_USE_LEVEL2] > 0.5
    has_age = ix[G_AGE] >= 0
    has_rates = ix[G_RATES] >= 0
    i_sec = ix[G_SECTORS]
    use_sectors = i_sec >= 0
    sec = np.empty(SONAR_SECTORS)
    bounds = np.empty((4, 3))  # D15's per-corner bounds, one scratch array for every tank
    for r in range(n):
        o, s, ns = obs[r], state[r], new[r]
        px, py = np.float64(o[ix[G_TAG]]), np.float64(o[ix[G_TAG] + 1])
        detected = o[ix[G_DET]] > 0.5
        rel_yaw = np.float64(o[ix[G_TAG_YAW]])
        zone = zone_code(px, py, detected, p[U_SAFE_X], p[U_SAFE_Y])
        level2_left = int(s[S_L2_LEFT])
        lam = s[S_LAM]
        if use_level2:  # eq. (7) (docs/paper.md R3); the detector is idle in the baseline
            t_now = s[S_D_STEP] * p[U_DT]
            ns[S_D_STEP] = s[S_D_STEP] + 1.0
            age = np.float64(o[ix[G_AGE]]) if has_age else 0.0
            fresh, t_s = fresh_sample(t_now, detected, age, has_age, rel_yaw, px, py, s[S_D_HAS_LAST] > 0.5,
                                      s[S_D_LAST_T], s[S_D_LAST_YAW], s[S_D_LAST_X], s[S_D_LAST_Y], p[U_DT])
            slot = int(s[S_D_I])
            turn_seen, d_i, lam, d_flips, ns[S_D_LAST] = lambda_update(
                t_s, rel_yaw, fresh, s[AUV_BUF : AUV_BUF + n1], s[AUV_BUF + n1 : AUV_BUF + 2 * n1],
                s[AUV_BUF + 2 * n1 :], slot, lam, int(s[S_D_FLIPS]), s[S_D_LAST], p[U_THRESHOLD],
                p[U_RATE_WINDOW], p[U_T_1], int(p[U_MIN_SAMPLES]))
            if fresh:
                ns[AUV_BUF + slot], ns[AUV_BUF + n1 + slot], ns[AUV_BUF + 2 * n1 + slot] = t_s, rel_yaw, 1.0
                ns[S_D_HAS_LAST], ns[S_D_LAST_T], ns[S_D_LAST_YAW] = 1.0, t_s, rel_yaw
                ns[S_D_LAST_X], ns[S_D_LAST_Y] = px, py
            ns[S_D_I], ns[S_LAM], ns[S_D_FLIPS] = d_i, lam, d_flips
            if turn_seen:
                level2_left = int(p[U_HOLD_STEPS])
        (v_surge, v_sway, v_yaw, ns[SU_V_SURGE], ns[SU_V_SWAY], v_has, ns[SU_V_PX], ns[SU_V_PY]) = visual_command(
            px, py, detected, rel_yaw, s[SU_V_SURGE], s[SU_V_SWAY], s[SU_V_HAS] > 0.5, s[SU_V_PX], s[SU_V_PY],
            1.0, p[U_SAFE_X], p[U_SAFE_Y], p[U_XI_SURGE], p[U_XI_SWAY], p[U_DAMPING], p[U_YAW_GAIN],
            p[U_YAW_MAX], p[U_DT], p[U_RHO])  # up camera: +x_n = the AUV's left = +sway
        ns[SU_V_HAS] = 1.0 if v_has else 0.0
        d_o, bearing = np.float64(o[ix[G_SONAR]]), np.float64(o[ix[G_BEARING]])
        m_state, m_left = avoid_update(d_o, p[U_D_SAFE], int(s[S_M_LEFT]), int(s[S_M_STATE]), int(p[U_N_HOLD]),
                                       p[U_D_HOLD])
        ns[S_M_STATE], ns[S_M_LEFT] = m_state, m_left
        if use_sectors:
            for k in range(SONAR_SECTORS):
                sec[k] = np.float64(o[i_sec + k])
        # D22: a new avoidance goes round the fan's roomier side unless a Level 2 turn is being read (the
        # walker's side); nothing is under way, so no held sway is reversed and eq. (4) takes it at once.
        picked = room_side(sec, p[U_HFOV], p[U_LAM_ROOM]) if use_level2 and use_sectors and level2_left == 0 \
            and p[U_LAM_ROOM] > 0.0 and int(s[S_M_STATE]) == AVOID_OFF and m_state == AVOID_ACTIVE else 0.0
        lam = picked if picked != 0.0 else lam
        ns[S_LAM] = lam
        # A flip reaches the repulsion only once it cannot reverse a held sway into the obstacle.
        lam_o = lam if picked != 0.0 else repulsion_lambda(lam, s[S_LAM_O], m_state, bearing, p[U_DEFER_BEARING])
        ns[S_LAM_O] = lam_o
        if m_state == AVOID_ACTIVE:  # eq. (4) (docs/paper.md R1-R2)
            o_surge, o_sway = obstacle_repulsion(d_o, p[U_D_SAFE], p[U_ALPHA], p[U_O_X], p[U_O_Y], lam_o)
        elif m_state == AVOID_HOLD:  # the obstacle is abeam, out of the sonar's view
            o_surge, o_sway = held_repulsion(p[U_O_Y], lam_o)
        else:
            o_surge, o_sway = 0.0, 0.0
        if m_state == AVOID_ACTIVE and o_sway * bearing > 0.0 and abs(bearing) >= p[U_REVERSE_BEARING] \
                and d_o <= p[U_REVERSE_RANGE]:
            o_sway = -o_sway  # eq. (4) would sway toward the side its return lies on: away from it (D6)
        elif o_sway * bearing > 0.0 and abs(bearing) >= p[U_SIDE_GUARD] and d_o <= p[U_D_HOLD]:
            o_sway = 0.0  # the return is alongside on the side it would sway to: not into it
        feed_l_r, feed_l_b, feed_r_r, feed_r_b = d_o, bearing, d_o, bearing
        sec_memory = use_sectors and p[U_SEC_MEMORY] > 0.5
        if use_sectors:  # Round 3: the fan's sectors see a return behind the nearest one
            block_l, block_r, f_l_r, f_l_b, f_r_r, f_r_b = sector_sides(sec, p[U_HFOV], p[U_SEC_BEARING],
                                                                        p[U_MEM_BEARING])
            if p[U_SEC_RANGE] > 0.0:
                left_blocked, right_blocked = block_l <= p[U_SEC_RANGE], block_r <= p[U_SEC_RANGE]
                if (o_sway > 0.0 and left_blocked) or (o_sway < 0.0 and right_blocked):
                    o_sway = 0.0
                if left_blocked and right_blocked and m_state == AVOID_ACTIVE:
                    o_surge -= p[U_SEC_BACK]  # squeezed from both sides: back off rather than sway
            # D7 stores the nearest return when it lies at a side's fan edge; a side it does not feed is
            # fed by its own edge sectors, so an obstacle there behind a nearer return is stored too.
            if sec_memory:
                edge = d_o <= p[U_MEM_RANGE] and abs(bearing) >= p[U_MEM_BEARING]
                if not (edge and bearing > 0.0):
                    feed_l_r, feed_l_b = f_l_r, f_l_b
                if not (edge and bearing < 0.0):
                    feed_r_r, feed_r_b = f_r_r, f_r_b
        # Return memory (D7): a return that left the fan is still beside the hull; no sway into it.
        rate = np.float64(o[ix[G_RATES] + 2]) if has_rates else 0.0
        u_dr, v_dr = s[S_LAST_SURGE] * p[U_U_SCALE], s[S_LAST_SWAY] * p[U_V_SCALE]
        a_u, a_v = -rate * s[S_CUR + C_CY], rate * s[S_CUR + C_CX]  # D16's current turning in the body frame
        if p[U_DR_MODEL] > 0.5:  # D8: the velocity its own model predicts under those commands
            (ns[S_DR_U], ns[S_DR_FU], u_dr) = model_velocity(s[S_DR_U], s[S_DR_FU], u_dr, p[U_DR_M_U], p[U_DR_DL_U],
                                                             p[U_DR_DQ_U], p[U_DR_LAG], p[U_DT], a_u)
            (ns[S_DR_V], ns[S_DR_FV], v_dr) = model_velocity(s[S_DR_V], s[S_DR_FV], v_dr, p[U_DR_M_V], p[U_DR_DL_V],
                                                             p[U_DR_DQ_V], p[U_DR_LAG], p[U_DT], a_v)
        sh_x, sh_y = 0.0, 0.0  # D16 off: no estimate, so D23 has nothing to re-carry
        if p[U_CUR_PRIOR] > 0.0:  # D16: the current its sonar's static returns show, added to its water velocity
            slope = p[U_CUR_SLOPE] > 0.5  # D26: each window's least-squares rate
            current_readings(s[S_CUR:], ns[S_CUR:], d_o, bearing, u_dr, v_dr, rate, p[U_DT], p[U_HFOV], slope)
            if p[U_CUR_WALLS] > 0.5 and use_sectors:  # D21: a wall beside it shows the current across the heading
                wall_update(s[S_WALL:], ns[S_WALL:], ns[S_CUR:], sec, int(p[U_BEAMS]), p[U_HFOV], u_dr, v_dr, rate, p[U_DT], slope)
            c_x, c_y = current_fit(ns[S_CUR:], p[U_CUR_PRIOR], p[U_CUR_FLOOR], p[U_CUR_Z])
            u_dr, v_dr = u_dr + c_x, v_dr + c_y
            sh_x, sh_y = current_shift(s[S_CUR:], ns[S_CUR:], rate, p[U_DT], p[U_RECARRY] > 0.5)  # D23: re-carried
            if p[U_LAUNCH_LATCH] > 0.5 and (c_x != 0.0 or c_y != 0.0):  # Rounds 9-13: D15 off in a current
                ns[S_LAUNCH_OFF] = 1.0
        blk_l, blk_r = False, False  # a remembered point beside the hull blocks that side
        for slot, side in ((S_L_X, 1.0), (S_R_X, -1.0)):  # one memory per side: x, y, steps left
            f_r, f_b = (feed_l_r, feed_l_b) if side > 0.0 else (feed_r_r, feed_r_b)
            m_x, m_y, m_n = return_memory(f_r, f_b, side, s[slot], s[slot + 1], int(s[slot + 2]), u_dr, v_dr,
                                          rate, p[U_DT], p[U_MEM_RANGE], p[U_MEM_BEARING], int(p[U_MEM_STEPS]),
                                          p[U_MEM_BACK], sh_x, sh_y)
            ns[slot], ns[slot + 1], ns[slot + 2] = m_x, m_y, m_n
            beside = memory_side(m_x, m_y, m_n, d_o, p[U_MEM_FRONT], p[U_MEM_BACK], p[U_MEM_SIDE], p[U_FAN_HALF])
            if v_sway * beside > 0.0 and not (blk_l if beside > 0.0 else blk_r):  # once per side
                o_surge += p[U_MEM_SURGE] if m_x < 0.0 else -p[U_MEM_SURGE]  # get clear of it lengthwise
            blk_l, blk_r = blk_l or beside > 0.0, blk_r or beside < 0.0
        k_pts = int(p[U_PM_POINTS])
        if k_pts > 0:  # D9 (Round 5): several remembered points per side, fed what D7 is fed
            for side_i in range(2):
                side = 1.0 if side_i == 0 else -1.0
                base = S_PM + 3 * MAX_MEMORY_POINTS * side_i
                f_r, f_b = (feed_l_r, feed_l_b) if side > 0.0 else (feed_r_r, feed_r_b)
                end = base + 3 * MAX_MEMORY_POINTS
                beside, _ = point_memory(s[base:end], ns[base:end], f_r, f_b, side, u_dr, v_dr, rate, p[U_DT],
                                         p[U_MEM_RANGE], p[U_MEM_BEARING], int(p[U_MEM_STEPS]), p[U_MEM_BACK], d_o,
                                         p[U_MEM_FRONT], p[U_MEM_SIDE], p[U_FAN_HALF], k_pts, p[U_MEM_SPACING],
                                         p[U_MEM_BLEND], sh_x, sh_y)
                if use_sectors and p[U_MAP] > 0.5:  # D12: every sector's return on this side is stored too
                    for k in range(SONAR_SECTORS):
                        b_k = sector_centre(k, SONAR_SECTORS, p[U_HFOV])
                        if b_k * side > 0.0 and sec[k] <= p[U_MEM_RANGE]:
                            point_feed(ns[base:end], sec[k], b_k, int(p[U_MEM_STEPS]), k_pts, p[U_MEM_SPACING], p[U_MEM_BLEND])
                blk_l, blk_r = blk_l or beside > 0.0, blk_r or beside < 0.0
        o_sway, v_sway = no_sway_toward(o_sway, v_sway, blk_l, blk_r, p[U_MEM_VU])
        launch_on = p[U_LAUNCH] > 0.0 and ns[S_LAUNCH_OFF] == 0.0
        if launch_on and d_o > p[U_LAUNCH_CLOSE] and behind_launch(s[S_LAUNCH:S_LAUNCH + 3]):
            o_surge = max(o_surge, 0.0)  # D15: behind the launch line eq. (4) backs off a close return only
        surge, sway = o_surge + v_surge, o_sway + v_sway
        if p[U_PUSH_C] > 0.0:  # D11: away from the remembered points the hull is closing on
            fx, fy = 0.0, 0.0
            if k_pts == 0:  # D7's one point per side
                for at in (S_L_X, S_R_X):
                    gx, gy = point_push(ns[at], ns[at + 1], int(ns[at + 2]), d_o, p[U_FAN_HALF], p[U_PUSH_C],
                                        p[U_PUSH_GAIN])
                    fx, fy = fx + gx, fy + gy
            else:  # D9's points hold every return D7's do: D7's copy is not pushed twice
                fx, fy = memory_push(ns[S_PM:S_PM + 6 * MAX_MEMORY_POINTS], d_o, p[U_FAN_HALF], p[U_PUSH_C],
                                     p[U_PUSH_GAIN], p[U_PUSH_POOL] > 0.5)
            surge, sway = surge + clip(fx, p[U_O_X]), sway + clip(fy, p[U_O_Y])
        if p[U_BARRIER] > 0.0 and k_pts > 0:  # D14: close on an unseen remembered point slowly, by its own model
            c_l, c_r = side_clearances(ns[S_PM:S_PM + 6 * MAX_MEMORY_POINTS], d_o, p[U_FAN_HALF], p[U_MARGIN])
            sway = sway_barrier(sway, v_dr, c_l, c_r, p[U_BARRIER], p[U_V_SCALE])
        if p[U_ROOM] > 0.0:  # D13: its sonar looks ahead, so it backs only into water it has come through
            ns[S_ROOM] = reverse_room(s[S_ROOM], u_dr, rate, p[U_DT], p[U_ROOM])
            surge = max(surge, 0.0) if ns[S_ROOM] <= 0.0 and d_o > p[U_ROOM_CLOSE] else surge
        if launch_on:  # D15: behind and beside its launch point is water its sonar never saw
            surge, sway = launch_guard(s[S_LAUNCH:], ns[S_LAUNCH:], surge, sway, u_dr, v_dr, rate, p[U_DT],
                                       p[U_LAUNCH], p[U_LAUNCH_RATE], p[U_U_SCALE], p[U_V_SCALE], bounds, sh_x, sh_y)
        avoiding = m_state == AVOID_ACTIVE or m_state == AVOID_HOLD
        heave, roll, pitch = depth_attitude_hold(np.float64(o[ix[G_DEPTH]]), np.float64(o[ix[G_ROLL]]), np.float64(o[ix[G_PITCH]]),
                                                 p[U_DEPTH_REF], p[U_DEPTH_KP], p[U_ATT_KP])
        surge, sway = current_offset(surge, sway, ns[S_CUR + C_CX], ns[S_CUR + C_CY], p[U_CUR_COMP], p[U_U_SCALE], p[U_V_SCALE])
        actions[r, 0], actions[r, 1] = clip(surge, 1.0), clip(sway, 1.0)
        ns[S_LAST_SURGE], ns[S_LAST_SWAY] = np.float64(actions[r, 0]), np.float64(actions[r, 1])
        actions[r, 2], actions[r, 3], actions[r, 4] = heave, roll, pitch
        actions[r, 5] = clip(v_yaw, 1.0)
        level = 0.0
        if level2_left > 0:
            level2_left -= 1
            level = 2.0
        elif avoiding:
            level = 1.0
        ns[S_L2_LEFT] = level2_left
        rec[r, 0], rec[r, 1], rec[r, 2], rec[r, 3] = level, lam, zone, 1.0 if avoiding else 0.0
        rec[r, 4], rec[r, 5], rec[r, 6], rec[r, 7] = d_o, ns[S_D_LAST], 1.0 if m_state == AVOID_HOLD else 0.0, lam_o
    return actions, new, rec
