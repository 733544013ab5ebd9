"""The batch kernels: N independent tanks stepped (or reset) by one compiled, thread-parallel call.

Every tank runs the single env's per-tank step, :func:`dogwalk_env.engine.envstep.step_into` (the tank
step, then its scoring), inside one ``numba.prange`` loop. The inputs and outputs are the NamedTuples of
:mod:`dogwalk_env.engine.structs`; the kernels return new arrays and never write their inputs.
"""

from __future__ import annotations

from typing import Final

import numba as nb
import numpy as np

from dogwalk_env import noise
from dogwalk_env.engine import envstep, tank
from dogwalk_env.engine.structs import BatchParams, Episode, Physics, Rows, Scene, Slots, StepResult, Tanks
from dogwalk_env.layout import (
    ASV,
    ASV_OBS_DIM,
    AUV,
    AUV_OBS_DIM,
    AUX_DIM,
    F_COLLISION,
    F_TAG_SAFE,
    F_TAG_VISIBLE,
    FLAGS_DIM,
    N_TERMS,
    NOISE_DIM,
    OUTCOME_PHYSICS_ERROR,
    OUTCOME_RUNNING,
    X_COLLISION,
    X_TAG_SAFE,
    X_TAG_SEEN,
)

#: The batch step's status for a tank with a non-finite action (beside tank.STATUS_*).
STATUS_BAD_ACTION: Final[int] = 3


# The small per-tank helpers are inlined (inline="always"): a compiled call costs a reference count in
# and out per array it passes, which at N tanks per step would show.
@nb.njit(cache=True, inline="always")
def _scene(slots: Slots, i: int, s: int) -> Scene:
    """Tank i's scenario in slot s, as views of the padded slot arrays."""
    n_path = slots.n_path[i, s]
    return Scene(slots.obstacles[i, s, : slots.n_obs[i, s]], slots.tanks[i, s], slots.paths[i, s, :n_path],
                 slots.rests[i, s, :n_path], slots.currents[i, s], slots.starts[i, s], slots.time_limits[i, s])


@nb.njit(cache=True, inline="always")
def info_flags_into(aux: np.ndarray, out: np.ndarray) -> None:
    """The integer infos of one aux row into ``out`` [FLAGS_DIM] (layout.FLAGS), so that building the
    infos reads no aux column."""
    for k in (ASV, AUV):
        out[F_COLLISION + k] = int(aux[X_COLLISION + k])
        out[F_TAG_VISIBLE + k] = 1 if aux[X_TAG_SEEN + k] > 0.5 else 0
        out[F_TAG_SAFE + k] = 1 if aux[X_TAG_SAFE + k] > 0.5 else 0


@nb.njit(cache=True)
def info_flags(aux: np.ndarray) -> np.ndarray:
    """int64 [N, FLAGS_DIM] :func:`info_flags_into` of every aux row."""
    out = np.empty((aux.shape[0], FLAGS_DIM), dtype=np.int64)
    for i in range(aux.shape[0]):
        info_flags_into(aux[i], out[i])
    return out


@nb.njit(cache=True, inline="always")
def _decode_tank(actions_asv: np.ndarray, actions_auv: np.ndarray, i: int, params: BatchParams,
                 command: np.ndarray) -> int:
    """Tank i's [2, 6] command in Fossen DoF order (clipped to [-1, 1], 0 elsewhere) into ``command``;
    returns -1, or the index of the first agent with a non-finite action (``command`` is then unused)."""
    for k in range(6):
        command[ASV, k] = 0.0
        command[AUV, k] = 0.0
    for j in range(params.asv_dofs.shape[0]):
        a = actions_asv[i, j]
        if not np.isfinite(a):
            return ASV
        command[ASV, params.asv_dofs[j]] = min(max(a, -1.0), 1.0)
    for j in range(params.auv_dofs.shape[0]):
        a = actions_auv[i, j]
        if not np.isfinite(a):
            return AUV
        command[AUV, params.auv_dofs[j]] = min(max(a, -1.0), 1.0)
    return -1


