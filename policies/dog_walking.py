"""The dog walking controller (paper Section IV): the ASV (walker) and AUV (dog) controllers.

Each controller reads only its own agent's observation, by field name, and keeps only its own
timers. Levels (paper Sec. IV-C):
  Level 0: the visual connection V u on both robots (eq. IBVS).
  Level 1: the AUV's obstacle repulsion O u^U (eq. level_1_0, ERRATA 1-2) with an avoidance memory
           for the sonar's blind sides (documented addition, blocks.AvoidanceMemory); the ASV's weighting
           K_P = beta K_V after the AUV tag stays in Omega_I for t_o (eqs. level_1_1-2, ERRATA 6).
  Level 2: the ASV's Algorithm I turn away from a near wall (ERRATA 4); the AUV reads the turn from
           the tag's relative yaw and sets lambda (eq. level_2_0, ERRATA 3).
Formation (ERRATA 5): both controllers work to keep the other's tag in the image; a lost tag holds
the last visual command.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from policies.base import Controller, ControllerRecord, MultiAgentPolicy
from policies.blocks import (
    AVOID_ACTIVE,
    AVOID_HOLD,
    ZONE_INTEGRATION,
    AvoidanceMemory,
    LambdaDetector,
    LevelTwoIndicator,
    PathFollower,
    VisualConnection,
    WeightingTimer,
    classify_zone,
    clip,
    depth_attitude_hold,
    held_repulsion,
    obstacle_repulsion,
)
from policies.config import DogWalkingConfig

_ASV_FIELDS = ("tag_pixel", "tag_detected", "tag_yaw", "wall_distance", "pose", "velocity", "waypoint")
_AUV_FIELDS = ("tag_pixel", "tag_detected", "tag_yaw", "sonar_range", "depth", "roll", "pitch")


def _index(fields: Mapping[str, slice], names: tuple[str, ...]) -> dict[str, int]:
    """Start index of each needed field (checked to exist)."""
    missing = [n for n in names if n not in fields]
    if missing:
        raise KeyError(f"observation lacks field(s) {missing}; has {list(fields)}")
    return {n: int(fields[n].start) for n in names}


class ASVController(Controller):
    """The walker: u^S = K_P P u^S + K_V V u^S (eq. control_inputs_sub a) plus Algorithm I's yaw.

    Args:
        fields, dt: From the env (``observation_fields("asv")``, ``config.dt``).
        safe_area: Omega_S half-extents (x_n, y_n) (``EnvConfig.safe_area``).
        config: The parameters.
        weighting: Use the Level 1 weighting (False: fixed K_P = K_V, the baseline).
        level2: Use Algorithm I (False: the baseline).
    """

    def __init__(self, fields: Mapping[str, slice], dt: float, safe_area: tuple[float, float],
                 config: DogWalkingConfig | None = None, weighting: bool = True, level2: bool = True) -> None:
        super().__init__("asv", fields, dt)
        self.cfg = cfg = config or DogWalkingConfig()
        self.safe = (float(safe_area[0]), float(safe_area[1]))
        self.use_weighting, self.use_level2 = bool(weighting), bool(level2)
        self._ix = _index(fields, _ASV_FIELDS)
        self.path = PathFollower(cfg.path_kp, cfg.path_kd, cfg.p_max, cfg.path_yaw_kp, cfg.path_yaw_max,
                                 cfg.path_heading)
        self.visual = VisualConnection("down", self.safe, cfg.asv_xi_max, cfg.vis_damping, cfg.asv_yaw_gain,
                                       cfg.asv_yaw_max, dt, cfg.asv_rho)
        self.weighting = WeightingTimer(cfg.t_o, dt, cfg.weighting_rate_hz, cfg.weighting_mode)
        self.indicator = LevelTwoIndicator(cfg.d_wall_safe, cfg.turn_rate, cfg.t_1, cfg.turn_cooldown, dt)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.path.reset()
        self.visual.reset()
        self.weighting.reset()
        self.indicator.reset()
        self.record = ControllerRecord(level=0, k_ratio=1.0, zone="safe")

    def act(self, observation: np.ndarray) -> np.ndarray:
        o, ix = observation, self._ix
        px, py = float(o[ix["tag_pixel"]]), float(o[ix["tag_pixel"] + 1])
        detected = o[ix["tag_detected"]] > 0.5
        zone = classify_zone(px, py, detected, self.safe)
        iv = ix["velocity"]
        iw, ip = ix["waypoint"], ix["pose"]
        p_surge, p_sway, p_yaw = self.path.command(float(o[iw]), float(o[iw + 1]), float(o[iv]), float(o[iv + 1]),
                                                   float(o[ip]), float(o[ip + 1]), float(o[ip + 2]))
        v_surge, v_sway, v_yaw = self.visual.command(px, py, detected, float(o[ix["tag_yaw"]]))
        # Eq. level_1_1: K_V = 1, K_P = beta while the weighting is in force.
        weighted = self.use_weighting and self.weighting.update(zone)
        k_p = self.cfg.beta if weighted else 1.0
        yaw = k_p * p_yaw + v_yaw
        turn = 0.0
        if self.use_level2:
            turn = self.indicator.step(float(o[ix["wall_distance"]]), zone == ZONE_INTEGRATION)
        yaw += turn  # Algorithm I line 2 (ERRATA 4)
        action = np.array((clip(k_p * p_surge + v_surge, 1.0), clip(k_p * p_sway + v_sway, 1.0), clip(yaw, 1.0)),
                          dtype=np.float32)
        level = 2 if turn != 0.0 else (1 if weighted else 0)
        self.record = ControllerRecord(
            level=level, k_ratio=k_p, zone=zone, avoiding=weighted or turn != 0.0,
            extra={"k_integral": self.weighting.integral, "mu": self.indicator.mu, "turns": float(self.indicator.fired)},
        )
        return action


class AUVController(Controller):
    """The dog: u^U = O u^U + V u^U + P u^U (eq. control_inputs_sub b).

    Args:
        fields, dt, safe_area, config: As for :class:`ASVController`.
        level2: Read the ASV's Level 2 cue and update lambda (False: fixed lambda, the baseline).
    """

    def __init__(self, fields: Mapping[str, slice], dt: float, safe_area: tuple[float, float],
                 config: DogWalkingConfig | None = None, level2: bool = True) -> None:
        super().__init__("auv", fields, dt)
        self.cfg = cfg = config or DogWalkingConfig()
        self.safe = (float(safe_area[0]), float(safe_area[1]))
        self.use_level2 = bool(level2)
        self._ix = _index(fields, _AUV_FIELDS)
        self.visual = VisualConnection("up", self.safe, cfg.auv_xi_max, cfg.vis_damping, cfg.auv_yaw_gain,
                                       cfg.auv_yaw_max, dt, cfg.auv_rho)
        self.detector = LambdaDetector(cfg.t_1, cfg.yaw_change_threshold, dt, cfg.lam0)
        self.memory = AvoidanceMemory(cfg.avoid_hold, cfg.d_hold, dt)
        self._hold_steps = max(1, round(cfg.level2_hold / dt))
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.visual.reset()
        self.detector.reset()
        self.memory.reset()
        self._level2_left = 0
        self.record = ControllerRecord(level=0, lam=float(self.cfg.lam0), zone="safe")

    @property
    def lam(self) -> float:
        return self.detector.lam

    def act(self, observation: np.ndarray) -> np.ndarray:
        o, ix, cfg = observation, self._ix, self.cfg
        px, py = float(o[ix["tag_pixel"]]), float(o[ix["tag_pixel"] + 1])
        detected = o[ix["tag_detected"]] > 0.5
        rel_yaw = float(o[ix["tag_yaw"]])
        zone = classify_zone(px, py, detected, self.safe)
        if self.use_level2 and self.detector.update(rel_yaw, detected):
            self._level2_left = self._hold_steps
        lam = self.detector.lam
        v_surge, v_sway, v_yaw = self.visual.command(px, py, detected, rel_yaw)
        d_o = float(o[ix["sonar_range"]])
        state = self.memory.update(d_o, cfg.d_safe)
        if state == AVOID_ACTIVE:  # eq. level_1_0 (ERRATA 1-2)
            o_surge, o_sway = obstacle_repulsion(d_o, cfg.d_safe, cfg.alpha, cfg.o_max, lam)
        elif state == AVOID_HOLD:  # the obstacle is abeam, out of the sonar's view
            o_surge, o_sway = held_repulsion(cfg.o_max, lam)
        else:
            o_surge, o_sway = 0.0, 0.0
        avoiding = state in (AVOID_ACTIVE, AVOID_HOLD)
        heave, roll, pitch = depth_attitude_hold(float(o[ix["depth"]]), float(o[ix["roll"]]), float(o[ix["pitch"]]),
                                                 cfg.depth_ref, cfg.depth_kp, cfg.attitude_kp)
        action = np.array((clip(o_surge + v_surge, 1.0), clip(o_sway + v_sway, 1.0), heave, roll, pitch,
                           clip(v_yaw, 1.0)), dtype=np.float32)
        level = 0
        if self._level2_left > 0:
            self._level2_left -= 1
            level = 2
        elif avoiding:
            level = 1
        self.record = ControllerRecord(level=level, lam=lam, zone=zone, avoiding=avoiding,
                                       extra={"d_o": d_o, "yaw_change": self.detector.last_change,
                                              "hold": float(state == AVOID_HOLD)})
        return action


def make_dog_walking(env: Any, config: DogWalkingConfig | None = None) -> MultiAgentPolicy:
    """The dog walking policy for ``env`` (reads only its static metadata)."""
    cfg = config or DogWalkingConfig()
    dt, safe = env.config.dt, tuple(env.config.safe_area)
    return MultiAgentPolicy(
        {"asv": ASVController(env.observation_fields("asv"), dt, safe, cfg),
         "auv": AUVController(env.observation_fields("auv"), dt, safe, cfg)},
        name="dog_walking",
    )
