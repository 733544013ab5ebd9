"""Every packed array of the simulator, defined once: which named fields it holds, their sizes and order.

The compiled kernels pass plain float arrays; this module is the one place that says what is where.
Each layout is a :class:`Layout` of :class:`Field` rows; the ``UPPER_CASE`` integer constants below are
read off those rows by name (numba compiles module-level ints as constants, so a kernel indexing
``obs[OA_WAYPOINT]`` costs what a literal did). Nothing here may import the rest of the package
except :mod:`dogwalk_env.physics` (the state row is the physics' vehicle row), so every module can
import it.

Layouts:

- observations (:data:`ASV_OBSERVATION`, :data:`AUV_OBSERVATION`): what each agent's own sensors
  measure, with units, meanings and the bounds of the observation spaces. ``observation_fields``
  of the envs and the controllers' field start indices (``policies.kernels``) come from these.
- actions (:data:`ACTION_DOFS`): the controlled body DoFs of each agent.
- the tank state (``ETA`` ... ``STATE_DIM``): one row per robot, the physics' vehicle row.
- ground truth (:data:`AUX`): poses, velocities, tag visibility, clearances, collisions.
- sensor noise (:data:`NOISE`): one noise row (standard normals, then uniforms).
- parameters (:data:`SENSOR_PARAMS`, :data:`EPISODE_PARAMS`): what ``config.pack_sensors`` and
  ``config.pack_episode`` pack from an ``EnvConfig``, field names equal to its attributes.
- camera memory (:data:`CAMERA`): what each camera carries from step to step (held detection, frames
  in flight, its dropout channel), ``engine.camera``.
- episode results: :data:`REWARD_TERMS`, outcome codes, collision codes, the infos' integer flags.
- obstacles (:data:`OBSTACLE`): one packed row per obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Final

import numpy as np

from dogwalk_env.physics.integrator import ROW_EST, ROW_ETA, ROW_INTEGRAL, ROW_NU, ROW_SIZE, ROW_THRUST

#: Bounds of a field for one env: (config, scenario tank) -> (low, high), scalars or one per entry.
Bounds = Callable[[Any, Any], tuple[Any, Any]]


@dataclass(frozen=True)
class Field:
    """One named run of entries in a packed array."""

    name: str
    size: int = 1
    unit: str = "-"
    meaning: str = ""
    bounds: Bounds | None = None  # observation fields only


class Layout:
    """Named fields packed back to back, in order, in one flat array of ``size`` entries."""

    def __init__(self, title: str, fields: Sequence[Field]) -> None:
        self.title = title
        self.fields: tuple[Field, ...] = tuple(fields)
        slices, pos = {}, 0
        for f in self.fields:
            if f.name in slices or f.size < 1:
                raise ValueError(f"{title}: field {f.name!r} repeated or empty")
            slices[f.name] = slice(pos, pos + f.size)
            pos += f.size
        self.slices: Mapping[str, slice] = MappingProxyType(slices)
        self.size: int = pos

    @property
    def names(self) -> tuple[str, ...]:
        """Field names in order."""
        return tuple(self.slices)

    def start(self, name: str) -> int:
        """Index of the field's first entry (KeyError naming the layout for an unknown field)."""
        return self[name].start

    def __getitem__(self, name: str) -> slice:
        try:
            return self.slices[name]
        except KeyError:
            raise KeyError(f"{self.title} has no field {name!r}; fields: {list(self.slices)}") from None

    def __len__(self) -> int:
        return self.size

    def require(self, **sizes: int) -> tuple[str, ...]:
        """The given field names, in the given order, after checking each has the given size.

        A reader that assumes a field's size (``policies.kernels`` reads ``pose`` as x, y, yaw) states
        it here, so a layout change that breaks the assumption fails at import."""
        for name, size in sizes.items():
            have = self[name].stop - self[name].start
            if have != size:
                raise ValueError(f"{self.title}: field {name!r} has {have} entries, the reader expects {size}")
        return tuple(sizes)


def _names(names: Sequence[str], size: int = 1) -> list[Field]:
    return [Field(n, size) for n in names]


def _starts(layout: Layout, *names: str) -> tuple[int, ...]:
    """Start indices of the named fields, for binding constants by name (never by position)."""
    return tuple(layout.start(n) for n in names)


