"""Environment configuration: one frozen, validated dataclass of every tunable of the simulator.

``dogwalk_env.parallel_env(**overrides)`` accepts any field of :class:`EnvConfig` as a keyword.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any, Final

import numpy as np

from dogwalk_env import honest, sensors
from dogwalk_env.checks import check_choice, check_flag, named_fields
from dogwalk_env.physics.vehicles import THRUST_CURVES
from dogwalk_env.layout import (
    CAMERA_FRAMES,
    EPISODE_PARAMS,
    NOISE_NAMES,
    PRESETS,
    S_CX,
    S_CY,
    S_DVL,
    S_DVL_DROPOUT,
    S_DVL_NOISE,
    S_DVL_PING,
    S_FX,
    S_FY,
    S_HEIGHT,
    S_LIDAR_BEAMS,
    S_LIDAR_RMAX,
    S_FRAME_STEPS,
    S_LATENCY_STEPS,
    S_LOSS_ENTER,
    S_LOSS_LEAVE,
    S_PRESET,
    S_TAG_SIZE,
    S_SAFE_X,
    S_SAFE_Y,
    S_SONAR_BEAMS,
    S_SONAR_HFOV,
    S_SONAR_RMAX,
    S_SONAR_RMIN,
    S_SONAR_VFOV,
    S_TAG_RANGE,
    S_VELOCITY_FILTER,
    S_WIDTH,
    SENSOR_PARAMS,
    SENSOR_SIZE,
)

#: Most obstacles per random tank (``random_obstacles``; the ``random:MIN-MAX`` families).
MAX_RANDOM_OBSTACLES: Final[int] = 10
#: EnvConfig.heave_feedback's values: the "honest" AUV's heave loop on w, or on its pressure rate.
HEAVE_FEEDBACKS: Final[tuple[str, ...]] = ("w", "pressure")


def check_preset(value: object) -> None:
    """ValueError naming the allowed presets unless ``value`` is one (EnvConfig and the training configs)."""
    check_choice("preset", value, PRESETS)


def check_number(
    name: str, value: Any, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
    hi_open: bool = False,
) -> None:
    """Raise a ValueError naming ``name`` unless ``value`` is a finite real (not a bool) within the bounds."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {value!r}")
    if hi is not None and (value >= hi if hi_open else value > hi):
        raise ValueError(f"{name} must be {'<' if hi_open else '<='} {hi}, got {value!r}")


def _python_number(value: Any) -> Any:
    """A numpy scalar as Python's number (a float32 as the shortest decimal it rounds to: np.float32(0.05)
    is 0.05, not 0.0500000007); anything else as it is."""
    if isinstance(value, np.floating) and value.dtype != np.float64:
        return float(str(value))
    return value.item() if isinstance(value, (np.integer, np.floating, np.bool_)) else value


