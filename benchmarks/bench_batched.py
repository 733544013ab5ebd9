"""Batched dogwalk_env beside VMAS navigation at the same N, and SB3 PPO throughput, in one run.

Rows (``--json FILE`` writes them as ``{name, n_envs, env_steps_per_s, peer, peer_env_steps_per_s, ratio}``):
- ``BatchedDogWalkEnv`` (obscured_tank, all sensors, noise on) vs ``vmas.make_env("navigation",
  n_agents=2, device="cpu", continuous_actions=True)`` at N = 1, 64, 1024, 4096. Env-steps = tank
  steps (N per batch step). Random actions drawn before timing; our auto-resets are timed (they are
  part of stepping), the initial reset is not. VMAS is stepped without resets (navigation has no
  time limit here).
- SB3 PPO ``learn()`` timesteps/s with :class:`dogwalk_env.vec_env.DogWalkVecEnv` vs ``SubprocVecEnv``
  of single envs (a minimal single-agent Gymnasium wrapper, the same zero-action partner).

Threads: numba and torch both get ``--threads`` (default 2) so the peers share the same cores; numba
uses its workqueue threading layer unless NUMBA_THREADING_LAYER says otherwise (see below).

    NUMBA_NUM_THREADS=2 python benchmarks/bench_batched.py --json bench_batched.json
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any

_THREADS_DEFAULT = "2"
os.environ.setdefault("NUMBA_NUM_THREADS", _THREADS_DEFAULT)  # must precede the numba import
# numba's default OpenMP layer spin-waits between parallel regions. With anything else on the 2 cores
# (torch's own OpenMP pool for the VMAS and PPO rows, another job) the spinning threads starve each
# other: 43k instead of 290k env-steps/s at N = 1024 with one busy core. numba's workqueue layer
# sleeps instead, and is as fast on idle cores. Override with NUMBA_THREADING_LAYER=omp to compare.
os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")

import numpy as np  # noqa: E402
from common import record, write_json  # noqa: E402

#: Batch steps timed per N (about a second or two each on 2 cores).
_STEPS = {1: 3000, 64: 300, 1024: 40, 4096: 12}
_BANK = 8  # distinct pre-drawn action sets, cycled


def _time_ours(n: int, steps: int, scenario: str) -> float:
    from dogwalk_env.batched import BatchedDogWalkEnv

    env = BatchedDogWalkEnv(n, scenario=scenario, sensor_noise=True)
    rng = np.random.default_rng(0)
    bank = [{a: rng.uniform(-1, 1, (n, env.action_space(a).shape[0])) for a in ("asv", "auv")}
            for _ in range(_BANK)]
    env.reset(seed=0)
    for k in range(3):  # warm-up: compilation/caches
        env.step(bank[k])
    env.reset(seed=1)
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(bank[k % _BANK])
    return n * steps / (time.perf_counter() - t0)


def _time_vmas(n: int, steps: int) -> float:
    import torch
    import vmas

    env = vmas.make_env("navigation", num_envs=n, device="cpu", continuous_actions=True, n_agents=2, seed=0)
    g = torch.Generator().manual_seed(0)
    bank = [[2 * torch.rand((n, 2), generator=g) - 1 for _ in env.agents] for _ in range(_BANK)]
    for k in range(3):
        env.step(bank[k])
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(bank[k % _BANK])
    return n * steps / (time.perf_counter() - t0)


def _make_single(learner: str, scenario: str, seed: int) -> Any:
    import gymnasium

    import dogwalk_env

    class SingleAgentEnv(gymnasium.Env):
        def __init__(self) -> None:
            self.env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True)
            self.partner = "asv" if learner == "auv" else "auv"
            self.observation_space = self.env.observation_space(learner)
            self.action_space = self.env.action_space(learner)
            self._zero = np.zeros(self.env.action_space(self.partner).shape, np.float32)

        def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
            obs, _ = self.env.reset(seed=seed)
            return obs[learner], {}

        def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
            obs, rew, term, trunc, _ = self.env.step({learner: action, self.partner: self._zero})
            return obs[learner], rew[learner], term[learner], trunc[learner], {}

    return SingleAgentEnv


def _time_ppo(n: int, timesteps: int, scenario: str) -> tuple[float, float]:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from dogwalk_env.vec_env import DogWalkVecEnv

    def run(venv: Any) -> float:
        model = PPO("MlpPolicy", venv, n_steps=128, batch_size=256, n_epochs=1, seed=0, device="cpu")
        model.learn(n * 128)  # warm-up (compilation, process start)
        t0 = time.perf_counter()
        model.learn(timesteps, reset_num_timesteps=False)
        rate = timesteps / (time.perf_counter() - t0)
        venv.close()
        return rate

    ours = run(DogWalkVecEnv(n, learner="auv", scenario=scenario, sensor_noise=True, seed=0))
    cls = _make_single("auv", scenario, 0)
    peer = run(SubprocVecEnv([cls for _ in range(n)]))
    return ours, peer


def measure(sizes: list[int], scenario: str, threads: int, ppo_envs: int, ppo_timesteps: int) -> list[dict]:
    """The batched rows (one per N) and the PPO row, printed as they are measured."""
    import numba
    import torch

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    torch.set_num_threads(threads)
    load_start = os.getloadavg()
    records = []
    for n in sizes:
        steps = _STEPS.get(n, max(10, 40_000 // n))
        ours = _time_ours(n, steps, scenario)
        peer = _time_vmas(n, steps)
        records.append(record(f"BatchedDogWalkEnv({scenario}, all sensors, noise on)", n, ours,
                              "vmas navigation (2 agents, cpu, continuous)", peer))
        print(f"N={n:<5} ours {ours:>12.0f}  vmas {peer:>12.0f}  ratio {ours / peer:6.2f}", flush=True)
    if ppo_envs > 0:
        ours, peer = _time_ppo(ppo_envs, ppo_timesteps, scenario)
        records.append(record("SB3 PPO learn() with DogWalkVecEnv (learner auv, timesteps/s)", ppo_envs, ours,
                              "SB3 PPO learn() with SubprocVecEnv of single envs", peer))
        print(f"PPO N={ppo_envs}: ours {ours:.0f}  subproc {peer:.0f}  ratio {ours / peer:.2f}", flush=True)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cpus, threads {threads}, "
          f"python {platform.python_version()}, torch {torch.__version__}, numba {numba.__version__} "
          f"({numba.threading_layer()} threading layer); load average before {load_start[0]:.2f}, "
          f"after {os.getloadavg()[0]:.2f} (1 min)")
    return records


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,64,1024,4096", help="comma-separated N")
    parser.add_argument("--scenario", default="obscured_tank")
    parser.add_argument("--threads", type=int, default=int(os.environ["NUMBA_NUM_THREADS"]))
    parser.add_argument("--ppo-envs", type=int, default=8, help="N for the PPO rows (0 = skip)")
    parser.add_argument("--ppo-timesteps", type=int, default=8192)
    parser.add_argument("--json", default=None, help="write the records to this file")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    write_json(args.json, measure(sizes, args.scenario, args.threads, args.ppo_envs, args.ppo_timesteps))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