# --------------------------------------------------------------------------------------------------
# Observations (float32 per agent)
# --------------------------------------------------------------------------------------------------
#: Saturation of the velocity-like readings (m/s and rad/s), far above what the thrusters can reach.
VELOCITY_LIMIT: Final[float] = 5.0
RATE_LIMIT: Final[float] = 10.0


def _reach(tank: Any) -> float:
    return math.hypot(tank.length, tank.width)


def _half_sonar(cfg: Any) -> float:
    return math.radians(cfg.sonar_hfov_deg) / 2


#: Sectors of the ``sonar_sectors`` reading: equal bearing slices of the sonar's fan, sector 0 the rightmost
#: (bearings -hfov/2 .. -hfov/2 + hfov/K), the middle one (K odd) straight ahead (dogwalk_env.sonar_sectors).
SONAR_SECTORS: Final[int] = 9

#: Cap of the ``tag_age`` readings (s): an older (or no) detection reads as this old.
TAG_AGE_LIMIT: Final[float] = 10.0
_TAG_AGE_MEANING = ("age of tag_pixel / tag_yaw: now - capture time of the last decoded frame, capped "
                    "(preset ideal: 0 while detected, else time since the last detection); cap = none yet")


def _tag_age() -> Field:
    return Field("tag_age", 1, "s", _TAG_AGE_MEANING, lambda c, t: (0.0, TAG_AGE_LIMIT))


#: The ASV's observation: its camera, LiDAR, localisation and planner.
ASV_OBSERVATION: Final[Layout] = Layout("asv observation", [
    Field("tag_pixel", 2, "-", "AUV tag in the down camera, (u-cx)/cx, (v-cy)/cy; +x right (starboard), +y down "
          "(aft)", lambda c, t: (-1.0, 1.0)),
    Field("tag_detected", 1, "-", "1 if the AUV tag is decoded (honest: in the latest frame delivered)",
          lambda c, t: (0.0, 1.0)),
    Field("tag_yaw", 1, "rad", "AUV heading relative to the ASV heading (AprilTag pose)", lambda c, t: (-np.pi, np.pi)),
    Field("wall_distance", 1, "m", "signed d_W (LiDAR): the nearest side wall (honest; ideal: any wall), < 0 left",
          lambda c, t: (-c.lidar_max_range, c.lidar_max_range)),
    Field("pose", 3, "m, rad", "x, y, yaw estimate (LiDAR localisation), tank frame",
          lambda c, t: ([0.0, 0.0, -np.pi], [t.length, t.width, np.pi])),
    Field("velocity", 3, "m/s, rad/s", "body surge u, sway v (left +), yaw rate r (CCW +)",
          lambda c, t: ([-VELOCITY_LIMIT, -VELOCITY_LIMIT, -RATE_LIMIT], [VELOCITY_LIMIT, VELOCITY_LIMIT, RATE_LIMIT])),
    Field("waypoint", 2, "m", "planner's current waypoint in the ASV body frame (fwd, left)",
          lambda c, t: (-_reach(t), _reach(t))),
    Field("target", 2, "m", "final target in the ASV body frame (fwd, left)", lambda c, t: (-_reach(t), _reach(t))),
    _tag_age(),  # last: no older index moves (a model without observation_fields.json reads the fields before it)
])
#: The AUV's observation: its camera, sonar, pressure sensor, IMU and (optional) DVL.
AUV_OBSERVATION: Final[Layout] = Layout("auv observation", [
    Field("tag_pixel", 2, "-", "ASV tag in the up camera, normalised; +x right = AUV's left, +y down = aft",
          lambda c, t: (-1.0, 1.0)),
    Field("tag_detected", 1, "-", "1 if the ASV tag is decoded (honest: in the latest frame delivered)",
          lambda c, t: (0.0, 1.0)),
    Field("tag_yaw", 1, "rad", "ASV heading relative to the AUV heading", lambda c, t: (-np.pi, np.pi)),
    Field("sonar_range", 1, "m", "nearest sonar return d_O (obstacles and walls), max range if none",
          lambda c, t: (c.sonar_min_range, c.sonar_max_range)),
    Field("sonar_bearing", 1, "rad", "bearing of that return, CCW + (left), 0 if none",
          lambda c, t: (-_half_sonar(c), _half_sonar(c))),
    Field("depth", 1, "m", "pressure depth below the surface (positive down)", lambda c, t: (0.0, t.depth)),
    Field("roll", 1, "rad", "IMU roll", lambda c, t: (-np.pi, np.pi)),
    Field("pitch", 1, "rad", "IMU pitch (FLU: positive nose down)", lambda c, t: (-np.pi, np.pi)),
    Field("angular_rates", 3, "rad/s", "IMU body rates p, q, r (FLU)", lambda c, t: (-RATE_LIMIT, RATE_LIMIT)),
    _tag_age(),
    # Appended last, so that no older index moves (readers take the fields by name).
    Field("sonar_sectors", SONAR_SECTORS, "m", f"nearest return in each of {SONAR_SECTORS} equal bearing sectors of "
          "the fan, right to left; max range if none", lambda c, t: (c.sonar_min_range, c.sonar_max_range)),
    Field("dvl_velocity", 2, "m/s", "the DVL's last reading of body surge u and sway v over the ground (FLU), held "
          "between pings and over a lost one; 0 without a DVL (dvl=False, or preset ideal)",
          lambda c, t: (-VELOCITY_LIMIT, VELOCITY_LIMIT)),
])
OBSERVATIONS: Final[Mapping[str, Layout]] = MappingProxyType({"asv": ASV_OBSERVATION, "auv": AUV_OBSERVATION})
ASV_OBS_DIM: Final[int] = ASV_OBSERVATION.size
AUV_OBS_DIM: Final[int] = AUV_OBSERVATION.size
OA_TAG_PIXEL, OA_TAG_DETECTED, OA_TAG_YAW = _starts(ASV_OBSERVATION, "tag_pixel", "tag_detected", "tag_yaw")
OA_WALL_DISTANCE, OA_POSE, OA_VELOCITY = _starts(ASV_OBSERVATION, "wall_distance", "pose", "velocity")
OA_WAYPOINT, OA_TARGET, OA_TAG_AGE = _starts(ASV_OBSERVATION, "waypoint", "target", "tag_age")
OU_TAG_PIXEL, OU_TAG_DETECTED, OU_TAG_YAW = _starts(AUV_OBSERVATION, "tag_pixel", "tag_detected", "tag_yaw")
OU_SONAR_RANGE, OU_SONAR_BEARING, OU_DEPTH = _starts(AUV_OBSERVATION, "sonar_range", "sonar_bearing", "depth")
OU_ROLL, OU_PITCH, OU_ANGULAR_RATES = _starts(AUV_OBSERVATION, "roll", "pitch", "angular_rates")
OU_TAG_AGE, OU_SONAR_SECTORS, OU_DVL_VELOCITY = _starts(AUV_OBSERVATION, "tag_age", "sonar_sectors", "dvl_velocity")


