"""Building blocks of the paper's controllers (Section V), each small and testable alone.

Every block works on plain floats taken from one robot's own observation; none knows about the other
robot or the env. Commands are normalised velocity-mode actions (1.0 = the DoF's speed limit).

The logic of each block is a numba kernel in :mod:`dogwalk_policies.kernels` (the one source of truth, also
composed there into the controllers over N tanks); the classes here keep one block's state and call
its kernel, so each mechanism can be unit-tested alone.

Image conventions (README "Frames", env docstring): tag pixels are normalised, x_n = (u - cx)/cx,
y_n = (v - cy)/cy. ASV down camera: +x_n = the ASV's starboard (right), +y_n = aft. AUV up camera:
+x_n = the AUV's LEFT, +y_n = aft. Body frame FLU: +sway = left, +yaw = CCW.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from dogwalk_policies import kernels as K

ZONE_SAFE: Final[str] = "safe"  # Omega_S
ZONE_INTEGRATION: Final[str] = "integration"  # Omega_I
ZONE_LOST: Final[str] = "lost"  # tag not in view (formation constraint at risk, docs/paper.md R5)
#: Zone name of each kernel zone code (kernels.ZONE_SAFE, ZONE_INTEGRATION, ZONE_LOST).
ZONE_NAMES: Final[tuple[str, str, str]] = (ZONE_SAFE, ZONE_INTEGRATION, ZONE_LOST)
_ZONE_CODES: Final[dict[str, int]] = {name: code for code, name in enumerate(ZONE_NAMES)}

#: States of the AUV's avoidance memory (:class:`AvoidanceMemory`).
AVOID_OFF: Final[int] = K.AVOID_OFF  # no obstacle within d^U_S, and none for longer than t_hold
AVOID_ACTIVE: Final[int] = K.AVOID_ACTIVE  # the sonar reports d_O <= d^U_S: eq. (4)
AVOID_HOLD: Final[int] = K.AVOID_HOLD  # the obstacle left the sonar's view less than t_hold ago


def clip(x: float, limit: float) -> float:
    """x clipped to [-limit, limit]."""
    return K.clip(float(x), float(limit))


def sign(x: float) -> float:
    """Sign of x with sign(0) = 0 (so Algorithm I never turns on d_W = 0)."""
    return K.sign(float(x))


def wrap(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return K.wrap(float(a))


def classify_zone(x_n: float, y_n: float, detected: bool, safe: tuple[float, float]) -> str:
    """Omega_S (|x_n| <= safe_x and |y_n| <= safe_y), Omega_I (the rest of the image) or lost."""
    return ZONE_NAMES[K.zone_code(float(x_n), float(y_n), bool(detected), float(safe[0]), float(safe[1]))]


def visual_axis(error: float, safe_half: float, xi_max: float, rho: float = 1.0) -> float:
    """One image axis of the visual connection Xi (paper eq. (3), per-axis zones as in docs/model.md M3).

    Inside the safe band the command grows linearly with the tag's offset, reaching rho * Xi_max at
    the band edge (gain rho * xi_max / safe_half); outside it, in Omega_I, it is Xi_max. rho = 1 is
    continuous; rho < 1 makes the tether slack inside Omega_S and taut (a step to Xi_max) at its edge,
    as the authors' code does with its constant "danger" command. The sign is that of the offset:
    move the camera toward the tag.
    """
    return K.visual_axis(float(error), float(safe_half), float(xi_max), float(rho))


class VisualConnection:
    """V u: drive the other robot's tag to the image centre (IBVS / VET, paper eq. (3a-b)).

    Per image axis (docs/model.md M3): linear in Omega_S, saturated at Xi_max in Omega_I, plus an optional
    damping on the tag's pixel velocity inside Omega_S. Yaw: align with the other robot's heading from
    the tag's relative yaw, capped. While the tag is lost the last translation command is held (the tag
    left the image on that side), and yaw alignment stops.

    Args:
        camera: "down" (ASV: +x_n starboard) or "up" (AUV: +x_n the robot's left).
        safe: Omega_S half-extents (x_n, y_n).
        xi_max: Xi_max (surge, sway), normalised.
        damping: Gain on the normalised pixel velocity (1/s) in Omega_S.
        yaw_gain, yaw_max: Relative-yaw alignment gain and cap.
        dt: Control step (s).
        rho: Fraction of Xi_max reached at the edge of Omega_S (see :func:`visual_axis`).
    """

    def __init__(self, camera: str, safe: tuple[float, float], xi_max: tuple[float, float], damping: float,
                 yaw_gain: float, yaw_max: float, dt: float, rho: float = 1.0) -> None:
        if camera not in ("down", "up"):
            raise ValueError(f"camera must be 'down' or 'up', got {camera!r}")
        # Image x -> body sway: down camera +x_n is starboard (-sway), up camera +x_n is left (+sway).
        self._sway_sign = -1.0 if camera == "down" else 1.0
        self.safe = (float(safe[0]), float(safe[1]))
        self.xi_max = (float(xi_max[0]), float(xi_max[1]))
        self.damping = float(damping)
        self.yaw_gain = float(yaw_gain)
        self.yaw_max = float(yaw_max)
        self.dt = float(dt)
        self.rho = float(rho)
        self.reset()

    def reset(self) -> None:
        self._last = (0.0, 0.0)
        self._prev: tuple[bool, float, float] = (False, 0.0, 0.0)

    def command(self, x_n: float, y_n: float, detected: bool, rel_yaw: float) -> tuple[float, float, float]:
        """(surge, sway, yaw) toward the tag; both cameras have +y_n = aft, so surge = -Xi(y_n)."""
        surge, sway, yaw, ls, lw, has, px, py = K.visual_command(
            float(x_n), float(y_n), bool(detected), float(rel_yaw), self._last[0], self._last[1], self._prev[0],
            self._prev[1], self._prev[2], self._sway_sign, self.safe[0], self.safe[1], self.xi_max[0],
            self.xi_max[1], self.damping, self.yaw_gain, self.yaw_max, self.dt, self.rho)
        self._last, self._prev = (ls, lw), (has, px, py)
        return surge, sway, yaw


class PathFollower:
    """P u^S: PD toward the planner's current waypoint (Groves 2019), from the LiDAR pose estimate.

    The waypoint comes in the ASV body frame (forward, left); the translation command is
    K_p e - K_d v, saturated per axis at P u^S_max (the same box as V u^S's Xi_max, so that
    P u^S_max = V u^S_max axis by axis, paper Sec. V-A). The heading is held along the planned
    segment (from the previous waypoint, or the start pose, to the current one) at a capped rate, so
    the body-frame lateral error is the cross-track error and the ASV keeps to its planned path.
    The segment is rebuilt from the ASV's own pose estimate when the planner's waypoint moves.
    """

    #: A waypoint move larger than this (m) starts a new segment.
    WP_JUMP: Final[float] = 0.2

    def __init__(self, kp: float, kd: float, p_max: float, yaw_kp: float, yaw_max: float,
                 heading: str = "segment", wp_jump: float = WP_JUMP) -> None:
        if heading not in ("segment", "waypoint"):
            raise ValueError(f"heading must be 'segment' or 'waypoint', got {heading!r}")
        self.heading = heading
        self.kp, self.kd, self.p_max = float(kp), float(kd), float(p_max)
        self.yaw_kp, self.yaw_max = float(yaw_kp), float(yaw_max)
        self.wp_jump = float(wp_jump)
        self.reset()

    def reset(self) -> None:
        self._seg: tuple[bool, float, float] = (False, 0.0, 0.0)
        self._wp: tuple[float, float] = (0.0, 0.0)
        self.heading_ref = 0.0

    def command(self, wp_fwd: float, wp_left: float, u: float, v: float, x: float, y: float,
                yaw: float) -> tuple[float, float, float]:
        """(surge, sway, yaw) from the waypoint (m, body frame), body velocity (m/s) and pose estimate."""
        sx, sy, syaw, has, seg_x, seg_y, wx, wy, ref = K.path_command(
            float(wp_fwd), float(wp_left), float(u), float(v), float(x), float(y), float(yaw), self._seg[0],
            self._seg[1], self._seg[2], self._wp[0], self._wp[1], self.heading_ref, self.kp, self.kd, self.p_max,
            self.yaw_kp, self.yaw_max, self.heading == "segment", self.wp_jump)
        self._seg, self._wp, self.heading_ref = (has, seg_x, seg_y), (wx, wy), ref
        return sx, sy, syaw


def depth_attitude_hold(depth: float, roll: float, pitch: float, depth_ref: float, depth_kp: float,
                        attitude_kp: float) -> tuple[float, float, float]:
    """P u^U: (heave, roll, pitch) commands holding depth_ref (m, positive down) and roll = pitch = 0.

    Heave +1 is up, so too deep (depth > ref) gives a positive command; the pitch action and the
    pitch observation share the same sign (nose down), so both attitude terms are -K angle.
    """
    return K.depth_attitude_hold(float(depth), float(roll), float(pitch), float(depth_ref), float(depth_kp),
                                 float(attitude_kp))


def obstacle_repulsion(d_o: float, d_safe: float, alpha: float, o_max: tuple[float, float],
                       lam: float) -> tuple[float, float]:
    """O u^U (eq. (4) read per docs/paper.md R1-R2): (surge, sway) when d_O <= d^U_S, else (0, 0).

    Surge: -min(alpha/d_O, Xi_max|x), away from the obstacle ahead (docs/paper.md R2). Sway: lambda *
    min(alpha/d_O, Xi_max|y); FLU +sway is left, so lambda = +1 avoids left and -1 right (docs/paper.md R1).
    """
    return K.obstacle_repulsion(float(d_o), float(d_safe), float(alpha), float(o_max[0]), float(o_max[1]),
                                float(lam))


class AvoidanceMemory:
    """Avoidance memory for the forward sonar's blind sides (a documented addition to eq. (4)).

    The sonar sees only +-65 deg ahead, so while the AUV is abeam of an obstacle d_O rises above
    d^U_S, O u^U drops to 0 and V u^U pulls the AUV sideways toward the ASV, into the obstacle. The
    memory is started by the repulsion (d_O <= d^U_S); it stays engaged while the sonar still reports
    a return within ``d_hold`` (the obstacle beside the bow), and then for ``t_hold`` after the last
    such return, the time to pass an obstacle that is abeam and out of view. While it holds, the
    lateral avoidance stays on (toward lambda's side, saturated at Xi^U_max|y) and the backward surge
    term is dropped, so the AUV moves on past the obstacle (docs/controllers.md). ``t_hold = 0`` and
    ``d_hold = d^U_S`` give eq. (4) alone.
    """

    def __init__(self, t_hold: float, d_hold: float, dt: float) -> None:
        self.n_hold = max(0, round(t_hold / dt))
        self.d_hold = float(d_hold)
        self.reset()

    def reset(self) -> None:
        self._left = 0  # control steps of the hold left
        self.state = AVOID_OFF

    def update(self, d_o: float, d_safe: float) -> int:
        """Feed one sonar reading; returns AVOID_ACTIVE, AVOID_HOLD or AVOID_OFF."""
        self.state, self._left = K.avoid_update(float(d_o), float(d_safe), self._left, self.state, self.n_hold,
                                                self.d_hold)
        return self.state


def held_repulsion(o_max: tuple[float, float], lam: float) -> tuple[float, float]:
    """O u^U while the avoidance memory holds: no surge term, sway lambda * Xi^U_max|y (saturated)."""
    return K.held_repulsion(float(o_max[1]), float(lam))


class WeightingTimer:
    """The ASV's weighting mechanism (eqs. (5), (6); docs/paper.md R6), evaluated at ``rate_hz``.

    k(t) = 1 while the AUV tag is in Omega_I, 0 in Omega_S (a lost tag keeps the last k). Two readings:
      - "window": the integral of k over the last t_o seconds (sampled every dt) reaches t_o, i.e. the
        tag has been in Omega_I for the whole window;
      - "counter" (authors' ROS code): a counter rises 1 per second in Omega_I, capped at t_o, and falls
        1 per 0.5 s outside; weighted while the counter is at t_o.
    ``update`` returns True when K_P = beta K_V is in force. The decision changes only at the
    evaluation instants (every 1/rate_hz s). With ``release = 0`` the ASV returns to K_P = K_V at the
    first evaluation after the tag is back in Omega_S (1 s pulses); with ``release > 0`` (the hysteresis
    reading of R6) only once the tag has been in Omega_S for ``release`` seconds in a row.
    """

    def __init__(self, t_o: float, dt: float, rate_hz: float, mode: str, release: float = 0.0) -> None:
        if mode not in ("window", "counter"):
            raise ValueError(f"mode must be 'window' or 'counter', got {mode!r}")
        self.t_o, self.dt, self.mode = float(t_o), float(dt), mode
        self.n_release = max(0, round(release / dt))
        self.n_window = max(1, round(t_o / dt))
        if mode == "window":  # compared with the window's own length (policies/batched.py asv_params)
            self.t_o = self.n_window * self.dt
        self.eval_every = max(1, round(1.0 / (rate_hz * dt)))
        self._buf = np.zeros(self.n_window)
        self.reset()

    def reset(self) -> None:
        self._buf[:] = 0.0
        self._i = 0
        self._sum = 0.0
        self._count = 0.0
        self._step = 0
        self._k = 0
        self._safe_run = 0
        self.weighted = False

    @property
    def integral(self) -> float:
        """Current value compared with t_o: the window integral (s) or the counter."""
        return self._sum * self.dt if self.mode == "window" else self._count

    def update(self, zone: str) -> bool:
        """Feed one control step's zone; returns whether K_P = beta K_V."""
        (self.weighted, _, self._i, self._sum, self._count, self._step, self._k, write_i, write_v,
         self._safe_run) = K.weighting_update(
            _ZONE_CODES[zone], self._buf, self._i, self._sum, self._count, self._step, self._k, self.weighted,
            self.mode == "window", self.eval_every, self.dt, self.t_o, self._safe_run, self.n_release)
        if write_i >= 0:
            self._buf[write_i] = write_v
        return self.weighted


class LevelTwoIndicator:
    """Algorithm I (ASV): while |d_W| <= d^S_S and the AUV tag is in Omega_I, add
    sign(d_W) * C u_psi to the yaw command for t_1 (docs/paper.md R4: d_W > 0 is a wall on the right, so
    mu = +1 turns CCW, to the left, away from it).

    After each turn the loop may fire again only once ``cooldown`` has passed (a documented addition:
    back-to-back turns would spin the ASV and could swing the AUV tag out of the image).
    ``step`` returns the yaw increment for this control step.
    """

    def __init__(self, d_wall_safe: float, turn_rate: float, t_1: float, cooldown: float, dt: float) -> None:
        self.d_wall_safe, self.turn_rate = float(d_wall_safe), float(turn_rate)
        self.n_turn = max(1, round(t_1 / dt))
        self.n_cool = max(0, round(cooldown / dt))
        self.reset()

    def reset(self) -> None:
        self._left = 0  # control steps of the current turn left
        self._cool = 0
        self.mu = 0.0
        self.fired = 0

    @property
    def turning(self) -> bool:
        return self._left > 0

    def step(self, d_w: float, tag_in_integration: bool) -> float:
        inc, self._left, self._cool, self.mu, self.fired, _ = K.indicator_step(
            float(d_w), bool(tag_in_integration), self._left, self._cool, self.mu, self.fired, self.d_wall_safe,
            self.turn_rate, self.n_turn, self.n_cool, 0.0)  # Algorithm I alone (no D17 yank)
        return inc


class LambdaDetector:
    """The AUV's Level 2 cue (eq. (7) read per docs/paper.md R3), as a filtered yaw rate (issue 11).

    Keeps the fresh camera samples (new frames, not the held last detection) of the tag's relative yaw
    (the ASV heading relative to the AUV) over the last ``window``; the change over t_1 is t_1 times
    their least-squares slope. When it reaches the threshold, lambda = its sign: the ASV turned CCW
    (left) gives lambda = +1 (avoid left), CW gives -1. Gaps leave too few samples: no decision.

    Args:
        t_1, threshold, dt, lam0: As in :class:`DogWalkingConfig`.
        window, min_samples: The fit's window (s) and fewest samples.
    """

    def __init__(self, t_1: float, threshold: float, dt: float, lam0: int, window: float = 1.5,
                 min_samples: int = 4) -> None:
        self.t_1, self.window, self.min_samples = float(t_1), float(window), int(min_samples)
        self.threshold, self.dt = float(threshold), float(dt)
        self.lam0 = float(lam0)
        n = max(1, round(self.window / dt)) + 1
        self._t, self._yaw, self._ok = np.zeros(n), np.zeros(n), np.zeros(n)
        self.reset()

    def reset(self) -> None:
        self._t[:] = self._yaw[:] = self._ok[:] = 0.0
        self._i = 0
        self._step = 0
        self._last: tuple[bool, float, float, float, float] = (False, 0.0, 0.0, 0.0, 0.0)
        self.lam = self.lam0
        self.flips = 0
        self.last_change = 0.0

    def update(self, rel_yaw: float, detected: bool, x_n: float = 0.0, y_n: float = 0.0,
               age: float | None = None) -> bool:
        """Feed one control step's reading (``age``: the camera's tag_age, if it has one); returns True
        when this sample detected a turn (lambda set)."""
        has, t_last, yaw_last, x_last, y_last = self._last
        fresh, t_s = K.fresh_sample(self._step * self.dt, bool(detected), float(age or 0.0), age is not None,
                                    float(rel_yaw), float(x_n), float(y_n), has, t_last, yaw_last, x_last, y_last,
                                    self.dt)
        self._step += 1
        slot = self._i
        turn, self._i, self.lam, self.flips, self.last_change = K.lambda_update(
            t_s, float(rel_yaw), fresh, self._t, self._yaw, self._ok, slot, self.lam, self.flips,
            self.last_change, self.threshold, self.window, self.t_1, self.min_samples)
        if fresh:
            self._t[slot], self._yaw[slot], self._ok[slot] = t_s, float(rel_yaw), 1.0
            self._last = (True, t_s, float(rel_yaw), float(x_n), float(y_n))
        return turn
