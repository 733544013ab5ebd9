"""Reinforcement learning with stable-baselines3: train one robot with the other one scripted.

``train(TrainConfig(...), partner=spec)`` trains PPO or SAC on the batched engine
(:class:`~dogwalk_baselines.rl.vec_env.DogWalkVecEnv`, the scripted partner batched and reset per tank;
``vec_env="subproc"`` or ``"dummy"`` run :class:`~dogwalk_baselines.rl.single_agent.SingleAgentEnv`s
instead, on request), evaluates on held-out tanks every ``eval_every`` steps through the one episode
runner (:func:`dogwalk_policies.runner.run_episodes`), writes checkpoints with the full config beside
them, a CSV learning curve and a PNG plot of it. ``train(..., resume=DIR)`` continues from the last
checkpoint. A new run needs an output directory that does not exist yet or is empty (a second run into
one would mix two runs' curves and checkpoints), and everything is checked (config, envs, partner, model)
before anything is written there, so a run refused at the start leaves no trace. Training and inference
read the observation through the same normalisation (:func:`dogwalk_policies.learned.normalize_observation`).
torch and stable-baselines3 come with the ``rl`` extra.

Output directory::

    DIR/config.json            the TrainConfig (and what was resumed)
    DIR/observation_fields.json each robot's observation field names (what the model reads, by name)
    DIR/model.zip              the latest model (also what `dogwalk evaluate --policy DIR/model.zip` loads)
    DIR/checkpoints/step_N.zip periodic checkpoints
    DIR/learning_curve.csv     timesteps, wall_s, eval_success_rate, eval_return, eval_length
    DIR/learning_curve.png     the curve (needs matplotlib)

config.json, observation_fields.json, model.zip, the checkpoints and the plot are each written whole or not at
all (a temporary file beside it, then renamed), so an interrupted run never leaves a truncated one.
"""

from __future__ import annotations

import csv
import dataclasses
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dogwalk_baselines.rl.run_config import JsonConfig, check_train_seed
from dogwalk_env.atomic import atomic_output, write_json
from dogwalk_env.config import EnvConfig, check_preset
from dogwalk_env.layout import OBSERVATIONS
from dogwalk_env.scenarios import Scenario, load, random_scenario
from dogwalk_policies.dog_walking import DOG_WALKING
from dogwalk_policies.learned import ALGORITHMS, FIELDS_FILE, LearnedModel, algo_class, learned_spec, require_rl
from dogwalk_policies.runner import run_episodes
from dogwalk_policies.spec import PolicySpec

#: Evaluation seeds start here, far from the training seeds (held out).
EVAL_SEED_OFFSET = 1_000_000
#: How the training envs are vectorised: the batched engine (default), or single envs on request.
VEC_ENVS = ("batched", "subproc", "dummy")
#: The preset of a run whose config.json predates the field (the only preset there was).
LEGACY_PRESET = "ideal"