def observation_bounds(agent: str, config: Any, tank: Any) -> tuple[np.ndarray, np.ndarray]:
    """float32 (low, high) of the agent's observation for an ``EnvConfig`` and a scenario ``Tank``: every
    reading saturates as its sensor does (``engine.tank.sense_into``)."""
    layout = OBSERVATIONS[agent]
    lo = np.zeros(layout.size, dtype=np.float32)
    hi = np.zeros_like(lo)
    for f in layout.fields:
        assert f.bounds is not None
        lo[layout[f.name]], hi[layout[f.name]] = f.bounds(config, tank)
    return lo, hi


def observation_table() -> str:
    """The observation fields of both agents as a Markdown table (the env's docstring shows it)."""
    rows = ["| agent | idx   | field         | meaning (sensor) | unit |", "|-------|-------|---------------|---|---|"]
    for agent, layout in OBSERVATIONS.items():
        for f in layout.fields:
            s = layout[f.name]
            idx = str(s.start) if f.size == 1 else f"{s.start}-{s.stop - 1}"
            rows.append(f"| {agent:<5} | {idx:<5} | {f.name:<13} | {f.meaning} | {f.unit} |")
    return "\n".join(rows)


# --------------------------------------------------------------------------------------------------
# Actions and the tank state
# --------------------------------------------------------------------------------------------------
#: Controlled body-frame DoFs per agent, in action order, with their index in Fossen's order.
ACTION_DOFS: Final[Mapping[str, tuple[tuple[str, int], ...]]] = MappingProxyType({
    "asv": (("surge", 0), ("sway", 1), ("yaw", 5)),
    "auv": (("surge", 0), ("sway", 1), ("heave", 2), ("roll", 3), ("pitch", 4), ("yaw", 5)),
})
#: The agents, in the order of a tank's [2, STATE_DIM] state rows and of every per-robot pair below.
AGENTS: Final[tuple[str, str]] = ("asv", "auv")
ASV, AUV = 0, 1
#: A state row is the physics' vehicle row (physics.integrator ROW_*): eta (NED), nu (FRD), each
#: thruster's actual thrust (padded to MAX_THRUSTERS), the autopilot integrators, then the onboard
#: estimate the "honest" sense step leaves for the next step's autopilot (EST: surge, sway, yaw rate in
#: FRD, and the DVL's ping phase; zeros under "ideal").
ETA, NU, THRUST, INTEGRAL, EST = ROW_ETA, ROW_NU, ROW_THRUST, ROW_INTEGRAL, ROW_EST
STATE_DIM: Final[int] = ROW_SIZE

