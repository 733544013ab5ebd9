"""The named structures the compiled kernels pass: NamedTuples of arrays and scalars.

numba passes a NamedTuple as one struct of its members (no copy, no Python object inside a kernel), so
a kernel reads ``scene.path`` where it used to take one more positional argument. The arrays inside
are themselves packed by :mod:`dogwalk_env.layout`. Build them with the exact scalar types given
(``int``, ``float``, ``bool``): another type is another compiled specialisation.

From Python, hand a kernel each structure as a plain tuple, ``tuple(s)``; the kernels Python calls
rebuild the NamedTuple (``Scene(*scene)``, free) and accept either. Why: numba's dispatcher types a
plain tuple of arrays in C, but a NamedTuple in Python, about 0.2 us per member on every call, which
would be a fifth of a single-env step. Structures are never nested, so that ``tuple(s)`` is flat.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


# --------------------------------------------------------------------------------------------------
# One tank (the single env, and each tank inside the batch kernels)
# --------------------------------------------------------------------------------------------------
class Physics(NamedTuple):
    """Both vehicles and the integrator of an env, fixed for its life."""

    asv: np.ndarray  # physics.pack(mallard())
    auv: np.ndarray  # physics.pack(bluerov2_heavy())
    mode: int  # physics.MODE_VELOCITY, MODE_WRENCH or actuation.MODE_VELOCITY_HONEST (preset "honest")
    n_substeps: int  # physics steps per control step
    dt: float  # one physics step (s)
    pitch_limit: float  # largest |pitch| of a valid state (rad)


class Scene(NamedTuple):
    """One tank's scenario as the kernels read it (tank frame, SI units)."""

    obstacles: np.ndarray  # [n, layout.OBSTACLE_SIZE]
    tank: np.ndarray  # [length, width, depth]
    path: np.ndarray  # [m, 2] the ASV's waypoints; the last one is the target
    rest: np.ndarray  # [m] path length left after each waypoint (scoring.path_tables)
    current: np.ndarray  # [3] ocean current (m/s)
    start: np.ndarray  # [2, 6] start poses [asv, auv] (x, y, z, roll, pitch, yaw)
    time_limit: float  # (s)


class Episode(NamedTuple):
    """What the scoring carries from one step of an episode to the next."""

    time: float  # (s), a whole number of steps
    unseen_asv: float  # time the ASV camera has been without the AUV tag (s)
    unseen_auv: float  # and the AUV camera without the ASV tag (s)
    waypoint: int  # the ASV planner's current waypoint
    dist_to_go: float  # ASV path length left (m), for the progress reward


# --------------------------------------------------------------------------------------------------
# N tanks (engine.batch)
# --------------------------------------------------------------------------------------------------
class BatchParams(NamedTuple):
    """What every tank of a batch shares, fixed for the batch's life (and its :class:`Physics`)."""

    sensors: np.ndarray  # config.pack_sensors
    episode: np.ndarray  # config.pack_episode
    asv_dofs: np.ndarray  # int64 [3]: the Fossen DoF of each ASV action entry (layout.ACTION_DOFS)
    auv_dofs: np.ndarray  # int64 [6]
    noisy: bool  # sensor noise on
    auto_reset: bool  # reset a finished tank within the step (else freeze it)
    flip_slot: bool  # a reset tank moves to its other scenario slot (the random family)


class Slots(NamedTuple):
    """Two scenario slots per tank, padded to the largest scenario: slot s of tank i is ``[i, s]``."""

    starts: np.ndarray  # [N, 2, 2, 6]
    obstacles: np.ndarray  # [N, 2, max obstacles, OBSTACLE_SIZE]
    n_obs: np.ndarray  # int64 [N, 2] obstacles used
    tanks: np.ndarray  # [N, 2, 3]
    paths: np.ndarray  # [N, 2, max waypoints, 2]
    rests: np.ndarray  # [N, 2, max waypoints]
    n_path: np.ndarray  # int64 [N, 2] waypoints used
    currents: np.ndarray  # [N, 2, 3]
    time_limits: np.ndarray  # [N, 2]


class Tanks(NamedTuple):
    """Every tank's state from one batch call to the next (row i is tank i). Kernels return new ones."""

    state: np.ndarray  # [N, 2, STATE_DIM]
    obs_asv: np.ndarray  # float32 [N, ASV_OBS_DIM] the last observations (a frozen tank repeats them)
    obs_auv: np.ndarray  # float32 [N, AUV_OBS_DIM]
    aux: np.ndarray  # [N, AUX_DIM] their ground truth
    time: np.ndarray  # [N] (s)
    unseen: np.ndarray  # [N, 2] (Episode.unseen_asv, unseen_auv)
    waypoint: np.ndarray  # int64 [N]
    dist: np.ndarray  # [N] (Episode.dist_to_go)
    slot: np.ndarray  # int64 [N] the scenario slot in use
    noise_key: np.ndarray  # uint64 [N] the episode's noise key (dogwalk_env.noise)
    noise_row: np.ndarray  # int64 [N] the next noise row
    ended: np.ndarray  # int64 [N] a frozen tank's outcome code, OUTCOME_RUNNING for a live one
    camera: np.ndarray  # [N, 2, CAMERA_DIM] each tank's camera memory (engine.camera)


class Rows(NamedTuple):
    """What one set of tank rows reports: the observations, their ground truth and the episode results."""

    obs_asv: np.ndarray  # float32 [N, ASV_OBS_DIM]
    obs_auv: np.ndarray  # float32 [N, AUV_OBS_DIM]
    aux: np.ndarray  # [N, AUX_DIM]
    terms: np.ndarray  # [N, N_TERMS] reward terms
    time: np.ndarray  # [N]
    waypoint: np.ndarray  # int64 [N]
    outcome: np.ndarray  # int64 [N] outcome code
    flags: np.ndarray  # int64 [N, FLAGS_DIM] infos' integer fields of aux (layout.FLAGS)


class StepResult(NamedTuple):
    """One batch step. The rows to return are ``now()``: ``tanks``' observations, ground truth, time and
    waypoint with ``terms``, ``outcome`` and ``flags`` (a tank reset in this step: its new episode's first
    reading, terms 0, outcome running). ``final``: the step's own rows (an ended episode's last)."""

    status: np.ndarray  # int64 [N] tank.STATUS_* or batch.STATUS_BAD_ACTION; the batch is void unless all 0
    status_robot: np.ndarray  # int64 [N] the robot (or agent) a non-OK status refers to
    reward: np.ndarray  # [N]
    tanks: Tanks  # after the step (and the auto-resets)
    terms: np.ndarray  # [N, N_TERMS] the returned rows' reward terms
    outcome: np.ndarray  # int64 [N] their outcome codes
    flags: np.ndarray  # int64 [N, FLAGS_DIM] their infos' integer fields
    final: Rows

    def now(self) -> Rows:
        """The rows to return (the same arrays, no copies)."""
        t = self.tanks
        return Rows(t.obs_asv, t.obs_auv, t.aux, self.terms, t.time, t.waypoint, self.outcome, self.flags)
