"""RLlib's sampling rate on the dog walking task: the batched env runner vs RLlib's PettingZoo path.

Rows (``--json FILE`` writes them as ``{name, n_envs, env_steps_per_s, peer, peer_env_steps_per_s, ratio}``):

- ``sample``: env steps per second that RLlib's own counter reports, ``num_env_steps_sampled_lifetime``
  from the env runner's ``get_metrics()``, over the wall time of repeated ``EnvRunner.sample()`` calls
  (exploration on, IPPO's modules, one runner in the process). Ours:
  :class:`dogwalk_baselines.rllib.env_runner.BatchedEnvRunner` with N tanks per runner. Peer: RLlib's
  ``MultiAgentEnvRunner`` on ``ParallelPettingZooEnv(dogwalk_env.parallel_env(...))`` with k envs per
  runner (RLlib's ``SyncVectorMultiAgentEnv``).
- ``train``: the same counter over the wall time of ``Algorithm.train()`` iterations (PPO learning
  included: 5 epochs, minibatch 1,024), ours vs the same peer path.

Both sides: the bench's scenario, all sensors, sensor noise on, RLlib 2.60's new API stack, the same
:class:`dogwalk_policies.team_module.TeamPPOModule`; compilation and the first sample are not timed.
Each side runs in a fresh worker process (``--worker``), alternating ``--repeats`` times; a row keeps
each side's best. Needs ``ray[rllib]``.

    python benchmarks/bench_rllib.py --json bench_rllib.json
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

from common import record, write_json

_PZ = "RLlib MultiAgentEnvRunner + ParallelPettingZooEnv(parallel_env({scenario})), {k} env(s)/runner"
_OURS = "RLlib BatchedEnvRunner (dogwalk_baselines.rllib), {n} tanks/runner"


def _config(side: str, scenario: str, n: int) -> Any:
    import dogwalk_env
    from dogwalk_baselines.rllib import config as rl_config

    if side.endswith("ours"):
        env_cfg = {"scenario": scenario, "sensor_noise": True, "global_state": False}
        return rl_config.ppo_config("ippo", env_cfg, n_envs=n, fragment=64, minibatch=1024, epochs=5, seed=0)
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    from dogwalk_policies.team_module import TeamPPOModule

    make = lambda cfg: ParallelPettingZooEnv(dogwalk_env.parallel_env(scenario=scenario, sensor_noise=True))  # noqa: E731
    register_env("dogwalk_pettingzoo", make)
    probe = dogwalk_env.parallel_env(scenario=scenario)
    specs = {a: RLModuleSpec(module_class=TeamPPOModule, observation_space=probe.observation_space(a),
                             action_space=probe.action_space(a), model_config={"critic": "local"})
             for a in probe.possible_agents}
    cfg = rl_config.ppo_config("ippo", {"scenario": scenario}, n_envs=n, fragment=64, minibatch=1024, epochs=5,
                               seed=0, runner="stock")
    return cfg.environment("dogwalk_pettingzoo", env_config={}).rl_module(
        rl_module_spec=MultiRLModuleSpec(rl_module_specs=specs))


def _steps(metrics: dict) -> float:
    from ray.rllib.utils.metrics import NUM_ENV_STEPS_SAMPLED_LIFETIME

    value = metrics[NUM_ENV_STEPS_SAMPLED_LIFETIME]
    return float(value.peek() if hasattr(value, "peek") else value)


def _worker(side: str, scenario: str, n: int, seconds: float) -> dict[str, float]:
    import torch

    torch.set_num_threads(1)
    os.environ.setdefault("RAY_AUTH_MODE", "disabled")
    if side.startswith("sample"):
        from dogwalk_baselines.rllib.env_runner import BatchedEnvRunner
        from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner

        cfg = _config(side, scenario, n)
        runner = (BatchedEnvRunner if side.endswith("ours") else MultiAgentEnvRunner)(config=cfg)
        runner.sample()  # compilation, first resets
        start_steps = _steps(runner.get_metrics())
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            runner.sample()
        wall = time.perf_counter() - t0
        return {"rate": (_steps(runner.get_metrics()) - start_steps) / wall}
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS

    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    algo = _config(side, scenario, n).build_algo()
    first = algo.train()
    start_steps = _steps(first[ENV_RUNNER_RESULTS])
    t0 = time.perf_counter()
    last = first
    while time.perf_counter() - t0 < seconds:
        last = algo.train()
    wall = time.perf_counter() - t0
    algo.stop()
    ray.shutdown()
    return {"rate": (_steps(last[ENV_RUNNER_RESULTS]) - start_steps) / wall}


def _run_worker(side: str, scenario: str, n: int, seconds: float) -> dict[str, float]:
    cmd = [sys.executable, __file__, "--worker", side, "--scenario", scenario, "--n", str(n),
           "--seconds", str(seconds)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=1800,
                         env={**os.environ, "RAY_AUTH_MODE": "disabled"})
    if out.returncode != 0:
        raise SystemExit(f"worker {side} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def measure(scenario: str, tanks: int = 256, pz_envs: int = 4, seconds: float = 20.0, repeats: int = 2,
            train: bool = True) -> list[dict[str, Any]]:
    """The sample row (and the train row), printed as they are measured."""
    records = []
    kinds = ["sample", "train"] if train else ["sample"]
    for kind in kinds:
        best: dict[str, float] = {}
        for _ in range(repeats):
            for side, n in ((f"{kind}-ours", tanks), (f"{kind}-pz", pz_envs)):
                best[side] = max(best.get(side, 0.0), _run_worker(side, scenario, n, seconds)["rate"])
        what = "EnvRunner.sample()" if kind == "sample" else "Algorithm.train() (PPO learning included)"
        rec = record(f"{_OURS.format(n=tanks)}: {what}, num_env_steps_sampled_lifetime/s", tanks, best[f"{kind}-ours"],
                     _PZ.format(scenario=scenario, k=pz_envs), best[f"{kind}-pz"])
        records.append(rec)
        print(f"RLlib {kind:<6} ours {rec['env_steps_per_s']:>10,.0f}  PettingZoo wrapper "
              f"{rec['peer_env_steps_per_s']:>8,.0f}  ratio {rec['ratio']:.1f}x", flush=True)
    return records


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="obscured_tank")
    parser.add_argument("--tanks", type=int, default=256, help="tanks per BatchedEnvRunner (default 256)")
    parser.add_argument("--pz-envs", type=int, default=4, help="envs per MultiAgentEnvRunner (default 4)")
    parser.add_argument("--seconds", type=float, default=20.0, help="timed seconds per side and repeat")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--no-train", action="store_true", help="the sample row only")
    parser.add_argument("--json", default=None)
    parser.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--n", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(_worker(args.worker, args.scenario, args.n, args.seconds)))
        return 0
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          f"load {os.getloadavg()[0]:.2f}")
    write_json(args.json, measure(args.scenario, args.tanks, args.pz_envs, args.seconds, args.repeats,
                                  train=not args.no_train))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