# --------------------------------------------------------------------------------------------------
# Ground truth after a reading (float64; infos, rewards and episode ends read it, controllers never)
# --------------------------------------------------------------------------------------------------
AUX: Final[Layout] = Layout("aux", [
    Field("asv_pose", 6, "m, rad", "ASV [x, y, z, roll, pitch, yaw], tank frame"),
    Field("asv_velocity", 6, "m/s, rad/s", "ASV [u, v, w, p, q, r], FLU body frame"),
    Field("auv_pose", 6, "m, rad", "AUV pose"),
    Field("auv_velocity", 6, "m/s, rad/s", "AUV body velocity"),
    Field("tag_seen", 2, "-", "1 if [asv, auv]'s camera sees the other's tag (before dropout)"),
    Field("tag_pixel", 4, "-", "that tag's normalised pixel, [asv x, asv y, auv x, auv y] (no noise)"),
    Field("tag_safe", 2, "-", "1 if [asv, auv] sees the tag inside Omega_S"),
    Field("clearance", 2, "m", "[asv, auv] hull distance to the nearest obstacle it could hit"),
    Field("wall_clearance", 2, "m", "[asv, auv] hull distance to the nearest wall"),
    Field("collision", 2, "-", "[asv, auv] collision code (COLLISION_NAMES)"),
    Field("sonar_range", 1, "m", "the AUV sonar's nearest return (no noise)"),
    Field("sonar_bearing", 1, "rad", "its bearing"),
    Field("wall_distance", 1, "m", "the ASV LiDAR's signed d_W (no noise)"),
    Field("auv_floor", 1, "m", "AUV hull bottom above the floor"),
])
AUX_DIM: Final[int] = AUX.size
X_ASV_POSE, X_ASV_VEL = _starts(AUX, "asv_pose", "asv_velocity")
X_AUV_POSE, X_AUV_VEL = _starts(AUX, "auv_pose", "auv_velocity")
X_TAG_SEEN, X_TAG_PIXEL, X_TAG_SAFE = _starts(AUX, "tag_seen", "tag_pixel", "tag_safe")
X_CLEARANCE, X_WALL_CLEARANCE, X_COLLISION = _starts(AUX, "clearance", "wall_clearance", "collision")
X_SONAR_RANGE, X_SONAR_BEARING = _starts(AUX, "sonar_range", "sonar_bearing")
X_WALL_DISTANCE, X_AUV_FLOOR = _starts(AUX, "wall_distance", "auv_floor")
#: Collision codes in aux[X_COLLISION + robot] and infos["collision_with"].
COLLISION_NAMES: Final[tuple[str, ...]] = ("none", "wall", "floor", "surface", "obstacle", "robot")
C_NONE, C_WALL, C_FLOOR, C_SURFACE, C_OBSTACLE, C_ROBOT = range(len(COLLISION_NAMES))