@named_fields
@dataclass(frozen=True, kw_only=True)
class EnvConfig:
    """Simulator, sensor and reward parameters (SI units unless the name says otherwise).

    Timing:
        dt: Control step (s). The paper gives no control rate (its eq. (5) runs at 1 Hz; the authors'
            code loops at 50 Hz); 10 Hz is this project's choice (docs/model.md).
        substeps: Physics steps per control step (physics step = dt / substeps; 10 gives 0.01 s).
    Cameras (both robots, pinhole; docs/model.md M3):
        camera_width, camera_height: Resolution (px). 640 x 480 as the authors' simulation.
        camera_hfov_deg: Horizontal field of view (deg). Not stated by the authors; 80 deg is a
            documented choice (f = 381 px) that sees about +-1.1 m across at 1.3 m range.
        tag_detection_range: Largest camera-to-tag distance at which the AprilTag is decoded (m).
        safe_area: Half-extent of the safe area Omega_S in normalised image coordinates (x, y);
            the rest of the image is the integration area Omega_I. The default is the authors'
            edge bands x < 200, x > 440, y < 140, y > 340 of a 640 x 480 image (docs/model.md M3).
    Sonar and LiDAR: beam counts, apertures (deg) and ranges (m); see :mod:`dogwalk_env.sensors`.
    Noise (used when ``sensor_noise=True``): standard deviations, and the per-frame tag dropout rate.
        Under "honest" the tag yaw's standard deviation follows from ``pixel_noise_px``, the range and
        the viewing angle (``honest.tag_yaw_sigma``), so ``pixel_noise_px`` sets both the pixel and the
        yaw noise and ``tag_yaw_noise`` (the "ideal" preset's fixed yaw noise) is not read.
    Episode:
        formation_grace: A tag may be out of view this long before the formation counts as broken (s).
        success_radius: ASV distance to the target that counts as arrival (m).
        waypoint_radius: The ASV planner moves to the next waypoint within this distance (m).
    Reward weights: see :meth:`dogwalk_env.env.DogWalkParallelEnv.step`.
    Honesty:
        preset: ``"honest"`` (the default; README, "Presets": d_W from the side walls only; the tag a
            square that decodes only with its four corners in the image, its yaw noise growing with
            range and viewing angle; a camera with a frame rate, a latency and dropout bursts; in
            velocity control no ground truth in the onboard loops: the ASV's on its filtered
            localisation estimate, the AUV without a DVL (surge and sway feed-forward) unless ``dvl``;
            the BlueROV2's T200s with their reverse thrust below forward; docs/model.md M3.7, M9) or
            ``"ideal"`` (the paper's Gazebo-like conditions: d_W from the nearest wall in any
            direction, a point tag seen at every step, velocity loops on the true velocity, +-40 N
            thrusters; the simulator as it was before issue 11, bit for bit).
        tag_size: Side of the square AprilTag (m), read by the "honest" camera only. Not stated by
            the authors: 0.16 m is a documented choice (``honest.TAG_SIZE``).
        velocity_filter_tau: Time constant (s) of the low-pass on the "honest" ASV's LiDAR-localisation
            velocity (its observation and its velocity loop read the filtered value; 0: no filter).
        dvl: The "honest" AUV carries a DVL: its surge and sway loops close on the DVL reading, which its
            observation's ``dvl_velocity`` also holds (else feed-forward only, as ArduSub without one,
            and that field is 0). docs/model.md M9.
        dvl_noise: DVL velocity noise per ping (m/s, standard deviation, with ``sensor_noise``).
        dvl_dropout: Probability that a ping gives no reading (the last one is held).
        dvl_rate_hz: Ping rate (Hz); the reading updates at most once per control step.
        thrust_curve: How the "honest" AUV's autopilot commands its T200s (docs/model.md M1.6):
            ``"inverted"`` (the default: it inverts the T200's published thrust-command curve, so each
            thruster makes the thrust allocated, to within the 1 us command step) or ``"linear"``
            (stock ArduSub, AP_Motors6DOF::calc_thrust_to_pwm: the command is linear in the demand, so
            the thrust follows the curve: none within +-30 us of neutral, then about |u|^1.3).
        heave_feedback: What the "honest" AUV's heave loop reads (docs/model.md M9): ``"pressure"``
            (the default: w solved from the pressure depth's rate over the previous 0.01 s substep,
            its attitude and the surge and sway it believes, so what its own sensors give, one substep
            late) or ``"w"`` (the true body heave rate, as an ideal sensor would give it; the default
            before Round 21 of docs/controllers.md).
        camera_rate_hz: Frames per second the "honest" tag detector decodes (engine.camera); frames
            are captured at control steps, so under "honest" it must be 1 / (n dt), n >= 1 (dt = 0.1 s:
            10, 5, 3.33.., 2.5, 2 ... Hz). The authors state no rate: 5 Hz is a documented choice for
            AprilTag detection at 640 x 480 on the robots' companion computers (docs/model.md).
        camera_latency: Capture-to-controller delay of a frame's detection (s), read by "honest";
            a frame reaches the controllers at the first control step at or after capture + latency.
            At most (CAMERA_FRAMES frame periods - one step) (the frames kept in flight). Not stated:
            0.2 s is a documented choice (exposure, transfer and decoding on that computer).
        tag_dropout_burst: Mean length of a run of lost frames (frames, >= 1), read by "honest": the
            losses follow a two-state Gilbert-Elliott chain per camera whose stationary loss
            probability is ``tag_dropout``. Documented choice: 3 frames (0.6 s at 5 Hz: glare,
            turbidity or motion blur last several frames); 1 with a small ``tag_dropout`` is close to
            independent losses. It must be >= tag_dropout / (1 - tag_dropout) (the chain exists).
    Other:
        trail_length: Past positions kept for rendering.
        random_obstacles: (min, max) obstacles per tank for ``scenario="random"``.
    """

    dt: float = 0.1
    substeps: int = 10
    camera_width: int = 640
    camera_height: int = 480
    camera_hfov_deg: float = 80.0
    tag_detection_range: float = 4.0
    safe_area: tuple[float, float] = (120.0 / 320.0, 100.0 / 240.0)
    sonar_beams: int = sensors.SONAR_BEAMS
    sonar_hfov_deg: float = math.degrees(sensors.SONAR_HFOV)
    sonar_vfov_deg: float = math.degrees(sensors.SONAR_VFOV)
    sonar_min_range: float = sensors.SONAR_RANGE[0]
    sonar_max_range: float = sensors.SONAR_RANGE[1]
    lidar_beams: int = sensors.LIDAR_BEAMS
    lidar_max_range: float = sensors.LIDAR_RANGE
    # Noise levels (estimates for a pool-test setup; documented choices).
    pixel_noise_px: float = 2.0
    tag_dropout: float = 0.02
    tag_yaw_noise: float = 0.02
    sonar_range_noise: float = 0.03
    sonar_bearing_noise: float = 0.02
    lidar_range_noise: float = 0.01
    pose_xy_noise: float = 0.02
    pose_yaw_noise: float = 0.01
    velocity_noise: float = 0.01
    depth_noise: float = 0.01
    attitude_noise: float = 0.005
    rate_noise: float = 0.01
    formation_grace: float = 2.0
    success_radius: float = 0.3
    waypoint_radius: float = 0.3
    reward_progress: float = 1.0
    reward_formation: float = -0.01
    reward_tag_lost: float = -0.05
    reward_collision: float = -10.0
    reward_formation_break: float = -10.0
    reward_success: float = 10.0
    reward_effort: float = -0.001
    preset: str = "honest"
    tag_size: float = honest.TAG_SIZE
    velocity_filter_tau: float = 0.2
    dvl: bool = False
    dvl_noise: float = 0.01
    dvl_dropout: float = 0.02
    dvl_rate_hz: float = 10.0
    thrust_curve: str = "inverted"
    heave_feedback: str = "pressure"
    camera_rate_hz: float = 5.0
    camera_latency: float = 0.2
    tag_dropout_burst: float = 3.0
    trail_length: int = 5000
    random_obstacles: tuple[int, int] = (1, 3)

    def __post_init__(self) -> None:
        # numpy scalars (a value read from an array) become Python's, and safe_area a tuple, so a config
        # compares, hashes and prints as the same values given as Python numbers do.
        for f in fields(self):
            object.__setattr__(self, f.name, _python_number(getattr(self, f.name)))
        if isinstance(self.safe_area, (list, tuple, np.ndarray)) and len(self.safe_area) == 2:
            object.__setattr__(self, "safe_area", tuple(_python_number(v) for v in self.safe_area))
        check_number("dt", self.dt, lo=0.0, hi=1.0, lo_open=True)
        check_preset(self.preset)
        for name, lo in (("substeps", 1), ("camera_width", 16), ("camera_height", 16), ("sonar_beams", 2),
                         ("lidar_beams", 4), ("trail_length", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
                raise ValueError(f"{name} must be an integer >= {lo}, got {value!r}")
        if self.dt / self.substeps > 0.05:
            raise ValueError(f"physics step dt/substeps must be <= 0.05 s for stability, got {self.dt / self.substeps}")
        check_number("camera_hfov_deg", self.camera_hfov_deg, lo=1.0, hi=170.0)
        check_number("tag_size", self.tag_size, lo=0.0, lo_open=True)
        check_number("velocity_filter_tau", self.velocity_filter_tau, lo=0.0, hi=10.0)
        check_flag("dvl", self.dvl)
        check_number("dvl_noise", self.dvl_noise, lo=0.0)
        check_number("dvl_dropout", self.dvl_dropout, lo=0.0, hi=1.0)
        check_number("dvl_rate_hz", self.dvl_rate_hz, lo=0.0, hi=1000.0, lo_open=True)
        check_choice("thrust_curve", self.thrust_curve, THRUST_CURVES)
        check_choice("heave_feedback", self.heave_feedback, HEAVE_FEEDBACKS)
        check_number("tag_detection_range", self.tag_detection_range, lo=0.0, lo_open=True)
        if not isinstance(self.safe_area, (tuple, list, np.ndarray)) or len(self.safe_area) != 2:
            raise ValueError(f"safe_area must be a pair (x, y) of fractions in (0, 1], got {self.safe_area!r}")
        for i, v in enumerate(self.safe_area):
            check_number(f"safe_area[{i}]", v, lo=0.0, hi=1.0, lo_open=True)
        check_number("sonar_hfov_deg", self.sonar_hfov_deg, lo=1.0, hi=360.0)
        check_number("sonar_vfov_deg", self.sonar_vfov_deg, lo=0.0, hi=180.0)
        check_number("sonar_min_range", self.sonar_min_range, lo=0.0)
        check_number("sonar_max_range", self.sonar_max_range, lo=self.sonar_min_range, lo_open=True)
        check_number("lidar_max_range", self.lidar_max_range, lo=0.0, lo_open=True)
        for f in ("pixel_noise_px", "tag_yaw_noise", "sonar_range_noise", "sonar_bearing_noise", "lidar_range_noise",
                  "pose_xy_noise", "pose_yaw_noise", "velocity_noise", "depth_noise", "attitude_noise", "rate_noise"):
            check_number(f, getattr(self, f), lo=0.0)
        check_number("tag_dropout", self.tag_dropout, lo=0.0, hi=1.0)
        self._check_camera()
        check_number("formation_grace", self.formation_grace, lo=0.0)
        check_number("success_radius", self.success_radius, lo=0.0, lo_open=True)
        check_number("waypoint_radius", self.waypoint_radius, lo=0.0, lo_open=True)
        lo_hi = tuple(self.random_obstacles) if isinstance(self.random_obstacles, (tuple, list, np.ndarray)) else ()
        if len(lo_hi) != 2 or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in lo_hi) \
                or not 0 <= lo_hi[0] <= lo_hi[1] <= MAX_RANDOM_OBSTACLES:
            raise ValueError(f"random_obstacles must be (min, max) integers with 0 <= min <= max <= "
                             f"{MAX_RANDOM_OBSTACLES}, got {self.random_obstacles!r}")
        object.__setattr__(self, "random_obstacles", (int(lo_hi[0]), int(lo_hi[1])))
        for f in fields(self):
            if f.name.startswith("reward_"):
                check_number(f.name, getattr(self, f.name))

    def _check_camera(self) -> None:
        """One-line errors for the camera's frame rate, latency and dropout bursts; the frame timing must
        fit the control steps only where it is read (preset "honest")."""
        check_number("camera_rate_hz", self.camera_rate_hz, lo=0.0, lo_open=True)
        check_number("camera_latency", self.camera_latency, lo=0.0)
        check_number("tag_dropout_burst", self.tag_dropout_burst, lo=1.0)
        p = self.tag_dropout
        if p < 1.0 and self.tag_dropout_burst * (1.0 - p) < p:
            raise ValueError(f"tag_dropout_burst must be >= tag_dropout / (1 - tag_dropout) = {p / (1.0 - p):.6g} "
                             f"frames (mean burst, lost frames per good frame), got {self.tag_dropout_burst!r}")
        if self.preset != "honest":
            return
        steps = frame_steps(self)
        if steps < 1 or abs(steps * self.dt * self.camera_rate_hz - 1.0) > 1e-6:
            rates = ", ".join(f"{1.0 / (n * self.dt):.4g}" for n in range(1, 6))
            raise ValueError(f"camera_rate_hz must be 1 / (n dt) for a whole number n >= 1 (frames at control steps; "
                             f"dt = {self.dt}: {rates} ... Hz), got {self.camera_rate_hz!r} (preset 'honest'; "
                             f"'ideal' has no frame rate)")
        if latency_steps(self) > CAMERA_FRAMES * steps - 1:
            longest = (CAMERA_FRAMES * steps - 1) * self.dt
            raise ValueError(f"camera_latency must be <= {longest:.6g} s ({CAMERA_FRAMES} frames in flight at "
                             f"camera_rate_hz {self.camera_rate_hz}), got {self.camera_latency!r}")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names accepted as keyword overrides."""
        return tuple(f.name for f in fields(cls))

    def replace(self, **changes: Any) -> EnvConfig:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @property
    def focal_px(self) -> float:
        """Camera focal length (px): f = (W/2) / tan(HFOV/2)."""
        return sensors.focal_length(float(self.camera_width), math.radians(self.camera_hfov_deg))


def frame_steps(config: EnvConfig) -> int:
    """Control steps per camera frame, round(1 / (camera_rate_hz dt)) (0 for a frame per 1e5 s or slower:
    refused under "honest")."""
    ratio = 1.0 / (config.camera_rate_hz * config.dt)
    return int(round(ratio)) if ratio < 1e6 else 0


def latency_steps(config: EnvConfig) -> int:
    """Control steps from a frame's capture to its delivery: the first step at or after the latency
    (with a margin over round-off, so 0.2 s at dt 0.1 s is 2 steps)."""
    return int(math.ceil(config.camera_latency / config.dt - 1e-9))


def loss_rates(config: EnvConfig) -> tuple[float, float]:
    """(P(good -> lost), P(lost -> good)) per frame of the Gilbert-Elliott chain whose stationary loss
    probability is tag_dropout = enter / (enter + leave), with mean burst 1 / leave (tag_dropout_burst)."""
    p = config.tag_dropout
    if p >= 1.0:
        return 1.0, 0.0
    leave = 1.0 / config.tag_dropout_burst
    return min(p * leave / (1.0 - p), 1.0), leave


# ---------------------------------------------------------------------------------------------------
# Packed parameters for the compiled kernels (layouts: dogwalk_env.layout SENSOR_PARAMS, EPISODE_PARAMS)
# ---------------------------------------------------------------------------------------------------
def pack_sensors(config: EnvConfig) -> np.ndarray:
    """Sensor parameters as one float64 array for the compiled step (layout.SENSOR_PARAMS, then the
    sonar fan)."""
    out = np.zeros(SENSOR_SIZE)
    f = config.focal_px
    out[S_WIDTH], out[S_HEIGHT] = config.camera_width, config.camera_height
    out[S_FX] = out[S_FY] = f  # square pixels
    out[S_CX], out[S_CY] = 0.5 * config.camera_width, 0.5 * config.camera_height
    out[S_TAG_RANGE] = config.tag_detection_range
    out[S_SAFE_X], out[S_SAFE_Y] = config.safe_area
    out[S_SONAR_BEAMS] = config.sonar_beams
    out[S_SONAR_HFOV] = math.radians(config.sonar_hfov_deg)
    out[S_SONAR_VFOV] = math.radians(config.sonar_vfov_deg)
    out[S_SONAR_RMIN], out[S_SONAR_RMAX] = config.sonar_min_range, config.sonar_max_range
    out[S_LIDAR_BEAMS], out[S_LIDAR_RMAX] = config.lidar_beams, config.lidar_max_range
    for name in NOISE_NAMES:  # the noise levels are packed under their EnvConfig names
        out[SENSOR_PARAMS.start(name)] = getattr(config, name)
    out[S_PRESET] = PRESETS.index(config.preset)
    out[S_TAG_SIZE] = config.tag_size
    tau = config.velocity_filter_tau
    out[S_VELOCITY_FILTER] = 1.0 if tau == 0.0 else -math.expm1(-config.dt / tau)
    out[S_DVL], out[S_DVL_NOISE], out[S_DVL_DROPOUT] = float(config.dvl), config.dvl_noise, config.dvl_dropout
    out[S_DVL_PING] = config.dvl_rate_hz * config.dt
    for name in ("camera_rate_hz", "camera_latency", "tag_dropout_burst"):
        out[SENSOR_PARAMS.start(name)] = getattr(config, name)
    # At least one step per frame, so that the ideal camera's packed row is well defined too (unread).
    out[S_FRAME_STEPS], out[S_LATENCY_STEPS] = max(frame_steps(config), 1), latency_steps(config)
    out[S_LOSS_ENTER], out[S_LOSS_LEAVE] = loss_rates(config)
    # The sonar's beam bearings (cos, then sin), after the fixed part: [S_SONAR_FAN, S_SONAR_FAN + 2 beams).
    return np.concatenate([out, sensors.sonar_fan(config.sonar_beams, out[S_SONAR_HFOV])])


def pack_episode(config: EnvConfig, terminate_on_formation_break: bool) -> np.ndarray:
    """Episode parameters as one float64 array for the scoring kernel (layout.EPISODE_PARAMS)."""
    out = np.zeros(EPISODE_PARAMS.size)
    for name in EPISODE_PARAMS.names:  # EnvConfig attributes, but for the env's own option
        value = terminate_on_formation_break if name == "terminate_on_formation_break" else getattr(config, name)
        out[EPISODE_PARAMS.start(name)] = float(value)
    return out
