"""The compiled tank step: both vehicles' physics, every onboard sensor, collisions, observations.

One tank is one float64 state array of shape ``[2, STATE_DIM]`` (row 0 the ASV, row 1 the AUV) holding
Fossen's ``eta`` (NED), ``nu`` (FRD), the thrusters' actual thrust and the autopilot integrators.
:func:`step` (or :func:`step_into`, which writes into preallocated rows) advances it by one control
step and reads the sensors; :func:`sense` reads them alone. They are per-tank kernels with no Python
objects, so the single env and the batched env share them.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.config import (
    S_CX,
    S_CY,
    S_FX,
    S_FY,
    S_HEIGHT,
    S_LIDAR_BEAMS,
    S_LIDAR_RMAX,
    S_NOISE,
    S_SAFE_X,
    S_SAFE_Y,
    S_SONAR_BEAMS,
    S_SONAR_FAN,
    S_SONAR_HFOV,
    S_SONAR_RMAX,
    S_SONAR_RMIN,
    S_SONAR_VFOV,
    S_TAG_RANGE,
    S_WIDTH,
)
from dogwalk_env.geometry import (
    _rect_rect_distance,
    footprint_clearance_cs,
    pose_cos_sin,
    wall_clearance_cs,
    wrap_angle,
)
from dogwalk_env.hulls import ASV_DRAFT, ASV_HULL, AUV_HULL
from dogwalk_env.physics.actuation import ROW_SIZE, substeps_row
from dogwalk_env.physics.vehicles import MAX_THRUSTERS
from dogwalk_env.sensors import (
    ASV_CAMERA_AXES,
    AUV_CAMERA_AXES,
    lidar_nearest_wall,
    sonar_nearest_fast,
    tag_measurement_cs,
)

ASV, AUV = 0, 1
# State row layout.
ETA, NU, THRUST, INTEGRAL = 0, 6, 12, 12 + MAX_THRUSTERS
STATE_DIM: Final[int] = INTEGRAL + 6
assert STATE_DIM == ROW_SIZE  # a state row is physics.actuation's vehicle row

# Mounts in the FLU body frame (m). Estimates from the vehicles' geometry: the ASV camera and tag sit
# under the hull (draft 0.1 m), the AUV camera and tag on top of the frame (height 0.254 m); the sonar is
# at the front bottom of the BlueROV2, as in the paper (Section IV-B.2).
ASV_CAMERA_OFFSET: Final[np.ndarray] = np.array([0.0, 0.0, -0.08])
ASV_TAG_OFFSET: Final[np.ndarray] = np.array([0.0, 0.0, -0.10])
AUV_CAMERA_OFFSET: Final[np.ndarray] = np.array([0.0, 0.0, 0.12])
AUV_TAG_OFFSET: Final[np.ndarray] = np.array([0.0, 0.0, 0.127])
SONAR_OFFSET: Final[np.ndarray] = np.array([0.2, 0.0, -0.1])

_SIGN = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # FLU/z-up <-> FRD/NED (physics.fossen.FLU_FROM_FRD)

# Noise vector (standard normals, then two uniforms for tag dropout).
(N_ASV_PX, N_ASV_PY, N_AUV_PX, N_AUV_PY, N_ASV_TAGYAW, N_AUV_TAGYAW, N_SONAR_R, N_SONAR_B, N_LIDAR, N_POSE_X,
 N_POSE_Y, N_POSE_YAW, N_VEL_U, N_VEL_V, N_VEL_R, N_DEPTH, N_ROLL, N_PITCH, N_RATE_P, N_RATE_Q, N_RATE_R) = range(21)
N_NORMALS: Final[int] = 21
N_DROP_ASV, N_DROP_AUV = 21, 22
NOISE_DIM: Final[int] = 23
# Offsets of the noise standard deviations in the packed sensor array (config.NOISE_NAMES order).
_SD_PIXEL, _SD_TAGYAW, _SD_SONAR_R, _SD_SONAR_B, _SD_LIDAR, _SD_POSE_XY, _SD_POSE_YAW = range(S_NOISE, S_NOISE + 7)
_SD_VEL, _SD_DEPTH, _SD_ATT, _SD_RATE, _P_DROPOUT = range(S_NOISE + 7, S_NOISE + 12)

#: Saturation of the velocity-like readings (m/s and rad/s), far above what the thrusters can reach.
VELOCITY_LIMIT: Final[float] = 5.0
RATE_LIMIT: Final[float] = 10.0


@nb.njit(cache=True)
def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


# Observation layouts (fields and their order are documented in env.py).
ASV_OBS_DIM: Final[int] = 15
AUV_OBS_DIM: Final[int] = 12

# Aux (ground truth for infos, rewards and episode ends).
(X_ASV_POSE, X_ASV_VEL, X_AUV_POSE, X_AUV_VEL) = (0, 6, 12, 18)
(X_ASV_SEES, X_AUV_SEES, X_ASV_PIX, X_AUV_PIX, X_ASV_SAFE, X_AUV_SAFE) = (24, 25, 26, 28, 30, 31)
(X_AUV_CLEAR, X_ASV_CLEAR, X_AUV_WALL, X_ASV_WALL, X_ASV_COLL, X_AUV_COLL) = (32, 33, 34, 35, 36, 37)
(X_SONAR_R, X_SONAR_B, X_DW, X_AUV_FLOOR) = (38, 39, 40, 41)
AUX_DIM: Final[int] = 42

#: Collision codes in aux[X_*_COLL].
COLLISION_NAMES: Final[tuple[str, ...]] = ("none", "wall", "floor", "surface", "obstacle", "robot")


#: Scratch floats of :func:`physics_step_into`: thruster commands and one vehicle's command in FRD.
PHYSICS_WORK: Final[int] = MAX_THRUSTERS + 6


@nb.njit(cache=True)
def physics_step_into(
    state: np.ndarray,
    actions: np.ndarray,
    mode: int,
    p_asv: np.ndarray,
    p_auv: np.ndarray,
    n_substeps: int,
    dt: float,
    current_world: np.ndarray,
    out: np.ndarray,
    work: np.ndarray,
) -> None:
    """Advance both vehicles by one control step into the [2, STATE_DIM] array ``out``.

    ``state`` is not modified; ``actions`` are [2, 6] normalised FLU commands in Fossen DoF order (the
    ASV uses entries 0, 1 and 5); ``current_world`` is the ocean current (m/s, tank frame); ``work`` holds
    PHYSICS_WORK scratch floats."""
    # The current and the commands in Fossen's frames (elementwise sign flips, exact). The state rows use
    # actuation's row layout, so each vehicle steps in place on its copied row (no per-part views).
    cx, cy, cz = current_world[0] * _SIGN[0], current_world[1] * _SIGN[1], current_world[2] * _SIGN[2]
    command = work[MAX_THRUSTERS : MAX_THRUSTERS + 6]
    f_cmd = work[0:MAX_THRUSTERS]
    for k in range(2):
        for j in range(STATE_DIM):
            out[k, j] = state[k, j]
        for j in range(6):
            command[j] = actions[k, j] * _SIGN[j]
        substeps_row(p_asv if k == ASV else p_auv, out[k], command, mode, n_substeps, dt, cx, cy, cz, f_cmd)


@nb.njit(cache=True)
def world_pose(state: np.ndarray, k: int) -> np.ndarray:
    """Pose [x, y, z, roll, pitch, yaw] of robot k in the tank frame (z up, yaw CCW)."""
    pose = np.empty(6)
    world_pose_into(state, k, pose)
    return pose


@nb.njit(cache=True)
def world_pose_into(state: np.ndarray, k: int, pose: np.ndarray) -> None:
    """:func:`world_pose` into ``pose`` [6]."""
    for j in range(6):
        pose[j] = state[k, ETA + j] * _SIGN[j]
    pose[3] = wrap_angle(pose[3])
    pose[4] = wrap_angle(pose[4])
    pose[5] = wrap_angle(pose[5])


@nb.njit(cache=True)
def _robot_collision(
    pose: np.ndarray, cos_yaw: float, sin_yaw: float, hull_l: float, hull_w: float, z_lo: float, z_hi: float,
    obstacles: np.ndarray, length: float, width: float, depth: float, is_auv: bool,
) -> tuple[float, float, int]:
    """(obstacle clearance, wall clearance, collision code) of one robot; roll and pitch are ignored."""
    clear = footprint_clearance_cs(pose[0], pose[1], cos_yaw, sin_yaw, 0.5 * hull_l, 0.5 * hull_w, z_lo, z_hi,
                                   obstacles)
    wall = wall_clearance_cs(pose[0], pose[1], cos_yaw, sin_yaw, 0.5 * hull_l, 0.5 * hull_w, length, width)
    code = 0
    if wall <= 0.0:
        code = 1
    elif is_auv and z_lo <= -depth:
        code = 2
    elif is_auv and z_hi >= 0.0:
        code = 3
    elif clear <= 0.0:
        code = 4
    return clear, wall, code


#: Scratch floats that :func:`sense_into` needs per sonar beam (beam directions).
SENSE_WORK_PER_BEAM: Final[int] = 2


@nb.njit(cache=True)
def sense(
    state: np.ndarray,
    sp: np.ndarray,
    obstacles: np.ndarray,
    tank: np.ndarray,
    waypoint: np.ndarray,
    target: np.ndarray,
    noise: np.ndarray,
    noisy: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read every onboard sensor of both robots.

    Args:
        state: [2, STATE_DIM] tank state.
        sp: Packed sensor parameters (config.pack_sensors).
        obstacles: [n, 8] packed obstacles.
        tank: [length, width, depth] (m).
        waypoint, target: The ASV planner's current waypoint and the final target, tank frame (m).
        noise: [NOISE_DIM] standard normals and two uniforms, drawn by the env's generator.
        noisy: Apply the noise (False: ideal sensors, ``noise`` is ignored).

    Returns:
        (ASV observation float32 [ASV_OBS_DIM], AUV observation float32 [AUV_OBS_DIM], aux float64 [AUX_DIM]).
    """
    obs_asv = np.empty(ASV_OBS_DIM, dtype=np.float32)
    obs_auv = np.empty(AUV_OBS_DIM, dtype=np.float32)
    aux = np.empty(AUX_DIM)
    sense_into(state, sp, obstacles, tank, waypoint, target, noise, noisy, obs_asv, obs_auv, aux,
               np.empty(SENSE_WORK_PER_BEAM * int(sp[S_SONAR_BEAMS])))
    return obs_asv, obs_auv, aux


