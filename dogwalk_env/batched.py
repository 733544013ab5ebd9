"""A batched simulator: N independent tanks stepped by one compiled, thread-parallel call.

Every tank runs the same per-tank kernels as :class:`dogwalk_env.env.DogWalkParallelEnv`
(:func:`dogwalk_env.core.step` for physics and sensors, :func:`dogwalk_env.core.episode_step` for
rewards, formation timers, the waypoint planner and episode ends), inside one ``numba.prange`` loop
over tanks. Tank i, seeded as documented in :class:`BatchedDogWalkEnv`, gives the same trajectory as
a single env reset with the corresponding seed (``tests/test_batched.py`` checks it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Final

import numba as nb
import numpy as np
from gymnasium import spaces

from dogwalk_env import core
from dogwalk_env.config import EnvConfig, pack_sensors
from dogwalk_env.env import (
    ACTION_DOFS,
    AGENTS,
    CONTROL_MODES,
    OUTCOMES,
    PITCH_LIMIT,
    DogWalkParallelEnv,
    PhysicsError,
)
from dogwalk_env.scenarios import Scenario, load, random_scenario

#: Noise rows per generator call; must equal the single env's block (env._NOISE_BLOCK) for the
#: noise streams to match (each reset starts a fresh block, as the single env's reset does).
NOISE_BLOCK: Final[int] = 256
#: Outcome codes in ``infos["outcome"]``: -1 while running, else an index into OUTCOMES.
OUTCOME_RUNNING: Final[int] = core.OUTCOME_RUNNING

_ASV_DIM = core.ASV_OBS_DIM
_AUV_DIM = core.AUV_OBS_DIM


def tank_seed(seed: int | None, index: int) -> np.random.SeedSequence:
    """The seed of tank ``index`` in a batch seeded with ``seed``: ``SeedSequence(seed).spawn(n)[index]``.

    ``DogWalkParallelEnv.reset(seed=tank_seed(seed, i))`` reproduces tank i exactly (a fresh
    SeedSequence each call, since spawning from one advances its counter).
    """
    return np.random.SeedSequence(seed, spawn_key=(index,))


# --------------------------------------------------------------------------------------------------
# Compiled batch kernels
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def _start_state(start: np.ndarray) -> np.ndarray:
    """[2, STATE_DIM] state at rest at the start poses ``start`` [2, 6] (tank frame, z up)."""
    state = np.zeros((2, core.STATE_DIM))
    for k in range(2):
        for j in range(6):
            state[k, core.ETA + j] = start[k, j] * core._SIGN[j]
    return state


@nb.njit(cache=True)
def _reset_tank(
    i: int, slot: int, starts: np.ndarray, obstacles: np.ndarray, n_obs: np.ndarray, tanks: np.ndarray,
    paths: np.ndarray, rests: np.ndarray, n_path: np.ndarray, sp: np.ndarray, ep: np.ndarray, noise: np.ndarray,
    noisy: bool,
    state_out: np.ndarray, obs_asv: np.ndarray, obs_auv: np.ndarray, aux_out: np.ndarray,
) -> tuple[int, float]:
    """Reset tank i to the scenario in ``slot`` and read its sensors; returns (waypoint, distance to go)."""
    state = _start_state(starts[i, slot])
    npth = n_path[i, slot]
    path = paths[i, slot, :npth]
    o_asv, o_auv, aux = core.sense(state, sp, obstacles[i, slot, : n_obs[i, slot]], tanks[i, slot],
                                   path[0], path[npth - 1], noise, noisy)
    waypoint, dist = core.episode_start(aux, o_asv, path, rests[i, slot, :npth], ep)
    state_out[i] = state
    obs_asv[i] = o_asv
    obs_auv[i] = o_auv
    aux_out[i] = aux
    return waypoint, dist


@nb.njit(cache=True, parallel=True)
def batch_reset(
    reset_mask: np.ndarray, state: np.ndarray, slot: np.ndarray, starts: np.ndarray, obstacles: np.ndarray,
    n_obs: np.ndarray, tanks: np.ndarray, paths: np.ndarray, rests: np.ndarray, n_path: np.ndarray,
    sp: np.ndarray, ep: np.ndarray, noise_blocks: np.ndarray, noise_slot: np.ndarray, noisy: bool,
    obs_asv: np.ndarray, obs_auv: np.ndarray, aux: np.ndarray, waypoint: np.ndarray, dist: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Reset the tanks in ``reset_mask`` (scenario ``slot[i]``, noise row 0 of block ``noise_slot[i]``).

    Returns new (state, obs_asv, obs_auv, aux, waypoint, dist, noise_row); other tanks are copied.
    """
    n = state.shape[0]
    state_out = state.copy()
    obs_asv = obs_asv.copy()
    obs_auv = obs_auv.copy()
    aux = aux.copy()
    waypoint = waypoint.copy()
    dist = dist.copy()
    noise_row = np.zeros(n, dtype=np.int64)
    for i in nb.prange(n):
        if reset_mask[i]:
            wp, d = _reset_tank(i, slot[i], starts, obstacles, n_obs, tanks, paths, rests, n_path, sp, ep,
                                noise_blocks[i, noise_slot[i], 0], noisy, state_out, obs_asv, obs_auv, aux)
            waypoint[i] = wp
            dist[i] = d
            noise_row[i] = 1
    return state_out, obs_asv, obs_auv, aux, waypoint, dist, noise_row


