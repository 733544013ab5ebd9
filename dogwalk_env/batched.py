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

from dogwalk_env import core, noise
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

#: Outcome codes in ``infos["outcome"]``: -1 while running, else an index into OUTCOMES.
OUTCOME_RUNNING: Final[int] = core.OUTCOME_RUNNING

_ASV_DIM = core.ASV_OBS_DIM
#: Chunks of tanks per thread in the batch step's parallel loop (balances uneven resets).
_CHUNKS_PER_THREAD: Final[int] = 4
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
def _reset_tank(
    i: int, slot: int, starts: np.ndarray, obstacles: np.ndarray, n_obs: np.ndarray, tanks: np.ndarray,
    paths: np.ndarray, rests: np.ndarray, n_path: np.ndarray, sp: np.ndarray, ep: np.ndarray, key: np.uint64,
    noisy: bool, noise_buf: np.ndarray, work: np.ndarray,
    state_out: np.ndarray, obs_asv: np.ndarray, obs_auv: np.ndarray, aux_out: np.ndarray,
) -> tuple[int, float]:
    """Reset tank i to the scenario in ``slot``: at rest at its start poses, its sensors read with noise
    row 0 of the episode ``key`` (``work``: core.step_work_size scratch); returns (waypoint, distance to go)."""
    if noisy:
        noise.noise_row_into(key, 0, core.N_NORMALS, noise_buf)
    state = state_out[i]
    for k in range(2):
        for j in range(core.STATE_DIM):
            state[k, j] = 0.0
        for j in range(6):
            state[k, core.ETA + j] = starts[i, slot, k, j] * core._SIGN[j]
    npth = n_path[i, slot]
    path = paths[i, slot, :npth]
    core.sense_into(state, sp, obstacles[i, slot, : n_obs[i, slot]], tanks[i, slot], path[0], path[npth - 1],
                    noise_buf, noisy, obs_asv[i], obs_auv[i], aux_out[i], work[core.PHYSICS_WORK :])
    return core.episode_start(aux_out[i], obs_asv[i], path, rests[i, slot, :npth], ep)


