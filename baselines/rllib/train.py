"""``dogwalk train --algo ippo|mappo``: both robots learn with RLlib's PPO, fed by the batched engine.

``train(TeamTrainConfig(...))`` builds :func:`dogwalk_baselines.rllib.config.ppo_config`'s Algorithm
(in this process, on a local Ray, or on a running cluster with ``ray_address``), calls ``train()``
until ``timesteps`` env steps (RLlib's ``num_env_steps_sampled_lifetime``) are sampled, and every
``eval_every`` steps saves an RLlib checkpoint and evaluates it on held-out tanks through the one
episode runner, loading the team from that checkpoint exactly as ``dogwalk evaluate --policy RUN_DIR``
does (:mod:`dogwalk_policies.learned_team`). ``train(..., resume=DIR)`` restores the last checkpoint
(modules, optimisers, counters) and continues to the new total. As for the SB3 runs, a new run needs an
output directory that does not exist yet or is empty, and nothing is written there until the env settings
have been checked and the Algorithm built.

Output directory::

    DIR/config.json               the TeamTrainConfig
    DIR/team.json                 algorithm, checkpoint to act with (the latest), observation bounds and fields
    DIR/checkpoints/step_N/       RLlib Algorithm checkpoints (modules under learner_group/learner/rl_module/)
    DIR/learning_curve.csv        timesteps, wall_s (training time, evaluations excluded), eval_* (held-out),
                                  train_* (training episodes: success rate, team return, episodes so far)
    DIR/learning_curve.png, .pdf  the curve (needs matplotlib)
    DIR/evaluations.jsonl         per evaluation: timesteps, wall_s and each held-out episode's success,
                                  return, length and outcome

Reproducibility: RLlib seeds each env runner (``seed + runner index``: its tanks and torch) and the
learner. With the default ``runners=0`` a run is repeatable in the same environment, whatever the hash
seed (:class:`~dogwalk_baselines.rllib.config.OrderedPPOLearner`); with remote runners the order in
which their samples arrive, and so the result, can vary. A resume is seeded with
``resume_seed(seed, steps trained)``: new tanks and noise, the same for every resume from one checkpoint.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import os
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dogwalk_baselines.rl.run_config import JsonConfig, check_train_seed
from dogwalk_baselines.rl.sb3 import (
    EVAL_SEED_OFFSET,
    LEGACY_PRESET,
    check_new_out,
    check_resume_total,
    curve_title,
    held_out_tanks,
    plot_learning_curve,
    resume_seed,
)
from dogwalk_baselines.rllib import config as rl_config
from dogwalk_baselines.ray_cluster import check_reachable, init_ray
from dogwalk_baselines.rllib.env import BatchedDogWalkVectorEnv
from dogwalk_baselines.rllib.env_runner import SUCCESS_KEY
from dogwalk_env.atomic import write_json
from dogwalk_env.config import EnvConfig, check_preset
from dogwalk_env.layout import OBSERVATIONS
from dogwalk_policies.learned_team import RLMODULE_CONFIG_NOTICE, TEAM_FILE, load_team, team_spec
from dogwalk_policies.runner import run_episodes

#: Per-checkpoint held-out episodes, one JSON line per evaluation.
EVAL_FILE = "evaluations.jsonl"
#: The curve's columns.
CURVE_FIELDS = ("timesteps", "wall_s", "eval_success_rate", "eval_return", "eval_length", "train_success_rate",
                "train_return", "train_episodes")


@dataclass(frozen=True, kw_only=True)
class TeamTrainConfig(JsonConfig):
    """Everything a team run depends on (saved as ``config.json``).

    Attributes:
        algo: ``"ippo"`` (a PPO module per robot, critic on its own observation) or ``"mappo"`` (the same
            actors, critics on the env's global state too).
        scenarios: ``("random",)`` (random tanks with ``n_obstacles``) or scenario names/paths (cycled over
            the tanks).
        n_obstacles: Obstacles per random tank (min, max).
        timesteps: Env steps to sample in all (RLlib's count; a step moves both robots of one tank).
        n_envs: Tanks per env runner (one compiled call steps them all).
        runners: Remote env runners (0: sample in the driver).
        fragment: Steps per tank per sample; a train batch is ``max(runners, 1) * n_envs * fragment``.
        seed: RLlib's seed (runner k: ``seed + k``).
        sensor_noise: Train with sensor noise.
        preset: The EnvConfig preset of the training and evaluation envs (default ``EnvConfig().preset``);
            recorded so that ``dogwalk evaluate`` runs the team in it.
        eval_every: Checkpoint and held-out evaluation period in env steps.
        eval_episodes: Held-out episodes per evaluation (seeds ``EVAL_SEED_OFFSET + k``).
        hidden, lr, gamma, lambda_, minibatch, epochs: Networks and PPO's hyperparameters (RLlib's meanings).
        out: Output directory.
    """

    algo: str = "mappo"
    scenarios: tuple[str, ...] = ("random",)
    n_obstacles: tuple[int, int] = (1, 1)
    timesteps: int = 1_000_000
    n_envs: int = 64
    runners: int = 0
    fragment: int = 128
    seed: int = 0
    sensor_noise: bool = False
    eval_every: int = 100_000
    eval_episodes: int = 50
    hidden: tuple[int, ...] = (64, 64)
    lr: float = 3e-4
    gamma: float = 0.99
    lambda_: float = 0.95
    minibatch: int = 1024
    epochs: int = 5
    out: str = "runs/team"
    preset: str = field(default_factory=lambda: EnvConfig().preset)

    def __post_init__(self) -> None:
        check_preset(self.preset)
        if self.algo not in rl_config.ALGOS:
            raise ValueError(f"algo must be one of {sorted(rl_config.ALGOS)}, got {self.algo!r}")
        for name in ("timesteps", "n_envs", "fragment", "eval_every", "eval_episodes", "minibatch", "epochs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        check_train_seed(self.seed)
        if isinstance(self.runners, bool) or not isinstance(self.runners, int) or self.runners < 0:
            raise ValueError(f"runners must be an integer >= 0, got {self.runners!r}")
        # Each named as the command line names it (--gamma, --learning-rate), one at a time, as the SB3 config does.
        for name, value, ok, allowed in (("gamma", self.gamma, 0.0 < self.gamma < 1.0, "(0, 1)"),
                                         ("lr (--learning-rate)", self.lr, 0.0 < self.lr < 1.0, "(0, 1)"),
                                         ("lambda_", self.lambda_, 0.0 < self.lambda_ <= 1.0, "(0, 1]")):
            if not ok:  # also refuses nan
                raise ValueError(f"{name} must be in {allowed}, got {value!r}")
        if not self.scenarios or ("random" in self.scenarios and len(self.scenarios) > 1):
            raise ValueError("scenarios must be ('random',) or scenario names, not both")
        if len(self.n_obstacles) != 2:
            raise ValueError(f"n_obstacles must be (min, max), got {self.n_obstacles}")
        lo, hi = self.n_obstacles
        if not 0 <= lo <= hi:
            raise ValueError(f"n_obstacles must be (min, max) with 0 <= min <= max, got {self.n_obstacles}")
        object.__setattr__(self, "scenarios", tuple(self.scenarios))
        object.__setattr__(self, "n_obstacles", (int(lo), int(hi)))
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))

    def env_config(self) -> dict[str, Any]:
        """RLlib's ``env_config`` of the run."""
        scenario: Any = "random" if self.scenarios == ("random",) else list(self.scenarios)
        return {**rl_config.env_config(self.algo, scenario, self.n_obstacles, self.sensor_noise), "preset": self.preset}

    def algorithm_config(self, seed: int | None = None) -> Any:
        """The run's RLlib ``PPOConfig`` (``seed``: RLlib's, if not the run's own; a resume's)."""
        return rl_config.ppo_config(self.algo, self.env_config(), n_envs=self.n_envs, runners=self.runners,
                                    fragment=self.fragment, minibatch=self.minibatch, epochs=self.epochs, lr=self.lr,
                                    gamma=self.gamma, lambda_=self.lambda_, hidden=self.hidden,
                                    seed=self.seed if seed is None else seed)


def saved_config(run_dir: str | Path) -> TeamTrainConfig:
    """The :class:`TeamTrainConfig` a run directory was trained with."""
    path = Path(run_dir) / "config.json"
    if not path.exists():
        raise FileNotFoundError(f"{run_dir} is not a run folder (no config.json in it; give the --out folder of "
                                "an earlier dogwalk train)")
    return TeamTrainConfig.load(path, {"preset": LEGACY_PRESET})


def checkpoints(run_dir: str | Path) -> list[Path]:
    """The run's checkpoints, oldest first."""
    found = [p for p in (Path(run_dir) / "checkpoints").glob("step_*") if p.is_dir()]
    return sorted(found, key=_step_of)


def _step_of(checkpoint: Path) -> int:
    """The env steps a checkpoint ``step_N`` holds."""
    return int(checkpoint.name.split("_")[1])


def evaluate_checkpoint(config: TeamTrainConfig, run_dir: Path, checkpoint: Path, episodes: int,
                        seed_offset: int = EVAL_SEED_OFFSET) -> dict[str, list]:
    """Held-out episodes k = 0..episodes-1 (tank and seed ``seed_offset + k``) of the team loaded from
    ``checkpoint``: per episode its success (0/1), return, length (steps) and outcome."""
    team = load_team(str(run_dir), str(checkpoint))
    tanks = held_out_tanks(config, episodes, seed_offset)  # type: ignore[arg-type]
    results = run_episodes(team_spec(team), tanks, [seed_offset + k for k in range(episodes)],
                           sensor_noise=config.sensor_noise, env_kwargs={"preset": config.preset})
    return {"success": [int(r.success) for r in results], "return": [float(r.reward) for r in results],
            "length": [len(r.times) - 1 for r in results], "outcome": [r.outcome for r in results]}


def _start_ray(address: str | None, runners: int) -> bool:
    """Connect to ``address`` or start Ray in this process; True when this call started it."""
    import ray

    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
    if address:
        # `ray start` turns token authentication on (RAY_AUTH_MODE=token), but a driver joining it reads the
        # mode from its own environment, so without it every call is refused ("Authentication token is
        # missing"). With the mode unset and a token saved (~/.ray/auth_token, where `ray start` puts it),
        # turn it on as a local `ray.init()` does: Ray's own helper, which also refreshes the config Ray
        # read at import (setting the variable alone comes too late once ray is imported).
        try:
            from ray._private.authentication.authentication_token_setup import (
                maybe_enable_token_auth_if_token_available,
            )

            maybe_enable_token_auth_if_token_available(warn_if_disabled=False)
        except ImportError:  # another Ray version: the variable, read by whatever starts after it
            if "RAY_AUTH_MODE" not in os.environ and (Path.home() / ".ray" / "auth_token").is_file():
                os.environ["RAY_AUTH_MODE"] = "token"
        init_ray(address, **kwargs)
    else:
        # "local": a Ray of this process's own, even where another one runs on this machine (a bare
        # ray.init() would join that one).
        ray.init(address="local", num_cpus=max(2, runners + 1), **kwargs)
    return True


def _warm_kernels(env_cfg: dict[str, Any]) -> None:
    """Compile (or load) the engine's kernels here once, so the runners load them from the disk cache
    instead of each compiling them (15-30 s each from an empty cache)."""
    env = BatchedDogWalkVectorEnv(1, **env_cfg)
    env.reset(seed=0)
    env.step({a: np.zeros((1, s.shape[0]), np.float32) for a, s in env.single_action_spaces.items()})


def _bar(config: TeamTrainConfig, initial: int) -> Any:
    from tqdm import tqdm

    return tqdm(total=config.timesteps, initial=initial, unit="step", file=sys.stderr, dynamic_ncols=True,
                disable=not sys.stderr.isatty(), desc=config.algo)


#: RLlib's notices that say nothing about a run here (logger: words of the message): the new API stack,
#: which config.py asks for; the ``RLModule(config=...)`` deprecation, which RLlib's own constructor
#: triggers (policies/learned_team.py); GPU monitoring, on a CPU run.
_NOTICES: dict[str, str] = {"ray.rllib.algorithms.algorithm_config": "on the new API stack!",
                            RLMODULE_CONFIG_NOTICE[0]: RLMODULE_CONFIG_NOTICE[1],
                            "ray.tune.utils.util": "Install gputil"}


def _not_a_notice(record: logging.LogRecord) -> bool:
    return _NOTICES.get(record.name, "\0") not in record.getMessage()


def train(config: TeamTrainConfig | None = None, resume: str | Path | None = None,
          ray_address: str | None = None, warn: Callable[[TeamTrainConfig], None] | None = None) -> Path:
    """Train (or resume) and return the output directory (module docstring).

    Args:
        config: The run (for a resume only its ``timesteps`` is read: the new total).
        resume: A run directory to continue from its last checkpoint.
        ray_address: A running Ray cluster to join (``ray start --head`` prints it; ``"auto"`` finds a local
            one); None starts Ray in this process.
        warn: Given the run's config once everything that can refuse the run has passed (its address,
            folder, total, env settings, Ray, the Algorithm and its checkpoint), just before training.
    """
    import torch
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

    check_reachable(ray_address)  # first: ray.init would retry a dead address for minutes, after the warm-up
    if resume is not None:
        out = Path(resume)
        saved = saved_config(out)
        config = dataclasses.replace(saved, timesteps=config.timesteps) if config is not None else saved
        done = checkpoints(out)
        if not done:
            raise FileNotFoundError(f"cannot resume: no checkpoints in {out / 'checkpoints'}")
        trained = _step_of(done[-1])
        check_resume_total(config.timesteps, trained, out)
    else:
        config = config if config is not None else TeamTrainConfig()
        out = Path(config.out)
        check_new_out(out)
        done, trained = [], 0
    # Everything that can refuse the run (env settings, Ray, the Algorithm) runs before anything is written.
    env_cfg = config.env_config()
    bounds = BatchedDogWalkVectorEnv(1, **env_cfg).observation_bounds()
    torch.set_num_threads(1)  # small MLPs: more threads only contend with the engine's on few cores
    _warm_kernels(env_cfg)
    started = _start_ray(ray_address, config.runners)
    algo: Any = None
    bar: Any = None
    for name in _NOTICES:
        logging.getLogger(name).addFilter(_not_a_notice)
    try:
        # A resume draws new tanks and noise (its own seed would replay those of the run's start).
        algo = config.algorithm_config(resume_seed(config.seed, trained) if done else None).build_algo()
        wall_offset = 0.0
        if done:
            algo.restore_from_path(str(done[-1].resolve()))
            curve_rows = _read_curve(out)
            wall_offset = float(curve_rows[-1]["wall_s"]) if curve_rows else 0.0
        else:
            check_new_out(out)  # again: building the Algorithm can take minutes (a cold kernel cache)
        if warn is not None:  # every check that can refuse the run has passed: the notes never precede one
            warn(config)
        write_json(out / "config.json", config.to_json())
        start = time.perf_counter()
        steps = _steps(algo) if done else 0
        next_eval = (steps // config.eval_every + 1) * config.eval_every
        last_ckpt = trained if done else -1
        bar = _bar(config, steps)
        train_stats: dict[str, float] = {}
        while steps < config.timesteps:
            result = algo.train()
            runners = result.get(ENV_RUNNER_RESULTS, {})
            before, steps = steps, int(runners.get(NUM_ENV_STEPS_SAMPLED_LIFETIME, steps))
            train_stats = {"train_success_rate": float(runners.get(SUCCESS_KEY, float("nan"))),
                           "train_return": float(runners.get("episode_return_mean", float("nan"))),
                           "train_episodes": int(runners.get("num_episodes_lifetime", 0))}
            rate = (steps - before) / max(float(result.get("time_this_iter_s", 0.0)), 1e-9)
            bar.set_postfix_str(f"{rate:,.0f} steps/s, success {train_stats['train_success_rate']:.2f}")
            bar.update(steps - before)
            if steps >= next_eval:
                next_eval = (steps // config.eval_every + 1) * config.eval_every
                paused = time.perf_counter()
                _checkpoint(algo, config, out, steps, wall_offset + paused - start, train_stats, bounds)
                start += time.perf_counter() - paused  # the curve's wall clock is training time only
                last_ckpt = steps
        if steps != last_ckpt:
            _checkpoint(algo, config, out, steps, wall_offset + time.perf_counter() - start, train_stats, bounds)
    finally:
        for name in _NOTICES:
            logging.getLogger(name).removeFilter(_not_a_notice)
        if bar is not None:
            bar.close()
        if algo is not None:
            algo.stop()
        if started:
            import ray

            ray.shutdown()
    plot_learning_curve(out / "learning_curve.csv", out / "learning_curve.png",
                        curve_title("both robots learning", config))
    return out


def _steps(algo: Any) -> int:
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME

    return int(algo.metrics.peek((ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME), default=0))


def _read_curve(out: Path) -> list[dict[str, str]]:
    path = out / "learning_curve.csv"
    return list(csv.DictReader(path.open())) if path.exists() else []


def _checkpoint(algo: Any, config: TeamTrainConfig, out: Path, steps: int, wall: float,
                train_stats: dict[str, float], bounds: dict[str, Any]) -> None:
    """Save an RLlib checkpoint, point team.json at it, evaluate it held out and append the curve row."""
    path = out / "checkpoints" / f"step_{steps}"
    # Saved under a hidden name, then renamed: an interrupted save leaves no step_N that --resume would take
    # (checkpoints() globs step_*; RLlib's checkpoints are folders that may be moved).
    tmp = path.with_name(f".{path.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    algo.save_to_path(str(tmp.resolve()))
    shutil.rmtree(path, ignore_errors=True)  # a step saved before, by a run resumed from an earlier one
    os.replace(tmp, path)
    meta = {"algo": config.algo, "checkpoint": str(path.relative_to(out)), "observation_bounds": bounds,
            "observation_fields": {a: list(OBSERVATIONS[a].names) for a in OBSERVATIONS}, "timesteps": steps}
    write_json(out / TEAM_FILE, meta)
    episodes = evaluate_checkpoint(config, out, path, config.eval_episodes)
    with (out / EVAL_FILE).open("a") as fh:  # per-episode results (the marl-eval export reads them)
        fh.write(json.dumps({"timesteps": steps, "wall_s": round(wall, 2), "seed_offset": EVAL_SEED_OFFSET,
                             **episodes}) + "\n")
    row: dict[str, Any] = {"timesteps": steps, "wall_s": round(wall, 2),
                           "eval_success_rate": float(np.mean(episodes["success"])),
                           "eval_return": float(np.mean(episodes["return"])),
                           "eval_length": float(np.mean(episodes["length"])), **train_stats}
    csv_path = out / "learning_curve.csv"
    new = not csv_path.exists()
    with csv_path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(CURVE_FIELDS))
        if new:
            writer.writeheader()
        writer.writerow({k: row.get(k, "") for k in CURVE_FIELDS})
    print(f"{config.algo} step {steps:,}: held-out success {row['eval_success_rate']:.2f}, return "
          f"{row['eval_return']:.2f} ({wall:.0f} s)", file=sys.stderr, flush=True)