# --------------------------------------------------------------------------------------------------
# One noise row: standard normals, then uniforms (dogwalk_env.noise draws the normals first)
# --------------------------------------------------------------------------------------------------
NOISE: Final[Layout] = Layout("noise row", [
    Field("tag_pixel", 4, meaning="[asv x, asv y, auv x, auv y] pixel noise"),
    Field("tag_yaw", 2, meaning="[asv, auv] tag yaw noise"),
    *_names(("sonar_range", "sonar_bearing", "lidar")),
    Field("pose", 3, meaning="ASV localisation x, y, yaw"),
    Field("velocity", 3, meaning="ASV u, v, r"),
    Field("depth"),
    Field("attitude", 2, meaning="AUV roll, pitch"),
    Field("rates", 3, meaning="AUV p, q, r"),
    Field("tag_dropout", 2, meaning="[asv, auv] uniforms in (0, 1): the tag is missed below the dropout rate"),
    # Appended after the uniforms, so every earlier draw keeps its bits (dogwalk_env.noise.layout_row_into).
    Field("dvl", 2, meaning="AUV DVL surge, sway noise (standard normals)"),
    Field("dvl_dropout", 1, meaning="uniform in (0, 1): a DVL ping is lost below dvl_dropout"),
    Field("sonar_sectors", SONAR_SECTORS, meaning="AUV sonar range noise per sector (standard normals)"),
])
N_TAG_PIXEL, N_TAG_YAW = _starts(NOISE, "tag_pixel", "tag_yaw")
N_SONAR_RANGE, N_SONAR_BEARING, N_LIDAR = _starts(NOISE, "sonar_range", "sonar_bearing", "lidar")
N_POSE, N_VELOCITY = _starts(NOISE, "pose", "velocity")
N_DEPTH, N_ATTITUDE, N_RATES = _starts(NOISE, "depth", "attitude", "rates")
N_DROPOUT = NOISE.start("tag_dropout")
N_DVL, N_DVL_DROPOUT, N_SONAR_SECTORS = _starts(NOISE, "dvl", "dvl_dropout", "sonar_sectors")
#: Standard normals at the row's start (every field before the tag dropout uniforms); the DVL's normals
#: follow the uniforms (noise.layout_row_into).
N_NORMALS: Final[int] = N_DROPOUT
NOISE_DIM: Final[int] = NOISE.size

