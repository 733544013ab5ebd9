"""The dog walking task as RLlib (new API stack) multi-agent envs: one tank, and N tanks per call.

- :class:`DogWalkMultiAgentEnv`: one tank as an RLlib ``MultiAgentEnv`` (passes RLlib's
  ``check_multiagent_environments``), for RLlib's stock ``MultiAgentEnvRunner``. Unlike RLlib's
  ``ParallelPettingZooEnv`` wrapper it ends episodes team-wide (:func:`team_ends`).
- :class:`BatchedDogWalkVectorEnv`: N tanks of :class:`dogwalk_env.batched.BatchedDogWalkEnv` behind
  RLlib's ``VectorMultiAgentEnv`` interface, stepped in one compiled call on per-agent ``[N, ...]``
  arrays, auto-reset in the same step. :class:`dogwalk_baselines.rllib.env_runner.BatchedEnvRunner`
  samples from it.

Both give each robot its own spaces: its observation normalised from its Box bounds to [-1, 1]
(:func:`dogwalk_policies.learned.normalize_observation`, as every learned policy of the project reads
it) and its own action Box. With ``global_state=True`` (MAPPO) each robot's observation is
``Dict(obs=own, state=global)``, where ``state`` is the ground truth of
:meth:`dogwalk_env.env.DogWalkParallelEnv.state` scaled to [-1, 1] (:func:`normalize_state`); it is for
the centralised critic only (:class:`dogwalk_policies.team_module.TeamPPOModule` never gives it to the
actor). The one team reward goes to both robots.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from ray.rllib.env.multi_agent_env import MultiAgentEnv
from ray.rllib.env.vector.vector_multi_agent_env import VectorMultiAgentEnv

from dogwalk_env.batched import BatchedDogWalkEnv
from dogwalk_env.env import AGENTS, DogWalkParallelEnv
from dogwalk_env.scenarios import Scenario, load
from dogwalk_policies.learned import normalize_observation

#: Entries of the global state (dogwalk_env.env.DogWalkParallelEnv.state): poses and FLU body velocities
#: of both robots, target xy, current waypoint xy, time.
STATE_DIM = 29
#: Speeds that map to 1 in the scaled state (m/s and rad/s; faster saturates).
_LIN_SCALE, _ANG_SCALE = 0.5, 1.0


def team_ends(terminated: Mapping[str, bool], truncated: Mapping[str, bool]) -> tuple[dict, dict]:
    """RLlib's terminateds/truncateds dicts for a team that ends together.

    The episode ends for both robots when either robot's end condition fires. A terminal outcome of
    either (collision, formation break, success) makes it terminated for both (the team's MDP ended:
    nothing to bootstrap); otherwise a time limit truncates both. Exactly one ``__all__`` is True at
    the end, so RLlib's episode ends (RLlib's PettingZoo wrapper sets ``__all__`` per dict as
    ``all(...)``, and a robot terminated beside one truncated then never ends).
    """
    term = any(bool(v) for k, v in terminated.items() if k != "__all__")
    trunc = (not term) and any(bool(v) for k, v in truncated.items() if k != "__all__")
    agents = [a for a in {*terminated, *truncated} if a != "__all__"]
    return ({**{a: term for a in agents}, "__all__": term}, {**{a: trunc for a in agents}, "__all__": trunc})


def state_space() -> gym.spaces.Box:
    """The scaled global state's space."""
    return gym.spaces.Box(-1.0, 1.0, (STATE_DIM,), dtype=np.float32)