@nb.njit(cache=True)
def _reset_tank(i: int, slot: int, key: np.uint64, params: BatchParams, slots: Slots, noise_buf: np.ndarray,
                work: np.ndarray, state: np.ndarray, obs_asv: np.ndarray, obs_auv: np.ndarray,
                aux: np.ndarray, camera: np.ndarray) -> Episode:
    """Reset tank i to the scenario in ``slot`` with episode ``key`` into row i of the outputs
    (envstep.reset_into; ``work``: tank.step_work_size scratch); returns the new episode state."""
    return envstep.reset_into(_scene(slots, i, slot), params.sensors, params.episode, key, params.noisy, noise_buf,
                              work[tank.PHYSICS_WORK :], state[i], obs_asv[i], obs_auv[i], aux[i], camera[i])


@nb.njit(cache=True, inline="always")
def _write_episode(i: int, e: Episode, time: np.ndarray, unseen: np.ndarray, waypoint: np.ndarray,
                   dist: np.ndarray) -> None:
    time[i] = e.time
    unseen[i, ASV] = e.unseen_asv
    unseen[i, AUV] = e.unseen_auv
    waypoint[i] = e.waypoint
    dist[i] = e.dist_to_go


@nb.njit(cache=True, parallel=True)
def batch_reset(reset_mask: np.ndarray, tanks: Tanks | tuple, params: BatchParams | tuple,
                slots: Slots | tuple) -> Tanks:
    """Reset the tanks in ``reset_mask`` (scenario ``tanks.slot[i]``, noise row 0 of episode key
    ``tanks.noise_key[i]``): new Tanks, the other tanks' rows copied. The structures may come as plain
    tuples (structs)."""
    # numba's parallel loop takes only arrays and scalars from outside: the structures go in as their
    # members and are rebuilt inside (no copies).
    sp, ep, asv_dofs, auv_dofs, noisy, auto_reset, flip_slot = params
    starts, obstacles, n_obs, dims, paths, rests, n_path, currents, time_limits = slots
    state, obs_asv, obs_auv, aux, time, unseen, waypoint, dist, slot, noise_key, noise_row, ended, camera = tanks
    state, obs_asv, obs_auv, aux, camera = state.copy(), obs_asv.copy(), obs_auv.copy(), aux.copy(), camera.copy()
    time, unseen, waypoint, dist = time.copy(), unseen.copy(), waypoint.copy(), dist.copy()
    slot, noise_key, noise_row, ended = slot.copy(), noise_key.copy(), noise_row.copy(), ended.copy()
    n = state.shape[0]
    for i in nb.prange(n):
        if reset_mask[i]:
            par = BatchParams(sp, ep, asv_dofs, auv_dofs, noisy, auto_reset, flip_slot)
            sl = Slots(starts, obstacles, n_obs, dims, paths, rests, n_path, currents, time_limits)
            noise_buf = np.zeros(NOISE_DIM)
            work = np.empty(tank.step_work_size(sp))
            e = _reset_tank(i, slot[i], noise_key[i], par, sl, noise_buf, work, state, obs_asv, obs_auv, aux, camera)
            _write_episode(i, e, time, unseen, waypoint, dist)
            noise_row[i] = 1
            ended[i] = OUTCOME_RUNNING
    return Tanks(state, obs_asv, obs_auv, aux, time, unseen, waypoint, dist, slot, noise_key, noise_row, ended, camera)


