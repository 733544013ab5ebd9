"""The cameras' memory from step to step: frame rate, latency, dropout bursts and the detection's age.

:func:`dogwalk_env.engine.tank.sense_into` reads each camera as if a frame were decoded at every control
step (the instantaneous detection). :func:`camera_into` runs after it, with the camera memory of the
tank (``layout.CAMERA``, one row per camera, float64 [2, CAMERA_DIM]), and turns that reading into what
the controllers get:

- preset ``"ideal"``: the reading unchanged; ``tag_age`` is 0 while the tag is detected, else the time
  since the last detection (``TAG_AGE_LIMIT`` when there was none yet).
- preset ``"honest"`` (docs/model.md, "Camera frames"): a frame is captured at every step that is a
  multiple of ``camera_frame_steps``; it is decoded when the whole tag is in view (the instantaneous
  reading) and a two-state Gilbert-Elliott channel is in its good state. The channel moves once per
  frame, drawn from the camera's ``tag_dropout`` uniform of the capture step's noise row (so the noise
  layout is today's): from good it enters the lost state with ``loss_enter``, from lost it leaves with
  ``loss_leave`` = 1 / mean burst length; its stationary loss probability is ``tag_dropout`` (the
  first frame draws the stationary state). A frame reaches the controllers ``camera_latency_steps``
  after its capture. ``tag_pixel`` / ``tag_yaw`` hold the last decoded frame delivered (0 before
  any), ``tag_detected`` is 1 while the latest delivered frame was decoded, and ``tag_age`` is now
  minus the capture time of the detection held (capped at ``TAG_AGE_LIMIT``).

The step index is the tank's noise row (0 at reset, ``t`` at step ``t``), so the single env and each
tank of the batch count frames alike. Scoring reads the ground truth in aux, never these fields.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from dogwalk_env.layout import (
    ASV,
    CAMERA_DIM,
    CAMERA_FRAMES,
    FR_DECODED,
    FR_TAG_PIXEL,
    FR_TAG_YAW,
    FRAME_SIZE,
    K_CAPTURE_STEP,
    K_FRAMES,
    K_FRESH,
    K_LOST,
    K_TAG_PIXEL,
    K_TAG_YAW,
    N_DROPOUT,
    OA_TAG_AGE,
    OA_TAG_DETECTED,
    OA_TAG_PIXEL,
    OA_TAG_YAW,
    OU_TAG_AGE,
    OU_TAG_DETECTED,
    OU_TAG_PIXEL,
    OU_TAG_YAW,
    PRESET_HONEST,
    S_FRAME_STEPS,
    S_LATENCY_STEPS,
    S_LOSS_ENTER,
    S_LOSS_LEAVE,
    S_P_DROPOUT,
    S_PRESET,
    TAG_AGE_LIMIT,
)


@nb.njit(cache=True)
def camera_start_into(camera: np.ndarray) -> None:
    """A fresh episode's camera memory (no detection yet, channel good) into ``camera`` [2, CAMERA_DIM]."""
    for k in range(2):
        for j in range(CAMERA_DIM):
            camera[k, j] = 0.0
        camera[k, K_CAPTURE_STEP] = -1.0


@nb.njit(cache=True, inline="always")
def _age(camera: np.ndarray, k: int, step: int, dt: float) -> float:
    held = camera[k, K_CAPTURE_STEP]
    if held < 0.0:
        return TAG_AGE_LIMIT
    return min((step - held) * dt, TAG_AGE_LIMIT)  # whole steps times dt: the same float in both engines


@nb.njit(cache=True, inline="always")
def _lost(camera: np.ndarray, k: int, step: int, sp: np.ndarray, noise: np.ndarray, noisy: bool) -> bool:
    """The Gilbert-Elliott channel of camera k for the frame captured at ``step`` (updates the memory)."""
    if not noisy:
        return False
    u = noise[N_DROPOUT + k]
    if step == 0:  # the first frame draws the stationary state: lost with probability tag_dropout
        lost = u < sp[S_P_DROPOUT]
    elif camera[k, K_LOST] > 0.5:
        lost = u >= sp[S_LOSS_LEAVE]  # stays lost with 1 - loss_leave
    else:
        lost = u < sp[S_LOSS_ENTER]
    camera[k, K_LOST] = 1.0 if lost else 0.0
    return lost


@nb.njit(cache=True, inline="always")  # inlined into the tank step: its arrays pass no call
def camera_into(camera: np.ndarray, step: int, sp: np.ndarray, dt: float, noise: np.ndarray, noisy: bool,
                obs_asv: np.ndarray, obs_auv: np.ndarray) -> None:
    """Apply the camera memory ``camera`` [2, CAMERA_DIM] (updated in place) to the instantaneous tag
    readings of ``obs_asv`` / ``obs_auv`` at control step ``step`` (the module docstring says how);
    writes both ``tag_age`` fields. ``noise`` is the step's noise row (unused unless ``noisy``)."""
    honest = sp[S_PRESET] == PRESET_HONEST
    n_frame = int(sp[S_FRAME_STEPS])
    n_late = int(sp[S_LATENCY_STEPS])
    for k in range(2):
        if k == ASV:
            obs, i_pix, i_det, i_yaw, i_age = obs_asv, OA_TAG_PIXEL, OA_TAG_DETECTED, OA_TAG_YAW, OA_TAG_AGE
        else:
            obs, i_pix, i_det, i_yaw, i_age = obs_auv, OU_TAG_PIXEL, OU_TAG_DETECTED, OU_TAG_YAW, OU_TAG_AGE
        if not honest:
            if obs[i_det] > 0.5:
                camera[k, K_CAPTURE_STEP] = step
            obs[i_age] = _age(camera, k, step, dt)
            continue
        if step % n_frame == 0:  # capture: the frame's decode and its detection wait in the ring
            base = K_FRAMES + FRAME_SIZE * ((step // n_frame) % CAMERA_FRAMES)
            lost = _lost(camera, k, step, sp, noise, noisy)
            camera[k, base + FR_DECODED] = 1.0 if obs[i_det] > 0.5 and not lost else 0.0
            camera[k, base + FR_TAG_PIXEL] = obs[i_pix]
            camera[k, base + FR_TAG_PIXEL + 1] = obs[i_pix + 1]
            camera[k, base + FR_TAG_YAW] = obs[i_yaw]
        captured = step - n_late
        if captured >= 0 and captured % n_frame == 0:  # delivery of the frame captured n_late steps ago
            base = K_FRAMES + FRAME_SIZE * ((captured // n_frame) % CAMERA_FRAMES)
            decoded = camera[k, base + FR_DECODED] > 0.5
            camera[k, K_FRESH] = 1.0 if decoded else 0.0
            if decoded:
                camera[k, K_TAG_PIXEL] = camera[k, base + FR_TAG_PIXEL]
                camera[k, K_TAG_PIXEL + 1] = camera[k, base + FR_TAG_PIXEL + 1]
                camera[k, K_TAG_YAW] = camera[k, base + FR_TAG_YAW]
                camera[k, K_CAPTURE_STEP] = captured
        # The held values were float32 readings: writing them back is exact.
        obs[i_pix] = camera[k, K_TAG_PIXEL]
        obs[i_pix + 1] = camera[k, K_TAG_PIXEL + 1]
        obs[i_yaw] = camera[k, K_TAG_YAW]
        obs[i_det] = camera[k, K_FRESH]
        obs[i_age] = _age(camera, k, step, dt)
