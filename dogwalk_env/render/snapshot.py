"""What a frame shows, from the simulator's own rows: one :class:`RenderFrame` of one tank.

Both envs draw with this: the single env from its last step's ground-truth row, the batched env from
tank k's (``BatchedDogWalkEnv.render_tank``), so a batched episode's frames equal the single env's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from dogwalk_env.config import EnvConfig
from dogwalk_env.engine import tank
from dogwalk_env.engine.structs import Scene
from dogwalk_env.geometry import rot_world_from_body
from dogwalk_env.layout import ASV, AUV, S_CX, S_CY, S_FX, X_ASV_POSE, X_AUV_POSE, X_TAG_SEEN
from dogwalk_env.render.scene import RenderFrame
from dogwalk_env.sensors import ASV_CAMERA_AXES, AUV_CAMERA_AXES, sonar_nearest


def camera_footprint(sensor_params: np.ndarray, pose: np.ndarray, offset: np.ndarray, agent: str,
                     plane_z: float) -> np.ndarray:
    """Corners (xy) where the camera's image corners meet the horizontal plane z = plane_z."""
    axes = ASV_CAMERA_AXES if agent == "asv" else AUV_CAMERA_AXES
    rot = rot_world_from_body(pose[3], pose[4], pose[5])
    r = rot @ axes
    cam = pose[:3] + rot @ offset
    fx, cx, cy = sensor_params[S_FX], sensor_params[S_CX], sensor_params[S_CY]
    corners = []
    for u, v in ((0.0, 0.0), (2 * cx, 0.0), (2 * cx, 2 * cy), (0.0, 2 * cy)):
        d = r @ np.array([(u - cx) / fx, (v - cy) / fx, 1.0])
        t = (plane_z - cam[2]) / d[2] if abs(d[2]) > 1e-9 else 0.0
        corners.append(cam[:2] + max(t, 0.0) * d[:2])
    return np.array(corners)


def _rows(trail: Sequence[np.ndarray]) -> np.ndarray:
    """A trail as [m, 3] rows; an empty one (the first frame) as [0, 3]."""
    rows = np.asarray(trail, dtype=np.float64)
    return rows.reshape(0, 3) if rows.size == 0 else rows


def tank_frame(scene: Scene, config: EnvConfig, sensor_params: np.ndarray, aux: np.ndarray,
               asv_trail: Sequence[np.ndarray], auv_trail: Sequence[np.ndarray], time: float,
               status: str) -> RenderFrame:
    """The frame of one tank: ``aux`` is its ground-truth row, the trails its robots' past positions."""
    asv = aux[X_ASV_POSE : X_ASV_POSE + 6]
    auv = aux[X_AUV_POSE : X_AUV_POSE + 6]
    mount = tank.SONAR_OFFSET
    hfov = math.radians(config.sonar_hfov_deg)
    _, _, ranges = sonar_nearest(auv, mount, config.sonar_beams, hfov, math.radians(config.sonar_vfov_deg),
                                 config.sonar_min_range, config.sonar_max_range, scene.obstacles, scene.tank[0],
                                 scene.tank[1])
    c, s = math.cos(auv[5]), math.sin(auv[5])
    origin = auv[:3] + np.array([c * mount[0] - s * mount[1], s * mount[0] + c * mount[1], mount[2]])
    return RenderFrame(
        tank=tuple(scene.tank),
        obstacles=scene.obstacles,
        path=scene.path,
        asv_pose=asv.copy(),
        auv_pose=auv.copy(),
        asv_trail=_rows(asv_trail)[:, :2],
        auv_trail=_rows(auv_trail),
        asv_footprint=camera_footprint(sensor_params, asv, tank.ASV_CAMERA_OFFSET, "asv",
                                       auv[2] + tank.AUV_TAG_OFFSET[2]),
        auv_footprint=camera_footprint(sensor_params, auv, tank.AUV_CAMERA_OFFSET, "auv", tank.ASV_TAG_OFFSET[2]),
        sonar_origin=origin,
        sonar_bearings=auv[5] + np.linspace(-hfov / 2, hfov / 2, config.sonar_beams),
        sonar_ranges=np.asarray(ranges),
        sonar_max_range=config.sonar_max_range,
        asv_sees_tag=bool(aux[X_TAG_SEEN + ASV] > 0.5),
        auv_sees_tag=bool(aux[X_TAG_SEEN + AUV] > 0.5),
        time=time,
        status=status,
    )