@nb.njit(cache=True)
def sense_into(
    state: np.ndarray,
    sp: np.ndarray,
    obstacles: np.ndarray,
    tank: np.ndarray,
    waypoint: np.ndarray,
    target: np.ndarray,
    noise: np.ndarray,
    noisy: bool,
    obs_asv: np.ndarray,
    obs_auv: np.ndarray,
    aux: np.ndarray,
    work: np.ndarray,
) -> None:
    """:func:`sense` into ``obs_asv``, ``obs_auv`` and ``aux`` (every entry written); ``work`` is scratch
    of SENSE_WORK_PER_BEAM floats per sonar beam. Allocates nothing."""
    length, width, depth = tank[0], tank[1], tank[2]
    for j in range(AUX_DIM):
        aux[j] = 0.0
    for j in range(ASV_OBS_DIM):
        obs_asv[j] = 0.0
    for j in range(AUV_OBS_DIM):
        obs_auv[j] = 0.0
    # Poses and velocities live in aux (views, no copies).
    asv = aux[X_ASV_POSE : X_ASV_POSE + 6]
    auv = aux[X_AUV_POSE : X_AUV_POSE + 6]
    asv_vel = aux[X_ASV_VEL : X_ASV_VEL + 6]
    auv_vel = aux[X_AUV_VEL : X_AUV_VEL + 6]
    world_pose_into(state, ASV, asv)
    world_pose_into(state, AUV, auv)
    for j in range(6):
        asv_vel[j] = state[ASV, NU + j] * _SIGN[j]
        auv_vel[j] = state[AUV, NU + j] * _SIGN[j]
    fx, fy, cx, cy = sp[S_FX], sp[S_FY], sp[S_CX], sp[S_CY]
    w_px, h_px, tag_range = sp[S_WIDTH], sp[S_HEIGHT], sp[S_TAG_RANGE]
    n = 1.0 if noisy else 0.0
    # cos/sin of both robots' roll, pitch and yaw, shared by the cameras and the collision tests.
    acr, asr, acp, asp, acy, asy = pose_cos_sin(asv)
    ucr, usr, ucp, usp, ucy, usy = pose_cos_sin(auv)

    # Cameras (paper eq. IBVS): each robot sees the other's tag.
    for k in range(2):
        if k == ASV:
            u, v, seen, rel_yaw = tag_measurement_cs(
                asv, acr, asr, acp, asp, acy, asy, ASV_CAMERA_OFFSET, ASV_CAMERA_AXES, auv, ucr, usr, ucp, usp, ucy, usy,
                AUV_TAG_OFFSET, fx, fy, cx, cy, w_px, h_px, tag_range, obstacles)
        else:
            u, v, seen, rel_yaw = tag_measurement_cs(
                auv, ucr, usr, ucp, usp, ucy, usy, AUV_CAMERA_OFFSET, AUV_CAMERA_AXES, asv, acr, asr, acp, asp, acy, asy,
                ASV_TAG_OFFSET, fx, fy, cx, cy, w_px, h_px, tag_range, obstacles)
        xn = (u - cx) / cx
        yn = (v - cy) / cy
        in_safe = seen and abs(xn) <= sp[S_SAFE_X] and abs(yn) <= sp[S_SAFE_Y]
        aux[X_ASV_SEES + k] = 1.0 if seen else 0.0
        aux[X_ASV_PIX + 2 * k] = xn
        aux[X_ASV_PIX + 2 * k + 1] = yn
        aux[X_ASV_SAFE + k] = 1.0 if in_safe else 0.0
        detected = seen and not (noisy and noise[N_DROP_ASV + k] < sp[_P_DROPOUT])
        obs = obs_asv if k == ASV else obs_auv
        if detected:
            i_px = N_ASV_PX + 2 * k
            obs[0] = min(max(xn + n * noise[i_px] * sp[_SD_PIXEL] / cx, -1.0), 1.0)
            obs[1] = min(max(yn + n * noise[i_px + 1] * sp[_SD_PIXEL] / cy, -1.0), 1.0)
            obs[2] = 1.0
            obs[3] = wrap_angle(rel_yaw + n * noise[N_ASV_TAGYAW + k] * sp[_SD_TAGYAW])

    # AUV forward imaging sonar -> nearest return (d_O, bearing).
    s_range, s_bearing = sonar_nearest_fast(
        auv, SONAR_OFFSET, int(sp[S_SONAR_BEAMS]), sp[S_SONAR_HFOV], sp[S_SONAR_VFOV], sp[S_SONAR_RMIN],
        sp[S_SONAR_RMAX], obstacles, length, width, work, sp[S_SONAR_FAN : S_SONAR_FAN + 2 * int(sp[S_SONAR_BEAMS])])
    aux[X_SONAR_R] = s_range
    aux[X_SONAR_B] = s_bearing
    half_fov = 0.5 * sp[S_SONAR_HFOV]
    obs_auv[4] = min(max(s_range + n * noise[N_SONAR_R] * sp[_SD_SONAR_R], sp[S_SONAR_RMIN]), sp[S_SONAR_RMAX])
    obs_auv[5] = min(max(s_bearing + n * noise[N_SONAR_B] * sp[_SD_SONAR_B], -half_fov), half_fov)
    # AUV proprioception: pressure depth (m, positive down), IMU roll, pitch and body rates (FLU).
    obs_auv[6] = _clip(-auv[2] + n * noise[N_DEPTH] * sp[_SD_DEPTH], 0.0, depth)
    obs_auv[7] = wrap_angle(auv[3] + n * noise[N_ROLL] * sp[_SD_ATT])
    obs_auv[8] = wrap_angle(auv[4] + n * noise[N_PITCH] * sp[_SD_ATT])
    for i in range(3):
        obs_auv[9 + i] = _clip(auv_vel[3 + i] + n * noise[N_RATE_P + i] * sp[_SD_RATE], -RATE_LIMIT, RATE_LIMIT)

    # ASV 2D LiDAR: signed nearest-wall distance d_W and the localisation pose estimate.
    lidar_rmax = sp[S_LIDAR_RMAX]
    d_w = lidar_nearest_wall(asv[0], asv[1], asv[5], int(sp[S_LIDAR_BEAMS]), lidar_rmax, length, width)
    aux[X_DW] = d_w
    d_w_meas = abs(d_w) + n * noise[N_LIDAR] * sp[_SD_LIDAR]
    obs_asv[4] = math.copysign(min(max(d_w_meas, 0.0), lidar_rmax), d_w)
    # Localisation against the tank map never places the ASV outside the map.
    px = _clip(asv[0] + n * noise[N_POSE_X] * sp[_SD_POSE_XY], 0.0, length)
    py = _clip(asv[1] + n * noise[N_POSE_Y] * sp[_SD_POSE_XY], 0.0, width)
    pyaw = wrap_angle(asv[5] + n * noise[N_POSE_YAW] * sp[_SD_POSE_YAW])
    obs_asv[5] = px
    obs_asv[6] = py
    obs_asv[7] = pyaw
    obs_asv[8] = _clip(asv_vel[0] + n * noise[N_VEL_U] * sp[_SD_VEL], -VELOCITY_LIMIT, VELOCITY_LIMIT)
    obs_asv[9] = _clip(asv_vel[1] + n * noise[N_VEL_V] * sp[_SD_VEL], -VELOCITY_LIMIT, VELOCITY_LIMIT)
    obs_asv[10] = _clip(asv_vel[5] + n * noise[N_VEL_R] * sp[_SD_VEL], -RATE_LIMIT, RATE_LIMIT)
    # Planner waypoint and target in the ASV body frame, from the pose estimate.
    c, s = math.cos(pyaw), math.sin(pyaw)
    for i, goal in ((0, waypoint), (1, target)):
        dx = goal[0] - px
        dy = goal[1] - py
        obs_asv[11 + 2 * i] = c * dx + s * dy
        obs_asv[12 + 2 * i] = -s * dx + c * dy

    # Collisions (hull boxes, roll and pitch ignored).
    auv_lo = auv[2] - 0.5 * AUV_HULL[2]
    auv_hi = auv[2] + 0.5 * AUV_HULL[2]
    clear, wall, code = _robot_collision(auv, ucy, usy, AUV_HULL[0], AUV_HULL[1], auv_lo, auv_hi, obstacles, length,
                                         width, depth, True)
    aux[X_AUV_CLEAR], aux[X_AUV_WALL], aux[X_AUV_COLL] = clear, wall, code
    aux[X_AUV_FLOOR] = auv_lo + depth
    clear, wall, code = _robot_collision(asv, acy, asy, ASV_HULL[0], ASV_HULL[1], -ASV_DRAFT, ASV_HULL[2] - ASV_DRAFT,
                                         obstacles, length, width, depth, False)
    aux[X_ASV_CLEAR], aux[X_ASV_WALL], aux[X_ASV_COLL] = clear, wall, code
    if auv_hi > -ASV_DRAFT:
        gap = _rect_rect_distance(
            asv[0], asv[1], acy, asy, 0.5 * ASV_HULL[0], 0.5 * ASV_HULL[1],
            auv[0], auv[1], ucy, usy, 0.5 * AUV_HULL[0], 0.5 * AUV_HULL[1])
        if gap <= 0.0:
            aux[X_ASV_COLL] = 5
            aux[X_AUV_COLL] = 5


