"""Where a batch step's time goes: each part of the per-tank kernel timed alone, one thread.

The tanks are ``bench_batched.py``'s (``common.steady_batched_env``: obscured_tank, all sensors, noise
on, uniform random actions), captured in steady state. Each part runs in a compiled loop over the captured
tanks, ``--repeats`` times over, best of ``--rounds``; then the whole batch kernel (one and two threads)
and ``BatchedDogWalkEnv.step``. The parts are timed on fixed commands and states (not a rollout), so
they do not add up to the kernel exactly: the kernel also decodes the actions, builds the infos' rows
and auto-resets the tanks that ended.

    python benchmarks/profile_kernel.py [--n 1024] [--repeats 20] [--rounds 5]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numba as nb
import numpy as np

from common import at_least, cpu_name, steady_batched_env
from dogwalk_env import noise
from dogwalk_env.batched import _CHUNKS_PER_THREAD
from dogwalk_env.engine import batch, scoring, tank
from dogwalk_env.engine import camera as cam
from dogwalk_env.engine.structs import BatchParams, Episode, Physics, Slots, Tanks
from dogwalk_env.layout import (
    ASV,
    ASV_OBS_DIM,
    AUV,
    AUV_OBS_DIM,
    AUX_DIM,
    E_DT,
    N_TERMS,
    NOISE_DIM,
    S_SONAR_BEAMS,
    S_SONAR_FAN,
    S_SONAR_HFOV,
    S_SONAR_RMAX,
    S_SONAR_RMIN,
    S_SONAR_VFOV,
    SONAR_SECTORS,
)
from dogwalk_env.physics.actuation import MODE_VELOCITY_ESTIMATE, MODE_VELOCITY_NO_DVL
from dogwalk_env.physics.integrator import substeps_row
from dogwalk_env.physics.vehicles import MAX_THRUSTERS
from dogwalk_env.sonar_sectors import SCAN_WORK_PER_BEAM, sonar_scan_into

#: The fixed normalised command every timed physics step gets ([2, 6], Fossen DoF order).
_COMMAND = np.array([[0.3, -0.2, 0.0, 0.0, 0.0, 0.2], [0.3, -0.2, 0.1, 0.0, 0.0, 0.2]])


@nb.njit
def _physics(physics: Physics, state: np.ndarray, slots: Slots, out: np.ndarray, reps: int) -> None:
    work = np.empty(tank.PHYSICS_WORK)
    for _ in range(reps):
        for i in range(state.shape[0]):
            tank.physics_step_into(state[i], _COMMAND, physics, slots.currents[i, 0], out[i], work)


@nb.njit
def _vehicle(p: np.ndarray, rows: np.ndarray, mode: int, n_substeps: int, dt: float, reps: int) -> None:
    row = np.empty(rows.shape[1])
    work = np.empty(MAX_THRUSTERS)
    for _ in range(reps):
        for i in range(rows.shape[0]):
            row[:] = rows[i]
            substeps_row(p, row, _COMMAND[1], mode, n_substeps, dt, 0.0, 0.0, 0.0, work)


@nb.njit
def _sense(tanks: Tanks, slots: Slots, sp: np.ndarray, reps: int) -> None:
    work = np.empty(tank.sense_work_size(sp))
    row = np.zeros(NOISE_DIM)
    obs_asv, obs_auv = np.empty(ASV_OBS_DIM, np.float32), np.empty(AUV_OBS_DIM, np.float32)
    aux = np.empty(AUX_DIM)
    state = np.empty(tanks.state.shape[1:])
    for _ in range(reps):
        for i in range(tanks.state.shape[0]):
            sc = batch._scene(slots, i, tanks.slot[i])
            state[:] = tanks.state[i]  # sense_into writes the onboard estimates into the state row
            tank.sense_into(state, sp, sc.obstacles, sc.tank, sc.path, tanks.waypoint[i], row, True, obs_asv,
                            obs_auv, aux, work)


@nb.njit
def _sonar(tanks: Tanks, slots: Slots, sp: np.ndarray, reps: int) -> None:
    n_beams = int(sp[S_SONAR_BEAMS])
    work = np.empty(SCAN_WORK_PER_BEAM * n_beams)
    sectors = np.empty(SONAR_SECTORS)
    pose = np.empty(6)
    for _ in range(reps):
        for i in range(tanks.state.shape[0]):
            tank.world_pose_into(tanks.state[i], AUV, pose)
            sc = batch._scene(slots, i, tanks.slot[i])
            sonar_scan_into(pose, tank.SONAR_OFFSET, n_beams, sp[S_SONAR_HFOV], sp[S_SONAR_VFOV], sp[S_SONAR_RMIN],
                            sp[S_SONAR_RMAX], sc.obstacles, sc.tank[0], sc.tank[1], work,
                            sp[S_SONAR_FAN : S_SONAR_FAN + 2 * n_beams], sectors)


@nb.njit
def _noise(keys: np.ndarray, rows: np.ndarray, reps: int) -> None:
    out = np.zeros(NOISE_DIM)
    for r in range(reps):
        for i in range(keys.shape[0]):
            noise.layout_row_into(keys[i], rows[i] + r, out)


@nb.njit
def _camera_scoring(tanks: Tanks, slots: Slots, params: BatchParams, camera: np.ndarray, reps: int) -> None:
    row = np.zeros(NOISE_DIM)
    terms = np.empty(N_TERMS)
    obs_asv, obs_auv = tanks.obs_asv.copy(), tanks.obs_auv.copy()
    for r in range(reps):
        for i in range(tanks.state.shape[0]):
            sc = batch._scene(slots, i, tanks.slot[i])
            before = Episode(tanks.time[i], tanks.unseen[i, ASV], tanks.unseen[i, AUV], tanks.waypoint[i],
                             tanks.dist[i])
            cam.camera_into(camera[i], tanks.noise_row[i] + r, params.sensors, params.episode[E_DT], row, True,
                            obs_asv[i], obs_auv[i])
            scoring.episode_step_into(tanks.aux[i], _COMMAND, obs_asv[i], sc.path, sc.rest, sc.time_limit,
                                      params.episode, before, terms)


def _best(run: Callable[[], None], rounds: int) -> float:
    run()  # compile
    best = np.inf
    for _ in range(rounds):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=at_least(1), default=1024, help="tanks (default 1024)")
    parser.add_argument("--repeats", type=at_least(1), default=20, help="passes over the tanks per timing (default 20)")
    parser.add_argument("--rounds", type=at_least(1), default=5, help="timings per part; the best counts (default 5)")
    args = parser.parse_args(argv)
    n, reps = args.n, args.repeats

    env, bank = steady_batched_env(n, "obscured_tank")
    tanks = env._tanks
    physics, params, slots = Physics(*tuple(env._physics)), BatchParams(*tuple(env._params)), Slots(*tuple(env._slots))
    sp = params.sensors
    out = np.empty_like(tanks.state)
    asv_rows, auv_rows = tanks.state[:, ASV].copy(), tanks.state[:, AUV].copy()

    nb.set_num_threads(1)
    parts = {
        "physics, both vehicles": lambda: _physics(physics, tanks.state, slots, out, reps),
        "  ASV (LiDAR velocity estimate loop)": lambda: _vehicle(physics.asv, asv_rows, MODE_VELOCITY_ESTIMATE,
                                                                physics.n_substeps, physics.dt, reps),
        "  AUV (no DVL)": lambda: _vehicle(physics.auv, auv_rows, MODE_VELOCITY_NO_DVL, physics.n_substeps,
                                           physics.dt, reps),
        "sensing (tank.sense_into)": lambda: _sense(tanks, slots, sp, reps),
        "  sonar scan (64 beams, sectors)": lambda: _sonar(tanks, slots, sp, reps),
        "noise row": lambda: _noise(tanks.noise_key, tanks.noise_row, reps),
        "camera memory and scoring": lambda: _camera_scoring(tanks, slots, params, tanks.camera.copy(), reps),
    }
    print(f"per tank step, N = {n}, one thread, best of {args.rounds}:")
    for name, run in parts.items():
        print(f"  {name:<40} {_best(run, args.rounds) / (reps * n) * 1e6:6.3f} us")
    args_step = (tuple(env._params), tuple(env._physics), tuple(env._slots), tuple(tanks), bank[0]["asv"],
                 bank[0]["auv"])
    most = min(2, nb.config.NUMBA_NUM_THREADS)  # two threads, as bench_batched.py, where the host has them
    for threads in sorted({1, most}):
        nb.set_num_threads(threads)
        t = _best(lambda: batch.batch_step(*args_step, _CHUNKS_PER_THREAD * threads), 3 * args.rounds)
        label = f"whole batch kernel, {threads} thread{'s' if threads > 1 else ''}"
        print(f"  {label:<40} {t / n * 1e6:6.3f} us  ({t * 1e3:.2f} ms per call)")
    nb.set_num_threads(most)

    def rollout() -> None:
        for k in range(100):
            env.step(bank[k % len(bank)])

    t = _best(rollout, args.rounds) / 100
    label = f"BatchedDogWalkEnv.step, {most} thread{'s' if most > 1 else ''}"
    print(f"  {label:<40} {t / n * 1e6:6.3f} us  ({t * 1e3:.2f} ms per step, {n / t:,.0f} env-steps/s)")
    print(f"machine: {cpu_name()}, numba {nb.__version__} ({nb.threading_layer()} threading layer)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