@nb.njit(cache=True, parallel=True)
def batch_step(
    state: np.ndarray, commands: np.ndarray, mode: int, p_asv: np.ndarray, p_auv: np.ndarray, n_substeps: int,
    dt_sub: float, pitch_limit: float, sp: np.ndarray, ep: np.ndarray,
    slot: np.ndarray, flip_slot: bool, starts: np.ndarray, obstacles: np.ndarray, n_obs: np.ndarray,
    tanks: np.ndarray, paths: np.ndarray, rests: np.ndarray, n_path: np.ndarray, currents: np.ndarray,
    time_limits: np.ndarray,
    noise_blocks: np.ndarray, noise_slot: np.ndarray, noise_row: np.ndarray, noisy: bool,
    time: np.ndarray, unseen: np.ndarray, waypoint: np.ndarray, dist: np.ndarray,
) -> tuple:
    """One control step of every tank, with auto-reset of the tanks whose episode ended.

    A finished tank switches to scenario slot ``1 - slot[i]`` when ``flip_slot`` (random family; the
    caller then draws a new scenario into the old slot) and to its next noise block (the caller then
    refills the old block), and is reset; its step results are kept in the ``final_*`` outputs.

    Returns a tuple of new arrays: (status [N], status_robot [N], state, obs_asv, obs_auv, aux,
    final_obs_asv, final_obs_auv, final_aux, reward [N], terms [N, 6], outcome [N], final_time,
    final_waypoint, time, unseen, waypoint, dist, slot, noise_slot, noise_row). On a non-OK status
    the tank's outputs are undefined and the caller must discard the batch.
    """
    n = state.shape[0]
    status = np.zeros(n, dtype=np.int64)
    status_robot = np.full(n, -1, dtype=np.int64)
    state_out = np.empty_like(state)
    obs_asv = np.empty((n, _ASV_DIM), dtype=np.float32)
    obs_auv = np.empty((n, _AUV_DIM), dtype=np.float32)
    aux_out = np.empty((n, core.AUX_DIM))
    f_asv = np.empty((n, _ASV_DIM), dtype=np.float32)
    f_auv = np.empty((n, _AUV_DIM), dtype=np.float32)
    f_aux = np.empty((n, core.AUX_DIM))
    reward = np.empty(n)
    terms = np.empty((n, 6))
    outcome = np.empty(n, dtype=np.int64)
    f_time = np.empty(n)
    f_waypoint = np.empty(n, dtype=np.int64)
    time_out = np.empty(n)
    unseen_out = np.empty((n, 2))
    waypoint_out = np.empty(n, dtype=np.int64)
    dist_out = np.empty(n)
    slot_out = slot.copy()
    noise_slot_out = noise_slot.copy()
    noise_row_out = noise_row.copy()
    zero_noise = np.zeros(core.NOISE_DIM)
    work = np.empty((n, core.step_work_size(sp)))  # per-tank scratch: the step allocates nothing
    for i in nb.prange(n):
        s = slot[i]
        npth = n_path[i, s]
        path = paths[i, s, :npth]
        rest = rests[i, s, :npth]
        obs = obstacles[i, s, : n_obs[i, s]]
        wp = waypoint[i]
        noise = noise_blocks[i, noise_slot[i], noise_row[i]] if noisy else zero_noise
        # The step's results go straight into the final_* rows (they are the step's observations).
        st, robot = core.step_into(
            state[i], commands[i], mode, p_asv, p_auv, n_substeps, dt_sub, currents[i, s], pitch_limit, sp, obs,
            tanks[i, s], path[wp], path[npth - 1], noise, noisy, state_out[i], f_asv[i], f_auv[i], f_aux[i], work[i])
        if st != core.STATUS_OK:
            status[i] = st
            status_robot[i] = robot
            continue
        rw, oc, t_new, un_asv, un_auv, wp_new, d_new = core.episode_step_into(
            f_aux[i], commands[i], f_asv[i], path, rest, ep, time_limits[i, s], time[i], unseen[i, 0], unseen[i, 1],
            wp, dist[i], terms[i])
        reward[i] = rw
        outcome[i] = oc
        f_time[i] = t_new
        f_waypoint[i] = wp_new
        if oc == core.OUTCOME_RUNNING:
            obs_asv[i] = f_asv[i]
            obs_auv[i] = f_auv[i]
            aux_out[i] = f_aux[i]
            time_out[i] = t_new
            unseen_out[i, 0] = un_asv
            unseen_out[i, 1] = un_auv
            waypoint_out[i] = wp_new
            dist_out[i] = d_new
            noise_row_out[i] = noise_row[i] + 1
        else:
            s_new = 1 - s if flip_slot else s
            ns = 1 - noise_slot[i]
            slot_out[i] = s_new
            noise_slot_out[i] = ns
            wp0, d0 = _reset_tank(i, s_new, starts, obstacles, n_obs, tanks, paths, rests, n_path, sp, ep,
                                  noise_blocks[i, ns, 0] if noisy else zero_noise, noisy, state_out, obs_asv,
                                  obs_auv, aux_out)
            time_out[i] = 0.0
            unseen_out[i, 0] = 0.0
            unseen_out[i, 1] = 0.0
            waypoint_out[i] = wp0
            dist_out[i] = d0
            noise_row_out[i] = 1
    return (status, status_robot, state_out, obs_asv, obs_auv, aux_out, f_asv, f_auv, f_aux, reward, terms, outcome,
            f_time, f_waypoint, time_out, unseen_out, waypoint_out, dist_out, slot_out, noise_slot_out,
            noise_row_out)