#: Status codes of :func:`step`.
STATUS_OK, STATUS_NONFINITE, STATUS_PITCH = 0, 1, 2


@nb.njit(cache=True)
def check_state(state: np.ndarray, pitch_limit: float) -> tuple[int, int]:
    """(status, robot) of a state: non-finite values, or a pitch beyond the Euler-angle limit."""
    for k in range(state.shape[0]):
        for i in range(state.shape[1]):
            if not np.isfinite(state[k, i]):
                return STATUS_NONFINITE, k
        if abs(state[k, ETA + 4]) > pitch_limit:
            return STATUS_PITCH, k
    return STATUS_OK, -1


@nb.njit(cache=True)
def step(
    state: np.ndarray,
    actions: np.ndarray,
    mode: int,
    p_asv: np.ndarray,
    p_auv: np.ndarray,
    n_substeps: int,
    dt: float,
    current_world: np.ndarray,
    pitch_limit: float,
    sp: np.ndarray,
    obstacles: np.ndarray,
    tank: np.ndarray,
    waypoint: np.ndarray,
    target: np.ndarray,
    noise: np.ndarray,
    noisy: bool,
) -> tuple[np.ndarray, int, int, np.ndarray, np.ndarray, np.ndarray]:
    """One control step (:func:`physics_step_into`), the state check, then :func:`sense`, in one call.

    Returns (new state, status, robot the status refers to, ASV obs, AUV obs, aux). When the status is
    not STATUS_OK the observations are empty and the caller must keep the old state.
    """
    new_state = np.empty_like(state)
    obs_asv = np.empty(ASV_OBS_DIM, dtype=np.float32)
    obs_auv = np.empty(AUV_OBS_DIM, dtype=np.float32)
    aux = np.empty(AUX_DIM)
    status, robot = step_into(state, actions, mode, p_asv, p_auv, n_substeps, dt, current_world, pitch_limit, sp,
                              obstacles, tank, waypoint, target, noise, noisy, new_state, obs_asv, obs_auv, aux,
                              np.empty(step_work_size(sp)))
    if status != STATUS_OK:
        empty = np.zeros(0, dtype=np.float32)
        return new_state, status, robot, empty, empty, np.zeros(0)
    return new_state, status, robot, obs_asv, obs_auv, aux