# --------------------------------------------------------------------------------------------------
# Packed parameters (float64; field names are EnvConfig attributes where they are copied from one)
# --------------------------------------------------------------------------------------------------
#: The noise levels, in packed order (standard deviations, then the dropout probability).
NOISE_NAMES: Final[tuple[str, ...]] = (
    "pixel_noise_px", "tag_yaw_noise", "sonar_range_noise", "sonar_bearing_noise", "lidar_range_noise",
    "pose_xy_noise", "pose_yaw_noise", "velocity_noise", "depth_noise", "attitude_noise", "rate_noise", "tag_dropout",
)
SENSOR_PARAMS: Final[Layout] = Layout("sensor parameters", [
    Field("camera_width", unit="px"), Field("camera_height", unit="px"), Field("fx", unit="px"),
    Field("fy", unit="px"), Field("cx", unit="px"), Field("cy", unit="px"),
    Field("tag_detection_range", unit="m"), Field("safe_x"), Field("safe_y"),
    Field("sonar_beams"), Field("sonar_hfov", unit="rad"), Field("sonar_vfov", unit="rad"),
    Field("sonar_min_range", unit="m"), Field("sonar_max_range", unit="m"),
    Field("lidar_beams"), Field("lidar_max_range", unit="m"),
    *_names(NOISE_NAMES),
    Field("preset", meaning="index into PRESETS: 0 ideal (today's sensors), 1 honest (config.EnvConfig.preset)"),
    Field("tag_size", unit="m", meaning="AprilTag side (the honest camera)"),
    Field("velocity_filter", meaning="1 - exp(-dt / velocity_filter_tau): the honest ASV velocity low-pass gain"),
    Field("dvl", meaning="1.0 when the honest AUV carries a DVL (EnvConfig.dvl)"),
    Field("dvl_noise", unit="m/s"), Field("dvl_dropout", meaning="probability per ping"),
    Field("dvl_ping", meaning="dvl_rate_hz * dt: the DVL ping phase gained per control step"),
    # The honest camera's frames (engine.camera); the last four are derived by config.pack_sensors.
    Field("camera_rate_hz", unit="1/s"), Field("camera_latency", unit="s"), Field("tag_dropout_burst", unit="frames"),
    Field("camera_frame_steps", meaning="control steps per frame, 1 / (camera_rate_hz dt)"),
    Field("camera_latency_steps", meaning="control steps from capture to delivery, ceil(camera_latency / dt)"),
    Field("loss_enter", meaning="Gilbert-Elliott P(good -> lost) per frame"),
    Field("loss_leave", meaning="Gilbert-Elliott P(lost -> good) per frame, 1 / tag_dropout_burst"),
])
#: ``EnvConfig.preset`` values, packed as their index (sensor parameter ``preset``).
PRESETS: Final[tuple[str, ...]] = ("ideal", "honest")
PRESET_IDEAL, PRESET_HONEST = range(len(PRESETS))
S_WIDTH, S_HEIGHT = _starts(SENSOR_PARAMS, "camera_width", "camera_height")
S_FX, S_FY, S_CX, S_CY = _starts(SENSOR_PARAMS, "fx", "fy", "cx", "cy")
S_TAG_RANGE, S_SAFE_X, S_SAFE_Y = _starts(SENSOR_PARAMS, "tag_detection_range", "safe_x", "safe_y")
S_SONAR_BEAMS, S_SONAR_HFOV, S_SONAR_VFOV = _starts(SENSOR_PARAMS, "sonar_beams", "sonar_hfov", "sonar_vfov")
S_SONAR_RMIN, S_SONAR_RMAX = _starts(SENSOR_PARAMS, "sonar_min_range", "sonar_max_range")
S_LIDAR_BEAMS, S_LIDAR_RMAX = _starts(SENSOR_PARAMS, "lidar_beams", "lidar_max_range")
S_SD_PIXEL, S_SD_TAG_YAW = _starts(SENSOR_PARAMS, "pixel_noise_px", "tag_yaw_noise")
S_SD_SONAR_R, S_SD_SONAR_B = _starts(SENSOR_PARAMS, "sonar_range_noise", "sonar_bearing_noise")
S_SD_LIDAR, S_SD_POSE_XY, S_SD_POSE_YAW = _starts(SENSOR_PARAMS, "lidar_range_noise", "pose_xy_noise", "pose_yaw_noise")
S_SD_VEL, S_SD_DEPTH = _starts(SENSOR_PARAMS, "velocity_noise", "depth_noise")
S_SD_ATT, S_SD_RATE, S_P_DROPOUT = _starts(SENSOR_PARAMS, "attitude_noise", "rate_noise", "tag_dropout")
S_PRESET, S_TAG_SIZE = _starts(SENSOR_PARAMS, "preset", "tag_size")
S_VELOCITY_FILTER, S_DVL, S_DVL_NOISE = _starts(SENSOR_PARAMS, "velocity_filter", "dvl", "dvl_noise")
S_DVL_DROPOUT, S_DVL_PING = _starts(SENSOR_PARAMS, "dvl_dropout", "dvl_ping")
S_FRAME_STEPS, S_LATENCY_STEPS = _starts(SENSOR_PARAMS, "camera_frame_steps", "camera_latency_steps")
S_LOSS_ENTER, S_LOSS_LEAVE = _starts(SENSOR_PARAMS, "loss_enter", "loss_leave")
#: Start of the noise levels (NOISE_NAMES order).
S_NOISE: Final[int] = SENSOR_PARAMS.start(NOISE_NAMES[0])
SENSOR_SIZE: Final[int] = SENSOR_PARAMS.size
#: The packed sensor array ends with the sonar fan (sensors.sonar_fan: cos, then sin of each beam's
#: bearing), 2 sonar_beams entries from here.
S_SONAR_FAN: Final[int] = SENSOR_SIZE

EPISODE_PARAMS: Final[Layout] = Layout("episode parameters", [
    Field("dt", unit="s"), Field("formation_grace", unit="s"), Field("success_radius", unit="m"),
    Field("waypoint_radius", unit="m"),
    Field("terminate_on_formation_break", meaning="1.0 or 0.0 (the env option, not an EnvConfig field)"),
    *_names(("reward_progress", "reward_formation", "reward_tag_lost", "reward_effort", "reward_collision",
             "reward_formation_break", "reward_success")),
])
E_DT, E_GRACE = _starts(EPISODE_PARAMS, "dt", "formation_grace")
E_SUCCESS_RADIUS, E_WAYPOINT_RADIUS = _starts(EPISODE_PARAMS, "success_radius", "waypoint_radius")
E_TERMINATE_BREAK = EPISODE_PARAMS.start("terminate_on_formation_break")
E_W_PROGRESS, E_W_FORMATION, E_W_TAG_LOST = _starts(EPISODE_PARAMS, "reward_progress", "reward_formation",
                                                    "reward_tag_lost")
E_W_EFFORT, E_W_COLLISION = _starts(EPISODE_PARAMS, "reward_effort", "reward_collision")
E_W_BREAK, E_W_SUCCESS = _starts(EPISODE_PARAMS, "reward_formation_break", "reward_success")
EPISODE_SIZE: Final[int] = EPISODE_PARAMS.size

