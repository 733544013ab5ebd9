"""A batched simulator: N independent tanks stepped by one compiled, thread-parallel call.

Every tank runs the single env's per-tank kernels (:func:`dogwalk_env.engine.tank.step_into`: physics and sensors;
:func:`dogwalk_env.engine.scoring.episode_step_into`: rewards, formation timers, the planner, episode ends) in one
``numba.prange`` loop over tanks (:mod:`dogwalk_env.engine.batch`). Tank i, seeded as :class:`BatchedDogWalkEnv`
says, follows a single env reset with the corresponding seed (``tests/dogwalk_env/test_batched.py`` checks it).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Final

import numba as nb
import numpy as np
from gymnasium import spaces

from dogwalk_env import noise
from dogwalk_env.checks import check_flag, check_index, real_array
from dogwalk_env.config import EnvConfig, pack_episode, pack_sensors
from dogwalk_env.engine.batch import batch_reset, batch_step, info_flags
from dogwalk_env.engine.structs import BatchParams, Rows, Slots, Tanks
from dogwalk_env.env import DogWalkParallelEnv, check_keywords, check_options, check_scenario_name, check_seed
from dogwalk_env.env import make_physics, make_scene
from dogwalk_env.layout import (
    ACTION_DOFS,
    AGENTS,
    ASV,
    ASV_OBS_DIM,
    AUV,
    AUV_OBS_DIM,
    AUX_DIM,
    CAMERA_DIM,
    F_COLLISION,
    F_TAG_SAFE,
    F_TAG_VISIBLE,
    N_TERMS,
    OBSTACLE_SIZE,
    OUTCOME_RUNNING,
    OUTCOME_TIMEOUT,
    OUTCOMES,
    REWARD_TERMS,
    STATE_DIM,
    X_ASV_POSE,
    X_ASV_VEL,
    X_AUV_POSE,
    X_AUV_VEL,
    X_CLEARANCE,
    X_WALL_CLEARANCE,
    observation_bounds,
)
from dogwalk_env.scenarios import Scenario, load, random_scenario

__all__ = ["BATCHED_PARAMETERS", "OUTCOME_RUNNING", "BatchedDogWalkEnv", "tank_seed"]

#: The constructor's named parameters (the rest are EnvConfig fields).
BATCHED_PARAMETERS: Final = ("n_envs", "scenario", "control", "sensor_noise", "terminate_on_formation_break", "seed",
                             "auto_reset")

#: Chunks of tanks per thread in the batch step's parallel loop (balances uneven resets).
_CHUNKS_PER_THREAD: Final[int] = 4


def tank_seed(seed: int | None, index: int) -> np.random.SeedSequence:
    """The seed of tank ``index`` in a batch seeded with ``seed``: ``SeedSequence(seed).spawn(n)[index]``.

    ``DogWalkParallelEnv.reset(seed=tank_seed(seed, i))`` reproduces tank i exactly (a fresh
    SeedSequence each call, since spawning from one advances its counter).
    """
    return np.random.SeedSequence(seed, spawn_key=(index,))


def _named(scenario: Any, listed: bool = False) -> Any:
    """``scenario``, a string checked first against every form the env takes (the single env's message);
    an entry of a per-tank list cannot be "random", which is for the whole batch."""
    if isinstance(scenario, str):
        if listed and scenario == "random":
            raise ValueError("scenario list entries are built-in names, YAML paths or Scenarios; 'random' is "
                             "for the whole batch: scenario='random'")
        check_scenario_name(scenario)
    return scenario


class BatchedDogWalkEnv:
    """N independent dog-walking tanks stepped per call; arrays shaped ``[N, ...]`` per agent.

    Observations, actions, rewards and episode ends are those of
    :class:`dogwalk_env.env.DogWalkParallelEnv` (see its docstring for every index and unit).

    ## Interface
    ``reset(seed=None, *, seeds=None) -> (obs, infos)`` and ``step(actions) -> (obs, rewards, terminations,
    truncations, infos)``. ``obs[agent]`` is float32 ``[N, obs_dim]``, ``actions[agent]`` ``[N, act_dim]``,
    ``rewards[agent]`` float64 ``[N]`` (one team reward), ``terminations``/``truncations`` bool ``[N]``.
    ``infos`` is a dict of arrays (fresh every call):

    | key | shape | meaning |
    |-----|-------|---------|
    | ``true_pose`` / ``true_velocity`` | {agent: [N, 6]} | ground truth (tank frame / FLU body) |
    | ``reward_terms`` | {term: [N]} | the terms of the reward, summing to it |
    | ``time`` | [N] | episode time (s) |
    | ``waypoint_index`` | [N] int | the ASV planner's waypoint |
    | ``outcome`` | [N] int | -1 running, else index into ``OUTCOMES`` (``outcome_names`` gives strings) |
    | ``collision_with`` | {agent: [N] int} | index into ``layout.COLLISION_NAMES`` |
    | ``tag_visible``, ``tag_in_safe_area`` | {agent: [N] bool} | ground truth for the agent's camera |
    | ``clearance``, ``wall_clearance`` | {agent: [N]} | hull distances (m) |
    | ``final_obs`` | {agent: [N, obs_dim]} | step only: the last observation of the episode that ended |
    | ``final_info`` | dict as above | step only: that step's infos (before the reset) |
    | ``_final_obs``, ``_final_info`` | [N] bool | step only: which tanks ended this step (rows valid there; one mask, under both of Gymnasium's names) |

    ## Auto-reset (Gymnasium's same-step convention)
    A tank whose episode ended in a step is reset inside that same step: the returned ``obs`` row is
    the first observation of its new episode, ``rewards``/``terminations``/``truncations`` belong to the
    finished episode, the top-level infos describe the new episode's start (time 0, outcome -1), and
    ``infos["final_obs"]`` / ``infos["final_info"]`` hold the finished episode's last observation and
    step infos (``outcome`` there says how it ended). Rows where ``_final_obs`` is False equal the
    top-level ones.

    ## A tank whose physics diverges
    In wrench mode random actions can drive an AUV into the Euler-angle singularity or a non-finite state
    (the single env raises :class:`PhysicsError`). In a batch only that tank's episode ends: its outcome is
    ``physics_error`` (a termination, reward 0), its final rows are its last valid step's, and it is
    reset (or frozen) like any ended tank while the other tanks go on.

    ## Without auto-reset (``auto_reset=False``: one episode per tank per ``reset()``)
    A tank whose episode ended is frozen until the next ``reset()``: the batch kernel skips it (no
    physics, no sensing, no noise drawn). In the step that ends it, the returned rows are that step's
    (top-level infos equal ``final_info``, ``outcome`` says how it ended, ``_final_obs`` True). In every
    later step its ``obs`` and infos stay those of its last step, except ``reward_terms``, which are 0
    like its reward (so the terms still sum to the reward); ``terminations``/``truncations`` stay as
    they were (one of them True) and ``_final_obs`` is False. ``finished`` says which tanks are frozen.
    ``reset()`` then starts a new episode in every tank, each continuing its own generators exactly as
    a single env's ``reset()`` does after its episode ended.

    ## Seeding
    ``reset(seed=s)`` gives tank i the generator ``default_rng(tank_seed(s, i))``, i.e. child i of
    ``SeedSequence(s)``; like the single env it spawns (noise, scenario) generators from it. So tank i
    reproduces ``DogWalkParallelEnv(...).reset(seed=tank_seed(s, i))`` and its later resets without a seed
    (its noise stream, and with ``scenario="random"`` its sequence of random tanks). ``reset(seeds=[s_0,
    ..., s_{N-1}])`` gives tank i ``default_rng(s_i)`` instead, so tank i reproduces
    ``DogWalkParallelEnv(...).reset(seed=s_i)`` (what ``dogwalk evaluate`` needs: episode i seeded
    ``S + i``). ``reset()`` without a seed keeps the generators and starts a new episode in every tank.

    Args:
        n_envs: Number of tanks N >= 1.
        scenario: A built-in name or YAML path (every tank the same), a ``Scenario``, a list of N
            scenarios (tank i always runs ``scenario[i]``), or ``"random"`` (each tank draws a new
            ``random_scenario`` from its own generator at every reset).
        control, sensor_noise, terminate_on_formation_break, **overrides: as the single env.
        seed: Seed used by the first ``reset()`` that has none.
        auto_reset: Reset a finished tank within the step (default); False freezes it until the next
            ``reset()`` (see "Without auto-reset").
    """

    possible_agents: Final[tuple[str, str]] = AGENTS
    OUTCOMES: Final[tuple[str, ...]] = OUTCOMES

    def __init__(
        self,
        n_envs: int,
        scenario: str | Scenario | Sequence[Scenario] = "case1",
        control: str = "velocity",
        sensor_noise: bool = False,
        terminate_on_formation_break: bool = True,
        seed: int | None = None,
        auto_reset: bool = True,
        **overrides: Any,
    ) -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        self.n_envs = int(n_envs)
        if "render_mode" in overrides:  # the single env would take it, and nothing here would draw
            raise TypeError("BatchedDogWalkEnv takes no render_mode: it draws one tank on request, "
                            "render_tank(k, asv_trail, auv_trail); a rendered env is dogwalk_env.parallel_env("
                            "render_mode='rgb_array' or 'human')")
        check_keywords("BatchedDogWalkEnv", overrides, BATCHED_PARAMETERS)
        check_seed(seed)
        self._random = isinstance(scenario, str) and scenario == "random"
        if isinstance(scenario, (list, tuple)):
            if len(scenario) != self.n_envs:
                raise ValueError(f"scenario list must have n_envs = {self.n_envs} entries, got {len(scenario)}")
            scenarios = [load(_named(s, listed=True)) for s in scenario]
        elif self._random:
            scenarios = []
        else:
            scenarios = [load(_named(scenario))] * self.n_envs
        # The single env validates the options and defines the spaces (the same objects every call).
        self._proto = DogWalkParallelEnv(
            scenario="random" if self._random else scenarios[0], control=control, sensor_noise=sensor_noise,
            terminate_on_formation_break=terminate_on_formation_break, **overrides)
        self.config: EnvConfig = self._proto.config
        self.control = control
        self.sensor_noise = bool(sensor_noise)
        self.terminate_on_formation_break = bool(terminate_on_formation_break)
        check_flag("auto_reset", auto_reset)
        self.auto_reset = bool(auto_reset)
        dofs = {a: np.array([i for _, i in ACTION_DOFS[a]], dtype=np.int64) for a in AGENTS}
        self._physics = make_physics(self._proto.vehicles, control, self.config)
        self._params = BatchParams(
            sensors=pack_sensors(self.config), episode=pack_episode(self.config, self.terminate_on_formation_break),
            asv_dofs=dofs["asv"], auv_dofs=dofs["auv"], noisy=self.sensor_noise, auto_reset=self.auto_reset,
            flip_slot=self._random)
        self._seed = seed
        self._rngs: list[np.random.Generator] | None = None
        self._noise_rngs: list[np.random.Generator] = []
        self._scenario_rngs: list[np.random.Generator] = []
        self._alloc_scenarios(max_obs=max([len(s.obstacles) for s in scenarios] + [1]),
                              max_path=max([len(s.path) for s in scenarios] + [2]))
        self.scenarios: list[Scenario | None] = [None] * self.n_envs
        self._next_scenarios: list[Scenario | None] = [None] * self.n_envs
        for i, sc in enumerate(scenarios):
            for s in (0, 1):
                self._write_scenario(i, s, sc)
            self.scenarios[i] = sc
        self._tanks: Tanks | None = None  # every tank's state between calls, after the first reset()
        # Position-like bounds depend on the tank's size (layout.observation_bounds): each tank's are its
        # single env's; random tanks share the default tank. Where the sizes differ, the declared space
        # spans them all, so that every row lies in it.
        tanks = [sc.tank for sc in scenarios] if scenarios else [self._proto.scenario.tank] * self.n_envs
        each = {t: {a: observation_bounds(a, self.config, t) for a in AGENTS} for t in dict.fromkeys(tanks)}
        self._bounds = {a: (np.stack([each[t][a][0] for t in tanks]), np.stack([each[t][a][1] for t in tanks]))
                        for a in AGENTS}
        self._mixed = any(bool((lo != lo[0]).any() or (hi != hi[0]).any()) for lo, hi in self._bounds.values())
        self._spaces = {a: spaces.Box(self._bounds[a][0].min(axis=0), self._bounds[a][1].max(axis=0),
                                      dtype=np.float32) if self._mixed else self._proto.observation_space(a)
                        for a in AGENTS}

    # ------------------------------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Box:
        """The observation space of ``agent`` in every tank: the single env's, or, when the tanks differ
        in size, the Box that spans theirs (:meth:`tank_observation_bounds` gives each tank's own)."""
        self._proto.observation_space(agent)  # the single env's check of the name
        return self._spaces[agent]

    def tank_observation_bounds(self, agent: str) -> tuple[np.ndarray, np.ndarray]:
        """Each tank's observation bounds of ``agent``, float32 (low, high) of shape [N, obs_dim]: row i
        is the single env's of tank i (what a learned policy there normalises with)."""
        self._proto.observation_space(agent)
        lo, hi = self._bounds[agent]
        return lo.copy(), hi.copy()

    @property
    def tanks_differ(self) -> bool:
        """Whether the tanks differ in size (then their observation bounds differ)."""
        return self._mixed

    def action_space(self, agent: str) -> spaces.Box:
        """One tank's action space of ``agent`` (the single env's)."""
        return self._proto.action_space(agent)

    def observation_fields(self, agent: str) -> Mapping[str, slice]:
        """Field name -> slice of the agent's observation row."""
        return self._proto.observation_fields(agent)

    @staticmethod
    def outcome_names(codes: np.ndarray) -> np.ndarray:
        """Object array of outcome strings (None while running) for an array of outcome codes."""
        names = np.array([None, *OUTCOMES], dtype=object)
        return names[np.asarray(codes) + 1]

    # --------------------------------------------------------------------------------- scenarios
    def _alloc_scenarios(self, max_obs: int, max_path: int) -> None:
        n = self.n_envs
        self._slots = Slots(
            starts=np.zeros((n, 2, 2, 6)), obstacles=np.zeros((n, 2, max_obs, OBSTACLE_SIZE)),
            n_obs=np.zeros((n, 2), dtype=np.int64), tanks=np.zeros((n, 2, 3)), paths=np.zeros((n, 2, max_path, 2)),
            rests=np.zeros((n, 2, max_path)), n_path=np.ones((n, 2), dtype=np.int64), currents=np.zeros((n, 2, 3)),
            time_limits=np.ones((n, 2)))

    def _grow(self, max_obs: int, max_path: int) -> None:
        """Enlarge the padded obstacle/path capacity, keeping the stored scenarios."""
        old = self._slots
        m0, p0 = old.obstacles.shape[2], old.paths.shape[2]
        obstacles = np.zeros((self.n_envs, 2, max(max_obs, m0), OBSTACLE_SIZE))
        obstacles[:, :, :m0] = old.obstacles
        paths = np.zeros((self.n_envs, 2, max(max_path, p0), 2))
        paths[:, :, :p0] = old.paths
        rests = np.zeros((self.n_envs, 2, max(max_path, p0)))
        rests[:, :, :p0] = old.rests
        self._slots = old._replace(obstacles=obstacles, paths=paths, rests=rests)

    def _write_scenario(self, i: int, s: int, sc: Scenario) -> None:
        scene = make_scene(sc)  # the single env's packing of a scenario, written into slot s of tank i
        n_obs, n_path = len(scene.obstacles), len(scene.path)
        if n_obs > self._slots.obstacles.shape[2] or n_path > self._slots.paths.shape[2]:
            self._grow(2 * n_obs, 2 * n_path)
        slots = self._slots
        slots.obstacles[i, s, :n_obs] = scene.obstacles
        slots.n_obs[i, s] = n_obs
        slots.tanks[i, s] = scene.tank
        slots.paths[i, s, :n_path] = scene.path
        slots.rests[i, s, :n_path] = scene.rest
        slots.n_path[i, s] = n_path
        slots.currents[i, s] = scene.current
        slots.time_limits[i, s] = scene.time_limit
        slots.starts[i, s] = scene.start

    def _refill_scenario(self, i: int, slot: int) -> None:
        """Random family: tank i moved to ``slot``; draw its next scenario into the other slot."""
        self.scenarios[i] = self._next_scenarios[i]
        nxt = random_scenario(self._scenario_rngs[i], n_obstacles=self.config.random_obstacles)
        self._next_scenarios[i] = nxt
        self._write_scenario(i, 1 - slot, nxt)

    # ------------------------------------------------------------------------------------- reset
    def _check_seeds(self, seeds: Any) -> list[int]:
        """The per-tank seeds as Python ints; ValueError naming the problem."""
        if isinstance(seeds, (str, bytes, Mapping)) or not hasattr(seeds, "__len__"):
            raise ValueError(f"seeds must be a sequence of n_envs = {self.n_envs} integers >= 0, "
                             f"got {type(seeds).__name__}")
        if len(seeds) != self.n_envs:
            raise ValueError(f"seeds must have n_envs = {self.n_envs} entries (one per tank), got {len(seeds)}")
        out = []
        for i, s in enumerate(seeds):
            if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or s < 0:
                raise ValueError(f"seeds[{i}] must be an integer >= 0, got {s!r}")
            out.append(int(s))
        return out

    def reset(self, seed: int | None = None, options: dict | None = None, *,
              seeds: Sequence[int] | None = None) -> tuple[dict, dict]:
        """Start a new episode in every tank (see Seeding).

        Args:
            seed: Re-seeds every tank: tank i gets ``default_rng(tank_seed(seed, i))``.
            options: Unused (Gymnasium signature), but for Gymnasium's ``reset_mask``, which is refused:
                every tank is reset here (``auto_reset=True`` resets each tank as its episode ends).
            seeds: N integers >= 0, one per tank: tank i gets ``default_rng(seeds[i])``, as a single env
                reset with ``seed=seeds[i]``. Not together with ``seed``.

        Raises:
            ValueError: ``seeds`` is not N integers >= 0, both ``seed`` and ``seeds`` are given, or
                ``options`` is not a dict or holds a ``reset_mask`` (a partial reset would reset every tank).
        """
        n = self.n_envs
        check_options(options)
        if options and "reset_mask" in options:
            raise ValueError("BatchedDogWalkEnv.reset resets every tank; a partial reset (options['reset_mask']) "
                             "is not supported: auto_reset=True resets each tank as its episode ends")
        if seeds is not None:
            if seed is not None:
                raise ValueError("pass either seed (one seed for the batch) or seeds (one per tank), not both")
            tank_seeds: list[Any] = self._check_seeds(seeds)
        else:
            check_seed(seed)
            if seed is None and self._rngs is None:
                seed = self._seed
            tank_seeds = [tank_seed(seed, i) for i in range(n)]
        reseed = seeds is not None or seed is not None or self._rngs is None
        slot = np.zeros(n, dtype=np.int64) if self._tanks is None else self._tanks.slot.copy()
        if reseed:
            self._rngs = [np.random.default_rng(s) for s in tank_seeds]
            pairs = [rng.spawn(2) for rng in self._rngs]
            self._noise_rngs = [p[0] for p in pairs]
            self._scenario_rngs = [p[1] for p in pairs]
            keys = np.array([noise.first_key(r) for r in self._noise_rngs], dtype=np.uint64)
            if self._random:
                for i in range(n):
                    self._next_scenarios[i] = random_scenario(self._scenario_rngs[i],
                                                              n_obstacles=self.config.random_obstacles)
                    self._write_scenario(i, 1, self._next_scenarios[i])
                slot[:] = 0  # flipped to 1 below
        else:
            assert self._tanks is not None  # a reset without a seed follows a seeded one
            keys = self._tanks.noise_key
        # Every tank moves to its next scenario and noise key, as the single env's reset() does.
        if self._random:
            slot = 1 - slot
            for i in range(n):
                self._refill_scenario(i, int(slot[i]))
        empty = Tanks(
            state=np.zeros((n, 2, STATE_DIM)), obs_asv=np.zeros((n, ASV_OBS_DIM), np.float32),
            obs_auv=np.zeros((n, AUV_OBS_DIM), np.float32), aux=np.zeros((n, AUX_DIM)), time=np.zeros(n),
            unseen=np.zeros((n, 2)), waypoint=np.zeros(n, dtype=np.int64), dist=np.zeros(n), slot=slot,
            noise_key=noise.next_keys(keys), noise_row=np.zeros(n, dtype=np.int64),
            ended=np.full(n, OUTCOME_RUNNING, dtype=np.int64), camera=np.zeros((n, 2, CAMERA_DIM)))
        # Plain tuples cross into the kernels fastest (engine.structs).
        tanks = batch_reset(np.ones(n, dtype=np.bool_), tuple(empty), tuple(self._params), tuple(self._slots))
        self._keep(tanks)
        obs = {"asv": tanks.obs_asv, "auv": tanks.obs_auv}
        infos = self._infos(Rows(tanks.obs_asv, tanks.obs_auv, tanks.aux, np.zeros((n, N_TERMS)), tanks.time,
                                 tanks.waypoint, np.full(n, OUTCOME_RUNNING, dtype=np.int64), info_flags(tanks.aux)))
        return obs, infos

    def _keep(self, tanks: Tanks) -> None:
        """Keep the tanks for the next call; without auto-reset, with copies of the observations and ground
        truth returned (a frozen tank repeats its last, and the caller may write into the arrays it was given)."""
        if not self.auto_reset:  # with auto-reset no tank is ever frozen: they are never read
            tanks = tanks._replace(obs_asv=tanks.obs_asv.copy(), obs_auv=tanks.obs_auv.copy(), aux=tanks.aux.copy())
        self._tanks = tanks

    @property
    def finished(self) -> np.ndarray:
        """Which tanks are frozen after their episode ended (always False with ``auto_reset``), a copy."""
        if self._tanks is None:
            return np.zeros(self.n_envs, dtype=bool)
        return self._tanks.ended != OUTCOME_RUNNING

    # -------------------------------------------------------------------------------------- step
    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Step every tank by ``dt``; finished tanks are auto-reset or frozen (see the class docstring)."""
        before = self._tanks
        if before is None:
            raise RuntimeError("step() called before reset(); call reset() first")
        actions_asv, actions_auv = self._action_arrays(actions)
        out = batch_step(tuple(self._params), tuple(self._physics), tuple(self._slots), tuple(before), actions_asv,
                         actions_auv, _CHUNKS_PER_THREAD * nb.get_num_threads())
        status = out.status
        if status.any():  # a bad action: nothing is kept, the batch's state, generators and noise stay as they were
            self._raise_if_not_finite("asv", actions_asv)
            self._raise_if_not_finite("auv", actions_auv)
        now, final = out.now(), out.final
        outcome = final.outcome
        done = outcome != OUTCOME_RUNNING
        self._keep(out.tanks)
        if self._random and self.auto_reset:  # each tank that ended moved slots: refill the one it left
            for i in np.flatnonzero(done):
                self._refill_scenario(int(i), int(out.tanks.slot[i]))
        obs = {"asv": now.obs_asv, "auv": now.obs_auv}
        terminated = done & (outcome != OUTCOME_TIMEOUT)
        truncated = outcome == OUTCOME_TIMEOUT
        rewards = {"asv": out.reward, "auv": out.reward.copy()}
        infos = self._infos(now)
        infos["final_obs"] = {"asv": final.obs_asv, "auv": final.obs_auv}
        infos["final_info"] = self._infos(final, kept=False)  # the step's own arrays, never read again
        # Tanks that ended in this step (without auto-reset, not those frozen before it).
        infos["_final_obs"] = done if self.auto_reset else done & (before.ended == OUTCOME_RUNNING)
        infos["_final_info"] = infos["_final_obs"].copy()  # Gymnasium's vector envs give both masks
        return obs, rewards, {"asv": terminated, "auv": terminated.copy()}, \
            {"asv": truncated, "auv": truncated.copy()}, infos

    def check_actions(self, agent: str, actions: Any) -> np.ndarray:
        """``agent``'s actions as :meth:`step` takes them ([N, act_dim] float64), or the ValueError it would
        raise for them, non-finite values included; changes nothing (a wrapper checks its learner's actions
        before a partner acts on the step, and steps with the array returned, which is not converted again)."""
        a = self._action_array(agent, actions)
        self._raise_if_not_finite(agent, a)
        return a

    def _action_arrays(self, actions: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """The per-agent [N, act_dim] float64 arrays, keys, types and shapes checked (ValueError naming the
        problem). Non-finite values are found by the batch kernel (:meth:`_raise_if_not_finite`)."""
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict {{agent: [N, act_dim] array}} for agents {list(AGENTS)}, "
                             f"got {type(actions).__name__}")
        unknown = [k for k in actions if k not in AGENTS]
        if unknown:
            raise ValueError(f"unknown agent key(s) {unknown} in actions; agents are {list(AGENTS)}")
        for agent in AGENTS:
            if agent not in actions:
                raise ValueError(f"missing actions for agent {agent!r}; every agent {list(AGENTS)} needs an array")
        return self._action_array("asv", actions["asv"]), self._action_array("auv", actions["auv"])

    def _action_array(self, agent: str, actions: Any) -> np.ndarray:
        """One agent's [N, act_dim] contiguous float64 array, its type and shape checked."""
        dofs = ACTION_DOFS[agent]
        shape = (self.n_envs, len(dofs))
        try:
            a = real_array(actions)
        except ValueError as exc:
            raise ValueError(f"actions for agent {agent!r} must be a numeric array of shape {shape}: {exc}") from None
        if a.shape != shape:
            raise ValueError(f"actions for agent {agent!r} must have shape {shape} (n_envs, "
                             f"{', '.join(n for n, _ in dofs)}), got shape {a.shape}")
        return np.ascontiguousarray(a)

    @staticmethod
    def _raise_if_not_finite(agent: str, a: np.ndarray) -> None:
        """ValueError naming the agent's first non-finite action (tank, element)."""
        finite = np.isfinite(a)
        if not finite.all():
            i, j = map(int, np.argwhere(~finite)[0])
            raise ValueError(f"actions for agent {agent!r}: tank {i} element {j} ({ACTION_DOFS[agent][j][0]}) "
                             f"is {a[i, j]}; actions must be finite, in [-1, 1]")

    def render_tank(self, k: int, asv_trail: Sequence[np.ndarray], auv_trail: Sequence[np.ndarray]) -> np.ndarray:
        """Tank k as the single env's ``rgb_array`` frame (the same drawing; the trails are the robots' past
        positions, which the batched env does not keep: ``[x, y, z]`` rows from ``infos["true_pose"]``)."""
        from dogwalk_env.render import render_rgb
        from dogwalk_env.render.snapshot import tank_frame

        tanks = self._tanks
        if tanks is None:
            raise RuntimeError("render_tank() called before reset()")
        k = check_index("tank", k, self.n_envs)
        scenario = self.scenarios[k]
        assert scenario is not None
        code = int(tanks.ended[k]) if not self.auto_reset else OUTCOME_RUNNING
        status = OUTCOMES[code] if code != OUTCOME_RUNNING else "running"
        return render_rgb(tank_frame(make_scene(scenario), self.config, pack_sensors(self.config), tanks.aux[k],
                                     asv_trail, auv_trail, float(tanks.time[k]), status))

    @staticmethod
    def _infos(rows: Rows, kept: bool = True) -> dict[str, Any]:
        """The infos of a set of rows: views, but copies of the time and waypoint of rows the next step reads
        (``kept``: the tanks' own; a caller writing into its infos must not move the episodes)."""
        aux, flags = rows.aux, rows.flags
        return {
            "true_pose": {"asv": aux[:, X_ASV_POSE : X_ASV_POSE + 6], "auv": aux[:, X_AUV_POSE : X_AUV_POSE + 6]},
            "true_velocity": {"asv": aux[:, X_ASV_VEL : X_ASV_VEL + 6], "auv": aux[:, X_AUV_VEL : X_AUV_VEL + 6]},
            "reward_terms": {name: rows.terms[:, k] for k, name in enumerate(REWARD_TERMS)},
            "time": rows.time.copy() if kept else rows.time,
            "waypoint_index": rows.waypoint.copy() if kept else rows.waypoint,
            "outcome": rows.outcome,
            "collision_with": {"asv": flags[:, F_COLLISION + ASV], "auv": flags[:, F_COLLISION + AUV]},
            "tag_visible": {"asv": flags[:, F_TAG_VISIBLE + ASV] != 0, "auv": flags[:, F_TAG_VISIBLE + AUV] != 0},
            "tag_in_safe_area": {"asv": flags[:, F_TAG_SAFE + ASV] != 0, "auv": flags[:, F_TAG_SAFE + AUV] != 0},
            "clearance": {"asv": aux[:, X_CLEARANCE + ASV], "auv": aux[:, X_CLEARANCE + AUV]},
            "wall_clearance": {"asv": aux[:, X_WALL_CLEARANCE + ASV], "auv": aux[:, X_WALL_CLEARANCE + AUV]},
        }

    # ----------------------------------------------------------------------------------- global
    @property
    def time(self) -> np.ndarray:
        """Episode time of each tank (s), a copy."""
        if self._tanks is None:
            raise RuntimeError("time read before reset()")
        return self._tanks.time.copy()

    def close(self) -> None:
        """Nothing to release (kept for symmetry with the single env)."""