@dataclass(frozen=True, kw_only=True)
class TrainConfig(JsonConfig):
    """Everything a training run depends on (saved as ``config.json``).

    Attributes:
        agent: The learner, ``"auv"`` or ``"asv"``.
        algo: ``"ppo"`` or ``"sac"``.
        partner: Scripted controller of the other robot (a registered policy name).
        scenarios: Scenario names/paths, or ``"random"`` (random single-obstacle tanks); sub-env i uses
            ``scenarios[i % len(scenarios)]``.
        n_obstacles: Obstacles per random tank (min, max).
        timesteps: Total environment steps to train for.
        n_envs: Parallel environments (tanks of the batched engine).
        vec_env: ``"batched"`` (:class:`DogWalkVecEnv`), or ``"subproc"`` / ``"dummy"`` (SB3's
            SubprocVecEnv / DummyVecEnv of single envs, e.g. for scenarios that mix random and named tanks).
        seed: Seeds the learner, the envs (env i gets seed + i) and nothing else.
        sensor_noise: Train with sensor noise.
        preset: The EnvConfig preset of the training and evaluation envs (default ``EnvConfig().preset``);
            recorded so that ``dogwalk evaluate`` runs the model in it.
        eval_every: Evaluate (and checkpoint) every this many steps.
        eval_episodes: Held-out episodes per evaluation (seeds EVAL_SEED_OFFSET + k).
        net_arch: Hidden layer sizes of the policy and value networks.
        learning_rate, n_steps, batch_size, gamma: Algorithm hyperparameters (SB3 meanings).
        out: Output directory.
    """

    agent: str = "auv"
    algo: str = "ppo"
    partner: str = "dog_walking"
    scenarios: tuple[str, ...] = ("random",)
    n_obstacles: tuple[int, int] = (1, 1)
    timesteps: int = 200_000
    n_envs: int = 8
    vec_env: str = "batched"
    seed: int = 0
    sensor_noise: bool = False
    eval_every: int = 20_000
    eval_episodes: int = 10
    net_arch: tuple[int, ...] = (64, 64)
    learning_rate: float = 3e-4
    n_steps: int = 1024
    batch_size: int = 256
    gamma: float = 0.99
    out: str = "runs/auv_ppo"
    extra: dict[str, Any] = field(default_factory=dict)
    preset: str = field(default_factory=lambda: EnvConfig().preset)

    def __post_init__(self) -> None:
        check_preset(self.preset)
        if self.agent not in ("auv", "asv"):
            raise ValueError(f"agent must be 'auv' or 'asv', got {self.agent!r}")
        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo must be one of {ALGORITHMS}, got {self.algo!r}")
        if self.vec_env not in VEC_ENVS:
            raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {self.vec_env!r}")
        if self.vec_env == "batched" and "random" in self.scenarios and len(set(self.scenarios)) > 1:
            raise ValueError("the batched engine runs either random tanks or named scenarios, not both; "
                             "use vec_env 'subproc' (--vec-env subproc) to mix them")
        check_train_seed(self.seed)
        for name in ("timesteps", "n_envs", "eval_every", "eval_episodes", "n_steps", "batch_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if not (0.0 < self.gamma < 1.0):
            raise ValueError(f"gamma must be in (0, 1), got {self.gamma!r}")
        if not (0.0 < self.learning_rate < 1.0):
            raise ValueError(f"learning_rate must be in (0, 1), got {self.learning_rate!r}")
        if not self.scenarios:
            raise ValueError("scenarios must name at least one scenario (or 'random')")
        if len(self.n_obstacles) != 2:
            raise ValueError(f"n_obstacles must be (min, max), got {self.n_obstacles}")
        lo, hi = self.n_obstacles
        if not 0 <= lo <= hi:
            raise ValueError(f"n_obstacles must be (min, max) with 0 <= min <= max, got {self.n_obstacles}")
        object.__setattr__(self, "scenarios", tuple(self.scenarios))
        object.__setattr__(self, "net_arch", tuple(int(n) for n in self.net_arch))
        object.__setattr__(self, "n_obstacles", (int(lo), int(hi)))



def check_new_out(out: Path) -> None:
    """Refuse ``out`` for a new run unless it is missing or an empty folder: a second run there would replace
    the first one's model and config, append to its curve and leave its checkpoints for a later resume."""
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"output folder {out} is a file: pass a new folder as --out")
    if out.is_dir() and any(out.iterdir()):
        raise FileExistsError(f"output folder {out} already exists and is not empty: pass a new folder as --out, "
                              f"or continue the run in it with --resume {out}")


def write_whole(path: Path, write: Callable[[Path], object]) -> None:
    """``write(tmp)`` to a temporary file beside ``path``, then rename it to ``path``
    (:func:`dogwalk_env.atomic.atomic_output`): a crash or Ctrl-C part-way leaves the old file (or none),
    never a truncated one passed off as whole."""
    with atomic_output(path) as tmp:  # it keeps the suffix: SB3 adds .zip to a bare name
        write(tmp)


