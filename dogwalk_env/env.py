"""The PettingZoo ParallelEnv: a MallARD ASV (walker) guiding a BlueROV2 AUV (dog) through a tank."""

from __future__ import annotations

import math
import textwrap
from collections import deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

import numpy as np
from gymnasium import logger, spaces
from pettingzoo import ParallelEnv

from dogwalk_env import noise
from dogwalk_env.checks import check_flag, real_array
from dogwalk_env.config import EnvConfig, pack_episode, pack_sensors
from dogwalk_env.engine import envstep, scoring, tank
from dogwalk_env.engine.structs import Physics, Scene
from dogwalk_env.engine.tank import PITCH_LIMIT
from dogwalk_env.layout import (
    ACTION_DOFS,
    AGENTS,
    ASV,
    AUV,
    COLLISION_NAMES,
    ETA,
    OBSERVATIONS,
    OUTCOME_COLLISION,
    OUTCOME_FORMATION_BROKEN,
    OUTCOME_RUNNING,
    OUTCOME_SUCCESS,
    OUTCOME_TIMEOUT,
    OUTCOMES,
    REWARD_TERMS,
    X_ASV_POSE,
    X_ASV_VEL,
    X_AUV_POSE,
    X_AUV_VEL,
    X_CLEARANCE,
    X_COLLISION,
    X_TAG_SAFE,
    X_TAG_SEEN,
    X_WALL_CLEARANCE,
    observation_bounds,
    observation_table,
)
from dogwalk_env.physics import MODE_VELOCITY, MODE_WRENCH, VehicleModel, bluerov2_heavy, mallard, pack
from dogwalk_env.physics.actuation import MODE_VELOCITY_HONEST, MODE_VELOCITY_HONEST_DVL
from dogwalk_env.scenarios import Scenario, ScenarioError, load, names, random_scenario
from dogwalk_env.scenarios.files import YAML_SUFFIXES

__all__ = ["ACTION_DOFS", "AGENTS", "CONTROL_MODES", "OUTCOMES", "PITCH_LIMIT", "DogWalkParallelEnv", "PhysicsError",
           "check_keywords", "check_seed", "make_physics", "make_scene"]

CONTROL_MODES: Final[Mapping[str, int]] = MappingProxyType({"velocity": MODE_VELOCITY, "wrench": MODE_WRENCH})
_FIELDS: Final[Mapping[str, Mapping[str, slice]]] = MappingProxyType({a: OBSERVATIONS[a].slices for a in AGENTS})


def check_scenario_name(value: str) -> None:
    """ScenarioError naming every form the env takes, for a string that is none of them (a built-in
    name, a .yaml/.yml path, "random"); the CLI's random families (``random:1+current``) are named with
    their env equivalent."""
    if value in names() or Path(value).suffix.lower() in YAML_SUFFIXES:
        return
    forms = (f"a built-in name ({', '.join(names())}), a path to a {'/'.join(YAML_SUFFIXES)} file, 'random' (a new "
             "random tank at every reset; random_obstacles=(MIN, MAX) sets its obstacles) or a Scenario")
    if value.startswith("random"):
        raise ScenarioError("scenario", f"{value!r} is a dogwalk CLI family, not an env scenario: the env takes {forms}; "
                            "dogwalk.families.scenario_for(family, seed, i) builds that family's tank i as a Scenario")
    raise ScenarioError("scenario", f"unknown scenario {value!r}: give {forms}")


class PhysicsError(RuntimeError):
    """The simulated state diverged (non-finite, or the Euler-angle singularity); the env keeps the
    last valid state."""


def make_physics(vehicles: Mapping[str, VehicleModel], control: str, config: EnvConfig) -> Physics:
    """The kernels' :class:`~dogwalk_env.engine.structs.Physics` of an env's vehicles, control mode and timing."""
    mode = int(CONTROL_MODES[control])
    if config.preset == "honest" and mode == MODE_VELOCITY:
        # Loops on onboard sensors only: the ASV on its localisation estimate, the AUV on its DVL or
        # without one (physics.actuation).
        mode = MODE_VELOCITY_HONEST_DVL if config.dvl else MODE_VELOCITY_HONEST
    return Physics(pack(vehicles["asv"]), pack(vehicles["auv"]), mode, int(config.substeps),
                   config.dt / config.substeps, PITCH_LIMIT)