@nb.njit(cache=True, parallel=True)
def batch_reset(
    reset_mask: np.ndarray, state: np.ndarray, slot: np.ndarray, starts: np.ndarray, obstacles: np.ndarray,
    n_obs: np.ndarray, tanks: np.ndarray, paths: np.ndarray, rests: np.ndarray, n_path: np.ndarray,
    sp: np.ndarray, ep: np.ndarray, noise_key: np.ndarray, noisy: bool,
    obs_asv: np.ndarray, obs_auv: np.ndarray, aux: np.ndarray, waypoint: np.ndarray, dist: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Reset the tanks in ``reset_mask`` (scenario ``slot[i]``, noise row 0 of episode key ``noise_key[i]``).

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
            noise_buf = np.zeros(core.NOISE_DIM)
            work = np.empty(core.step_work_size(sp))
            wp, d = _reset_tank(i, slot[i], starts, obstacles, n_obs, tanks, paths, rests, n_path, sp, ep,
                                noise_key[i], noisy, noise_buf, work, state_out, obs_asv, obs_auv, aux)
            waypoint[i] = wp
            dist[i] = d
            noise_row[i] = 1
    return state_out, obs_asv, obs_auv, aux, waypoint, dist, noise_row


@nb.njit(cache=True, parallel=True)
def batch_step(
    state: np.ndarray, actions_asv: np.ndarray, actions_auv: np.ndarray, asv_dofs: np.ndarray, auv_dofs: np.ndarray,
    mode: int, p_asv: np.ndarray, p_auv: np.ndarray, n_substeps: int,
    dt_sub: float, pitch_limit: float, sp: np.ndarray, ep: np.ndarray,
    slot: np.ndarray, flip_slot: bool, starts: np.ndarray, obstacles: np.ndarray, n_obs: np.ndarray,
    tanks: np.ndarray, paths: np.ndarray, rests: np.ndarray, n_path: np.ndarray, currents: np.ndarray,
    time_limits: np.ndarray,
    noise_key: np.ndarray, noise_row: np.ndarray, noisy: bool,
    time: np.ndarray, unseen: np.ndarray, waypoint: np.ndarray, dist: np.ndarray,
    auto_reset: bool, ended: np.ndarray, obs_asv_prev: np.ndarray, obs_auv_prev: np.ndarray, aux_prev: np.ndarray,
    n_chunks: int,
) -> tuple:
    """One control step of every tank, with auto-reset of the tanks whose episode ended.

    With ``auto_reset``, a finished tank switches to scenario slot ``1 - slot[i]`` when ``flip_slot``
    (random family; the caller then draws a new scenario into the old slot) and to its next noise key
    (:func:`dogwalk_env.noise.next_key`), and is reset; its step results are kept in the ``final_*``
    outputs. Without it, a finished tank keeps its step results in both outputs, and a frozen tank
    (``ended[i]`` its outcome code, -1 for a running one) is not simulated: its state, observations
    (``obs_*_prev``, ``aux_prev``), time, planner and noise position are copied, reward and terms are 0
    and its outcome is ``ended[i]``.

    The actions are the agents' [N, act_dim] arrays (float64), clipped to [-1, 1] and placed at their
    Fossen DoFs here; a tank with a non-finite action gets status STATUS_BAD_ACTION (status_robot: the
    agent) and is not stepped.

    Returns a tuple of new arrays: (status [N], status_robot [N], state, obs_asv, obs_auv, aux,
    final_obs_asv, final_obs_auv, final_aux, reward [N], terms [N, 6], outcome [N], final_time,
    final_waypoint, time, unseen, waypoint, dist, slot, noise_key, noise_row, terms_now [N, 6],
    outcome_now [N], flags [N, 6], final_flags [N, 6]): ``*_now`` are the top-level infos' (0 and
    OUTCOME_RUNNING for a tank reset in this step), flags the infos' per-robot collision codes, tag
    visibility and safe-area bits of aux and final_aux (:func:`_info_flags`). On a non-OK status the
    tank's outputs are undefined and the caller must discard the batch. ``n_chunks``: how many
    blocks of consecutive tanks the parallel loop hands out (a few per thread); the results do not
    depend on it.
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
    noise_key_out = noise_key.copy()
    noise_row_out = noise_row.copy()
    terms_now = np.empty((n, 6))
    outcome_now = np.empty(n, dtype=np.int64)
    flags = np.empty((n, 6), dtype=np.int64)
    f_flags = np.empty((n, 6), dtype=np.int64)
    # Chunks of consecutive tanks, a few per thread: each chunk's scratch (sonar beams, thruster
    # commands, the noise row) stays in cache instead of one scratch row per tank.
    n_chunks = max(1, min(n, n_chunks))
    for c in nb.prange(n_chunks):
        work = np.empty(core.step_work_size(sp))
        noise_buf = np.zeros(core.NOISE_DIM)  # the tank's noise row (zeros without noise)
        command = np.zeros((2, 6))
        for i in range(c * n // n_chunks, (c + 1) * n // n_chunks):
            bad = _decode_tank(actions_asv, actions_auv, i, asv_dofs, auv_dofs, command)
            if bad >= 0:
                status[i] = STATUS_BAD_ACTION
                status_robot[i] = bad
                continue
            if ended[i] != core.OUTCOME_RUNNING:  # frozen (auto_reset off): no physics until the next reset()
                state_out[i] = state[i]
                obs_asv[i] = obs_asv_prev[i]
                obs_auv[i] = obs_auv_prev[i]
                aux_out[i] = aux_prev[i]
                f_asv[i] = obs_asv_prev[i]
                f_auv[i] = obs_auv_prev[i]
                f_aux[i] = aux_prev[i]
                reward[i] = 0.0
                terms[i] = 0.0
                outcome[i] = ended[i]
                f_time[i] = time[i]
                f_waypoint[i] = waypoint[i]
                time_out[i] = time[i]
                unseen_out[i] = unseen[i]
                waypoint_out[i] = waypoint[i]
                dist_out[i] = dist[i]
                terms_now[i] = 0.0
                outcome_now[i] = ended[i]
                _info_flags(aux_out[i], flags[i])
                _info_flags(f_aux[i], f_flags[i])
                continue
            s = slot[i]
            npth = n_path[i, s]
            path = paths[i, s, :npth]
            rest = rests[i, s, :npth]
            obs = obstacles[i, s, : n_obs[i, s]]
            wp = waypoint[i]
            if noisy:
                noise.noise_row_into(noise_key[i], noise_row[i], core.N_NORMALS, noise_buf)
            # The step's results go straight into the final_* rows (they are the step's observations).
            st, robot = core.step_into(
                state[i], command, mode, p_asv, p_auv, n_substeps, dt_sub, currents[i, s], pitch_limit, sp, obs,
                tanks[i, s], path[wp], path[npth - 1], noise_buf, noisy, state_out[i], f_asv[i], f_auv[i], f_aux[i],
                work)
            if st != core.STATUS_OK:
                status[i] = st
                status_robot[i] = robot
                continue
            rw, oc, t_new, un_asv, un_auv, wp_new, d_new = core.episode_step_into(
                f_aux[i], command, f_asv[i], path, rest, ep, time_limits[i, s], time[i], unseen[i, 0], unseen[i, 1],
                wp, dist[i], terms[i])
            reward[i] = rw
            outcome[i] = oc
            f_time[i] = t_new
            f_waypoint[i] = wp_new
            _info_flags(f_aux[i], f_flags[i])
            if oc == core.OUTCOME_RUNNING or not auto_reset:
                terms_now[i] = terms[i]
                outcome_now[i] = oc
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
                key = noise.next_key(noise_key[i])
                slot_out[i] = s_new
                noise_key_out[i] = key
                wp0, d0 = _reset_tank(i, s_new, starts, obstacles, n_obs, tanks, paths, rests, n_path, sp, ep,
                                      key, noisy, noise_buf, work, state_out, obs_asv, obs_auv, aux_out)
                time_out[i] = 0.0
                unseen_out[i, 0] = 0.0
                unseen_out[i, 1] = 0.0
                waypoint_out[i] = wp0
                dist_out[i] = d0
                noise_row_out[i] = 1
                terms_now[i] = 0.0
                outcome_now[i] = core.OUTCOME_RUNNING
            _info_flags(aux_out[i], flags[i])
    return (status, status_robot, state_out, obs_asv, obs_auv, aux_out, f_asv, f_auv, f_aux, reward, terms, outcome,
            f_time, f_waypoint, time_out, unseen_out, waypoint_out, dist_out, slot_out, noise_key_out,
            noise_row_out, terms_now, outcome_now, flags, f_flags)


@nb.njit(cache=True)
def _decode_tank(actions_asv: np.ndarray, actions_auv: np.ndarray, i: int, asv_dofs: np.ndarray,
                 auv_dofs: np.ndarray, command: np.ndarray) -> int:
    """Tank i's [2, 6] command in Fossen DoF order (clipped to [-1, 1], 0 elsewhere) into ``command``;
    returns -1, or the index of the first agent with a non-finite action (``command`` is then unused)."""
    for k in range(6):
        command[0, k] = 0.0
        command[1, k] = 0.0
    for j in range(asv_dofs.shape[0]):
        a = actions_asv[i, j]
        if not np.isfinite(a):
            return 0
        command[0, asv_dofs[j]] = min(max(a, -1.0), 1.0)
    for j in range(auv_dofs.shape[0]):
        a = actions_auv[i, j]
        if not np.isfinite(a):
            return 1
        command[1, auv_dofs[j]] = min(max(a, -1.0), 1.0)
    return -1


@nb.njit(cache=True)
def _info_flags_rows(aux: np.ndarray) -> np.ndarray:
    """[N, 6] :func:`_info_flags` of every aux row."""
    out = np.empty((aux.shape[0], 6), dtype=np.int64)
    for i in range(aux.shape[0]):
        _info_flags(aux[i], out[i])
    return out


#: The batch step's status for a tank with a non-finite action (beside core.STATUS_*).
STATUS_BAD_ACTION: Final[int] = 3


@nb.njit(cache=True)
def _info_flags(aux: np.ndarray, out: np.ndarray) -> None:
    """The integer infos of one aux row: collision codes (asv, auv), tag visible (asv, auv), tag in the
    safe area (asv, auv), so that building the infos reads no aux column."""
    out[0] = int(aux[core.X_ASV_COLL])
    out[1] = int(aux[core.X_AUV_COLL])
    out[2] = 1 if aux[core.X_ASV_SEES] > 0.5 else 0
    out[3] = 1 if aux[core.X_AUV_SEES] > 0.5 else 0
    out[4] = 1 if aux[core.X_ASV_SAFE] > 0.5 else 0
    out[5] = 1 if aux[core.X_AUV_SAFE] > 0.5 else 0


# --------------------------------------------------------------------------------------------------
# The batched env
# --------------------------------------------------------------------------------------------------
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
        if not isinstance(auto_reset, (bool, np.bool_)):
            raise ValueError(f"auto_reset must be True or False, got {auto_reset!r}")
        self.auto_reset = bool(auto_reset)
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
        nxt = random_scenario(self._scenario_rngs[i], n_obstacles=self.config.random_obstacles)
        self._next_scenarios[i] = nxt
        self._write_scenario(i, 1 - int(self._slot[i]), nxt)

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
            options: Unused (Gymnasium signature).
            seeds: N integers >= 0, one per tank: tank i gets ``default_rng(seeds[i])``, as a single env
                reset with ``seed=seeds[i]``. Not together with ``seed``.

        Raises:
            ValueError: ``seeds`` is not N integers >= 0, or both ``seed`` and ``seeds`` are given.
        """
        n = self.n_envs
        if seeds is not None:
            if seed is not None:
                raise ValueError("pass either seed (one seed for the batch) or seeds (one per tank), not both")
            tank_seeds: list[Any] = self._check_seeds(seeds)
        else:
            if seed is None and self._rngs is None:
                seed = self._seed
            tank_seeds = [tank_seed(seed, i) for i in range(n)]
        reseed = seeds is not None or seed is not None or self._rngs is None
        if reseed:
            self._rngs = [np.random.default_rng(s) for s in tank_seeds]
            pairs = [rng.spawn(2) for rng in self._rngs]
            self._noise_rngs = [p[0] for p in pairs]
            self._scenario_rngs = [p[1] for p in pairs]
            self._noise_key = np.array([noise.first_key(r) for r in self._noise_rngs], dtype=np.uint64)
            if self._random:
                for i in range(n):
                    self._next_scenarios[i] = random_scenario(self._scenario_rngs[i],
                                                              n_obstacles=self.config.random_obstacles)
                    self._write_scenario(i, 1, self._next_scenarios[i])
                self._slot[:] = 0  # flipped to 1 below
        # Every tank moves to its next scenario and noise key, as the single env's reset() does.
        if self._random:
            self._slot = 1 - self._slot
            for i in range(n):
                self._refill_scenario(i)
        self._noise_key = noise.next_keys(self._noise_key)
        empty_state = np.zeros((n, 2, core.STATE_DIM))
        (self._state, obs_asv, obs_auv, self._aux, self._waypoint, self._dist, self._noise_row) = batch_reset(
            np.ones(n, dtype=np.bool_), empty_state, self._slot, self._starts, self._obstacles, self._n_obs,
            self._tanks, self._paths, self._rests, self._n_path, self._sp, self._ep, self._noise_key,
            self.sensor_noise, np.zeros((n, _ASV_DIM), np.float32), np.zeros((n, _AUV_DIM), np.float32),
            np.zeros((n, core.AUX_DIM)), np.zeros(n, dtype=np.int64), np.zeros(n))
        self._time = np.zeros(n)
        self._unseen = np.zeros((n, 2))
        self._ended = np.full(n, OUTCOME_RUNNING, dtype=np.int64)  # outcome of each frozen tank, else -1
        self._keep_obs(obs_asv, obs_auv)
        obs = {"asv": obs_asv, "auv": obs_auv}
        infos = self._infos(self._aux, np.zeros((n, 6)), self._time, self._waypoint,
                            np.full(n, OUTCOME_RUNNING, dtype=np.int64))
        return obs, infos

    def _keep_obs(self, obs_asv: np.ndarray, obs_auv: np.ndarray) -> None:
        """Without auto-reset, keep copies of the returned observations (a frozen tank repeats its last)."""
        if self.auto_reset:  # never read: no tank is ever frozen
            self._obs_prev = (obs_asv, obs_auv)
        else:  # copies: the caller may write into the arrays it was given
            self._obs_prev = (obs_asv.copy(), obs_auv.copy())

    @property
    def finished(self) -> np.ndarray:
        """Which tanks are frozen after their episode ended (always False with ``auto_reset``), a copy."""
        if self._state is None:
            return np.zeros(self.n_envs, dtype=bool)
        return self._ended != OUTCOME_RUNNING

    # -------------------------------------------------------------------------------------- step
    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Step every tank by ``dt``; finished tanks are auto-reset or frozen (see the class docstring)."""
        if self._state is None:
            raise RuntimeError("step() called before reset(); call reset() first")
        actions_asv, actions_auv = self._action_arrays(actions)
        cfg = self.config
        out = batch_step(
            self._state, actions_asv, actions_auv, self._dofs["asv"], self._dofs["auv"], self._mode, self._p_asv,
            self._p_auv, cfg.substeps, cfg.dt / cfg.substeps,
            PITCH_LIMIT, self._sp, self._ep, self._slot, self._random, self._starts, self._obstacles, self._n_obs,
            self._tanks, self._paths, self._rests, self._n_path, self._currents, self._time_limits,
            self._noise_key, self._noise_row, self.sensor_noise, self._time, self._unseen, self._waypoint,
            self._dist, self.auto_reset, self._ended, self._obs_prev[0], self._obs_prev[1], self._aux,
            _CHUNKS_PER_THREAD * nb.get_num_threads())
        (status, status_robot, state, obs_asv, obs_auv, aux, f_asv, f_auv, f_aux, reward, terms, outcome, f_time,
         f_waypoint, time, unseen, waypoint, dist, slot, noise_key, noise_row, terms_now, outcome_now, flags,
         f_flags) = out
        if status.any():  # nothing is kept: the batch's state, generators and noise stay as they were
            bad = np.flatnonzero(status)
            if (status == STATUS_BAD_ACTION).any():
                self._raise_bad_action(actions_asv, actions_auv)
            self._raise_physics_error(int(bad[0]), int(status[bad[0]]), int(status_robot[bad[0]]))
        done = outcome != OUTCOME_RUNNING
        self._state, self._aux, self._time, self._unseen = state, aux, time, unseen
        self._waypoint, self._dist, self._noise_row, self._noise_key = waypoint, dist, noise_row, noise_key
        obs = {"asv": obs_asv, "auv": obs_auv}
        terminated = done & (outcome != core.OUTCOME_TIMEOUT)
        truncated = outcome == core.OUTCOME_TIMEOUT
        rewards = {"asv": reward, "auv": reward.copy()}
        if not self.auto_reset:
            ended_now = done & (self._ended == OUTCOME_RUNNING)
            self._ended = outcome.copy()
            self._keep_obs(obs_asv, obs_auv)
            infos = self._infos(aux, terms_now, time, waypoint, outcome_now, flags)
            infos["final_obs"] = {"asv": f_asv, "auv": f_auv}
            infos["final_info"] = self._infos(f_aux, terms, f_time, f_waypoint, outcome, f_flags)
            infos["_final_obs"] = ended_now
            return obs, rewards, {"asv": terminated, "auv": terminated.copy()}, \
                {"asv": truncated, "auv": truncated.copy()}, infos
        self._slot = slot
        if self._random:
            for i in np.flatnonzero(done):
                self._refill_scenario(int(i))
        infos = self._infos(aux, terms_now, time, waypoint, outcome_now, flags)
        infos["final_obs"] = {"asv": f_asv, "auv": f_auv}
        infos["final_info"] = self._infos(f_aux, terms, f_time, f_waypoint, outcome, f_flags)
        infos["_final_obs"] = done
        return obs, rewards, {"asv": terminated, "auv": terminated.copy()}, \
            {"asv": truncated, "auv": truncated.copy()}, infos

    def _action_arrays(self, actions: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """The per-agent [N, act_dim] float64 arrays, keys, types and shapes checked (ValueError naming the
        problem). Non-finite values are found by the batch kernel (:meth:`_raise_bad_action`)."""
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
            arrays.append(np.ascontiguousarray(a))
        return arrays[0], arrays[1]

    @staticmethod
    def _raise_bad_action(actions_asv: np.ndarray, actions_auv: np.ndarray) -> None:
        """ValueError naming the first non-finite action (agent, tank, element)."""
        for agent, a in zip(AGENTS, (actions_asv, actions_auv)):
            finite = np.isfinite(a)
            if not finite.all():
                i, j = map(int, np.argwhere(~finite)[0])
                raise ValueError(f"actions for agent {agent!r}: tank {i} element {j} ({ACTION_DOFS[agent][j][0]}) "
                                 f"is {a[i, j]}; actions must be finite, in [-1, 1]")

    def _raise_physics_error(self, i: int, status: int, robot: int) -> None:
        agent = AGENTS[robot]
        t = float(self._time[i]) + self.config.dt
        if status == core.STATUS_NONFINITE:
            raise PhysicsError(f"tank {i}: the {agent} state became non-finite at t={t:.2f} s; the previous "
                               "state of every tank is kept")
        raise PhysicsError(f"tank {i}: the {agent} pitched beyond +-{math.degrees(PITCH_LIMIT):.0f} deg at "
                           f"t={t:.2f} s (Euler-angle singularity, Fossen 2021, eq. 2.28); the previous state of "
                           "every tank is kept")

    def _infos(self, aux: np.ndarray, terms: np.ndarray, time: np.ndarray, waypoint: np.ndarray,
               outcome: np.ndarray, flags: np.ndarray | None = None) -> dict[str, Any]:
        """The infos dict of one set of rows; ``flags`` [N, 6] from the kernel (_info_flags), else from aux."""
        if flags is None:
            flags = _info_flags_rows(aux)
        pose = {"asv": aux[:, core.X_ASV_POSE : core.X_ASV_POSE + 6], "auv": aux[:, core.X_AUV_POSE : core.X_AUV_POSE + 6]}
        vel = {"asv": aux[:, core.X_ASV_VEL : core.X_ASV_VEL + 6], "auv": aux[:, core.X_AUV_VEL : core.X_AUV_VEL + 6]}
        return {
            "true_pose": pose,
            "true_velocity": vel,
            "reward_terms": {name: terms[:, k] for k, name in enumerate(core.REWARD_TERMS)},
            "time": time,
            "waypoint_index": waypoint,
            "outcome": outcome,
            "collision_with": {"asv": flags[:, 0], "auv": flags[:, 1]},
            "tag_visible": {"asv": flags[:, 2] != 0, "auv": flags[:, 3] != 0},
            "tag_in_safe_area": {"asv": flags[:, 4] != 0, "auv": flags[:, 5] != 0},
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
