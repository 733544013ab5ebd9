"""The PettingZoo ParallelEnv: a MallARD ASV (walker) guiding a BlueROV2 AUV (dog) through a tank."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, Final

import numpy as np
from gymnasium import logger, spaces
from pettingzoo import ParallelEnv

from dogwalk_env import core, noise
from dogwalk_env.config import S_CX, S_CY, S_FX, EnvConfig, pack_sensors
from dogwalk_env.physics import MODE_VELOCITY, MODE_WRENCH, bluerov2_heavy, mallard, pack
from dogwalk_env.scenarios import Scenario, load, random_scenario

AGENTS: Final[tuple[str, str]] = ("asv", "auv")
#: Controlled body-frame DoFs per agent, in action order, with their index in Fossen's order.
ACTION_DOFS: Final[Mapping[str, tuple[tuple[str, int], ...]]] = MappingProxyType({
    "asv": (("surge", 0), ("sway", 1), ("yaw", 5)),
    "auv": (("surge", 0), ("sway", 1), ("heave", 2), ("roll", 3), ("pitch", 4), ("yaw", 5)),
})
#: Observation fields per agent: (name, size), in order.
OBSERVATION_LAYOUT: Final[Mapping[str, tuple[tuple[str, int], ...]]] = MappingProxyType({
    "asv": (("tag_pixel", 2), ("tag_detected", 1), ("tag_yaw", 1), ("wall_distance", 1), ("pose", 3),
            ("velocity", 3), ("waypoint", 2), ("target", 2)),
    "auv": (("tag_pixel", 2), ("tag_detected", 1), ("tag_yaw", 1), ("sonar_range", 1), ("sonar_bearing", 1),
            ("depth", 1), ("roll", 1), ("pitch", 1), ("angular_rates", 3)),
})
OUTCOMES: Final[tuple[str, ...]] = ("success", "collision", "formation_broken", "timeout")
CONTROL_MODES: Final[Mapping[str, int]] = MappingProxyType({"velocity": MODE_VELOCITY, "wrench": MODE_WRENCH})
#: Largest |pitch| (rad) before the zyx Euler-angle kinematics become singular (Fossen 2021, eq. 2.28).
PITCH_LIMIT: Final[float] = math.radians(89.0)


class PhysicsError(RuntimeError):
    """The simulated state diverged (non-finite, or the Euler-angle singularity); the env keeps the
    last valid state."""


def _fields(agent: str) -> Mapping[str, slice]:
    out, pos = {}, 0
    for name, size in OBSERVATION_LAYOUT[agent]:
        out[name] = slice(pos, pos + size)
        pos += size
    return MappingProxyType(out)


_FIELDS: Final[Mapping[str, Mapping[str, slice]]] = MappingProxyType({a: _fields(a) for a in AGENTS})


class DogWalkParallelEnv(ParallelEnv):
    """Fully distributed cooperative obstacle avoidance: a surface robot guides an underwater robot.

    The ASV ("walker", MallARD) knows the surface path to the target and localises with its LiDAR; the
    AUV ("dog", BlueROV2 Heavy) cannot localise and sees obstacles with a forward imaging sonar. They do
    not communicate: each camera sees the other's AprilTag (the ASV's looks down, the AUV's looks up).
    Physics: Fossen's 6-DoF model of both robots (the ASV planar), thrusters with saturation, integrated
    at ``dt / substeps``; see :mod:`dogwalk_env.physics`.

    Frames: tank frame x along the length, y across, z up, surface z = 0, yaw counter-clockwise from +x.
    Body frame FLU (x forward, y left, z up); body rates p, q, r about those axes.

    ## Action space
    ``Box(-1, 1, (n,), float32)`` per agent, one entry per controlled body DoF. ``control="velocity"``
    (default): an onboard autopilot tracks the commanded body velocity, the entry times the robot's
    speed limit. ``control="wrench"``: normalised body force/torque, 1.0 is the largest wrench the
    thrusters can give in that DoF alone; the allocation scales a saturating demand down as a whole.

    | agent | idx | DoF   | velocity mode: 1.0 means | wrench mode: 1.0 means |
    |-------|-----|-------|--------------------------|------------------------|
    | asv   | 0   | surge | 0.25 m/s forward         | 14.0 N                 |
    | asv   | 1   | sway  | 0.25 m/s to the left     | 14.0 N                 |
    | asv   | 2   | yaw   | 0.8 rad/s CCW            | 5.86 N m               |
    | auv   | 0   | surge | 0.5 m/s forward          | 113 N                  |
    | auv   | 1   | sway  | 0.45 m/s to the left     | 113 N                  |
    | auv   | 2   | heave | 0.5 m/s up               | 160 N                  |
    | auv   | 3   | roll  | 0.5 rad/s                | 34.9 N m               |
    | auv   | 4   | pitch | 0.5 rad/s (nose down)    | 19.2 N m               |
    | auv   | 5   | yaw   | 1.0 rad/s CCW            | 30.2 N m               |

    ## Observation space
    ``Box(float32)`` per agent; ``observation_fields(agent)`` maps each name to its slice. Only what the
    agent's own sensors measure. A tag that is not detected reads pixel (0, 0), yaw 0, detected 0.

    | agent | idx   | field         | meaning (sensor)                                            | unit |
    |-------|-------|---------------|-------------------------------------------------------------|------|
    | asv   | 0-1   | tag_pixel     | AUV tag in the down camera, (u-cx)/cx, (v-cy)/cy; +x right (starboard), +y down (aft) | -    |
    | asv   | 2     | tag_detected  | 1 if the AUV tag is decoded                                 | -    |
    | asv   | 3     | tag_yaw       | AUV heading relative to the ASV heading (AprilTag pose)     | rad  |
    | asv   | 4     | wall_distance | signed nearest-wall distance d_W (LiDAR): < 0 wall on the left, > 0 right | m |
    | asv   | 5-7   | pose          | x, y, yaw estimate (LiDAR localisation), tank frame         | m, rad |
    | asv   | 8-10  | velocity      | body surge u, sway v (left +), yaw rate r (CCW +)            | m/s, rad/s |
    | asv   | 11-12 | waypoint      | planner's current waypoint in the ASV body frame (fwd, left) | m   |
    | asv   | 13-14 | target        | final target in the ASV body frame (fwd, left)              | m    |
    | auv   | 0-1   | tag_pixel     | ASV tag in the up camera, normalised; +x right = AUV's left, +y down = aft | - |
    | auv   | 2     | tag_detected  | 1 if the ASV tag is decoded                                 | -    |
    | auv   | 3     | tag_yaw       | ASV heading relative to the AUV heading                     | rad  |
    | auv   | 4     | sonar_range   | nearest sonar return d_O (obstacles and walls), max range if none | m |
    | auv   | 5     | sonar_bearing | bearing of that return, CCW + (left), 0 if none             | rad  |
    | auv   | 6     | depth         | pressure depth below the surface (positive down)            | m    |
    | auv   | 7     | roll          | IMU roll                                                    | rad  |
    | auv   | 8     | pitch         | IMU pitch (FLU: positive nose down)                          | rad  |
    | auv   | 9-11  | angular_rates | IMU body rates p, q, r (FLU)                                | rad/s |

    ## Rewards
    One team reward, the same for both agents, the sum of ``infos[agent]["reward_terms"]``:
    ``progress`` (weight x metres of path covered by the ASV this step), ``formation`` (per tag outside
    Omega_S, or a larger weight per tag not in view), ``effort`` (weight x sum of squared actions),
    and once at the end ``collision``, ``formation_break`` or ``success``. Weights: ``EnvConfig.reward_*``.

    ## Episode end
    Terminated on ``success`` (ASV within ``success_radius`` of the target while its camera sees the AUV
    tag), ``collision`` (either robot with a wall, the floor, an obstacle or the other robot; the AUV
    breaching the surface), or ``formation_broken`` (a tag out of view longer than ``formation_grace``,
    paper eq. formation_constraint read per ERRATA 5; off with ``terminate_on_formation_break=False``).
    Truncated at the scenario's ``time_limit`` (``timeout``). ``infos[agent]["outcome"]`` says which.

    ## Infos (analysis only; never for controllers)
    ``true_pose`` [x, y, z, roll, pitch, yaw] tank frame, ``true_velocity`` [u, v, w, p, q, r] FLU body
    frame, ``reward_terms``, ``time``, ``outcome`` (None while running), ``collision_with``,
    ``tag_visible`` and ``tag_in_safe_area`` (ground truth for the agent's camera), ``clearance`` (the
    agent's hull distance to the nearest obstacle it could hit, m), ``wall_clearance`` (m).

    Args:
        scenario: Built-in name (see ``dogwalk_env.scenarios.names()``), a YAML path, a ``Scenario``,
            or ``"random"`` for a new seeded random tank at every reset.
        control: ``"velocity"`` or ``"wrench"``.
        sensor_noise: Add sensor noise and tag dropout (levels in :class:`EnvConfig`).
        terminate_on_formation_break: End the episode when the formation breaks.
        render_mode: None, ``"rgb_array"`` or ``"human"``.
        **overrides: Any field of :class:`dogwalk_env.config.EnvConfig`.
    """

    metadata: dict[str, Any] = {
        "name": "dogwalk_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | Scenario = "case1",
        control: str = "velocity",
        sensor_noise: bool = False,
        terminate_on_formation_break: bool = True,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        unknown = sorted(set(overrides) - set(EnvConfig.field_names()))
        if unknown:
            raise TypeError(
                f"unknown keyword argument(s) {', '.join(map(repr, unknown))}; allowed: the named parameters "
                f"and EnvConfig fields {', '.join(EnvConfig.field_names())}"
            )
        if control not in CONTROL_MODES:
            raise ValueError(f"control must be one of {sorted(CONTROL_MODES)}, got {control!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.config = EnvConfig(**overrides)
        self.control = control
        self.sensor_noise = bool(sensor_noise)
        self.terminate_on_formation_break = bool(terminate_on_formation_break)
        self.render_mode = render_mode
        self._random_scenarios = isinstance(scenario, str) and scenario == "random"
        self.scenario: Scenario = (
            random_scenario(0, n_obstacles=self.config.random_obstacles) if self._random_scenarios else load(scenario)
        )
        self.vehicles = {"asv": mallard(), "auv": bluerov2_heavy()}
        self._p_asv = pack(self.vehicles["asv"])
        self._p_auv = pack(self.vehicles["auv"])
        self._sensor_params = pack_sensors(self.config)
        self._mode = CONTROL_MODES[control]
        self._episode_params = core.pack_episode(self.config, self.terminate_on_formation_break)

        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self._action_spaces = {
            a: spaces.Box(-1.0, 1.0, (len(ACTION_DOFS[a]),), dtype=np.float32) for a in AGENTS
        }
        self._observation_spaces = {a: self._make_observation_space(a) for a in AGENTS}
        self.state_space = spaces.Box(-np.inf, np.inf, (29,), dtype=np.float32)
        self._rng: np.random.Generator | None = None
        self._noise_rng: np.random.Generator | None = None
        self._noise_key = np.uint64(0)
        self._noise_buf = np.zeros(core.NOISE_DIM)
        self._scenario_rng: np.random.Generator | None = None
        self._state: np.ndarray | None = None
        self._viewer: Any = None
        self._set_scenario(self.scenario)

    # ----------------------------------------------------------------------------------------- spaces
    def _make_observation_space(self, agent: str) -> spaces.Box:
        """Finite bounds: every reading saturates as its sensor does (see core.sense)."""
        cfg, tank = self.config, self.scenario.tank
        f = _FIELDS[agent]
        lo = np.zeros(sum(n for _, n in OBSERVATION_LAYOUT[agent]), dtype=np.float32)
        hi = np.zeros_like(lo)

        def bound(name: str, low: Any, high: Any) -> None:
            lo[f[name]], hi[f[name]] = low, high

        bound("tag_pixel", -1.0, 1.0)
        bound("tag_detected", 0.0, 1.0)
        bound("tag_yaw", -np.pi, np.pi)
        if agent == "asv":
            reach = math.hypot(tank.length, tank.width)
            bound("wall_distance", -cfg.lidar_max_range, cfg.lidar_max_range)
            bound("pose", [0.0, 0.0, -np.pi], [tank.length, tank.width, np.pi])
            v, r = core.VELOCITY_LIMIT, core.RATE_LIMIT
            bound("velocity", [-v, -v, -r], [v, v, r])
            bound("waypoint", -reach, reach)
            bound("target", -reach, reach)
        else:
            half = math.radians(cfg.sonar_hfov_deg) / 2
            bound("sonar_range", cfg.sonar_min_range, cfg.sonar_max_range)
            bound("sonar_bearing", -half, half)
            bound("depth", 0.0, tank.depth)
            bound("roll", -np.pi, np.pi)
            bound("pitch", -np.pi, np.pi)
            bound("angular_rates", -core.RATE_LIMIT, core.RATE_LIMIT)
        return spaces.Box(lo, hi, dtype=np.float32)

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation space (the same object every call)."""
        return self._observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> spaces.Box:
        """The agent's action space (the same object every call)."""
        return self._action_spaces[self._check_agent(agent)]

    def observation_fields(self, agent: str) -> Mapping[str, slice]:
        """Ordered mapping from observation field name to its slice in the agent's observation."""
        return _FIELDS[self._check_agent(agent)]

    def _check_agent(self, agent: str) -> str:
        if agent not in AGENTS:
            raise KeyError(f"unknown agent {agent!r}; agents are {list(AGENTS)}")
        return agent

    # ------------------------------------------------------------------------------------------ reset
    def _set_scenario(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._obstacles = np.ascontiguousarray(scenario.obstacle_array(), dtype=np.float64)
        self._tank = np.array([scenario.tank.length, scenario.tank.width, scenario.tank.depth])
        self._path = np.array(scenario.path, dtype=np.float64).reshape(-1, 2)
        self._target = self._path[-1].copy()
        self._current = np.array(scenario.current, dtype=np.float64)
        self._rest = core.path_tables(self._path)  # path length left after each waypoint

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Start an episode at the scenario's start poses; ``seed`` seeds the one generator of the env."""
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
            self._noise_rng, self._scenario_rng = self._rng.spawn(2)
            self._noise_key = noise.first_key(self._noise_rng)
        if self._random_scenarios:
            self._set_scenario(random_scenario(self._scenario_rng, n_obstacles=self.config.random_obstacles))
        sc = self.scenario
        state = np.zeros((2, core.STATE_DIM))
        state[core.ASV, core.ETA : core.NU] = np.array([sc.asv.x, sc.asv.y, 0.0, 0.0, 0.0, sc.asv.yaw]) * core._SIGN
        state[core.AUV, core.ETA : core.NU] = np.array([sc.auv.x, sc.auv.y, sc.auv.z, 0.0, 0.0, sc.auv.yaw]) * core._SIGN
        self._state = state
        self.agents = list(AGENTS)
        self._time = 0.0
        self._waypoint = 0
        self._unseen_asv = self._unseen_auv = 0.0
        # Every episode gets the next noise key; its rows are drawn in the kernels (dogwalk_env.noise).
        self._noise_key = np.uint64(noise.next_key(self._noise_key))
        self._noise_row = 0
        self._outcome: str | None = None
        self._trail = {a: deque(maxlen=self.config.trail_length) for a in AGENTS}
        obs, aux = self._sense()
        self._last_aux = aux
        self._waypoint, self._dist_to_go = core.episode_start(
            aux, obs["asv"], self._path, self._rest, self._episode_params)
        self._record_trail(aux)
        infos = self._infos(aux, dict.fromkeys(core.REWARD_TERMS, 0.0), "none", "none")
        if self.render_mode == "human":
            self.render()
        return obs, infos

    # ------------------------------------------------------------------------------------------- step
    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Apply one action per live agent for ``dt`` seconds; returns PettingZoo's five dicts."""
        if self._state is None:
            raise RuntimeError("step() called before reset(); call reset() first")
        if not self.agents:
            raise RuntimeError(
                f"the episode has ended (outcome: {self._outcome}); call reset() to start a new one"
            )
        command = self._decode_actions(actions)
        cfg = self.config
        noisy = self.sensor_noise
        new_state, status, robot, obs_asv, obs_auv, aux = core.step(
            self._state, command, self._mode, self._p_asv, self._p_auv, cfg.substeps, cfg.dt / cfg.substeps,
            self._current, PITCH_LIMIT, self._sensor_params, self._obstacles, self._tank,
            self._path[self._waypoint], self._target, self._noise() if noisy else _NO_NOISE, noisy,
        )
        if status != core.STATUS_OK:
            self._raise_physics_error(new_state, status, robot)
        self._state = new_state
        self._noise_row += 1  # only a step that happened uses up its noise row (as the batched env)
        obs = {"asv": obs_asv, "auv": obs_auv}
        self._last_aux = aux
        # Rewards, episode ends and the ASV planner: one compiled kernel shared with the batched env.
        (terms_arr, reward, code, self._time, self._unseen_asv, self._unseen_auv, self._waypoint,
         self._dist_to_go) = core.episode_step(
            aux, command, obs_asv, self._path, self._rest, self._episode_params, self.scenario.time_limit,
            self._time, self._unseen_asv, self._unseen_auv, self._waypoint, self._dist_to_go)
        terms = dict(zip(core.REWARD_TERMS, terms_arr.tolist()))
        coll_asv, coll_auv = int(aux[core.X_ASV_COLL]), int(aux[core.X_AUV_COLL])
        terminated = code in (core.OUTCOME_SUCCESS, core.OUTCOME_COLLISION, core.OUTCOME_FORMATION_BROKEN)
        truncated = code == core.OUTCOME_TIMEOUT
        if code != core.OUTCOME_RUNNING:
            self._outcome = OUTCOMES[code]
        self._record_trail(aux)
        infos = self._infos(aux, terms, core.COLLISION_NAMES[coll_asv], core.COLLISION_NAMES[coll_auv])
        rewards = {"asv": reward, "auv": reward}
        terminations = {"asv": terminated, "auv": terminated}
        truncations = {"asv": truncated, "auv": truncated}
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def _decode_actions(self, actions: Mapping[str, Any]) -> np.ndarray:
        """Validate and clip the actions; [2, 6] commands in Fossen DoF order (FLU)."""
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict {{agent: action}} for agents {self.agents}, got {type(actions).__name__}")
        if len(actions) != 2 or "asv" not in actions or "auv" not in actions:
            unknown = [k for k in actions if k not in self.agents]
            if unknown:
                raise ValueError(f"unknown agent key(s) {unknown} in actions; live agents are {self.agents}")
            missing = [a for a in self.agents if a not in actions]
            raise ValueError(f"missing action for agent {missing[0]!r}; every live agent {self.agents} needs one")
        command = np.zeros((2, 6))
        for k, agent in enumerate(AGENTS):
            dofs = ACTION_DOFS[agent]
            raw = actions[agent]
            try:
                a = np.asarray(raw, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"action for agent {agent!r} must be a numeric array of shape ({len(dofs)},): {exc}") from None
            if a.shape != (len(dofs),):
                raise ValueError(
                    f"action for agent {agent!r} must have shape ({len(dofs)},) for "
                    f"({', '.join(n for n, _ in dofs)}), got shape {a.shape}"
                )
            row = command[k]
            for i, value in enumerate(a.tolist()):
                if not math.isfinite(value):
                    raise ValueError(
                        f"action for agent {agent!r} element {i} ({dofs[i][0]}) is {value}; "
                        "actions must be finite, in [-1, 1]"
                    )
                row[dofs[i][1]] = -1.0 if value < -1.0 else (1.0 if value > 1.0 else value)
        return command

    def _raise_physics_error(self, new_state: np.ndarray, status: int, robot: int) -> None:
        agent = AGENTS[robot]
        row = new_state[robot]
        if status == core.STATUS_NONFINITE:
            raise PhysicsError(
                f"the {agent} state became non-finite at t={self._time:.2f} s (eta={row[:6]}, nu={row[6:12]}); "
                "the previous state is kept"
            )
        raise PhysicsError(
            f"the {agent} pitched to {math.degrees(row[core.ETA + 4]):.1f} deg at t={self._time:.2f} s: the zyx "
            "Euler-angle kinematics (Fossen 2021, eq. 2.28) are singular at +-90 deg; the previous state is kept"
        )

    def _noise(self) -> np.ndarray:
        """This episode's noise row for the current reading (:func:`dogwalk_env.noise.noise_row_into`);
        the caller moves ``_noise_row`` on once the reading is kept."""
        noise.noise_row_into(self._noise_key, self._noise_row, core.N_NORMALS, self._noise_buf)
        return self._noise_buf

    # ------------------------------------------------------------------------------------- internals
    def _sense(self) -> tuple[dict[str, np.ndarray], np.ndarray]:
        noisy = self.sensor_noise
        obs_asv, obs_auv, aux = core.sense(
            self._state, self._sensor_params, self._obstacles, self._tank, self._path[self._waypoint], self._target,
            self._noise() if noisy else _NO_NOISE, noisy,
        )
        self._noise_row += 1
        return {"asv": obs_asv, "auv": obs_auv}, aux

    def _infos(self, aux: np.ndarray, terms: dict[str, float], coll_asv: str, coll_auv: str) -> dict[str, dict]:
        infos = {}
        for k, agent in enumerate(AGENTS):
            pose = core.X_ASV_POSE if k == 0 else core.X_AUV_POSE
            vel = core.X_ASV_VEL if k == 0 else core.X_AUV_VEL
            infos[agent] = {
                "true_pose": aux[pose : pose + 6].copy(),
                "true_velocity": aux[vel : vel + 6].copy(),
                "reward_terms": dict(terms),
                "time": self._time,
                "outcome": self._outcome,
                "collision_with": coll_asv if k == 0 else coll_auv,
                "tag_visible": bool(aux[core.X_ASV_SEES + k] > 0.5),
                "tag_in_safe_area": bool(aux[core.X_ASV_SAFE + k] > 0.5),
                "clearance": float(aux[core.X_ASV_CLEAR if k == 0 else core.X_AUV_CLEAR]),
                "wall_clearance": float(aux[core.X_ASV_WALL if k == 0 else core.X_AUV_WALL]),
                "waypoint_index": self._waypoint,
            }
        return infos

    def _record_trail(self, aux: np.ndarray) -> None:
        self._trail["asv"].append(aux[core.X_ASV_POSE : core.X_ASV_POSE + 3].copy())
        self._trail["auv"].append(aux[core.X_AUV_POSE : core.X_AUV_POSE + 3].copy())

    # ----------------------------------------------------------------------------------------- global
    def state(self) -> np.ndarray:
        """Global state for centralised critics (float32 [29]): ASV pose (6), ASV body velocity (6), AUV
        pose (6), AUV body velocity (6), target xy (2), current waypoint xy (2), time (1). Tank/FLU frames."""
        if self._state is None:
            raise RuntimeError("state() called before reset()")
        aux = self._last_aux
        return np.concatenate([
            aux[core.X_ASV_POSE : core.X_AUV_VEL + 6], self._target, self._path[self._waypoint], [self._time]
        ]).astype(np.float32)

    @property
    def time(self) -> float:
        """Simulated time since reset (s)."""
        return self._time

    @property
    def outcome(self) -> str | None:
        """How the episode ended, or None while it runs."""
        return self._outcome

    # ------------------------------------------------------------------------------------------ render
    def render(self) -> np.ndarray | None:
        """Top-down and side view as an RGB array (``rgb_array``), or shown in a window (``human``)."""
        if self.render_mode is None:
            logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._state is None:
            raise RuntimeError("render() called before reset()")
        from dogwalk_env.render import HumanViewer, render_rgb

        rgb = render_rgb(self._render_frame())
        if self.render_mode == "rgb_array":
            return rgb
        if self._viewer is None:
            self._viewer = HumanViewer()
        self._viewer.show(rgb)
        return None

    def _render_frame(self) -> Any:
        from dogwalk_env.render import RenderFrame
        from dogwalk_env.sensors import sonar_nearest

        aux, cfg = self._last_aux, self.config
        asv = aux[core.X_ASV_POSE : core.X_ASV_POSE + 6]
        auv = aux[core.X_AUV_POSE : core.X_AUV_POSE + 6]
        hfov = math.radians(cfg.sonar_hfov_deg)
        _, _, ranges = sonar_nearest(auv, core.SONAR_OFFSET, cfg.sonar_beams, hfov, math.radians(cfg.sonar_vfov_deg),
                                     cfg.sonar_min_range, cfg.sonar_max_range, self._obstacles, self._tank[0], self._tank[1])
        c, s = math.cos(auv[5]), math.sin(auv[5])
        origin = auv[:3] + np.array([c * core.SONAR_OFFSET[0] - s * core.SONAR_OFFSET[1],
                                     s * core.SONAR_OFFSET[0] + c * core.SONAR_OFFSET[1], core.SONAR_OFFSET[2]])
        return RenderFrame(
            tank=tuple(self._tank),
            obstacles=self._obstacles,
            path=self._path,
            asv_pose=asv.copy(),
            auv_pose=auv.copy(),
            asv_trail=np.array(self._trail["asv"])[:, :2],
            auv_trail=np.array(self._trail["auv"]),
            asv_footprint=self._footprint(asv, core.ASV_CAMERA_OFFSET, "asv", auv[2] + core.AUV_TAG_OFFSET[2]),
            auv_footprint=self._footprint(auv, core.AUV_CAMERA_OFFSET, "auv", core.ASV_TAG_OFFSET[2]),
            sonar_origin=origin,
            sonar_bearings=auv[5] + np.linspace(-hfov / 2, hfov / 2, cfg.sonar_beams),
            sonar_ranges=np.asarray(ranges),
            sonar_max_range=cfg.sonar_max_range,
            asv_sees_tag=bool(aux[core.X_ASV_SEES] > 0.5),
            auv_sees_tag=bool(aux[core.X_AUV_SEES] > 0.5),
            time=self._time,
            status=self._outcome or "running",
        )

    def _footprint(self, pose: np.ndarray, offset: np.ndarray, agent: str, plane_z: float) -> np.ndarray:
        """Corners (xy) where the camera's image corners meet the horizontal plane z = plane_z."""
        from dogwalk_env.geometry import rot_world_from_body
        from dogwalk_env.sensors import ASV_CAMERA_AXES, AUV_CAMERA_AXES

        axes = ASV_CAMERA_AXES if agent == "asv" else AUV_CAMERA_AXES
        r = rot_world_from_body(pose[3], pose[4], pose[5]) @ axes
        cam = pose[:3] + rot_world_from_body(pose[3], pose[4], pose[5]) @ offset
        sp = self._sensor_params
        fx, cx, cy = sp[S_FX], sp[S_CX], sp[S_CY]
        corners = []
        for u, v in ((0.0, 0.0), (2 * cx, 0.0), (2 * cx, 2 * cy), (0.0, 2 * cy)):
            d = r @ np.array([(u - cx) / fx, (v - cy) / fx, 1.0])
            t = (plane_z - cam[2]) / d[2] if abs(d[2]) > 1e-9 else 0.0
            corners.append(cam[:2] + max(t, 0.0) * d[:2])
        return np.array(corners)

    def close(self) -> None:
        """Close the human-mode window, if any."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


_NO_NOISE: Final[np.ndarray] = np.zeros(core.NOISE_DIM)  # writable: numba compiles one specialisation