def make_scene(scenario: Scenario) -> Scene:
    """The kernels' :class:`~dogwalk_env.engine.structs.Scene` of a scenario (float64, C-contiguous)."""
    path = np.array(scenario.path, dtype=np.float64).reshape(-1, 2)
    asv, auv = scenario.asv, scenario.auv
    return Scene(
        obstacles=np.ascontiguousarray(scenario.obstacle_array(), dtype=np.float64),
        tank=np.array([scenario.tank.length, scenario.tank.width, scenario.tank.depth]),
        path=path,
        rest=scoring.path_tables(path),  # path length left after each waypoint
        current=np.array(scenario.current, dtype=np.float64),
        start=np.array([[asv.x, asv.y, 0.0, 0.0, 0.0, asv.yaw], [auv.x, auv.y, auv.z, 0.0, 0.0, auv.yaw]]),
        time_limit=float(scenario.time_limit),
    )


ENV_PARAMETERS: Final = ("scenario", "control", "sensor_noise", "terminate_on_formation_break", "render_mode")


def check_keywords(owner: str, given: Mapping[str, Any], own: Sequence[str]) -> None:
    """TypeError unless every key of ``given`` is an EnvConfig field or among ``own`` (the caller's named
    parameters, listed in the message so that a wrapper's misspelt argument is named with the wrapper's)."""
    unknown = sorted(set(given) - set(own) - set(EnvConfig.field_names()))
    if unknown:
        raise TypeError(f"unknown keyword argument(s) {', '.join(map(repr, unknown))} for {owner}; allowed: "
                        f"{', '.join(own)}, and the EnvConfig fields {', '.join(EnvConfig.field_names())}")


def check_seed(seed: object, name: str = "seed") -> None:
    """ValueError naming ``name`` unless ``seed`` is None, an integer >= 0 or a numpy SeedSequence (what
    ``numpy.random.default_rng`` takes; the batched env seeds its tanks' envs with SeedSequences)."""
    if seed is None or isinstance(seed, np.random.SeedSequence):
        return
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{name} must be None or an integer >= 0, got {seed!r}")