# --------------------------------------------------------------------------------------------------
# Camera memory (float64, one row per camera, [asv, auv]; engine.camera carries it from step to step)
# --------------------------------------------------------------------------------------------------
#: Frames a camera keeps in flight between capture and delivery (bounds camera_latency).
CAMERA_FRAMES: Final[int] = 8
#: One pending frame: decoded (1/0), then the detection it carries.
FRAME: Final[Layout] = Layout("camera frame", [Field("decoded"), Field("tag_pixel", 2), Field("tag_yaw")])
CAMERA: Final[Layout] = Layout("camera memory", [
    Field("tag_pixel", 2, meaning="the last decoded (delivered) detection's pixel"),
    Field("tag_yaw", 1, "rad", "and its tag yaw"),
    Field("capture_step", 1, meaning="its capture step (-1: none yet); preset ideal: the last detected step"),
    Field("fresh", 1, meaning="1 if the latest delivered frame decoded the tag"),
    Field("lost", 1, meaning="Gilbert-Elliott channel state of the latest captured frame (1 = lost)"),
    Field("frames", CAMERA_FRAMES * FRAME.size, meaning="ring of frames in flight, frame f in slot f % CAMERA_FRAMES"),
])
K_TAG_PIXEL, K_TAG_YAW, K_CAPTURE_STEP = _starts(CAMERA, "tag_pixel", "tag_yaw", "capture_step")
K_FRESH, K_LOST, K_FRAMES = _starts(CAMERA, "fresh", "lost", "frames")
FR_DECODED, FR_TAG_PIXEL, FR_TAG_YAW = _starts(FRAME, "decoded", "tag_pixel", "tag_yaw")
FRAME_SIZE: Final[int] = FRAME.size
CAMERA_DIM: Final[int] = CAMERA.size

# --------------------------------------------------------------------------------------------------
# Episode results
# --------------------------------------------------------------------------------------------------
#: Reward terms in the order they are summed (the order of ``infos[agent]["reward_terms"]``).
REWARD_TERMS: Final[tuple[str, ...]] = ("progress", "formation", "effort", "collision", "formation_break", "success")
R_PROGRESS, R_FORMATION, R_EFFORT, R_COLLISION, R_BREAK, R_SUCCESS = range(len(REWARD_TERMS))
N_TERMS: Final[int] = len(REWARD_TERMS)
#: How an episode ends; outcome codes are indices into it, OUTCOME_RUNNING while it runs.
#: ``physics_error`` ends one tank of a batched env whose state diverged (wrench mode; the single env
#: raises PhysicsError instead), so the other tanks go on.
OUTCOMES: Final[tuple[str, ...]] = ("success", "collision", "formation_broken", "timeout", "physics_error")
OUTCOME_RUNNING: Final[int] = -1
OUTCOME_SUCCESS, OUTCOME_COLLISION, OUTCOME_FORMATION_BROKEN, OUTCOME_TIMEOUT, OUTCOME_PHYSICS_ERROR = range(
    len(OUTCOMES))
#: The infos' integer fields of one aux row, as the batch kernel hands them out (int64, [asv, auv] each).
FLAGS: Final[Layout] = Layout("info flags", [Field("collision_with", 2), Field("tag_visible", 2),
                                             Field("tag_in_safe_area", 2)])
F_COLLISION, F_TAG_VISIBLE, F_TAG_SAFE = _starts(FLAGS, "collision_with", "tag_visible", "tag_in_safe_area")
FLAGS_DIM: Final[int] = FLAGS.size

# --------------------------------------------------------------------------------------------------
# Obstacles (Scenario.obstacle_array rows; half sizes, a cylinder's radius in hx)
# --------------------------------------------------------------------------------------------------
OBSTACLE: Final[Layout] = Layout("obstacle row", _names(("shape", "x", "y", "hx", "hy", "z_min", "z_max", "yaw")))
OBS_SHAPE, OBS_X, OBS_Y, OBS_YAW = _starts(OBSTACLE, "shape", "x", "y", "yaw")
OBS_HX, OBS_HY, OBS_ZMIN, OBS_ZMAX = _starts(OBSTACLE, "hx", "hy", "z_min", "z_max")
OBSTACLE_SIZE: Final[int] = OBSTACLE.size
SHAPE_CYLINDER, SHAPE_BOX = 0, 1
