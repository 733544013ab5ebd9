"""Episode scoring: the rewards, the formation timers, the ASV's waypoint planner and how an episode ends.

Shared by the single and the batched env, so both score a step with the same code (the env's docstring
explains the rewards and the episode ends). It reads the tank step's ground truth (``aux``) and, for
the planner, the ASV's own observation; it never touches the physics state.
"""

from __future__ import annotations

import math
from typing import Final

import numba as nb
import numpy as np

from dogwalk_env.engine.structs import Episode, Scene
from dogwalk_env.layout import (
    ASV,
    AUV,
    E_DT,
    E_GRACE,
    E_SUCCESS_RADIUS,
    E_TERMINATE_BREAK,
    E_W_BREAK,
    E_W_COLLISION,
    E_W_EFFORT,
    E_W_FORMATION,
    E_W_PROGRESS,
    E_W_SUCCESS,
    E_W_TAG_LOST,
    E_WAYPOINT_RADIUS,
    N_TERMS,
    OA_WAYPOINT,
    OUTCOME_COLLISION,
    OUTCOME_FORMATION_BROKEN,
    OUTCOME_RUNNING,
    OUTCOME_SUCCESS,
    OUTCOME_TIMEOUT,
    R_BREAK,
    R_COLLISION,
    R_EFFORT,
    R_FORMATION,
    R_PROGRESS,
    R_SUCCESS,
    X_ASV_POSE,
    X_COLLISION,
    X_TAG_SAFE,
    X_TAG_SEEN,
)

#: Slack (s) on the time limit so that accumulated dt round-off never adds a step.
TIME_LIMIT_SLACK: Final[float] = 1e-9