@nb.njit(cache=True)
def step_work_size(sp: np.ndarray) -> int:
    """Scratch floats :func:`step_into` needs: the thrusters' commands and the sonar beam directions."""
    return PHYSICS_WORK + SENSE_WORK_PER_BEAM * int(sp[S_SONAR_BEAMS])


@nb.njit(cache=True)
def step_into(
    state: np.ndarray,
    actions: np.ndarray,
    mode: int,
    p_asv: np.ndarray,
    p_auv: np.ndarray,
    n_substeps: int,
    dt: float,
    current_world: np.ndarray,
    pitch_limit: float,
    sp: np.ndarray,
    obstacles: np.ndarray,
    tank: np.ndarray,
    waypoint: np.ndarray,
    target: np.ndarray,
    noise: np.ndarray,
    noisy: bool,
    new_state: np.ndarray,
    obs_asv: np.ndarray,
    obs_auv: np.ndarray,
    aux: np.ndarray,
    work: np.ndarray,
) -> tuple[int, int]:
    """:func:`step` into ``new_state``, ``obs_asv``, ``obs_auv`` and ``aux``, with ``work`` scratch of
    :func:`step_work_size` floats; returns (status, robot). Allocates nothing for a diagonal mass
    matrix. When the status is not STATUS_OK the observations are not written."""
    physics_step_into(state, actions, mode, p_asv, p_auv, n_substeps, dt, current_world, new_state,
                      work[0:PHYSICS_WORK])
    status, robot = check_state(new_state, pitch_limit)
    if status == STATUS_OK:
        sense_into(new_state, sp, obstacles, tank, waypoint, target, noise, noisy, obs_asv, obs_auv, aux,
                   work[PHYSICS_WORK:])
    return status, robot