@nb.njit(cache=True, parallel=True)
def batch_step(params: BatchParams | tuple, physics: Physics | tuple, slots: Slots | tuple, tanks: Tanks | tuple,
               actions_asv: np.ndarray, actions_auv: np.ndarray, n_chunks: int) -> StepResult:
    """One control step of every tank, with auto-reset of the tanks whose episode ended.

    With ``params.auto_reset``, a finished tank switches to scenario slot ``1 - slot[i]`` when
    ``params.flip_slot`` (random family; the caller then draws a new scenario into the old slot) and to
    its next noise key (:func:`dogwalk_env.noise.next_key`), and is reset; ``final`` keeps its step's
    rows. Without it, a finished tank keeps its step's rows in both ``now`` and ``final``, and a frozen
    tank (``tanks.ended[i]`` its outcome code) is not simulated: its state, observations, time, planner
    and noise position are copied, reward and terms are 0 and its outcome is ``ended[i]``.

    The actions are the agents' [N, act_dim] arrays (float64), clipped to [-1, 1] and placed at their
    Fossen DoFs here; a tank with a non-finite action gets status STATUS_BAD_ACTION (status_robot: the
    agent) and is not stepped. On a non-OK status the tank's outputs are undefined and the caller must
    discard the batch. A tank whose physics diverges (a non-finite state or the Euler singularity,
    reachable in wrench mode) is not an error of the batch: its episode ends with outcome
    ``physics_error`` at its last valid step (status_robot: the robot), and it is reset or frozen like
    any ended tank. ``n_chunks``: how many blocks of consecutive tanks the parallel loop hands out (a
    few per thread); the results do not depend on it. The structures may come as plain tuples (structs).
    """
    n = actions_asv.shape[0]
    status = np.zeros(n, dtype=np.int64)
    status_robot = np.full(n, -1, dtype=np.int64)
    reward = np.empty(n)
    # numba's parallel loop takes only arrays and scalars from outside: every structure goes in as its
    # members (named here) and is rebuilt inside each chunk, which costs nothing (no copies).
    p_asv, p_auv, mode, n_substeps, dt, pitch_limit = physics
    sp, ep, asv_dofs, auv_dofs, noisy, auto_reset, flip_slot = params
    starts, obstacles, n_obs, dims, paths, rests, n_path, currents, time_limits = slots
    state, obs_asv, obs_auv, aux, time, unseen, waypoint, dist, slot, noise_key, noise_row, ended, camera = tanks
    # The tanks after the step ("new_"); the rows returned are theirs ("now_"), and the step's own rows
    # ("fin_", the final rows of an episode that ended) are separate.
    new_state, new_unseen, new_dist = np.empty_like(state), np.empty((n, 2)), np.empty(n)
    new_obs_asv, new_obs_auv = np.empty((n, ASV_OBS_DIM), dtype=np.float32), np.empty((n, AUV_OBS_DIM), np.float32)
    new_aux, new_time, new_waypoint = np.empty((n, AUX_DIM)), np.empty(n), np.empty(n, dtype=np.int64)
    new_slot, new_key, new_row, new_ended = slot.copy(), noise_key.copy(), noise_row.copy(), np.empty(n, np.int64)
    new_camera = camera.copy()  # each tank's step moves its own row on in place
    now_terms, now_outcome = np.empty((n, N_TERMS)), np.empty(n, dtype=np.int64)
    now_flags = np.empty((n, FLAGS_DIM), dtype=np.int64)
    fin_obs_asv, fin_obs_auv = np.empty((n, ASV_OBS_DIM), dtype=np.float32), np.empty((n, AUV_OBS_DIM), np.float32)
    fin_aux, fin_terms, fin_time = np.empty((n, AUX_DIM)), np.empty((n, N_TERMS)), np.empty(n)
    fin_waypoint, fin_outcome = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    fin_flags = np.empty((n, FLAGS_DIM), dtype=np.int64)
    # Chunks of consecutive tanks, a few per thread: each chunk's scratch (sonar beams, thruster
    # commands, the noise row) stays in cache instead of one scratch row per tank.
    n_chunks = max(1, min(n, n_chunks))
    for c in nb.prange(n_chunks):
        _step_chunk(
            c * n // n_chunks, (c + 1) * n // n_chunks, actions_asv, actions_auv,
            BatchParams(sp, ep, asv_dofs, auv_dofs, noisy, auto_reset, flip_slot),
            Physics(p_asv, p_auv, mode, n_substeps, dt, pitch_limit),
            Slots(starts, obstacles, n_obs, dims, paths, rests, n_path, currents, time_limits),
            Tanks(state, obs_asv, obs_auv, aux, time, unseen, waypoint, dist, slot, noise_key, noise_row, ended,
                  camera),
            Tanks(new_state, new_obs_asv, new_obs_auv, new_aux, new_time, new_unseen, new_waypoint, new_dist, new_slot,
                  new_key, new_row, new_ended, new_camera),
            Rows(new_obs_asv, new_obs_auv, new_aux, now_terms, new_time, new_waypoint, now_outcome, now_flags),
            Rows(fin_obs_asv, fin_obs_auv, fin_aux, fin_terms, fin_time, fin_waypoint, fin_outcome, fin_flags),
            status, status_robot, reward)
    return StepResult(
        status, status_robot, reward,
        Tanks(new_state, new_obs_asv, new_obs_auv, new_aux, new_time, new_unseen, new_waypoint, new_dist, new_slot,
              new_key, new_row, new_ended, new_camera),
        now_terms, now_outcome, now_flags,
        Rows(fin_obs_asv, fin_obs_auv, fin_aux, fin_terms, fin_time, fin_waypoint, fin_outcome, fin_flags))