def path_tables(path: np.ndarray) -> np.ndarray:
    """Remaining path length after each waypoint of a [n, 2] path (for the progress reward)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    return np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]]) if len(seg) else np.zeros(1)


@nb.njit(cache=True)
def distance_to_go(x: float, y: float, path: np.ndarray, rest: np.ndarray, waypoint: int) -> float:
    """Path length left for the ASV at (x, y) heading for ``waypoint``."""
    return math.hypot(path[waypoint, 0] - x, path[waypoint, 1] - y) + rest[waypoint]


@nb.njit(cache=True)
def advance_waypoint(wp_forward: float, wp_left: float, waypoint: int, n_path: int, radius: float) -> int:
    """The ASV's onboard planner: the next waypoint once the current one, as the ASV measures it in its
    body frame (``wp_forward``, ``wp_left``; the ``waypoint`` observation field), is within ``radius``."""
    if waypoint < n_path - 1 and math.hypot(wp_forward, wp_left) <= radius:
        return waypoint + 1
    return waypoint


@nb.njit(cache=True, inline="always")
def _planner_step(obs_asv: np.ndarray, waypoint: int, n_path: int, radius: float) -> int:
    """:func:`advance_waypoint` on the ASV observation just given: that observation keeps the old
    waypoint; the next one shows the new one."""
    # numba's float() keeps float32, so the distance is taken in float32, as it always was.
    return advance_waypoint(float(obs_asv[OA_WAYPOINT]), float(obs_asv[OA_WAYPOINT + 1]), waypoint, n_path, radius)


@nb.njit(cache=True)
def _sum_squares(command: np.ndarray) -> float:
    """sum(command**2) of a [2, 6] array in NumPy's pairwise order (so it equals ``(c * c).sum()``)."""
    c = command
    r0, r1, r2, r3 = c[0, 0] * c[0, 0], c[0, 1] * c[0, 1], c[0, 2] * c[0, 2], c[0, 3] * c[0, 3]
    r4, r5, r6, r7 = c[0, 4] * c[0, 4], c[0, 5] * c[0, 5], c[1, 0] * c[1, 0], c[1, 1] * c[1, 1]
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for k in range(8, 12):
        v = command[k // 6, k % 6]
        res += v * v
    return res


@nb.njit(cache=True)
def episode_start(aux: np.ndarray, obs_asv: np.ndarray, path: np.ndarray, rest: np.ndarray, ep: np.ndarray) -> Episode:
    """The episode state after a reset's first reading (``aux``, ``obs_asv``) in a tank with a Scene's
    ``path`` and ``rest``; ``ep``: config.pack_episode."""
    dist = distance_to_go(aux[X_ASV_POSE], aux[X_ASV_POSE + 1], path, rest, 0)
    waypoint = _planner_step(obs_asv, 0, path.shape[0], ep[E_WAYPOINT_RADIUS])
    return Episode(0.0, 0.0, 0.0, waypoint, dist)


@nb.njit(cache=True)
def episode_step(aux: np.ndarray, command: np.ndarray, obs_asv: np.ndarray, scene: Scene | tuple, ep: np.ndarray,
                 before: Episode | tuple) -> tuple[np.ndarray, float, int, Episode]:
    """Score one step and decide whether the episode ends (env docstring: Rewards, Episode end).

    Args:
        aux: The tank step's ground truth after the step; command: the [2, 6] clipped commands.
        obs_asv: The ASV observation after the step (its planner reads the waypoint field).
        scene: The tank's scenario (path, remaining lengths, time limit); ep: config.pack_episode.
        before: The episode state before the step. ``scene`` and ``before`` may be plain tuples (structs).

    Returns:
        (reward terms [N_TERMS] in REWARD_TERMS order, reward, outcome code, episode state after).
    """
    terms = np.empty(N_TERMS)
    sc = Scene(*scene)
    reward, outcome, after = episode_step_into(aux, command, obs_asv, sc.path, sc.rest, sc.time_limit, ep,
                                               Episode(*before), terms)
    return terms, reward, outcome, after


@nb.njit(cache=True)
def episode_step_into(aux: np.ndarray, command: np.ndarray, obs_asv: np.ndarray, path: np.ndarray, rest: np.ndarray,
                      time_limit: float, ep: np.ndarray, before: Episode, terms: np.ndarray) -> tuple[float, int, Episode]:
    """:func:`episode_step` writing the reward terms into ``terms``; ``path``, ``rest`` and ``time_limit``
    are the Scene's, passed alone (every array a compiled call passes costs a reference count in and
    out). Returns (reward, outcome, after)."""
    dt = ep[E_DT]
    time = (math.floor(before.time / dt + 0.5) + 1.0) * dt  # a whole number of steps: no drift from adding dt
    # Formation constraint (docs/paper.md R5): time each robot has been without the other's tag in view.
    seen_asv = aux[X_TAG_SEEN + ASV] > 0.5
    seen_auv = aux[X_TAG_SEEN + AUV] > 0.5
    unseen_asv = 0.0 if seen_asv else before.unseen_asv + dt
    unseen_auv = 0.0 if seen_auv else before.unseen_auv + dt
    collided = int(aux[X_COLLISION + ASV]) != 0 or int(aux[X_COLLISION + AUV]) != 0
    broken = ep[E_TERMINATE_BREAK] > 0.5 and max(unseen_asv, unseen_auv) > ep[E_GRACE]
    x, y = aux[X_ASV_POSE], aux[X_ASV_POSE + 1]
    n_path = path.shape[0]
    target_x, target_y = path[n_path - 1, 0], path[n_path - 1, 1]
    arrived = seen_asv and math.hypot(x - target_x, y - target_y) <= ep[E_SUCCESS_RADIUS]
    timeout = time >= time_limit - TIME_LIMIT_SLACK

    waypoint = before.waypoint
    dist = distance_to_go(x, y, path, rest, waypoint)
    # One formation penalty per tag that is in view but outside Omega_S.
    n_out = ((1 if (seen_asv and aux[X_TAG_SAFE + ASV] < 0.5) else 0)
             + (1 if (seen_auv and aux[X_TAG_SAFE + AUV] < 0.5) else 0))
    n_lost = (0 if seen_asv else 1) + (0 if seen_auv else 1)
    terms[R_PROGRESS] = ep[E_W_PROGRESS] * (before.dist_to_go - dist)
    terms[R_FORMATION] = ep[E_W_FORMATION] * n_out + ep[E_W_TAG_LOST] * n_lost
    terms[R_EFFORT] = ep[E_W_EFFORT] * _sum_squares(command)
    terms[R_COLLISION] = ep[E_W_COLLISION] if collided else 0.0
    terms[R_BREAK] = ep[E_W_BREAK] if (broken and not collided) else 0.0
    terms[R_SUCCESS] = ep[E_W_SUCCESS] if (arrived and not collided and not broken) else 0.0
    waypoint = _planner_step(obs_asv, waypoint, n_path, ep[E_WAYPOINT_RADIUS])
    dist_to_go = distance_to_go(x, y, path, rest, waypoint)
    reward = 0.0
    for k in range(N_TERMS):
        reward += terms[k]

    outcome = OUTCOME_RUNNING
    if collided:
        outcome = OUTCOME_COLLISION
    elif broken:
        outcome = OUTCOME_FORMATION_BROKEN
    elif arrived:
        outcome = OUTCOME_SUCCESS
    elif timeout:
        outcome = OUTCOME_TIMEOUT
    return reward, outcome, Episode(time, unseen_asv, unseen_auv, waypoint, dist_to_go)