def _is_random(config: TrainConfig) -> bool:
    return config.scenarios == ("random",)


def make_env(config: TrainConfig, index: int, partner: PolicySpec) -> Any:
    """Single sub-env ``index`` of a run (a :class:`SingleAgentEnv` with SB3's Monitor), for
    ``vec_env="subproc"`` / ``"dummy"``."""
    from stable_baselines3.common.monitor import Monitor

    from dogwalk_baselines.rl.single_agent import SingleAgentEnv

    scenario: str | Scenario = config.scenarios[index % len(config.scenarios)]
    kwargs: dict[str, Any] = {}
    if scenario == "random":
        kwargs["random_obstacles"] = config.n_obstacles
    env = SingleAgentEnv(agent=config.agent, partner=partner, scenario=scenario,
                         sensor_noise=config.sensor_noise, preset=config.preset, **kwargs)
    return Monitor(env)


def make_vec_env(config: TrainConfig, partner: PolicySpec) -> Any:
    """The training envs: ``config.n_envs`` tanks of the batched engine, or single envs on request."""
    if config.vec_env == "batched":
        from stable_baselines3.common.vec_env import VecMonitor

        from dogwalk_baselines.rl.vec_env import DogWalkVecEnv

        kwargs: dict[str, Any] = {"sensor_noise": config.sensor_noise, "preset": config.preset}
        if _is_random(config):
            kwargs.update(scenario="random", random_obstacles=config.n_obstacles)
        else:
            kwargs["scenario"] = [load(config.scenarios[i % len(config.scenarios)]) for i in range(config.n_envs)]
        venv = VecMonitor(DogWalkVecEnv(config.n_envs, learner=config.agent, partner=partner, **kwargs))
    else:
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

        fns = [lambda i=i: make_env(config, i, partner) for i in range(config.n_envs)]
        venv = SubprocVecEnv(fns) if config.vec_env == "subproc" else DummyVecEnv(fns)
    venv.seed(config.seed)
    return venv


def held_out_tanks(config: TrainConfig, episodes: int, seed_offset: int = EVAL_SEED_OFFSET) -> list[Scenario]:
    """The held-out evaluation tanks: fresh random tanks (seeded from ``seed_offset``, never trained on)
    or the training scenarios in turn."""
    if _is_random(config):
        return [random_scenario(np.random.default_rng(np.random.SeedSequence([seed_offset, k])),
                                n_obstacles=config.n_obstacles, name="random") for k in range(episodes)]
    return [load(config.scenarios[k % len(config.scenarios)]) for k in range(episodes)]


def evaluate_model(model: Any, config: TrainConfig, episodes: int, partner: PolicySpec,
                   seed_offset: int = EVAL_SEED_OFFSET) -> dict[str, float]:
    """Deterministic held-out episodes through the episode runner: success rate, mean return and length."""
    learning = LearnedModel(label="learning", agent=config.agent, partner=partner.name, model=model,
                            fields=OBSERVATIONS[config.agent].names)  # trained on today's fields
    spec = learned_spec(learning, partner)
    tanks = held_out_tanks(config, episodes, seed_offset)
    results = run_episodes(spec, tanks, [seed_offset + k for k in range(episodes)], sensor_noise=config.sensor_noise,
                           env_kwargs={"preset": config.preset})
    return {
        "eval_success_rate": sum(r.success for r in results) / episodes,
        "eval_return": float(np.mean([r.reward for r in results])),
        "eval_length": float(np.mean([len(r.times) - 1 for r in results])),
    }