@nb.njit(cache=True)
def _decode(actions_asv: np.ndarray, actions_auv: np.ndarray, asv_dofs: np.ndarray,
            auv_dofs: np.ndarray) -> np.ndarray:
    """[N, 2, 6] clipped commands in Fossen DoF order from the per-agent action arrays (finite, checked).

    Serial: ~10 ns per tank, less than waking the thread pool."""
    n = actions_asv.shape[0]
    out = np.zeros((n, 2, 6))
    for i in range(n):
        for j in range(asv_dofs.shape[0]):
            out[i, 0, asv_dofs[j]] = min(max(actions_asv[i, j], -1.0), 1.0)
        for j in range(auv_dofs.shape[0]):
            out[i, 1, auv_dofs[j]] = min(max(actions_auv[i, j], -1.0), 1.0)
    return out


# --------------------------------------------------------------------------------------------------
# The batched env
# --------------------------------------------------------------------------------------------------
class BatchedDogWalkEnv:
    """N independent dog-walking tanks stepped per call; arrays shaped ``[N, ...]`` per agent.

    Observations, actions, rewards and episode ends are those of
    :class:`dogwalk_env.env.DogWalkParallelEnv` (see its docstring for every index and unit).

    ## Interface
    ``reset(seed=None) -> (obs, infos)`` and ``step(actions) -> (obs, rewards, terminations,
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
    | ``collision_with`` | {agent: [N] int} | index into ``core.COLLISION_NAMES`` |
    | ``tag_visible``, ``tag_in_safe_area`` | {agent: [N] bool} | ground truth for the agent's camera |
    | ``clearance``, ``wall_clearance`` | {agent: [N]} | hull distances (m) |
    | ``final_obs`` | {agent: [N, obs_dim]} | step only: the last observation of the episode that ended |
    | ``final_info`` | dict as above | step only: that step's infos (before the reset) |
    | ``_final_obs`` | [N] bool | step only: which tanks ended this step (rows valid there) |

    ## Auto-reset (Gymnasium's same-step convention)
    A tank whose episode ended in a step is reset inside that same step: the returned ``obs`` row is
    the first observation of its new episode, ``rewards``/``terminations``/``truncations`` belong to the
    finished episode, the top-level infos describe the new episode's start (time 0, outcome -1), and
    ``infos["final_obs"]`` / ``infos["final_info"]`` hold the finished episode's last observation and
    step infos (``outcome`` there says how it ended). Rows where ``_final_obs`` is False equal the
    top-level ones.

    ## Seeding
    ``reset(seed=s)`` gives tank i the generator ``default_rng(tank_seed(s, i))``, i.e. child i of
    ``SeedSequence(s)``; like the single env it spawns (noise, scenario) generators from it. So tank i
    reproduces ``DogWalkParallelEnv(...).reset(seed=tank_seed(s, i))`` and its later resets without a seed
    (its noise stream, and with ``scenario="random"`` its sequence of random tanks). ``reset()``
    without a seed keeps the generators and starts a new episode in every tank.

    Args:
        n_envs: Number of tanks N >= 1.
        scenario: A built-in name or YAML path (every tank the same), a ``Scenario``, a list of N
            scenarios (tank i always runs ``scenario[i]``), or ``"random"`` (each tank draws a new
            ``random_scenario`` from its own generator at every reset).
        control, sensor_noise, terminate_on_formation_break, **overrides: as the single env.
        seed: Seed used by the first ``reset()`` that has none.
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
        **overrides: Any,
    ) -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        self.n_envs = int(n_envs)
        self._random = isinstance(scenario, str) and scenario == "random"
        if isinstance(scenario, (list, tuple)):
            if len(scenario) != self.n_envs:
                raise ValueError(f"scenario list must have n_envs = {self.n_envs} entries, got {len(scenario)}")
            scenarios = [load(s) for s in scenario]
        elif self._random:
            scenarios = []
        else:
            scenarios = [load(scenario)] * self.n_envs
        # The single env validates the options and defines the spaces (the same objects every call).
        self._proto = DogWalkParallelEnv(
            scenario="random" if self._random else scenarios[0], control=control, sensor_noise=sensor_noise,
            terminate_on_formation_break=terminate_on_formation_break, **overrides)
        self.config: EnvConfig = self._proto.config
        self.control = control
        self.sensor_noise = bool(sensor_noise)
        self.terminate_on_formation_break = bool(terminate_on_formation_break)
        self._mode = CONTROL_MODES[control]
        self._p_asv = self._proto._p_asv
        self._p_auv = self._proto._p_auv
        self._sp = pack_sensors(self.config)
        self._ep = core.pack_episode(self.config, self.terminate_on_formation_break)
        self._dofs = {a: np.array([i for _, i in ACTION_DOFS[a]], dtype=np.int64) for a in AGENTS}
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
        self._state: np.ndarray | None = None

    # ------------------------------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Box:
        """One tank's observation space of ``agent`` (the single env's)."""
        return self._proto.observation_space(agent)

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
        self._obstacles = np.zeros((n, 2, max_obs, 8))
        self._n_obs = np.zeros((n, 2), dtype=np.int64)
        self._tanks = np.zeros((n, 2, 3))
        self._paths = np.zeros((n, 2, max_path, 2))
        self._rests = np.zeros((n, 2, max_path))
        self._n_path = np.ones((n, 2), dtype=np.int64)
        self._currents = np.zeros((n, 2, 3))
        self._time_limits = np.ones((n, 2))
        self._starts = np.zeros((n, 2, 2, 6))
        self._slot = np.zeros(n, dtype=np.int64)

    def _grow(self, max_obs: int, max_path: int) -> None:
        """Enlarge the padded obstacle/path capacity, keeping the stored scenarios."""
        old = (self._obstacles, self._paths, self._rests)
        m0, p0 = old[0].shape[2], old[1].shape[2]
        self._obstacles = np.zeros((self.n_envs, 2, max(max_obs, m0), 8))
        self._obstacles[:, :, :m0] = old[0]
        self._paths = np.zeros((self.n_envs, 2, max(max_path, p0), 2))
        self._paths[:, :, :p0] = old[1]
        self._rests = np.zeros((self.n_envs, 2, max(max_path, p0)))
        self._rests[:, :, :p0] = old[2]

    def _write_scenario(self, i: int, s: int, sc: Scenario) -> None:
        obstacles = sc.obstacle_array()
        path = np.array(sc.path, dtype=np.float64).reshape(-1, 2)
        if len(obstacles) > self._obstacles.shape[2] or len(path) > self._paths.shape[2]:
            self._grow(2 * len(obstacles), 2 * len(path))
        self._obstacles[i, s, : len(obstacles)] = obstacles
        self._n_obs[i, s] = len(obstacles)
        self._tanks[i, s] = (sc.tank.length, sc.tank.width, sc.tank.depth)
        self._paths[i, s, : len(path)] = path
        self._rests[i, s, : len(path)] = core.path_tables(path)
        self._n_path[i, s] = len(path)
        self._currents[i, s] = sc.current
        self._time_limits[i, s] = sc.time_limit
        self._starts[i, s, 0] = (sc.asv.x, sc.asv.y, 0.0, 0.0, 0.0, sc.asv.yaw)
        self._starts[i, s, 1] = (sc.auv.x, sc.auv.y, sc.auv.z, 0.0, 0.0, sc.auv.yaw)

    def _refill_scenario(self, i: int) -> None:
        """Random family: the tank switched slots; draw its next scenario into the other slot."""
        self.scenarios[i] = self._next_scenarios[i]
        nxt = random_scenario(self._scenario_rngs[i])
        self._next_scenarios[i] = nxt
        self._write_scenario(i, 1 - int(self._slot[i]), nxt)

    def _refill_noise(self, i: int, s: int) -> None:
        """Draw tank i's next noise block into slot s, exactly as the single env's _next_noise does."""
        rng = self._noise_rngs[i]
        block = self._noise[i, s]
        block[:, : core.N_NORMALS] = rng.standard_normal((NOISE_BLOCK, core.N_NORMALS))
        block[:, core.N_NORMALS :] = rng.random((NOISE_BLOCK, core.NOISE_DIM - core.N_NORMALS))

    # ------------------------------------------------------------------------------------- reset
    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Start a new episode in every tank; ``seed`` re-seeds every tank's generator (see Seeding)."""
        n = self.n_envs
        if seed is None and self._rngs is None:
            seed = self._seed
        reseed = seed is not None or self._rngs is None
        if reseed:
            self._rngs = [np.random.default_rng(tank_seed(seed, i)) for i in range(n)]
            pairs = [rng.spawn(2) for rng in self._rngs]
            self._noise_rngs = [p[0] for p in pairs]
            self._scenario_rngs = [p[1] for p in pairs]
            if self.sensor_noise:
                self._noise = np.zeros((n, 2, NOISE_BLOCK, core.NOISE_DIM))
                for i in range(n):
                    self._refill_noise(i, 1)
                self._noise_slot = np.zeros(n, dtype=np.int64)  # flipped to 1 below
            else:
                self._noise = np.zeros((n, 2, 1, core.NOISE_DIM))
                self._noise_slot = np.zeros(n, dtype=np.int64)
            if self._random:
                for i in range(n):
                    self._next_scenarios[i] = random_scenario(self._scenario_rngs[i])
                    self._write_scenario(i, 1, self._next_scenarios[i])
                self._slot[:] = 0  # flipped to 1 below
        # Every tank moves to its next scenario and noise block, as the single env's reset() does.
        if self._random:
            self._slot = 1 - self._slot
            for i in range(n):
                self._refill_scenario(i)
        if self.sensor_noise:
            self._noise_slot = 1 - self._noise_slot
            for i in range(n):
                self._refill_noise(i, 1 - int(self._noise_slot[i]))
        empty_state = np.zeros((n, 2, core.STATE_DIM))
        (self._state, obs_asv, obs_auv, self._aux, self._waypoint, self._dist, self._noise_row) = batch_reset(
            np.ones(n, dtype=np.bool_), empty_state, self._slot, self._starts, self._obstacles, self._n_obs,
            self._tanks, self._paths, self._rests, self._n_path, self._sp, self._ep, self._noise, self._noise_slot,
            self.sensor_noise, np.zeros((n, _ASV_DIM), np.float32), np.zeros((n, _AUV_DIM), np.float32),
            np.zeros((n, core.AUX_DIM)), np.zeros(n, dtype=np.int64), np.zeros(n))
        self._time = np.zeros(n)
        self._unseen = np.zeros((n, 2))
        obs = {"asv": obs_asv, "auv": obs_auv}
        infos = self._infos(self._aux, np.zeros((n, 6)), self._time, self._waypoint,
                            np.full(n, OUTCOME_RUNNING, dtype=np.int64))
        return obs, infos

    # -------------------------------------------------------------------------------------- step
    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Step every tank by ``dt``; finished tanks are auto-reset (see the class docstring)."""
        if self._state is None:
            raise RuntimeError("step() called before reset(); call reset() first")
        commands = self._decode_actions(actions)
        if self.sensor_noise:
            # Tanks that used their whole noise block move to the next one (single env: _next_noise).
            for i in np.flatnonzero(self._noise_row >= NOISE_BLOCK):
                self._noise_slot[i] = 1 - self._noise_slot[i]
                self._noise_row[i] = 0
                self._refill_noise(i, 1 - int(self._noise_slot[i]))
        cfg = self.config
        out = batch_step(
            self._state, commands, self._mode, self._p_asv, self._p_auv, cfg.substeps, cfg.dt / cfg.substeps,
            PITCH_LIMIT, self._sp, self._ep, self._slot, self._random, self._starts, self._obstacles, self._n_obs,
            self._tanks, self._paths, self._rests, self._n_path, self._currents, self._time_limits, self._noise,
            self._noise_slot, self._noise_row, self.sensor_noise, self._time, self._unseen, self._waypoint,
            self._dist)
        (status, status_robot, state, obs_asv, obs_auv, aux, f_asv, f_auv, f_aux, reward, terms, outcome, f_time,
         f_waypoint, time, unseen, waypoint, dist, slot, noise_slot, noise_row) = out
        bad = np.flatnonzero(status)
        if len(bad):
            self._raise_physics_error(int(bad[0]), int(status[bad[0]]), int(status_robot[bad[0]]), commands)
        done = outcome != OUTCOME_RUNNING
        self._state, self._aux, self._time, self._unseen = state, aux, time, unseen
        self._waypoint, self._dist, self._noise_row = waypoint, dist, noise_row
        old_noise_slot = self._noise_slot
        self._slot, self._noise_slot = slot, noise_slot
        finished = np.flatnonzero(done)
        for i in finished:
            if self._random:
                self._refill_scenario(int(i))
            if self.sensor_noise:
                self._refill_noise(int(i), int(old_noise_slot[i]))
        terminated = done & (outcome != core.OUTCOME_TIMEOUT)
        truncated = outcome == core.OUTCOME_TIMEOUT
        obs = {"asv": obs_asv, "auv": obs_auv}
        infos = self._infos(aux, np.where(done[:, None], 0.0, terms), time, waypoint,
                            np.where(done, OUTCOME_RUNNING, outcome))
        infos["final_obs"] = {"asv": f_asv, "auv": f_auv}
        infos["final_info"] = self._infos(f_aux, terms, f_time, f_waypoint, outcome)
        infos["_final_obs"] = done
        rewards = {"asv": reward, "auv": reward.copy()}
        return obs, rewards, {"asv": terminated, "auv": terminated.copy()}, \
            {"asv": truncated, "auv": truncated.copy()}, infos

    def _decode_actions(self, actions: Mapping[str, Any]) -> np.ndarray:
        """Validate the per-agent [N, act_dim] arrays; [N, 2, 6] clipped commands (Fossen DoF order)."""
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict {{agent: [N, act_dim] array}} for agents {list(AGENTS)}, "
                             f"got {type(actions).__name__}")
        unknown = [k for k in actions if k not in AGENTS]
        if unknown:
            raise ValueError(f"unknown agent key(s) {unknown} in actions; agents are {list(AGENTS)}")
        arrays = []
        for agent in AGENTS:
            if agent not in actions:
                raise ValueError(f"missing actions for agent {agent!r}; every agent {list(AGENTS)} needs an array")
            dofs = ACTION_DOFS[agent]
            shape = (self.n_envs, len(dofs))
            try:
                a = np.asarray(actions[agent], dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"actions for agent {agent!r} must be a numeric array of shape {shape}: {exc}") from None
            if a.shape != shape:
                raise ValueError(f"actions for agent {agent!r} must have shape {shape} (n_envs, "
                                 f"{', '.join(n for n, _ in dofs)}), got shape {a.shape}")
            finite = np.isfinite(a)
            if not finite.all():
                i, j = map(int, np.argwhere(~finite)[0])
                raise ValueError(f"actions for agent {agent!r}: tank {i} element {j} ({dofs[j][0]}) is {a[i, j]}; "
                                 "actions must be finite, in [-1, 1]")
            arrays.append(np.ascontiguousarray(a))
        return _decode(arrays[0], arrays[1], self._dofs["asv"], self._dofs["auv"])

    def _raise_physics_error(self, i: int, status: int, robot: int, commands: np.ndarray) -> None:
        agent = AGENTS[robot]
        t = float(self._time[i]) + self.config.dt
        if status == core.STATUS_NONFINITE:
            raise PhysicsError(f"tank {i}: the {agent} state became non-finite at t={t:.2f} s; the previous "
                               "state of every tank is kept")
        raise PhysicsError(f"tank {i}: the {agent} pitched beyond +-{math.degrees(PITCH_LIMIT):.0f} deg at "
                           f"t={t:.2f} s (Euler-angle singularity, Fossen 2021, eq. 2.28); the previous state of "
                           "every tank is kept")

    def _infos(self, aux: np.ndarray, terms: np.ndarray, time: np.ndarray, waypoint: np.ndarray,
               outcome: np.ndarray) -> dict[str, Any]:
        pose = {"asv": aux[:, core.X_ASV_POSE : core.X_ASV_POSE + 6], "auv": aux[:, core.X_AUV_POSE : core.X_AUV_POSE + 6]}
        vel = {"asv": aux[:, core.X_ASV_VEL : core.X_ASV_VEL + 6], "auv": aux[:, core.X_AUV_VEL : core.X_AUV_VEL + 6]}
        return {
            "true_pose": pose,
            "true_velocity": vel,
            "reward_terms": {name: terms[:, k] for k, name in enumerate(core.REWARD_TERMS)},
            "time": time,
            "waypoint_index": waypoint,
            "outcome": outcome,
            "collision_with": {"asv": aux[:, core.X_ASV_COLL].astype(np.int64),
                               "auv": aux[:, core.X_AUV_COLL].astype(np.int64)},
            "tag_visible": {"asv": aux[:, core.X_ASV_SEES] > 0.5, "auv": aux[:, core.X_AUV_SEES] > 0.5},
            "tag_in_safe_area": {"asv": aux[:, core.X_ASV_SAFE] > 0.5, "auv": aux[:, core.X_AUV_SAFE] > 0.5},
            "clearance": {"asv": aux[:, core.X_ASV_CLEAR], "auv": aux[:, core.X_AUV_CLEAR]},
            "wall_clearance": {"asv": aux[:, core.X_ASV_WALL], "auv": aux[:, core.X_AUV_WALL]},
        }

    # ----------------------------------------------------------------------------------- global
    @property
    def time(self) -> np.ndarray:
        """Episode time of each tank (s), a copy."""
        return self._time.copy()

    def close(self) -> None:
        """Nothing to release (kept for symmetry with the single env)."""
