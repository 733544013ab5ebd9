"""One env step (and reset) of one tank: its noise row, the tank step, then the episode's scoring.

The camera memory (:mod:`dogwalk_env.engine.camera`) follows the tank's sensing. The single env calls
:func:`step` and :func:`reset`, one compiled call each; the batch kernels call
:func:`step_into` and :func:`reset_into` once per tank, so both compose the tank step
(:mod:`dogwalk_env.engine.tank`) and the scoring (:mod:`dogwalk_env.engine.scoring`) with the same code.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from dogwalk_env import noise
from dogwalk_env.engine import camera as cam
from dogwalk_env.engine import scoring, tank
from dogwalk_env.engine.structs import Episode, Physics, Scene
from dogwalk_env.layout import (
    ASV_OBS_DIM,
    AUV_OBS_DIM,
    AUX_DIM,
    CAMERA_DIM,
    E_DT,
    N_TERMS,
    NOISE_DIM,
    OUTCOME_RUNNING,
    STATE_DIM,
)


@nb.njit(cache=True)
def reset_into(scene: Scene, sp: np.ndarray, ep: np.ndarray, key: np.uint64, noisy: bool, noise_buf: np.ndarray,
               work: np.ndarray, state: np.ndarray, obs_asv: np.ndarray, obs_auv: np.ndarray,
               aux: np.ndarray, camera: np.ndarray) -> Episode:
    """A tank at rest at its start poses, its sensors read with noise row 0 of episode ``key``, into
    ``state``, ``obs_asv``, ``obs_auv``, ``aux`` and the fresh camera memory ``camera`` [2, CAMERA_DIM]
    (engine.camera, after its step-0 frame); returns the new episode's state.

    ``noise_buf`` [NOISE_DIM] must hold zeros when not ``noisy``; ``work``: tank.sense_work_size floats."""
    if noisy:
        noise.layout_row_into(key, 0, noise_buf)
    tank.start_state_into(scene.start, state)
    tank.sense_into(state, sp, scene.obstacles, scene.tank, scene.path, 0, noise_buf, noisy, obs_asv, obs_auv, aux,
                    work)
    cam.camera_start_into(camera)
    cam.camera_into(camera, 0, sp, ep[E_DT], noise_buf, noisy, obs_asv, obs_auv)
    return scoring.episode_start(aux, obs_asv, scene.path, scene.rest, ep)


@nb.njit(cache=True)
def reset(sp: np.ndarray, scene: Scene | tuple, ep: np.ndarray, key: np.uint64,
          noisy: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Episode, np.ndarray]:
    """:func:`reset_into` into new arrays: (state, ASV obs, AUV obs, aux, episode state, camera memory).
    ``scene`` may come as a plain tuple from Python (structs)."""
    state = np.empty((2, STATE_DIM))
    obs_asv = np.empty(ASV_OBS_DIM, dtype=np.float32)
    obs_auv = np.empty(AUV_OBS_DIM, dtype=np.float32)
    aux = np.empty(AUX_DIM)
    camera = np.empty((2, CAMERA_DIM))
    episode = reset_into(Scene(*scene), sp, ep, key, noisy, np.zeros(NOISE_DIM), np.empty(tank.sense_work_size(sp)),
                         state, obs_asv, obs_auv, aux, camera)
    return state, obs_asv, obs_auv, aux, episode, camera


@nb.njit(cache=True, inline="always")  # inlined into the batch's tank loop and step: its arrays pass no call
def step_into(state: np.ndarray, command: np.ndarray, physics: Physics, sp: np.ndarray, scene: Scene,
              ep: np.ndarray, before: Episode, key: np.uint64, row: int, noisy: bool, noise_buf: np.ndarray,
              work: np.ndarray, new_state: np.ndarray, obs_asv: np.ndarray, obs_auv: np.ndarray, aux: np.ndarray,
              terms: np.ndarray, camera: np.ndarray) -> tuple[int, int, float, int, Episode]:
    """One control step of a tank with noise row ``row`` of episode ``key``, then its scoring, into
    ``new_state``, ``obs_asv``, ``obs_auv``, ``aux`` and ``terms``; the camera memory ``camera``
    [2, CAMERA_DIM] moves on in place (engine.camera; step index ``row``).

    Returns (status, robot, reward, outcome code, episode state after). On a status other than
    tank.STATUS_OK nothing but ``new_state`` is written and the episode state is ``before``.
    ``noise_buf`` [NOISE_DIM] must hold zeros when not ``noisy``; ``work``: tank.step_work_size floats."""
    if noisy:
        noise.layout_row_into(key, row, noise_buf)
    status, robot = tank.step_into(state, command, physics, sp, scene, before.waypoint, noise_buf, noisy, new_state,
                                   obs_asv, obs_auv, aux, work)
    if status != tank.STATUS_OK:
        return status, robot, 0.0, OUTCOME_RUNNING, before
    cam.camera_into(camera, row, sp, ep[E_DT], noise_buf, noisy, obs_asv, obs_auv)
    reward, outcome, after = scoring.episode_step_into(aux, command, obs_asv, scene.path, scene.rest, scene.time_limit,
                                                       ep, before, terms)
    return status, robot, reward, outcome, after


@nb.njit(cache=True)
def step(state: np.ndarray, command: np.ndarray, physics: Physics | tuple, sp: np.ndarray, scene: Scene | tuple,
         ep: np.ndarray, before: Episode | tuple, key: np.uint64, row: int, noisy: bool,
         camera: np.ndarray) -> tuple:
    """:func:`step_into` into new arrays, for the single env; the structures may come as plain tuples,
    ``camera`` (not written) is the memory before the step.

    Returns (new state, status, robot, ASV obs, AUV obs, aux, reward terms, reward, outcome, episode
    state after, camera memory after). When the status is not tank.STATUS_OK only the new state is
    defined, and the caller keeps the old one."""
    new_state = np.empty_like(state)
    obs_asv = np.empty(ASV_OBS_DIM, dtype=np.float32)
    obs_auv = np.empty(AUV_OBS_DIM, dtype=np.float32)
    aux = np.empty(AUX_DIM)
    terms = np.empty(N_TERMS)
    camera_after = camera.copy()
    status, robot, reward, outcome, after = step_into(
        state, command, Physics(*physics), sp, Scene(*scene), ep, Episode(*before), key, row, noisy,
        np.zeros(NOISE_DIM), np.empty(tank.step_work_size(sp)), new_state, obs_asv, obs_auv, aux, terms, camera_after)
    return new_state, status, robot, obs_asv, obs_auv, aux, terms, reward, outcome, after, camera_after
