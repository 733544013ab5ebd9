"""Batched dogwalk_env beside VMAS navigation at the same N, and SB3 PPO throughput, in one run.

Rows (``--json FILE`` writes them as ``{name, n_envs, env_steps_per_s, peer, peer_env_steps_per_s, ratio}``):
- ``BatchedDogWalkEnv`` (obscured_tank, all sensors, sensor noise on) vs ``vmas.make_env("navigation",
  n_agents=2, device="cpu", continuous_actions=True)`` at N = 1, 64, 1024, 4096. Env-steps = tank steps
  (N per batch step). Actions are uniform in [-1, 1] on every action DoF, drawn before timing (a bank of
  8 cycled). Ours is timed in steady state: ``_WARMUP`` batch steps run first, so episodes end (random
  actions collide or break the formation within seconds) and auto-reset at their steady rate inside the
  timed steps. VMAS is stepped without resets (navigation has no time limit here).
- SB3 PPO ``learn()`` timesteps/s with :class:`dogwalk_baselines.rl.vec_env.DogWalkVecEnv` vs ``SubprocVecEnv`` of
  single envs (a minimal single-agent Gymnasium wrapper, the same zero-action partner).

Each peer runs in its own fresh worker process (``--worker``), alternating ours / peer ``--repeats``
times; a row keeps each side's best repeat. Separate processes keep numba's and torch's thread pools
(two OpenMP runtimes) from competing for the two cores, and alternating spreads any background load
over both sides. Both libraries get ``--threads`` threads (default 2) and their default threading (numba's OpenMP layer
with the passive wait policy dogwalk_env sets, :mod:`dogwalk_env.threads`).

    python benchmarks/bench_batched.py --json bench_batched.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from typing import Any

from common import STEADY_BANK, STEADY_WARMUP, at_least, cpu_name, record, steady_batched_env, write_json

#: Batch steps timed per N (about 0.2-1 s each on 2 cores); both sides run STEADY_WARMUP steps first and
#: cycle STEADY_BANK pre-drawn action sets (common.py).
_STEPS = {1: 3000, 64: 400, 1024: 100, 4096: 30}
_WARMUP = STEADY_WARMUP
_BANK = STEADY_BANK
_OURS = "BatchedDogWalkEnv({scenario}, all sensors, noise on, preset {preset}; numba {layer} layer)"
_VMAS = "vmas navigation (2 agents, cpu, continuous)"


def _steps(n: int) -> int:
    return _STEPS.get(n, max(10, 100_000 // n))


# ------------------------------------------------------------------------------------------ workers
def _time_ours(n: int, scenario: str, preset: str) -> dict[str, float]:
    env, bank = steady_batched_env(n, scenario, preset)
    steps, ends = _steps(n), 0
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, term, trunc, _ = env.step(bank[k % _BANK])
        ends += int(term["asv"].sum() + trunc["asv"].sum())
    rate = n * steps / (time.perf_counter() - t0)
    return {"rate": rate, "resets_per_1000_tank_steps": 1000.0 * ends / (n * steps)}


def _time_vmas(n: int) -> dict[str, float]:
    import torch
    import vmas

    env = vmas.make_env("navigation", num_envs=n, device="cpu", continuous_actions=True, n_agents=2, seed=0)
    g = torch.Generator().manual_seed(0)
    bank = [[2 * torch.rand((n, 2), generator=g) - 1 for _ in env.agents] for _ in range(_BANK)]
    for k in range(3):
        env.step(bank[k])
    steps = _steps(n)
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(bank[k % _BANK])
    return {"rate": n * steps / (time.perf_counter() - t0)}


def _make_single(learner: str, scenario: str) -> Any:
    import gymnasium
    import numpy as np

    import dogwalk_env

    class SingleAgentEnv(gymnasium.Env):
        def __init__(self) -> None:
            self.env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True)
            self.partner = "asv" if learner == "auv" else "auv"
            self.observation_space = self.env.observation_space(learner)
            self.action_space = self.env.action_space(learner)
            self._zero = np.zeros(self.env.action_space(self.partner).shape, np.float32)

        def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
            obs, _ = self.env.reset(seed=seed)
            return obs[learner], {}

        def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
            obs, rew, term, trunc, _ = self.env.step({learner: action, self.partner: self._zero})
            return obs[learner], rew[learner], term[learner], trunc[learner], {}

    return SingleAgentEnv


def _time_ppo(which: str, n: int, timesteps: int, scenario: str) -> dict[str, float]:
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from dogwalk_baselines.rl.vec_env import DogWalkVecEnv

    if which == "ours":
        # partner=None: zero partner actions, as the peer's single envs below command.
        venv = DogWalkVecEnv(n, learner="auv", partner=None, scenario=scenario, sensor_noise=True, seed=0)
    else:
        venv = SubprocVecEnv([_make_single("auv", scenario) for _ in range(n)])
    model = PPO("MlpPolicy", venv, n_steps=128, batch_size=256, n_epochs=1, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))  # SB3's default would leave a /tmp/SB3-<time> folder
    model.learn(n * 128)  # warm-up (compilation caches, process start)
    t0 = time.perf_counter()
    model.learn(timesteps, reset_num_timesteps=False)
    rate = timesteps / (time.perf_counter() - t0)
    venv.close()
    return {"rate": rate}


def _worker(args: argparse.Namespace) -> None:
    """Run one side's measurements in this process and print them as one JSON line."""
    threads = args.threads
    if args.worker in ("ours", "ppo-ours"):
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    if args.worker in ("vmas", "ppo-ours", "ppo-subproc"):
        import torch

        torch.set_num_threads(threads)
    sizes = [int(s) for s in args.sizes.split(",") if s]
    if args.worker == "ours":
        out: Any = {str(n): _time_ours(n, args.scenario, args.preset) for n in sizes}
    elif args.worker == "vmas":
        out = {str(n): _time_vmas(n) for n in sizes}
    else:
        out = _time_ppo(args.worker[4:], args.ppo_envs, args.ppo_timesteps, args.scenario)
    if args.worker in ("ours", "ppo-ours"):
        import numba

        out["_threading_layer"] = numba.threading_layer()
    print(json.dumps(out), flush=True)


