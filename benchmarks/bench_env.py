"""Env steps per second of dogwalk_env beside PettingZoo MPE's simple_spread, in the same run.

Random actions (drawn before timing), resets excluded from the timed total. Prints both figures and
their ratio; ``--json FILE`` writes one record per row:
``{name, n_envs, env_steps_per_s, peer, peer_env_steps_per_s, ratio}``. ``--batched`` adds the rows of
``bench_batched.py`` (the batched env vs VMAS at N = 1, 64, 1024, 4096 and SB3 PPO throughput) to the
same run and file; ``--rllib`` adds those of ``bench_rllib.py`` (RLlib's sampling rate with the batched
env runner beside RLlib's PettingZoo wrapper; needs ray[rllib]).

    python benchmarks/bench_env.py --steps 20000 --batched --rllib --json bench.json
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from common import at_least, cpu_name, record, write_json


def _time_steps(make_env: Callable[[], Any], steps: int, seed: int) -> float:
    """Steps per second of a ParallelEnv under pre-drawn random actions, resets not timed."""
    env = make_env()
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    bank = []
    for _ in range(min(steps, 2000)):
        bank.append({a: _sample(env.action_space(a), rng) for a in env.possible_agents})
    # Warm-up (JIT compilation, caches).
    for i in range(200):
        env.step({a: bank[i % len(bank)][a] for a in env.agents})
        if not env.agents:
            env.reset()
    env.reset(seed=seed)
    elapsed = 0.0
    done = 0
    while done < steps:
        t0 = time.perf_counter()
        while done < steps and env.agents:
            env.step({a: bank[done % len(bank)][a] for a in env.agents})
            done += 1
        elapsed += time.perf_counter() - t0
        if not env.agents:
            env.reset()
    env.close()
    return done / elapsed


def _sample(space: Any, rng: np.random.Generator) -> Any:
    if hasattr(space, "n"):  # Discrete
        return int(rng.integers(space.n))
    return rng.uniform(space.low, space.high).astype(space.dtype)


def _simple_spread() -> tuple[Any, str]:
    """MPE's simple_spread module and its name: mpe2 1.2 renamed simple_spread_v3 to simple_spread_v4
    (same task and dynamics); take whichever the installed mpe2 has."""
    import importlib

    for name in ("simple_spread_v4", "simple_spread_v3"):
        try:
            return importlib.import_module(f"mpe2.{name}"), name
        except ImportError:
            continue
    raise SystemExit("the MPE peer needs mpe2: pip install torch==2.13.0 && pip install -e \".[bench]\" "
                     "(from the repository's folder)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=at_least(1), default=20000, help="timed steps per env (default 20000)")
    parser.add_argument("--repeats", type=at_least(1), default=3,
                        help="alternating repeats; the best of each is kept (default 3)")
    parser.add_argument("--scenario", default="obscured_tank", help="the tank of our rows (default obscured_tank)")
    parser.add_argument("--preset", default=None, choices=["ideal", "honest"],
                        help="the env's preset (default: EnvConfig's, honest)")
    parser.add_argument("--batched", action="store_true", help="also run bench_batched.py's rows (needs vmas, torch)")
    parser.add_argument("--rllib", action="store_true", help="also run bench_rllib.py's rows (needs ray[rllib])")
    parser.add_argument("--json", default=None, help="write the records to this file")
    args = parser.parse_args(argv)

    import dogwalk_env
    from dogwalk_env.config import EnvConfig

    preset = args.preset or EnvConfig().preset
    spread, spread_name = _simple_spread()
    ours_make = lambda: dogwalk_env.parallel_env(scenario=args.scenario, sensor_noise=True, preset=preset)  # noqa: E731
    peer_make = lambda: spread.parallel_env(continuous_actions=True)  # noqa: E731
    ours, peer = [], []
    for r in range(args.repeats):  # alternate so both see the same machine load
        ours.append(_time_steps(ours_make, args.steps, seed=r))
        peer.append(_time_steps(peer_make, args.steps, seed=r))
    best_ours, best_peer = max(ours), max(peer)
    row = record(f"dogwalk_env parallel_env({args.scenario}, all sensors, noise on, preset {preset})", 1, best_ours,
                 f"mpe2 {spread_name} (continuous actions)", best_peer)
    print(f"machine: {cpu_name()}, python {platform.python_version()}")
    print(f"{'env':<60} {'steps/s':>10}")
    print(f"{row['name']:<60} {best_ours:>10.0f}")
    print(f"{row['peer']:<60} {best_peer:>10.0f}")
    print(f"ratio: {row['ratio']:.2f}x  (repeats: ours {[round(x) for x in ours]}, peer {[round(x) for x in peer]})")
    records = [row]
    if args.batched:
        import bench_batched

        # Its rows run in worker processes of their own (numba and torch threads each get the cores).
        records.extend(bench_batched.measure([1, 64, 1024, 4096], args.scenario, threads=2, ppo_envs=8,
                                             ppo_timesteps=8192, repeats=args.repeats, preset=preset))
    if args.rllib:
        import bench_rllib

        records.extend(bench_rllib.measure(args.scenario, repeats=max(1, args.repeats - 1)))
    write_json(args.json, records)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