def _callback(config: TrainConfig, out: Path, wall_offset: float, partner: PolicySpec) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class _Tracker(BaseCallback):
        """Periodic held-out evaluation, checkpoints, the CSV curve and a tqdm bar on a terminal.

        SB3 calls ``_on_step`` while it collects a rollout, before that rollout's update, so a checkpoint
        taken there would hold the weights from before the update (and a resume from it would lose that
        rollout). Reaching ``eval_every`` only marks a checkpoint due; it is taken when the next rollout
        starts, after the update, or by :func:`train` after the last one."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = 0
            self.due = False
            self.last_checkpoint = -1
            self.start = time.perf_counter()
            self.bar: Any = None

        def _on_training_start(self) -> None:
            self.next_eval = (self.num_timesteps // config.eval_every + 1) * config.eval_every
            if sys.stderr.isatty():
                from tqdm import tqdm

                self.bar = tqdm(total=config.timesteps, initial=self.num_timesteps, unit="step", file=sys.stderr)

        def _on_step(self) -> bool:
            if self.bar is not None:
                self.bar.n = self.num_timesteps
                self.bar.refresh()
            if self.num_timesteps >= self.next_eval:
                while self.next_eval <= self.num_timesteps:
                    self.next_eval += config.eval_every
                self.due = True
            return True

        def _on_rollout_start(self) -> None:  # the previous rollout's update is done
            if self.due:
                self.checkpoint()

        def checkpoint(self) -> None:
            self.due = False
            if self.num_timesteps == self.last_checkpoint:
                return
            self.last_checkpoint = self.num_timesteps
            stats = evaluate_model(self.model, config, config.eval_episodes, partner)
            row = {"timesteps": self.num_timesteps,
                   "wall_s": round(wall_offset + time.perf_counter() - self.start, 2), **stats}
            # The checkpoint first, then its curve row: a run stopped between the two leaves a checkpoint
            # whose row is missing, never a row without its checkpoint, which a resume would write twice.
            write_whole(out / "checkpoints" / f"step_{self.num_timesteps}.zip", self.model.save)
            write_whole(out / "model.zip", self.model.save)
            path = out / "learning_curve.csv"
            new = not path.exists()
            with path.open("a", newline="") as fh:
                writer = csv.DictWriter(fh, fieldnames=list(row))
                if new:
                    writer.writeheader()
                writer.writerow(row)
            # A line per evaluation, as team runs print: a run logged to a file says how it goes.
            line = (f"{config.algo} {config.agent} step {self.num_timesteps:,}: held-out success "
                    f"{stats['eval_success_rate']:.2f}, return {stats['eval_return']:.2f} ({row['wall_s']:.0f} s)")
            if self.bar is not None:
                self.bar.write(line, file=sys.stderr)
            else:
                print(line, file=sys.stderr, flush=True)

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.close()

    return _Tracker()


def check_resume_total(timesteps: int, trained: int, out: Path) -> None:
    """ValueError unless a resume's new total ``timesteps`` is above the ``trained`` steps of its last
    checkpoint: with nothing left to train the run folder is left as it is (its config, curve, model)."""
    if timesteps <= trained:
        raise ValueError(f"cannot resume: {out} has trained {trained} steps, not fewer than the total of {timesteps} "
                         f"(the run's own, or --timesteps); give --timesteps N above {trained} to train on")


def resume_seed(seed: int, trained: int) -> int:
    """The seed a run resumed after ``trained`` steps draws its tanks, noise and exploration from: new ones
    (the run's own seed would train again on the tanks and noise of its start, at every resume), and the
    same ones for every resume from that checkpoint."""
    # Below 2**31: RLlib seeds runner k with seed + k, and numpy takes seeds below 2**32.
    return int(np.random.SeedSequence([seed, trained]).generate_state(1)[0] >> 1)


def saved_config(run_dir: str | Path) -> TrainConfig:
    """The :class:`TrainConfig` a run directory was trained with."""
    cfg_path = Path(run_dir) / "config.json"
    if not cfg_path.exists():
        raise FileNotFoundError(f"cannot resume: {run_dir} is not a run folder (no config.json in it; "
                                "--resume takes the --out folder of an earlier dogwalk train)")
    return TrainConfig.load(cfg_path, {"preset": LEGACY_PRESET})


def train(config: TrainConfig | None = None, resume: str | Path | None = None,
          partner: PolicySpec | None = None, warn: Callable[[str], None] | None = None) -> Path:
    """Train (or resume) and return the output directory. See the module docstring for its layout.

    Args:
        config: The run (for a resume, only its ``timesteps`` is read: the new total).
        resume: A run directory to continue from its last checkpoint.
        partner: The spec of the scripted partner named by ``config.partner`` (the application resolves
            names: ``dogwalk.registry.get``); None is allowed for the default, dog walking.
        warn: Told, once the run's checks have passed, when PPO will train more steps than ``timesteps``
            (it learns whole rollouts of ``n_steps`` x ``n_envs``).
    """
    require_rl()
    import torch
    from stable_baselines3.common.logger import Logger

    if resume is not None:
        out = Path(resume)
        saved = saved_config(out)
        config = dataclasses.replace(saved, timesteps=config.timesteps) if config is not None else saved
        checkpoints = sorted((out / "checkpoints").glob("step_*.zip"), key=lambda p: int(p.stem.split("_")[1]))
        if not checkpoints:
            raise FileNotFoundError(f"cannot resume: no checkpoints in {out / 'checkpoints'}")
        check_resume_total(config.timesteps, int(checkpoints[-1].stem.split("_")[1]), out)
    else:
        if config is None:
            config = TrainConfig()
        out = Path(config.out)
        check_new_out(out)
        checkpoints = []
    if partner is None:
        if config.partner != DOG_WALKING.name:
            raise ValueError(f"pass the spec of partner {config.partner!r} (dogwalk.registry.get({config.partner!r}))")
        partner = DOG_WALKING
    if partner.name != config.partner:
        raise ValueError(f"partner spec {partner.name!r} does not match the config's partner {config.partner!r}")
    torch.set_num_threads(1)  # small MLPs: threads only add overhead on 2 cores
    # Everything that can refuse the run (env settings, scenarios, the model) runs before anything is written.
    venv = make_vec_env(config, partner)
    try:
        model, wall_offset = _model(config, venv, checkpoints, out)
        if resume is None:
            check_new_out(out)  # again: checking the settings can take minutes (a cold kernel cache)
        write_json(out / "config.json", config.to_json())
        # The fields the model reads, by name, so a later observation layout still feeds it these (issue 11).
        write_json(out / FIELDS_FILE, {a: list(OBSERVATIONS[a].names) for a in OBSERVATIONS})
    except Exception:
        venv.close()  # a refused start leaves no worker processes behind
        raise
    rollout = config.n_steps * config.n_envs
    if warn is not None and config.algo == "ppo" and config.timesteps % rollout:
        warn(f"PPO collects {config.n_steps} steps x {config.n_envs} envs = {rollout} per update, so "
             f"--timesteps {config.timesteps} trains {-(-config.timesteps // rollout) * rollout}")
    # SB3's default logger makes an empty SB3-<time> folder in the temp dir on every learn(); this run
    # logs through its own callback (learning_curve.csv), so SB3's logger gets no outputs and no folder.
    model.set_logger(Logger(folder=None, output_formats=[]))
    remaining = max(config.timesteps - model.num_timesteps, 0)
    tracker = _callback(config, out, wall_offset, partner)
    if remaining:
        model.learn(total_timesteps=remaining, callback=tracker, reset_num_timesteps=False)
    tracker.init_callback(model)
    tracker.num_timesteps = model.num_timesteps
    tracker.checkpoint()  # final evaluation and model.zip, after the last update (a due checkpoint is this one)
    venv.close()
    plot_learning_curve(out / "learning_curve.csv", out / "learning_curve.png",
                        curve_title(f"the {config.agent.upper()} learning beside {config.partner}", config))
    return out


def _model(config: TrainConfig, venv: Any, checkpoints: list[Path], out: Path) -> tuple[Any, float]:
    """The model to train on ``venv`` (the last checkpoint's, or a new one) and the wall clock it has
    already trained for (the curve's last ``wall_s``)."""
    algo = algo_class(config.algo)
    if checkpoints:
        model = algo.load(checkpoints[-1], env=venv, device="cpu")
        model.set_random_seed(resume_seed(config.seed, model.num_timesteps))  # load re-seeds with the run's seed
        curve = out / "learning_curve.csv"
        rows = list(csv.DictReader(curve.open())) if curve.exists() else []
        return model, float(rows[-1]["wall_s"]) if rows else 0.0
    kwargs: dict[str, Any] = {
        "learning_rate": config.learning_rate,
        "gamma": config.gamma,
        "policy_kwargs": {"net_arch": list(config.net_arch)},
        "seed": config.seed,
        "device": "cpu",
        "verbose": 0,
    }
    if config.algo == "ppo":
        kwargs.update(n_steps=config.n_steps, batch_size=config.batch_size)
    else:
        kwargs.update(batch_size=config.batch_size)
    return algo("MlpPolicy", venv, **kwargs), 0.0


def plot_learning_curve(csv_path: Path, png_path: Path, title: str | None = None) -> bool:
    """Plot the held-out success rate and return against timesteps into ``png_path`` (150 dpi) and, as a
    vector figure, the same name with ``.pdf``; False (and nothing written) without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import EngFormatter
    except ImportError:
        return False
    rows = list(csv.DictReader(Path(csv_path).open()))
    if not rows:
        return False
    steps = [int(r["timesteps"]) for r in rows]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True, layout="constrained")
    success = [float(r["eval_success_rate"]) for r in rows]
    returns = [float(r["eval_return"]) for r in rows]
    # The run's last evaluation, after its final update, can fall just past the last periodic one: said so,
    # or the two close points read as one evaluation drawn twice. Hollow, so a periodic dot of the same
    # value shows through it. (No evaluation at step 0: the first gap is the first step.)
    final = len(steps) >= 2 and steps[-1] - steps[-2] < 0.5 * (steps[-2] - (steps[-3] if len(steps) > 2 else 0))
    marked = range(len(steps) - 1) if final else range(len(steps))
    ax1.plot(steps, success, marker="o", markevery=list(marked), label="held-out success rate")
    ax2.plot(steps, returns, marker="o", markevery=list(marked), color="tab:orange",
             label="held-out return (team reward per episode)")
    if final:
        for ax, ys, colour in ((ax1, success, "tab:blue"), (ax2, returns, "tab:orange")):
            ax.plot(steps[-1:], ys[-1:], ls="none", marker="D", ms=7, mfc="none", color=colour,
                    label=f"after the final update ({steps[-1]:,} steps)")
    ax1.set_ylabel("success rate")
    ax1.set_ylim(-0.05, 1.05)
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8, loc="lower right")
    ax2.set_ylabel("return")
    ax2.set_xlabel("timesteps (tank steps of 0.1 s)")
    ax2.xaxis.set_major_formatter(EngFormatter(sep=""))  # 500k, 1M: no bare 1e6 offset
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    if title:
        fig.suptitle(title, fontsize=9)
    png = Path(png_path)
    write_whole(png, lambda tmp: fig.savefig(tmp, dpi=150, format="png"))
    with matplotlib.rc_context({"pdf.fonttype": 42}):  # fonts embedded as TrueType, as dogwalk's figures
        # No creation date: the same curve gives the same file.
        write_whole(png.with_suffix(".pdf"), lambda tmp: fig.savefig(tmp, format="pdf", metadata={"CreationDate": None}))
    plt.close(fig)
    return True


def curve_title(what: str, config: Any) -> str:
    """A learning curve's title: what learned, and the run's algorithm, preset, noise, seed and evaluation size."""
    return (f"{what}: {config.algo.upper()}, preset {config.preset}, sensor noise {'on' if config.sensor_noise else 'off'}, "
            f"seed {config.seed}\neach point: {config.eval_episodes} held-out episodes")


def parse_scenarios(values: Sequence[str] | None) -> tuple[str, ...]:
    """CLI helper: the --scenario values, default ("random",)."""
    return tuple(values) if values else ("random",)