@nb.njit(cache=True)
def _step_chunk(lo: int, hi: int, actions_asv: np.ndarray, actions_auv: np.ndarray, params: BatchParams,
                physics: Physics, slots: Slots, tanks: Tanks, after: Tanks, now: Rows, final: Rows, status: np.ndarray,
                status_robot: np.ndarray, reward: np.ndarray) -> None:
    """:func:`batch_step` for tanks lo..hi-1, writing their rows of the outputs."""
    sp, ep, noisy = params.sensors, params.episode, params.noisy
    work = np.empty(tank.step_work_size(sp))
    noise_buf = np.zeros(NOISE_DIM)  # the tank's noise row (zeros without noise)
    command = np.zeros((2, 6))
    for i in range(lo, hi):
        bad = _decode_tank(actions_asv, actions_auv, i, params, command)
        if bad >= 0:
            status[i] = STATUS_BAD_ACTION
            status_robot[i] = bad
            continue
        ended = tanks.ended[i]
        after.ended[i] = OUTCOME_RUNNING if params.auto_reset else ended
        if ended != OUTCOME_RUNNING:  # frozen (auto_reset off): no physics until the next reset()
            after.state[i] = tanks.state[i]
            for rows in (now, final):
                rows.obs_asv[i] = tanks.obs_asv[i]
                rows.obs_auv[i] = tanks.obs_auv[i]
                rows.aux[i] = tanks.aux[i]
                rows.terms[i] = 0.0
                rows.time[i] = tanks.time[i]
                rows.waypoint[i] = tanks.waypoint[i]
                rows.outcome[i] = ended
                info_flags_into(rows.aux[i], rows.flags[i])
            reward[i] = 0.0
            after.unseen[i] = tanks.unseen[i]
            after.dist[i] = tanks.dist[i]
            continue
        s = tanks.slot[i]
        before = Episode(tanks.time[i], tanks.unseen[i, ASV], tanks.unseen[i, AUV], tanks.waypoint[i],
                         tanks.dist[i])
        # The step's results go straight into the final rows (they are the step's observations).
        st, robot, rw, oc, e = envstep.step_into(
            tanks.state[i], command, physics, sp, _scene(slots, i, s), ep, before, tanks.noise_key[i],
            tanks.noise_row[i], noisy, noise_buf, work, after.state[i], final.obs_asv[i], final.obs_auv[i],
            final.aux[i], final.terms[i], after.camera[i])
        if st != tank.STATUS_OK:
            # This tank's state diverged (wrench mode): its episode ends at its last valid step with its own
            # outcome, and it is reset or frozen like any ended tank; the other tanks go on.
            after.state[i] = tanks.state[i]
            final.obs_asv[i] = tanks.obs_asv[i]
            final.obs_auv[i] = tanks.obs_auv[i]
            final.aux[i] = tanks.aux[i]
            final.terms[i] = 0.0
            status_robot[i] = robot
            rw, oc, e = 0.0, OUTCOME_PHYSICS_ERROR, before
        reward[i] = rw
        final.outcome[i] = oc
        final.time[i] = e.time
        final.waypoint[i] = e.waypoint
        info_flags_into(final.aux[i], final.flags[i])
        if oc == OUTCOME_RUNNING or not params.auto_reset:
            now.terms[i] = final.terms[i]
            now.outcome[i] = oc
            now.obs_asv[i] = final.obs_asv[i]
            now.obs_auv[i] = final.obs_auv[i]
            now.aux[i] = final.aux[i]
            _write_episode(i, e, after.time, after.unseen, after.waypoint, after.dist)
            after.noise_row[i] = tanks.noise_row[i] + 1
            after.ended[i] = OUTCOME_RUNNING if params.auto_reset else oc
        else:
            s_new = 1 - s if params.flip_slot else s
            key = noise.next_key(tanks.noise_key[i])
            after.slot[i] = s_new
            after.noise_key[i] = key
            e0 = _reset_tank(i, s_new, key, params, slots, noise_buf, work, after.state, after.obs_asv,
                             after.obs_auv, after.aux, after.camera)
            _write_episode(i, e0, after.time, after.unseen, after.waypoint, after.dist)
            after.noise_row[i] = 1
            now.terms[i] = 0.0
            now.outcome[i] = OUTCOME_RUNNING
        info_flags_into(now.aux[i], now.flags[i])
