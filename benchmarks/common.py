"""Helpers shared by the benchmark scripts: the row format, the JSON writer, and the training tanks a
controller diagnostic runs on."""

from __future__ import annotations

import argparse
import functools
import platform
from typing import Any


def at_least(lo: int) -> Any:
    """An argparse type: an integer >= ``lo`` (a rate of a run of 0 steps would divide by zero). Not
    dogwalk.arguments.int_at_least: that module imports the package, which the VMAS worker must not load."""
    def parse(text: str) -> int:
        if not (text.isascii() and text.isdigit()) or int(text) < lo:
            raise argparse.ArgumentTypeError(f"must be an integer >= {lo}, got {text!r}")
        return int(text)

    return parse


def record(name: str, n_envs: int, ours: float, peer: str, peer_rate: float) -> dict[str, Any]:
    """One benchmark row: ``{name, n_envs, env_steps_per_s, peer, peer_env_steps_per_s, ratio, host}``.
    ``host`` is :func:`cpu_name`: the ratios move with the host, so a results file names its own."""
    return {
        "name": name,
        "n_envs": n_envs,
        "env_steps_per_s": round(ours, 1),
        "peer": peer,
        "peer_env_steps_per_s": round(peer_rate, 1),
        "ratio": round(ours / peer_rate, 2),
        "host": cpu_name(),
    }


@functools.cache  # every results row names it; the host does not change within a run
def cpu_name() -> str:
    """The host CPU as the kernel names it and as LLVM targets it (numba compiles for the latter): the
    ratios move with the host (an AVX-512 Xeon and an AVX2 EPYC gave different N = 1,024 ratios for the
    same code, benchmarks/README.md)."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            model = next((line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")), model)
    except OSError:
        pass
    try:
        import llvmlite.binding as llvm

        return f"{model} (LLVM target {llvm.get_host_cpu_name()})"
    except ImportError:
        return model


#: The batched benchmark's tanks: pre-drawn random action sets, cycled, and the batch steps run before
#: timing, so that the random actions' episode ends and auto-resets have reached their steady rate.
STEADY_BANK = 8
STEADY_WARMUP = 150


def steady_batched_env(n: int, scenario: str, preset: str | None = None) -> tuple[Any, list[dict[str, Any]]]:
    """``BatchedDogWalkEnv(n, scenario, sensor noise on, preset)`` reset with seed 0 and stepped
    STEADY_WARMUP times on its action bank, and that bank (STEADY_BANK dicts of uniform [-1, 1] actions,
    seed 0): the tanks ``bench_batched.py`` times and ``profile_kernel.py`` takes apart."""
    import numpy as np

    from dogwalk_env.batched import BatchedDogWalkEnv

    kwargs = {} if preset is None else {"preset": preset}
    env = BatchedDogWalkEnv(n, scenario=scenario, sensor_noise=True, **kwargs)
    rng = np.random.default_rng(0)
    bank = [{a: rng.uniform(-1, 1, (n, env.action_space(a).shape[0])) for a in ("asv", "auv")}
            for _ in range(STEADY_BANK)]
    env.reset(seed=0)
    for k in range(STEADY_WARMUP):  # compilation is cached; this brings the auto-resets to their steady rate
        env.step(bank[k % STEADY_BANK])
    return env, bank


def write_json(path: str | None, records: list[dict[str, Any]]) -> None:
    """Write the rows to ``path`` whole or not at all (nothing when it is None)."""
    if path:
        from dogwalk_env.atomic import write_json

        write_json(path, records, end="\n")


def training_tanks(description: str) -> tuple[dict[str, Any], list[int], list[Any]]:
    """The command line of a tank-by-tank diagnostic (``--set FIELD=VALUE ...``, ``--first``,
    ``--episodes``): (the DogWalkingConfig overrides, the seeds, the training family's 1-3 obstacle
    tanks: seed 0, ``random``, tank i with seed i)."""
    from dogwalk.families import random_tank
    from tune_controllers import _pairs  # FIELD=VALUE words, as tune_controllers.py reads them

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--set", nargs="*", default=[], help="DogWalkingConfig overrides, field=value")
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=500)
    args = ap.parse_args()
    seeds = list(range(args.first, args.first + args.episodes))
    return _pairs(args.set), seeds, [random_tank(0, i, (1, 3)) for i in seeds]
