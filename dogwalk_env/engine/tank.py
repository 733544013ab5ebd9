"""The tank step: both vehicles' physics, every onboard sensor, the observations and collision detection.

One tank is one float64 state array of shape ``[2, STATE_DIM]`` (row ``layout.ASV`` the ASV, row
``layout.AUV`` the AUV), each row the physics' vehicle row: Fossen's ``eta`` (NED), ``nu`` (FRD), the
thrusters' actual thrust and the autopilot integrators. :func:`step` (or :func:`step_into`, which writes
into preallocated rows) advances it by one control step and reads the sensors; :func:`sense` reads them
alone. They are per-tank kernels with no Python objects, so the single env and the batched env share
them. What the readings mean, and where each sits, is :mod:`dogwalk_env.layout`.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.engine.structs import Physics, Scene
from dogwalk_env.geometry import (
    _rect_rect_distance,
    footprint_clearance_cs,
    pose_cos_sin,
    wall_clearance_cs,
    wrap_angle,
)
from dogwalk_env.hulls import ASV_DRAFT, ASV_HULL, AUV_HULL
from dogwalk_env.layout import (
    ASV,
    ASV_OBS_DIM,
    AUV,
    AUV_OBS_DIM,
    AUX_DIM,
    C_FLOOR,
    C_OBSTACLE,
    C_ROBOT,
    C_SURFACE,
    C_WALL,
    ETA,
    N_ATTITUDE,
    N_DEPTH,
    N_DROPOUT,
    N_LIDAR,
    N_POSE,
    N_RATES,
    N_SONAR_BEARING,
    N_SONAR_RANGE,
    N_SONAR_SECTORS,
    N_TAG_PIXEL,
    N_TAG_YAW,
    N_VELOCITY,
    NU,
    OA_POSE,
    OA_TAG_DETECTED,
    OA_TAG_PIXEL,
    OA_TAG_YAW,
    OA_TARGET,
    OA_VELOCITY,
    OA_WALL_DISTANCE,
    OA_WAYPOINT,
    OU_ANGULAR_RATES,
    OU_DEPTH,
    OU_DVL_VELOCITY,
    OU_PITCH,
    OU_ROLL,
    OU_SONAR_BEARING,
    OU_SONAR_RANGE,
    OU_SONAR_SECTORS,
    OU_TAG_DETECTED,
    OU_TAG_PIXEL,
    OU_TAG_YAW,
    PRESET_HONEST,
    RATE_LIMIT,
    S_CX,
    S_CY,
    S_FX,
    S_FY,
    S_HEIGHT,
    S_LIDAR_BEAMS,
    S_LIDAR_RMAX,
    S_P_DROPOUT,
    S_PRESET,
    S_TAG_SIZE,
    SONAR_SECTORS,
    S_SAFE_X,
    S_SAFE_Y,
    S_SD_ATT,
    S_SD_DEPTH,
    S_SD_LIDAR,
    S_SD_PIXEL,
    S_SD_POSE_XY,
    S_SD_POSE_YAW,
    S_SD_RATE,
    S_SD_SONAR_B,
    S_SD_SONAR_R,
    S_SD_TAG_YAW,
    S_SD_VEL,
    S_SONAR_BEAMS,
    S_SONAR_FAN,
    S_SONAR_HFOV,
    S_SONAR_RMAX,
    S_SONAR_RMIN,
    S_SONAR_VFOV,
    S_TAG_RANGE,
    S_WIDTH,
    STATE_DIM,
    VELOCITY_LIMIT,
    X_ASV_POSE,
    X_ASV_VEL,
    X_AUV_FLOOR,
    X_AUV_POSE,
    X_AUV_VEL,
    X_CLEARANCE,
    X_COLLISION,
    X_SONAR_BEARING,
    X_SONAR_RANGE,
    X_TAG_PIXEL,
    X_TAG_SAFE,
    X_TAG_SEEN,
    X_WALL_CLEARANCE,
    X_WALL_DISTANCE,
)
from dogwalk_env.honest import lidar_side_wall, tag_corners_view, tag_yaw_sigma
from dogwalk_env.onboard import asv_velocity_estimate, dvl_ping
from dogwalk_env.physics.actuation import (
    MODE_VELOCITY_DVL,
    MODE_VELOCITY_ESTIMATE,
    MODE_VELOCITY_HONEST,
    MODE_VELOCITY_HONEST_DVL,
    MODE_VELOCITY_NO_DVL,
)
from dogwalk_env.physics.integrator import substeps_row
from dogwalk_env.physics.frames import fossen_from_tank_into, fossen_from_tank_xyz, tank_from_fossen_into
from dogwalk_env.physics.vehicles import MAX_THRUSTERS
from dogwalk_env.sensors import (
    ASV_CAMERA_AXES,
    AUV_CAMERA_AXES,
    lidar_nearest_wall,
    tag_measurement_cs,
)
from dogwalk_env.sonar_sectors import SCAN_WORK_PER_BEAM, sonar_scan_into

# Mounts in the FLU body frame (m). Estimates from the vehicles' geometry: the ASV camera and tag sit
# under the hull (draft 0.1 m), the AUV camera and tag on top of the frame (height 0.254 m); the sonar is
# at the front bottom of the BlueROV2, as in the paper (Section V-B.2).
ASV_CAMERA_OFFSET: Final[np.ndarray] = np.array([0.0, 0.0, -0.08])
ASV_TAG_OFFSET: Final[np.ndarray] = np.array([0.0, 0.0, -0.10])
AUV_CAMERA_OFFSET: Final[np.ndarray] = np.array([0.0, 0.0, 0.12])
AUV_TAG_OFFSET: Final[np.ndarray] = np.array([0.0, 0.0, 0.127])
SONAR_OFFSET: Final[np.ndarray] = np.array([0.2, 0.0, -0.1])

#: Largest |pitch| (rad) before the zyx Euler-angle kinematics become singular (Fossen 2021, eq. 2.28).
PITCH_LIMIT: Final[float] = math.radians(89.0)
#: Status codes of :func:`step`.
STATUS_OK, STATUS_NONFINITE, STATUS_PITCH = 0, 1, 2
#: Scratch floats of :func:`physics_step_into`: thruster commands and one vehicle's command in FRD.
PHYSICS_WORK: Final[int] = MAX_THRUSTERS + 6
#: Scratch floats that :func:`sense_into` needs per sonar beam (beam directions and ranges).
SENSE_WORK_PER_BEAM: Final[int] = SCAN_WORK_PER_BEAM


@nb.njit(cache=True)
def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


# --------------------------------------------------------------------------------------------------
# State
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def start_state_into(start: np.ndarray, state: np.ndarray) -> None:
    """A tank at rest at its [2, 6] start poses (tank frame) into ``state`` [2, STATE_DIM]."""
    for k in range(2):
        for j in range(STATE_DIM):
            state[k, j] = 0.0
        fossen_from_tank_into(start[k], state[k, ETA : ETA + 6])


@nb.njit(cache=True)
def world_pose(state: np.ndarray, k: int) -> np.ndarray:
    """Pose [x, y, z, roll, pitch, yaw] of robot k in the tank frame (z up, yaw CCW)."""
    pose = np.empty(6)
    world_pose_into(state, k, pose)
    return pose


@nb.njit(cache=True)
def world_pose_into(state: np.ndarray, k: int, pose: np.ndarray) -> None:
    """:func:`world_pose` into ``pose`` [6]."""
    tank_from_fossen_into(state[k, ETA : ETA + 6], pose)
    pose[3] = wrap_angle(pose[3])
    pose[4] = wrap_angle(pose[4])
    pose[5] = wrap_angle(pose[5])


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


# --------------------------------------------------------------------------------------------------
# Physics
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def physics_step_into(state: np.ndarray, command: np.ndarray, physics: Physics, current: np.ndarray,
                      out: np.ndarray, work: np.ndarray) -> None:
    """Advance both vehicles by one control step into the [2, STATE_DIM] array ``out``.

    ``state`` is not modified; ``command`` is [2, 6] normalised FLU commands in Fossen DoF order (the
    ASV uses entries 0, 1 and 5); ``current`` is the ocean current (m/s, tank frame); ``work`` holds
    PHYSICS_WORK scratch floats."""
    # The current and the commands in Fossen's frames. The state rows use actuation's row layout, so
    # each vehicle steps in place on its copied row (no per-part views).
    cx, cy, cz = fossen_from_tank_xyz(current[0], current[1], current[2])
    frd = work[MAX_THRUSTERS : MAX_THRUSTERS + 6]
    f_cmd = work[0:MAX_THRUSTERS]
    for k in range(2):
        for j in range(STATE_DIM):
            out[k, j] = state[k, j]
        fossen_from_tank_into(command[k], frd)
        mode = physics.mode
        if mode == MODE_VELOCITY_HONEST or mode == MODE_VELOCITY_HONEST_DVL:
            # The ASV's loop on its localisation estimate; the AUV without a DVL, or on its DVL.
            if k == ASV:
                mode = MODE_VELOCITY_ESTIMATE
            else:
                mode = MODE_VELOCITY_DVL if mode == MODE_VELOCITY_HONEST_DVL else MODE_VELOCITY_NO_DVL
        substeps_row(physics.asv if k == ASV else physics.auv, out[k], frd, mode, physics.n_substeps,
                     physics.dt, cx, cy, cz, f_cmd)


# --------------------------------------------------------------------------------------------------
# Sensing, observations and collisions
# --------------------------------------------------------------------------------------------------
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
        code = C_WALL
    elif is_auv and z_lo <= -depth:
        code = C_FLOOR
    elif is_auv and z_hi >= 0.0:
        code = C_SURFACE
    elif clear <= 0.0:
        code = C_OBSTACLE
    return clear, wall, code


@nb.njit(cache=True)
def sense_work_size(sp: np.ndarray) -> int:
    """Scratch floats :func:`sense_into` needs (the sonar beams' directions and ranges, its sectors)."""
    return SENSE_WORK_PER_BEAM * int(sp[S_SONAR_BEAMS]) + SONAR_SECTORS


@nb.njit(cache=True)
def sense(state: np.ndarray, sp: np.ndarray, scene: Scene | tuple, waypoint: int, noise: np.ndarray,
          noisy: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read every onboard sensor of both robots.

    Args:
        state: [2, STATE_DIM] tank state. Under the "honest" preset its EST entries take the new onboard
            estimates (dogwalk_env.onboard), so a state is read once per control step.
        sp: Packed sensor parameters (config.pack_sensors).
        scene: The tank's Scene, or ``tuple(scene)`` from Python (structs); ``waypoint`` the ASV planner's
            current waypoint in ``scene.path``.
        noise: [NOISE_DIM] noise row (layout.NOISE), drawn by dogwalk_env.noise.
        noisy: Apply the noise (False: ideal sensors, ``noise`` is ignored).

    Returns:
        (ASV observation float32 [ASV_OBS_DIM], AUV observation float32 [AUV_OBS_DIM], aux float64 [AUX_DIM]).
    """
    obs_asv = np.empty(ASV_OBS_DIM, dtype=np.float32)
    obs_auv = np.empty(AUV_OBS_DIM, dtype=np.float32)
    aux = np.empty(AUX_DIM)
    sc = Scene(*scene)
    sense_into(state, sp, sc.obstacles, sc.tank, sc.path, waypoint, noise, noisy, obs_asv, obs_auv, aux,
               np.empty(sense_work_size(sp)))
    return obs_asv, obs_auv, aux


@nb.njit(cache=True)
def sense_into(state: np.ndarray, sp: np.ndarray, obstacles: np.ndarray, dims: np.ndarray, path: np.ndarray,
               waypoint: int, noise: np.ndarray, noisy: bool, obs_asv: np.ndarray, obs_auv: np.ndarray,
               aux: np.ndarray, work: np.ndarray) -> None:
    """:func:`sense` into ``obs_asv``, ``obs_auv`` and ``aux`` (every entry written): ``obstacles``,
    ``dims`` ([length, width, depth]) and ``path`` are a Scene's; ``work`` is scratch of
    :func:`sense_work_size` floats. Allocates nothing. It takes those three arrays, not the Scene:
    every array a compiled call passes costs a reference count in and out."""
    length, width, depth = dims[0], dims[1], dims[2]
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
    tank_from_fossen_into(state[ASV, NU : NU + 6], asv_vel)
    tank_from_fossen_into(state[AUV, NU : NU + 6], auv_vel)
    fx, fy, cx, cy = sp[S_FX], sp[S_FY], sp[S_CX], sp[S_CY]
    w_px, h_px, tag_range = sp[S_WIDTH], sp[S_HEIGHT], sp[S_TAG_RANGE]
    n = 1.0 if noisy else 0.0
    honest = sp[S_PRESET] == PRESET_HONEST
    # cos/sin of both robots' roll, pitch and yaw, shared by the cameras and the collision tests.
    acr, asr, acp, asp, acy, asy = pose_cos_sin(asv)
    ucr, usr, ucp, usp, ucy, usy = pose_cos_sin(auv)

    # Cameras (paper eq. (3)): each robot sees the other's tag.
    for k in range(2):
        if k == ASV:
            u, v, seen, rel_yaw, wx, wy, wz = tag_measurement_cs(
                asv, acr, asr, acp, asp, acy, asy, ASV_CAMERA_OFFSET, ASV_CAMERA_AXES, auv, ucr, usr, ucp, usp, ucy, usy,
                AUV_TAG_OFFSET, fx, fy, cx, cy, w_px, h_px, tag_range, obstacles)
        else:
            u, v, seen, rel_yaw, wx, wy, wz = tag_measurement_cs(
                auv, ucr, usr, ucp, usp, ucy, usy, AUV_CAMERA_OFFSET, AUV_CAMERA_AXES, asv, acr, asr, acp, asp, acy, asy,
                ASV_TAG_OFFSET, fx, fy, cx, cy, w_px, h_px, tag_range, obstacles)
        xn = (u - cx) / cx
        yn = (v - cy) / cy
        in_safe = seen and abs(xn) <= sp[S_SAFE_X] and abs(yn) <= sp[S_SAFE_Y]
        aux[X_TAG_SEEN + k] = 1.0 if seen else 0.0
        aux[X_TAG_PIXEL + 2 * k] = xn
        aux[X_TAG_PIXEL + 2 * k + 1] = yn
        aux[X_TAG_SAFE + k] = 1.0 if in_safe else 0.0
        # The honest camera draws its dropouts per frame, in bursts, from this uniform (engine.camera).
        detected = seen and not (noisy and not honest and noise[N_DROPOUT + k] < sp[S_P_DROPOUT])
        sd_yaw = sp[S_SD_TAG_YAW]
        if honest and detected:  # the whole tag must be in the image; its yaw noise grows with range
            if k == ASV:  # the observer's then the target's cos/sin, as in tag_measurement_cs above
                whole, cos_view, dist = tag_corners_view(
                    wx, wy, wz, acr, asr, acp, asp, acy, asy, ASV_CAMERA_AXES, ucr, usr, ucp, usp, ucy, usy,
                    0.5 * sp[S_TAG_SIZE], fx, fy, cx, cy, w_px, h_px)
            else:
                whole, cos_view, dist = tag_corners_view(
                    wx, wy, wz, ucr, usr, ucp, usp, ucy, usy, AUV_CAMERA_AXES, acr, asr, acp, asp, acy, asy,
                    0.5 * sp[S_TAG_SIZE], fx, fy, cx, cy, w_px, h_px)
            detected = whole
            sd_yaw = tag_yaw_sigma(sp[S_SD_PIXEL], dist, fx, sp[S_TAG_SIZE], cos_view)
        if k == ASV:
            obs, i_pix, i_det, i_yaw = obs_asv, OA_TAG_PIXEL, OA_TAG_DETECTED, OA_TAG_YAW
        else:
            obs, i_pix, i_det, i_yaw = obs_auv, OU_TAG_PIXEL, OU_TAG_DETECTED, OU_TAG_YAW
        if detected:
            n_px = N_TAG_PIXEL + 2 * k
            obs[i_pix] = min(max(xn + n * noise[n_px] * sp[S_SD_PIXEL] / cx, -1.0), 1.0)
            obs[i_pix + 1] = min(max(yn + n * noise[n_px + 1] * sp[S_SD_PIXEL] / cy, -1.0), 1.0)
            obs[i_det] = 1.0
            obs[i_yaw] = wrap_angle(rel_yaw + n * noise[N_TAG_YAW + k] * sd_yaw)

    # AUV forward imaging sonar -> nearest return (d_O, bearing) and the nearest return per fan sector.
    n_beams = int(sp[S_SONAR_BEAMS])
    sectors = work[SCAN_WORK_PER_BEAM * n_beams : SCAN_WORK_PER_BEAM * n_beams + SONAR_SECTORS]
    s_range, s_bearing = sonar_scan_into(
        auv, SONAR_OFFSET, n_beams, sp[S_SONAR_HFOV], sp[S_SONAR_VFOV], sp[S_SONAR_RMIN], sp[S_SONAR_RMAX], obstacles,
        length, width, work, sp[S_SONAR_FAN : S_SONAR_FAN + 2 * n_beams], sectors)
    aux[X_SONAR_RANGE] = s_range
    aux[X_SONAR_BEARING] = s_bearing
    half_fov = 0.5 * sp[S_SONAR_HFOV]
    obs_auv[OU_SONAR_RANGE] = min(max(s_range + n * noise[N_SONAR_RANGE] * sp[S_SD_SONAR_R], sp[S_SONAR_RMIN]),
                                  sp[S_SONAR_RMAX])
    obs_auv[OU_SONAR_BEARING] = min(max(s_bearing + n * noise[N_SONAR_BEARING] * sp[S_SD_SONAR_B], -half_fov), half_fov)
    for k in range(SONAR_SECTORS):
        obs_auv[OU_SONAR_SECTORS + k] = min(max(sectors[k] + n * noise[N_SONAR_SECTORS + k] * sp[S_SD_SONAR_R],
                                                sp[S_SONAR_RMIN]), sp[S_SONAR_RMAX])
    # AUV proprioception: pressure depth (m, positive down), IMU roll, pitch and body rates (FLU).
    obs_auv[OU_DEPTH] = _clip(-auv[2] + n * noise[N_DEPTH] * sp[S_SD_DEPTH], 0.0, depth)
    obs_auv[OU_ROLL] = wrap_angle(auv[3] + n * noise[N_ATTITUDE] * sp[S_SD_ATT])
    obs_auv[OU_PITCH] = wrap_angle(auv[4] + n * noise[N_ATTITUDE + 1] * sp[S_SD_ATT])
    for i in range(3):
        obs_auv[OU_ANGULAR_RATES + i] = _clip(auv_vel[3 + i] + n * noise[N_RATES + i] * sp[S_SD_RATE], -RATE_LIMIT,
                                              RATE_LIMIT)

    # ASV 2D LiDAR: signed nearest-wall distance d_W and the localisation pose estimate.
    lidar_rmax = sp[S_LIDAR_RMAX]
    if honest:  # the nearest side wall (walls ahead and behind left out)
        d_w = lidar_side_wall(asv[0], asv[1], asv[5], int(sp[S_LIDAR_BEAMS]), lidar_rmax, length, width)
    else:
        d_w = lidar_nearest_wall(asv[0], asv[1], asv[5], int(sp[S_LIDAR_BEAMS]), lidar_rmax, length, width)
    aux[X_WALL_DISTANCE] = d_w
    d_w_meas = abs(d_w) + n * noise[N_LIDAR] * sp[S_SD_LIDAR]
    obs_asv[OA_WALL_DISTANCE] = math.copysign(min(max(d_w_meas, 0.0), lidar_rmax), d_w)
    # Localisation against the tank map never places the ASV outside the map.
    px = _clip(asv[0] + n * noise[N_POSE] * sp[S_SD_POSE_XY], 0.0, length)
    py = _clip(asv[1] + n * noise[N_POSE + 1] * sp[S_SD_POSE_XY], 0.0, width)
    pyaw = wrap_angle(asv[5] + n * noise[N_POSE + 2] * sp[S_SD_POSE_YAW])
    obs_asv[OA_POSE] = px
    obs_asv[OA_POSE + 1] = py
    obs_asv[OA_POSE + 2] = pyaw
    if honest:  # the localisation filter's estimate, also left in the state row for the autopilots
        asv_velocity_estimate(state, sp, noise, n, asv_vel, obs_asv[OA_VELOCITY : OA_VELOCITY + 3])
        dvl_ping(state, sp, noise, noisy, obs_auv[OU_DVL_VELOCITY : OU_DVL_VELOCITY + 2])
    else:
        v_lim = VELOCITY_LIMIT
        obs_asv[OA_VELOCITY] = _clip(asv_vel[0] + n * noise[N_VELOCITY] * sp[S_SD_VEL], -v_lim, v_lim)
        obs_asv[OA_VELOCITY + 1] = _clip(asv_vel[1] + n * noise[N_VELOCITY + 1] * sp[S_SD_VEL], -v_lim, v_lim)
        obs_asv[OA_VELOCITY + 2] = _clip(asv_vel[5] + n * noise[N_VELOCITY + 2] * sp[S_SD_VEL], -RATE_LIMIT,
                                         RATE_LIMIT)
    # Planner waypoint and target in the ASV body frame, from the pose estimate.
    c, s = math.cos(pyaw), math.sin(pyaw)
    for i, g in ((OA_WAYPOINT, waypoint), (OA_TARGET, path.shape[0] - 1)):  # indices, not row views
        dx = path[g, 0] - px
        dy = path[g, 1] - py
        obs_asv[i] = c * dx + s * dy
        obs_asv[i + 1] = -s * dx + c * dy

    # Collisions (hull boxes, roll and pitch ignored).
    auv_lo = auv[2] - 0.5 * AUV_HULL[2]
    auv_hi = auv[2] + 0.5 * AUV_HULL[2]
    clear, wall, code = _robot_collision(auv, ucy, usy, AUV_HULL[0], AUV_HULL[1], auv_lo, auv_hi, obstacles, length,
                                         width, depth, True)
    aux[X_CLEARANCE + AUV], aux[X_WALL_CLEARANCE + AUV], aux[X_COLLISION + AUV] = clear, wall, code
    aux[X_AUV_FLOOR] = auv_lo + depth
    clear, wall, code = _robot_collision(asv, acy, asy, ASV_HULL[0], ASV_HULL[1], -ASV_DRAFT, ASV_HULL[2] - ASV_DRAFT,
                                         obstacles, length, width, depth, False)
    aux[X_CLEARANCE + ASV], aux[X_WALL_CLEARANCE + ASV], aux[X_COLLISION + ASV] = clear, wall, code
    if auv_hi > -ASV_DRAFT:
        gap = _rect_rect_distance(
            asv[0], asv[1], acy, asy, 0.5 * ASV_HULL[0], 0.5 * ASV_HULL[1],
            auv[0], auv[1], ucy, usy, 0.5 * AUV_HULL[0], 0.5 * AUV_HULL[1])
        if gap <= 0.0:
            aux[X_COLLISION + ASV] = C_ROBOT
            aux[X_COLLISION + AUV] = C_ROBOT


# --------------------------------------------------------------------------------------------------
# The tank step
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def step_work_size(sp: np.ndarray) -> int:
    """Scratch floats :func:`step_into` needs: the thrusters' commands, then :func:`sense_into`'s."""
    return PHYSICS_WORK + sense_work_size(sp)


@nb.njit(cache=True)
def step(state: np.ndarray, command: np.ndarray, physics: Physics | tuple, sp: np.ndarray, scene: Scene | tuple,
         waypoint: int, noise: np.ndarray, noisy: bool) -> tuple[np.ndarray, int, int, np.ndarray, np.ndarray, np.ndarray]:
    """One control step (:func:`physics_step_into`), the state check, then :func:`sense`, in one call.

    ``physics`` and ``scene`` may come as plain tuples from Python (structs). Returns (new state, status,
    robot the status refers to, ASV obs, AUV obs, aux). When the status is not STATUS_OK the
    observations are empty and the caller must keep the old state.
    """
    new_state = np.empty_like(state)
    obs_asv = np.empty(ASV_OBS_DIM, dtype=np.float32)
    obs_auv = np.empty(AUV_OBS_DIM, dtype=np.float32)
    aux = np.empty(AUX_DIM)
    status, robot = step_into(state, command, Physics(*physics), sp, Scene(*scene), waypoint, noise, noisy, new_state,
                              obs_asv, obs_auv, aux, np.empty(step_work_size(sp)))
    if status != STATUS_OK:
        empty = np.zeros(0, dtype=np.float32)
        return new_state, status, robot, empty, empty, np.zeros(0)
    return new_state, status, robot, obs_asv, obs_auv, aux


@nb.njit(cache=True, inline="always")  # a thin composition: inlined, its arrays pass no call
def step_into(state: np.ndarray, command: np.ndarray, physics: Physics, sp: np.ndarray, scene: Scene,
              waypoint: int, noise: np.ndarray, noisy: bool, new_state: np.ndarray, obs_asv: np.ndarray,
              obs_auv: np.ndarray, aux: np.ndarray, work: np.ndarray) -> tuple[int, int]:
    """:func:`step` into ``new_state``, ``obs_asv``, ``obs_auv`` and ``aux``, with ``work`` scratch of
    :func:`step_work_size` floats; returns (status, robot). Allocates nothing for a diagonal mass
    matrix. When the status is not STATUS_OK the observations are not written."""
    physics_step_into(state, command, physics, scene.current, new_state, work[0:PHYSICS_WORK])
    status, robot = check_state(new_state, physics.pitch_limit)
    if status == STATUS_OK:
        sense_into(new_state, sp, scene.obstacles, scene.tank, scene.path, waypoint, noise, noisy, obs_asv, obs_auv,
                   aux, work[PHYSICS_WORK:])
    return status, robot