# --------------------------------------------------------------------------------------------------
# Episode logic (rewards, formation timers, waypoint planner, episode ends), shared by the single and
# the batched env so both score a step with the same code.
# --------------------------------------------------------------------------------------------------
#: Reward terms in the order they are summed (the order of ``infos[agent]["reward_terms"]``).
REWARD_TERMS: Final[tuple[str, ...]] = ("progress", "formation", "effort", "collision", "formation_break", "success")
R_PROGRESS, R_FORMATION, R_EFFORT, R_COLLISION, R_BREAK, R_SUCCESS = range(6)
#: Outcome codes of :func:`episode_step`: an index into env.OUTCOMES, or OUTCOME_RUNNING.
OUTCOME_RUNNING, OUTCOME_SUCCESS, OUTCOME_COLLISION, OUTCOME_FORMATION_BROKEN, OUTCOME_TIMEOUT = -1, 0, 1, 2, 3
# Packed episode parameters (pack_episode).
(E_DT, E_GRACE, E_SUCCESS_RADIUS, E_WAYPOINT_RADIUS, E_TERMINATE_BREAK, E_W_PROGRESS, E_W_FORMATION, E_W_TAG_LOST,
 E_W_EFFORT, E_W_COLLISION, E_W_BREAK, E_W_SUCCESS) = range(12)