def check_options(options: object) -> None:
    """ValueError unless reset's ``options`` is None or a dict (Gymnasium's and PettingZoo's type)."""
    if options is not None and not isinstance(options, dict):
        raise ValueError(f"options must be None or a dict, got {type(options).__name__} {options!r}")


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

    | agent | idx | DoF   | velocity mode: 1.0 means | wrench mode: 1.0 means (honest; ideal) |
    |-------|-----|-------|--------------------------|----------------------------------------|
    | asv   | 0   | surge | 0.25 m/s forward         | 14.0 N                                 |
    | asv   | 1   | sway  | 0.25 m/s to the left     | 14.0 N                                 |
    | asv   | 2   | yaw   | 0.8 rad/s CCW            | 5.86 N m                               |
    | auv   | 0   | surge | 0.5 m/s forward          | 97.6 N; 113 N                          |
    | auv   | 1   | sway  | 0.45 m/s to the left     | 97.6 N; 113 N                          |
    | auv   | 2   | heave | 0.5 m/s up               | 138 N; 160 N                           |
    | auv   | 3   | roll  | 0.5 rad/s                | 30.1 N m; 34.9 N m                     |
    | auv   | 4   | pitch | 0.5 rad/s (nose down)    | 16.6 N m; 19.2 N m                     |
    | auv   | 5   | yaw   | 1.0 rad/s CCW            | 26.1 N m; 30.2 N m                     |

    Honest: the T200's reverse thrust binds (``env.vehicles["auv"].wrench_max`` gives the values in use).

    ## Observation space
    ``Box(float32)`` per agent; ``observation_fields(agent)`` maps each name to its slice. Only what the
    agent's own sensors measure. A tag that is not detected reads detected 0; its pixel and yaw read
    (0, 0) and 0 under ``ideal``, and under ``honest`` hold the last decoded frame (0 before the first),
    with ``tag_age`` saying how old it is.
    The fields are defined once, in :mod:`dogwalk_env.layout`:

    {observation_table}

    ## Rewards
    One team reward, the same for both agents, the sum of ``infos[agent]["reward_terms"]``:
    ``progress`` (weight x metres of path covered by the ASV this step), ``formation`` (per tag outside
    Omega_S, or a larger weight per tag not in view), ``effort`` (weight x sum of squared actions),
    and once at the end ``collision``, ``formation_break`` or ``success``. Weights: ``EnvConfig.reward_*``.

    ## Episode end
    Terminated on ``success`` (ASV within ``success_radius`` of the target while its camera sees the AUV
    tag), ``collision`` (either robot with a wall, the floor, an obstacle or the other robot; the AUV
    breaching the surface), or ``formation_broken`` (a tag out of view longer than ``formation_grace``,
    paper eq. (8) read per docs/paper.md R5; off with ``terminate_on_formation_break=False``).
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
        check_keywords("parallel_env", overrides, ENV_PARAMETERS)
        if control not in CONTROL_MODES:
            raise ValueError(f"control must be one of {sorted(CONTROL_MODES)}, got {control!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        check_flag("sensor_noise", sensor_noise)
        check_flag("terminate_on_formation_break", terminate_on_formation_break)
        self.config = EnvConfig(**overrides)
        # Frames come once per control step: a video tool (Gymnasium's RecordVideo) plays them in real time.
        fps = 1.0 / self.config.dt
        self.metadata = dict(type(self).metadata, render_fps=round(fps) if math.isclose(fps, round(fps)) else fps)
        self.control = control
        self.sensor_noise = bool(sensor_noise)
        self.terminate_on_formation_break = bool(terminate_on_formation_break)
        self.render_mode = render_mode
        self._random_scenarios = isinstance(scenario, str) and scenario == "random"
        if isinstance(scenario, str) and not self._random_scenarios:
            check_scenario_name(scenario)
        self.scenario: Scenario = (
            random_scenario(0, n_obstacles=self.config.random_obstacles) if self._random_scenarios else load(scenario)
        )
        # "honest": the BlueROV2's T200s with their asymmetric forward/reverse thrust and, with
        # thrust_curve "linear", their thrust-command curve (docs/model.md M1.6).
        honest = self.config.preset == "honest"
        self.vehicles = {"asv": mallard(), "auv": bluerov2_heavy(
            t200=honest, thrust_curve=self.config.thrust_curve if honest else "inverted",
            heave_from_pressure=honest and self.config.heave_feedback == "pressure")}
        self._physics = make_physics(self.vehicles, control, self.config)
        self._sensor_params = pack_sensors(self.config)
        self._episode_params = pack_episode(self.config, self.terminate_on_formation_break)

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
        self._scenario_rng: np.random.Generator | None = None
        self._state: np.ndarray | None = None
        self._viewer: Any = None
        self._set_scenario(self.scenario)
        if render_mode == "human":  # no display, no matplotlib: refused here, before any state exists
            from dogwalk_env.render import HumanViewer

            self._viewer = HumanViewer()

    # ----------------------------------------------------------------------------------------- spaces
    def _make_observation_space(self, agent: str) -> spaces.Box:
        """Finite bounds: every reading saturates as its sensor does (layout.observation_bounds)."""
        return spaces.Box(*observation_bounds(agent, self.config, self.scenario.tank), dtype=np.float32)

    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation space (the same object every call)."""
        return self._observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> spaces.Box:
        """The agent's action space (the same object every call)."""
        return self._action_spaces[self._check_agent(agent)]

    @property
    def observation_spaces(self) -> dict[str, spaces.Box]:
        """``{agent: observation_space(agent)}``, the attribute PettingZoo's ``ParallelEnv`` declares."""
        return dict(self._observation_spaces)

    @property
    def action_spaces(self) -> dict[str, spaces.Box]:
        """``{agent: action_space(agent)}``, the attribute PettingZoo's ``ParallelEnv`` declares."""
        return dict(self._action_spaces)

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
        self._scene = make_scene(scenario)

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Start an episode at the scenario's start poses; ``seed`` seeds the one generator of the env.
        ``options`` is taken and unused (PettingZoo's API test passes one): the scenario and the config are
        the constructor's."""
        check_seed(seed)
        check_options(options)
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed)
            self._noise_rng, self._scenario_rng = self._rng.spawn(2)
            self._noise_key = noise.first_key(self._noise_rng)
        if self._random_scenarios:
            self._set_scenario(random_scenario(self._scenario_rng, n_obstacles=self.config.random_obstacles))
        self.agents = list(AGENTS)
        # Every episode gets the next noise key; its rows are drawn in the kernels (dogwalk_env.noise).
        self._noise_key = np.uint64(noise.next_key(self._noise_key))
        self._outcome: str | None = None
        self._trail = {a: deque(maxlen=self.config.trail_length) for a in AGENTS}
        # Plain tuples cross into the kernels fastest (engine.structs).
        self._state, obs_asv, obs_auv, aux, self._episode, self._camera = envstep.reset(
            self._sensor_params, tuple(self._scene), self._episode_params, self._noise_key, self.sensor_noise)
        self._noise_row = 1  # the first reading used row 0
        obs = {"asv": obs_asv, "auv": obs_auv}
        self._last_aux = aux
        self._record_trail(aux)
        infos = self._infos(aux, dict.fromkeys(REWARD_TERMS, 0.0), "none", "none")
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
        # Physics, sensing, rewards, episode ends and the ASV planner: one compiled call, the per-tank
        # step of the batched env too. Plain tuples cross into the kernels fastest (engine.structs).
        (new_state, status, robot, obs_asv, obs_auv, aux, terms_arr, reward, code, episode, camera) = envstep.step(
            self._state, command, tuple(self._physics), self._sensor_params, tuple(self._scene), self._episode_params,
            tuple(self._episode), self._noise_key, self._noise_row, self.sensor_noise, self._camera)
        if status != tank.STATUS_OK:
            self._raise_physics_error(new_state, status, robot)
        self._state = new_state
        self._noise_row += 1  # only a step that happened uses up its noise row (as the batched env)
        self._episode = episode
        self._camera = camera  # the cameras' memory (engine.camera): held detections, frames in flight
        obs = {"asv": obs_asv, "auv": obs_auv}
        self._last_aux = aux
        terms = dict(zip(REWARD_TERMS, terms_arr.tolist()))
        coll_asv, coll_auv = int(aux[X_COLLISION + ASV]), int(aux[X_COLLISION + AUV])
        terminated = code in (OUTCOME_SUCCESS, OUTCOME_COLLISION, OUTCOME_FORMATION_BROKEN)
        truncated = code == OUTCOME_TIMEOUT
        if code != OUTCOME_RUNNING:
            self._outcome = OUTCOMES[code]
        self._record_trail(aux)
        infos = self._infos(aux, terms, COLLISION_NAMES[coll_asv], COLLISION_NAMES[coll_auv])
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
                a = real_array(raw)
            except ValueError as exc:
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
        if status == tank.STATUS_NONFINITE:
            raise PhysicsError(
                f"the {agent} state became non-finite at t={self.time:.2f} s (eta={row[:6]}, nu={row[6:12]}); "
                "the previous state is kept"
            )
        raise PhysicsError(
            f"the {agent} pitched to {math.degrees(row[ETA + 4]):.1f} deg at t={self.time:.2f} s: the zyx "
            "Euler-angle kinematics (Fossen 2021, eq. 2.28) are singular at +-90 deg; the previous state is kept"
        )

    # ------------------------------------------------------------------------------------- internals
    def _infos(self, aux: np.ndarray, terms: dict[str, float], coll_asv: str, coll_auv: str) -> dict[str, dict]:
        infos = {}
        episode = self._episode
        for k, agent in enumerate(AGENTS):
            pose = X_ASV_POSE if k == ASV else X_AUV_POSE
            vel = X_ASV_VEL if k == ASV else X_AUV_VEL
            infos[agent] = {
                "true_pose": aux[pose : pose + 6].copy(),
                "true_velocity": aux[vel : vel + 6].copy(),
                "reward_terms": dict(terms),
                "time": episode.time,
                "outcome": self._outcome,
                "collision_with": coll_asv if k == ASV else coll_auv,
                "tag_visible": bool(aux[X_TAG_SEEN + k] > 0.5),
                "tag_in_safe_area": bool(aux[X_TAG_SAFE + k] > 0.5),
                "clearance": float(aux[X_CLEARANCE + k]),
                "wall_clearance": float(aux[X_WALL_CLEARANCE + k]),
                "waypoint_index": episode.waypoint,
            }
        return infos

    def _record_trail(self, aux: np.ndarray) -> None:
        self._trail["asv"].append(aux[X_ASV_POSE : X_ASV_POSE + 3].copy())
        self._trail["auv"].append(aux[X_AUV_POSE : X_AUV_POSE + 3].copy())

    # ----------------------------------------------------------------------------------------- global
    def state(self) -> np.ndarray:
        """Global state for centralised critics (float32 [29]): ASV pose (6), ASV body velocity (6), AUV
        pose (6), AUV body velocity (6), target xy (2), current waypoint xy (2), time (1). Tank/FLU frames."""
        if self._state is None:
            raise RuntimeError("state() called before reset()")
        aux, path, episode = self._last_aux, self._scene.path, self._episode
        return np.concatenate([
            aux[X_ASV_POSE : X_ASV_POSE + 6], aux[X_ASV_VEL : X_ASV_VEL + 6], aux[X_AUV_POSE : X_AUV_POSE + 6],
            aux[X_AUV_VEL : X_AUV_VEL + 6], path[-1], path[episode.waypoint], [episode.time]
        ]).astype(np.float32)

    @property
    def time(self) -> float:
        """Simulated time since reset (s)."""
        if self._state is None:
            raise RuntimeError("time read before reset(); call reset() first")
        return self._episode.time

    @property
    def outcome(self) -> str | None:
        """How the episode ended, or None while it runs."""
        if self._state is None:
            raise RuntimeError("outcome read before reset(); call reset() first")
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
        from dogwalk_env.render.snapshot import tank_frame

        return tank_frame(self._scene, self.config, self._sensor_params, self._last_aux, self._trail["asv"],
                          self._trail["auv"], self.time, self._outcome or "running")

    def close(self) -> None:
        """Close the human-mode window, if any."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


# The observation table is the layout's (one definition of every field).
DogWalkParallelEnv.__doc__ = (DogWalkParallelEnv.__doc__ or "").replace(
    "    {observation_table}", textwrap.indent(observation_table(), "    "))