def normalize_state(raw: np.ndarray, tank: np.ndarray, time_limit: np.ndarray) -> np.ndarray:
    """Scale raw global states ``[N, 29]`` (tank frame, FLU) to [-1, 1]: positions by the tank's size
    ``tank [N, 3]`` (length, width, depth), angles by pi, speeds by 0.5 m/s and 1 rad/s, time by the
    time limit ``[N]``."""
    raw = np.asarray(raw, dtype=np.float64)
    out = np.empty_like(raw)
    length, width, depth = tank[:, 0:1], tank[:, 1:2], tank[:, 2:3]
    for base in (0, 12):  # ASV then AUV: pose (6), velocity (6)
        out[:, base] = 2.0 * raw[:, base] / length[:, 0] - 1.0
        out[:, base + 1] = 2.0 * raw[:, base + 1] / width[:, 0] - 1.0
        out[:, base + 2] = 2.0 * raw[:, base + 2] / depth[:, 0] + 1.0  # z in [-depth, 0]
        out[:, base + 3 : base + 6] = raw[:, base + 3 : base + 6] / np.pi
        out[:, base + 6 : base + 9] = raw[:, base + 6 : base + 9] / _LIN_SCALE
        out[:, base + 9 : base + 12] = raw[:, base + 9 : base + 12] / _ANG_SCALE
    for base in (24, 26):  # target xy, waypoint xy
        out[:, base] = 2.0 * raw[:, base] / length[:, 0] - 1.0
        out[:, base + 1] = 2.0 * raw[:, base + 1] / width[:, 0] - 1.0
    out[:, 28] = 2.0 * raw[:, 28] / time_limit - 1.0
    return np.clip(out, -1.0, 1.0).astype(np.float32)


def _agent_spaces(proto: Any, global_state: bool) -> tuple[dict[str, gym.Space], dict[str, gym.Space], dict]:
    """(observation spaces, action spaces, {agent: (low, span)}) of the RLlib envs."""
    obs_spaces: dict[str, gym.Space] = {}
    bounds = {}
    for a in AGENTS:
        raw = proto.observation_space(a)
        bounds[a] = (raw.low.astype(np.float64), (raw.high - raw.low).astype(np.float64))
        own = gym.spaces.Box(-1.0, 1.0, raw.shape, dtype=np.float32)
        obs_spaces[a] = gym.spaces.Dict({"obs": own, "state": state_space()}) if global_state else own
    return obs_spaces, {a: proto.action_space(a) for a in AGENTS}, bounds


def _tank_table(scenario: Scenario) -> tuple[np.ndarray, float, np.ndarray]:
    """(tank [3], time limit, path [P, 2]) of a scenario, as the env packs it."""
    tank = np.array([scenario.tank.length, scenario.tank.width, scenario.tank.depth], dtype=np.float64)
    return tank, float(scenario.time_limit), np.array(scenario.path, dtype=np.float64).reshape(-1, 2)