EPISODE_SIZE: Final[int] = 12
#: Slack (s) on the time limit so that accumulated dt round-off never adds a step.
TIME_LIMIT_SLACK: Final[float] = 1e-9
#: Index of the ASV's waypoint field (forward, left) in its observation (env.OBSERVATION_LAYOUT).
OBS_ASV_WAYPOINT: Final[int] = 11


def pack_episode(config: object, terminate_on_formation_break: bool) -> np.ndarray:
    """Episode parameters of an :class:`dogwalk_env.config.EnvConfig` as one float64 array."""
    out = np.zeros(EPISODE_SIZE)
    out[E_DT] = config.dt  # type: ignore[attr-defined]
    out[E_GRACE] = config.formation_grace  # type: ignore[attr-defined]
    out[E_SUCCESS_RADIUS] = config.success_radius  # type: ignore[attr-defined]
    out[E_WAYPOINT_RADIUS] = config.waypoint_radius  # type: ignore[attr-defined]
    out[E_TERMINATE_BREAK] = 1.0 if terminate_on_formation_break else 0.0
    for i, name in enumerate(("progress", "formation", "tag_lost", "effort", "collision", "formation_break",
                              "success")):
        out[E_W_PROGRESS + i] = getattr(config, "reward_" + name)
    return out