# ------------------------------------------------------------------------------------------ driver
def _run_worker(worker: str, args: argparse.Namespace, sizes: list[int]) -> dict[str, Any]:
    cmd = [sys.executable, os.path.abspath(__file__), "--worker", worker, "--sizes", ",".join(map(str, sizes)),
           "--scenario", args.scenario, "--preset", args.preset, "--threads", str(args.threads),
           "--ppo-envs", str(args.ppo_envs),
           "--ppo-timesteps", str(args.ppo_timesteps)]
    env = dict(os.environ, NUMBA_NUM_THREADS=os.environ.get("NUMBA_NUM_THREADS", str(args.threads)))
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"benchmark worker {worker!r} failed:\n{done.stderr[-4000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def measure(sizes: list[int], scenario: str, threads: int, ppo_envs: int, ppo_timesteps: int,
            repeats: int = 3, preset: str | None = None) -> list[dict]:
    """The batched rows (one per N) and the PPO row, printed as they are measured (``preset``: the env
    default when None)."""
    from dogwalk_env.config import EnvConfig

    preset = preset or EnvConfig().preset
    args = argparse.Namespace(scenario=scenario, threads=threads, ppo_envs=ppo_envs, ppo_timesteps=ppo_timesteps,
                              preset=preset)
    load_start = os.getloadavg()
    best: dict[str, dict[int, float]] = {"ours": {}, "vmas": {}}
    resets: dict[int, float] = {}
    layer = ppo_layer = "?"
    for rep in range(repeats):
        for side in ("ours", "vmas"):
            res = _run_worker(side, args, sizes)
            layer = res.pop("_threading_layer", layer)
            for key, row in res.items():
                n = int(key)
                if row["rate"] > best[side].get(n, 0.0):
                    best[side][n] = row["rate"]
                    if side == "ours":
                        resets[n] = row["resets_per_1000_tank_steps"]
        print(f"repeat {rep + 1}/{repeats}: " + "  ".join(
            f"N={n} {best['ours'][n]:,.0f} vs {best['vmas'][n]:,.0f}" for n in sizes), flush=True)
    records = []
    for n in sizes:
        ours, peer = best["ours"][n], best["vmas"][n]
        records.append(record(_OURS.format(scenario=scenario, preset=preset, layer=layer), n, ours, _VMAS, peer))
        print(f"N={n:<5} ours {ours:>12,.0f}  vmas {peer:>12,.0f}  ratio {ours / peer:6.2f}  "
              f"(resets per 1000 tank steps: {resets[n]:.1f})", flush=True)
    if ppo_envs > 0:
        rates: dict[str, float] = {}
        for _ in range(max(1, repeats - 1)):
            for side in ("ppo-ours", "ppo-subproc"):
                res = _run_worker(side, args, [])
                ppo_layer = res.pop("_threading_layer", ppo_layer)
                rates[side] = max(rates.get(side, 0.0), res["rate"])
        records.append(record(f"SB3 PPO learn() with DogWalkVecEnv (learner auv, timesteps/s; numba {ppo_layer} "
                              "layer)", ppo_envs,
                              rates["ppo-ours"], "SB3 PPO learn() with SubprocVecEnv of single envs",
                              rates["ppo-subproc"]))
        print(f"PPO N={ppo_envs}: ours {rates['ppo-ours']:,.0f}  subproc {rates['ppo-subproc']:,.0f}  "
              f"ratio {rates['ppo-ours'] / rates['ppo-subproc']:.2f}", flush=True)
    import numba
    import torch

    print(f"machine: {cpu_name()}, {os.cpu_count()} cpus, threads {threads}, "
          f"python {platform.python_version()}, torch {torch.__version__}, numba {numba.__version__} "
          f"({layer} threading layer); load average before {load_start[0]:.2f}, "
          f"after {os.getloadavg()[0]:.2f} (1 min)", flush=True)
    return records


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,64,1024,4096", help="comma-separated N (default 1,64,1024,4096)")
    parser.add_argument("--scenario", default="obscured_tank", help="the tank of our rows (default obscured_tank)")
    parser.add_argument("--preset", default=None, choices=["ideal", "honest"], help="the env's (default: its default)")
    parser.add_argument("--threads", type=at_least(1), default=int(os.environ.get("NUMBA_NUM_THREADS", "2")),
                        help="threads for each side (default NUMBA_NUM_THREADS, else 2)")
    parser.add_argument("--repeats", type=at_least(1), default=3, help="alternating runs per side; the best counts")
    parser.add_argument("--ppo-envs", type=at_least(0), default=8, help="N for the PPO rows (0 = skip)")
    parser.add_argument("--ppo-timesteps", type=at_least(1), default=8192,
                        help="PPO steps per timed run (skip the PPO rows with --ppo-envs 0)")
    parser.add_argument("--json", default=None, help="write the records to this file")
    parser.add_argument("--worker", default=None, choices=["ours", "vmas", "ppo-ours", "ppo-subproc"],
                        help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        _worker(args)
        return 0
    try:
        sizes = [int(s) for s in args.sizes.split(",")]
    except ValueError:
        parser.error(f"--sizes must be comma-separated integers, got {args.sizes!r}")
    if not sizes or min(sizes) < 1:
        parser.error(f"--sizes must be integers >= 1, got {args.sizes!r}")
    write_json(args.json, measure(sizes, args.scenario, args.threads, args.ppo_envs, args.ppo_timesteps,
                                  args.repeats, args.preset))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