class DogWalkMultiAgentEnv(MultiAgentEnv):
    """One tank as an RLlib ``MultiAgentEnv``: agents ``asv`` and ``auv``, each with its own spaces,
    both acting every step, team-wide ends (:func:`team_ends`).

    Args:
        config: RLlib's ``env_config``: the keywords of :class:`dogwalk_env.env.DogWalkParallelEnv`
            (scenario, control, sensor_noise, terminate_on_formation_break, EnvConfig overrides) and
            ``global_state`` (bool, MAPPO's Dict observation). ``scenario`` may be a team run's list of
            one name; several are refused (RLlib's stock runner gives every env of a runner the same
            config, so they cannot be cycled here; :class:`BatchedDogWalkVectorEnv` cycles them over
            its tanks).
    """

    def __init__(self, config: Mapping[str, Any] | None = None) -> None:
        super().__init__()
        cfg = dict(config or {})
        self.global_state = bool(cfg.pop("global_state", False))
        scenario = cfg.get("scenario")
        if isinstance(scenario, (list, tuple)):
            if len(scenario) != 1:
                raise ValueError(f"DogWalkMultiAgentEnv runs one scenario, got {len(scenario)}: {list(scenario)!r}; "
                                 "the batched runner (BatchedDogWalkVectorEnv) cycles several over its tanks")
            cfg["scenario"] = scenario[0]
        self.env = DogWalkParallelEnv(**cfg)
        self.possible_agents = list(AGENTS)
        self.agents = []
        self.observation_spaces, self.action_spaces, self._bounds = _agent_spaces(self.env, self.global_state)
        self.observation_space = gym.spaces.Dict(self.observation_spaces)
        self.action_space = gym.spaces.Dict(self.action_spaces)
        # Rendering is the tank's (render_mode in the config: "rgb_array" or "human").
        self.render_mode = self.env.render_mode
        self.metadata = {**self.metadata, "render_modes": list(self.env.metadata["render_modes"]),
                         "render_fps": self.env.metadata["render_fps"]}

    def render(self) -> Any:
        """The tank as the single env draws it (:meth:`DogWalkParallelEnv.render`)."""
        return self.env.render()

    def _obs(self, raw: Mapping[str, np.ndarray]) -> dict[str, Any]:
        own = {a: normalize_observation(raw[a], *self._bounds[a]) for a in AGENTS}
        if not self.global_state:
            return own
        sc = self.env.scenario
        tank, limit, _ = _tank_table(sc)
        state = normalize_state(self.env.state()[None], tank[None], np.array([limit]))[0]
        return {a: {"obs": own[a], "state": state} for a in AGENTS}

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        obs, _ = self.env.reset(seed=seed, options=options)
        self.agents = list(AGENTS)
        return self._obs(obs), {a: {} for a in AGENTS}

    def step(self, action_dict: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        obs, rewards, terminations, truncations, infos = self.env.step(dict(action_dict))
        terminateds, truncateds = team_ends(terminations, truncations)
        out_infos = {a: {} for a in AGENTS}
        if terminateds["__all__"] or truncateds["__all__"]:
            self.agents = []
            out_infos = {a: {"outcome": infos[a]["outcome"]} for a in AGENTS}
        return self._obs(obs), {a: float(rewards[a]) for a in AGENTS}, terminateds, truncateds, out_infos

    def close(self) -> None:
        self.env.close()


class BatchedDogWalkVectorEnv(VectorMultiAgentEnv):
    """N tanks of the batched engine behind RLlib's ``VectorMultiAgentEnv`` interface.

    Its ``step`` takes and returns per-agent arrays (one compiled call for all tanks) rather than the
    list of per-tank dicts of RLlib's ``SyncVectorMultiAgentEnv``, whose per-tank Python bookkeeping is
    what limits RLlib's PettingZoo path; :class:`~dogwalk_baselines.rllib.env_runner.BatchedEnvRunner`
    consumes the arrays. Tanks auto-reset within the step that ends them (Gymnasium's same-step
    convention, as the engine does).

    - ``reset(seed=None) -> obs``: ``obs[agent]`` is ``[N, obs_dim]`` float32 (with ``global_state``:
      ``{"obs": [N, obs_dim], "state": [N, 29]}``).
    - ``step(actions) -> (obs, reward, terminated, truncated, final)``: ``actions[agent]`` ``[N,
      act_dim]`` (clipped to [-1, 1] by the env); ``reward`` ``[N]`` float64, the team reward of both
      robots; ``terminated`` / ``truncated`` ``[N]`` bool, team-wide; ``final`` holds ``done`` ``[N]``,
      ``obs`` (the last observation of each episode that ended, rows valid where ``done``) and
      ``outcome`` ``[N]`` (index into ``BatchedDogWalkEnv.OUTCOMES``, -1 where not ``done``).

    Args:
        num_envs: Tanks N.
        seed: Batch seed of the first reset (tank i: ``dogwalk_env.batched.tank_seed(seed, i)``).
        global_state: Add the scaled global state to each robot's observation (MAPPO's critic).
        **env_kwargs: :class:`~dogwalk_env.batched.BatchedDogWalkEnv`'s keywords (scenario, sensor_noise,
            EnvConfig overrides such as ``random_obstacles``); a list of scenarios is cycled over the N tanks.
    """

    def __init__(self, num_envs: int, seed: int | None = None, global_state: bool = False,
                 **env_kwargs: Any) -> None:
        super().__init__()
        if "auto_reset" in env_kwargs:
            raise TypeError("BatchedDogWalkVectorEnv always auto-resets finished tanks; do not pass auto_reset")
        scenario = env_kwargs.get("scenario")
        if isinstance(scenario, (list, tuple)):  # names or scenarios, cycled over the tanks
            env_kwargs["scenario"] = [load(scenario[i % len(scenario)]) for i in range(int(num_envs))]
        self.batched = BatchedDogWalkEnv(num_envs, seed=seed, **env_kwargs)
        self.num_envs = self.batched.n_envs
        self.global_state = bool(global_state)
        self.possible_agents = list(AGENTS)
        obs_spaces, act_spaces, self._bounds = _agent_spaces(self.batched, self.global_state)
        self.single_observation_spaces = obs_spaces
        self.single_action_spaces = act_spaces
        self.single_observation_space = gym.spaces.Dict(obs_spaces)
        self.single_action_space = gym.spaces.Dict(act_spaces)
        self.observation_space = self.single_observation_space
        self.action_space = self.single_action_space
        n = self.num_envs
        self._tank = np.ones((n, 3))
        self._limit = np.ones(n)
        self._paths: list[np.ndarray] = [np.zeros((1, 2))] * n

    def observation_bounds(self) -> dict[str, tuple[list[float], list[float]]]:
        """Each robot's raw observation bounds (low, high) that the normalisation maps to [-1, 1]."""
        return {a: (lo.tolist(), (lo + span).tolist()) for a, (lo, span) in self._bounds.items()}

    # ---------------------------------------------------------------------------------- state
    def _refresh(self, rows: Sequence[int] | np.ndarray) -> None:
        """Re-read the scenario tables of the tanks that started a new episode (random tanks change)."""
        for i in rows:
            sc = self.batched.scenarios[int(i)]
            assert sc is not None
            self._tank[i], self._limit[i], self._paths[i] = _tank_table(sc)

    def _state(self, infos: Mapping[str, Any]) -> np.ndarray:
        """The scaled global state [N, 29] from the engine's infos (the single env's ``state()``)."""
        pose, vel = infos["true_pose"], infos["true_velocity"]
        wp = np.asarray(infos["waypoint_index"])
        target = np.stack([p[-1] for p in self._paths])
        waypoint = np.stack([p[min(int(k), len(p) - 1)] for p, k in zip(self._paths, wp)])
        raw = np.concatenate([pose["asv"], vel["asv"], pose["auv"], vel["auv"], target, waypoint,
                              np.asarray(infos["time"])[:, None]], axis=1)
        return normalize_state(raw, self._tank, self._limit)

    def _obs(self, raw: Mapping[str, np.ndarray], infos: Mapping[str, Any]) -> dict[str, Any]:
        own = {a: normalize_observation(raw[a], *self._bounds[a]) for a in AGENTS}
        if not self.global_state:
            return own
        state = self._state(infos)
        return {a: {"obs": own[a], "state": state} for a in AGENTS}

    # ----------------------------------------------------------------------------------- core
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> dict[str, Any]:  # type: ignore[override]
        obs, infos = self.batched.reset(seed=seed, options=options)  # which refuses a partial reset_mask
        self._refresh(range(self.num_envs))
        return self._obs(obs, infos)

    def step(self, actions: Mapping[str, np.ndarray]) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray, dict]:  # type: ignore[override]
        obs, rewards, term, trunc, infos = self.batched.step(actions)
        done = np.asarray(infos["_final_obs"], dtype=bool)
        final: dict[str, Any] = {"done": done, "outcome": np.where(done, infos["final_info"]["outcome"], -1)}
        if done.any():
            # The finished episodes' last observations, with the old scenarios' tables for the state.
            final["obs"] = self._obs(infos["final_obs"], infos["final_info"])
            self._refresh(np.flatnonzero(done))
        else:
            final["obs"] = None
        # Ends are team-wide in the engine (both robots' flags are one array each).
        terminated = np.asarray(term["asv"], dtype=bool)
        truncated = np.asarray(trunc["asv"], dtype=bool) & ~terminated
        return self._obs(obs, infos), rewards["asv"], terminated, truncated, final

    def close_extras(self, **kwargs: Any) -> None:
        # Also called from __del__ after an __init__ that refused its settings, before the engine existed.
        batched = getattr(self, "batched", None)
        if batched is not None:
            batched.close()