def path_tables(path: np.ndarray) -> np.ndarray:
    """Remaining path length after each waypoint of a [n, 2] path (for the progress reward)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]]) if len(seg) else np.zeros(1)


@nb.njit(cache=True)
def distance_to_go(x: float, y: float, path: np.ndarray, rest: np.ndarray, waypoint: int) -> float:
    """Path length left for the ASV at (x, y) heading for ``waypoint``."""
    return math.hypot(path[waypoint, 0] - x, path[waypoint, 1] - y) + rest[waypoint]


@nb.njit(cache=True)
def advance_waypoint(obs_asv: np.ndarray, waypoint: int, n_path: int, radius: float) -> int:
    """The ASV's onboard planner: the next waypoint once the pose estimate is within ``radius`` of it.

    The observation already given keeps the old waypoint; the next one shows the new one.
    """
    if waypoint < n_path - 1:
        wx = float(obs_asv[OBS_ASV_WAYPOINT])
        wy = float(obs_asv[OBS_ASV_WAYPOINT + 1])
        if math.hypot(wx, wy) <= radius:
            return waypoint + 1
    return waypoint


@nb.njit(cache=True)
def _sum_squares(command: np.ndarray) -> float:
    """sum(command**2) of a [2, 6] array in NumPy's pairwise order (so it equals ``(c * c).sum()``)."""
    c = command
    r0, r1, r2, r3 = c[0, 0] * c[0, 0], c[0, 1] * c[0, 1], c[0, 2] * c[0, 2], c[0, 3] * c[0, 3]
    r4, r5, r6, r7 = c[0, 4] * c[0, 4], c[0, 5] * c[0, 5], c[1, 0] * c[1, 0], c[1, 1] * c[1, 1]
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for k in range(8, 12):
        v = command[k // 6, k % 6]
        res += v * v
    return res


@nb.njit(cache=True)
def episode_start(aux: np.ndarray, obs_asv: np.ndarray, path: np.ndarray, rest: np.ndarray,
                  ep: np.ndarray) -> tuple[int, float]:
    """(waypoint, distance to go) after a reset's first reading."""
    dist = distance_to_go(aux[X_ASV_POSE], aux[X_ASV_POSE + 1], path, rest, 0)
    return advance_waypoint(obs_asv, 0, path.shape[0], ep[E_WAYPOINT_RADIUS]), dist


@nb.njit(cache=True)
def episode_step(
    aux: np.ndarray,
    command: np.ndarray,
    obs_asv: np.ndarray,
    path: np.ndarray,
    rest: np.ndarray,
    ep: np.ndarray,
    time_limit: float,
    time: float,
    unseen_asv: float,
    unseen_auv: float,
    waypoint: int,
    dist_to_go: float,
) -> tuple[np.ndarray, float, int, float, float, float, int, float]:
    """Score one step and decide whether the episode ends (env docstring: Rewards, Episode end).

    Args:
        aux: :func:`sense`'s ground truth after the step; command: the [2, 6] clipped commands.
        obs_asv: the ASV observation after the step (its planner reads the waypoint from it).
        path, rest: [n, 2] waypoints and the path length left after each (:func:`path_tables`).
        ep: :func:`pack_episode`; time_limit: the scenario's (s).
        time, unseen_asv, unseen_auv, waypoint, dist_to_go: the episode state before the step.

    Returns:
        (reward terms [6] in REWARD_TERMS order, reward, outcome code, and the new time, unseen_asv,
        unseen_auv, waypoint, dist_to_go).
    """
    terms = np.empty(6)
    out = episode_step_into(aux, command, obs_asv, path, rest, ep, time_limit, time, unseen_asv, unseen_auv,
                            waypoint, dist_to_go, terms)
    return (terms,) + out


@nb.njit(cache=True)
def episode_step_into(
    aux: np.ndarray,
    command: np.ndarray,
    obs_asv: np.ndarray,
    path: np.ndarray,
    rest: np.ndarray,
    ep: np.ndarray,
    time_limit: float,
    time: float,
    unseen_asv: float,
    unseen_auv: float,
    waypoint: int,
    dist_to_go: float,
    terms: np.ndarray,
) -> tuple[float, int, float, float, float, int, float]:
    """:func:`episode_step` writing the reward terms into ``terms`` [6]; returns the rest of its tuple."""
    dt = ep[E_DT]
    time = (math.floor(time / dt + 0.5) + 1.0) * dt  # a whole number of steps: no drift from adding dt
    # Formation constraint (ERRATA 5): time each robot has been without the other's tag in view.
    seen_asv = aux[X_ASV_SEES] > 0.5
    seen_auv = aux[X_AUV_SEES] > 0.5
    unseen_asv = 0.0 if seen_asv else unseen_asv + dt
    unseen_auv = 0.0 if seen_auv else unseen_auv + dt
    collided = int(aux[X_ASV_COLL]) != 0 or int(aux[X_AUV_COLL]) != 0
    broken = ep[E_TERMINATE_BREAK] > 0.5 and max(unseen_asv, unseen_auv) > ep[E_GRACE]
    x, y = aux[X_ASV_POSE], aux[X_ASV_POSE + 1]
    n_path = path.shape[0]
    target_x, target_y = path[n_path - 1, 0], path[n_path - 1, 1]
    arrived = seen_asv and math.hypot(x - target_x, y - target_y) <= ep[E_SUCCESS_RADIUS]
    timeout = time >= time_limit - TIME_LIMIT_SLACK

    dist = distance_to_go(x, y, path, rest, waypoint)
    # One formation penalty per tag that is in view but outside Omega_S.
    n_out = (1 if (seen_asv and aux[X_ASV_SAFE] < 0.5) else 0) + (1 if (seen_auv and aux[X_AUV_SAFE] < 0.5) else 0)
    n_lost = (0 if seen_asv else 1) + (0 if seen_auv else 1)
    terms[R_PROGRESS] = ep[E_W_PROGRESS] * (dist_to_go - dist)
    terms[R_FORMATION] = ep[E_W_FORMATION] * n_out + ep[E_W_TAG_LOST] * n_lost
    terms[R_EFFORT] = ep[E_W_EFFORT] * _sum_squares(command)
    terms[R_COLLISION] = ep[E_W_COLLISION] if collided else 0.0
    terms[R_BREAK] = ep[E_W_BREAK] if (broken and not collided) else 0.0
    terms[R_SUCCESS] = ep[E_W_SUCCESS] if (arrived and not collided and not broken) else 0.0
    waypoint = advance_waypoint(obs_asv, waypoint, n_path, ep[E_WAYPOINT_RADIUS])
    dist_to_go = distance_to_go(x, y, path, rest, waypoint)
    reward = 0.0
    for k in range(6):
        reward += terms[k]

    outcome = OUTCOME_RUNNING
    if collided:
        outcome = OUTCOME_COLLISION
    elif broken:
        outcome = OUTCOME_FORMATION_BROKEN
    elif arrived:
        outcome = OUTCOME_SUCCESS
    elif timeout:
        outcome = OUTCOME_TIMEOUT
    return reward, outcome, time, unseen_asv, unseen_auv, waypoint, dist_to_go
