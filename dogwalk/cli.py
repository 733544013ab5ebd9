"""The ``dogwalk`` command line (also ``python -m dogwalk``).

Commands:
    dogwalk scenarios                 the built-in scenarios, one line each
    dogwalk evaluate [options]        policies x scenarios x episodes -> table, JSON, comparison plots
    dogwalk show --out FILE [opts]    one episode as a Figs. 5/6-like PNG/PDF/SVG, or a GIF/MP4 animation
    dogwalk train --agent auv ...     train a learned agent with stable-baselines3 (the rl extra)

Bad input (option, policy, scenario name or file, output suffix) ends with one line on stderr naming the
problem and exit status 1 (2 for a malformed command line, as argparse does). ``DOGWALK_DEBUG=1``
re-raises instead, with the traceback. See ``docs/cli.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from dogwalk import evaluation, families, registry, stats
from dogwalk.errors import EvaluationError
from dogwalk.outputs import Interrupt, check_output_dir, check_output_file
from dogwalk_env import __version__
from dogwalk_env.scenarios import ScenarioError, load, names
from dogwalk_policies.spec import PolicySpec

PROG = "dogwalk"
SHOW_SUFFIXES = (".png", ".pdf", ".svg", ".gif", ".mp4")  # figures (raster, vector, vector), animations
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage block), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _int_at_least(lo: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {lo}, got {text!r}") from None
        if value < lo:
            raise argparse.ArgumentTypeError(f"must be an integer >= {lo}, got {text!r}")
        return value

    parse.__name__ = f"integer >= {lo}"
    return parse


def plotting_choices() -> tuple[str, ...]:
    """The values of ``evaluate --plots-episodes`` (:data:`dogwalk.plotting.PLOT_EPISODES`)."""
    from dogwalk.plotting import PLOT_EPISODES

    return PLOT_EPISODES


def _add_common(p: argparse.ArgumentParser, seed_help: str, learned: bool = True) -> None:
    from dogwalk_env.config import PRESETS, EnvConfig

    p.add_argument("--seed", type=_int_at_least(0), default=0, metavar="S", help=seed_help)
    p.add_argument("--noise", action="store_true", help="turn on sensor noise and tag dropout")
    p.add_argument("--preset", choices=PRESETS, default=None, help=f"the EnvConfig preset (default "
                   f"{EnvConfig().preset}" + ("; a learned policy runs in the preset it was trained in unless "
                   "this is given, then with a warning)" if learned else ")"))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dogwalk``."""
    parser = _Parser(prog=PROG, description="Evaluate, compare and show ASV-AUV 'dog walking' controllers.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="{scenarios,evaluate,show,study,train}", required=True)

    p = sub.add_parser("scenarios", help="list the built-in scenarios, or export a random tank as YAML",
                       description="List the built-in scenarios; with --export, write one tank as a YAML file.")
    p.add_argument("--export", metavar="FAMILY", help="a random family (random, random:K, random:MIN-MAX) or a "
                   "built-in name to write as YAML")
    p.add_argument("--index", type=_int_at_least(0), default=0, metavar="K",
                   help="tank K of the family (evaluate's episode K; default 0)")
    p.add_argument("--seed", type=_int_at_least(0), default=0, metavar="S",
                   help="the run's base seed S (tank K of seed S; evaluate it with --seed S+K; default 0)")
    p.add_argument("--out", metavar="FILE", help="the YAML file to write (with --export)")
    p.set_defaults(func=_cmd_scenarios)

    p = sub.add_parser(
        "evaluate", help="run policies on scenarios and print the comparison table",
        description="Run every policy on every scenario for N episodes and print a policy x scenario table.",
    )
    p.add_argument("--policy", action="append", metavar="NAME_OR_PATH",
                   help=f"registered policy name or model path; repeatable (default: "
                        f"{' '.join(evaluation.DEFAULT_POLICIES)})")
    p.add_argument("--scenario", action="append", metavar="NAME_OR_FILE",
                   help=f"built-in name, a YAML file, or seeded random tanks: 'random' (1-3 obstacles), "
                        f"'random:K' (K obstacles) or 'random:MIN-MAX', each optionally with '+current' (a random "
                        f"current of up to {families.DEFAULT_MAX_CURRENT:g} m/s) or '+current=SPEED'; repeatable "
                        f"(default: "
                        f"{' '.join(evaluation.DEFAULT_SCENARIOS)})")
    p.add_argument("--episodes", type=_int_at_least(1), default=1, metavar="N",
                   help="episodes per policy and scenario (default 1)")
    _add_common(p, "base seed: episode i uses seed S + i, and random tank i is fixed by (S, i) (default 0)")
    p.add_argument("--json", metavar="FILE", help="write {'meta', 'episodes', 'summary'} as JSON")
    p.add_argument("--plots", metavar="DIR",
                   help="write comparison figures (one panel per policy) to DIR: DIR/<scenario>.png for episode 0, "
                        "DIR/<scenario>_ep<i>.png with --plots-episodes failures or all")
    p.add_argument("--plots-episodes", choices=plotting_choices(), default="first", metavar="{first,failures,all}",
                   help="which episodes --plots draws: first (episode 0, default), failures (every episode in which "
                        "some policy did not succeed) or all; failures and all re-run those episodes to keep "
                        "their traces")
    p.add_argument("--workers", type=_int_at_least(1), default=1, metavar="K",
                   help="run episodes in K processes; results are identical to K = 1 (default 1)")
    p.add_argument("--no-batch", action="store_true",
                   help="run every episode in its own single env, even for policies with batched controllers "
                        "(dog_walking, dog_walking_paper, ibvs), which otherwise run as one batched env; results are "
                        "identical")
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser(
        "show", help="draw one episode (PNG, PDF, SVG) or animate it (GIF, MP4)",
        description="Run one episode (episode 0 of seed S) and draw it (.png raster; .pdf, .svg vector) or "
                    "animate it (.gif, .mp4; annotated with a clock, scale bar, robot labels and a legend).",
    )
    p.add_argument("--policy", default="dog_walking", metavar="NAME_OR_PATH", help="policy (default dog_walking)")
    p.add_argument("--scenario", default="case1", metavar="NAME_OR_FILE", help="scenario (default case1)")
    _add_common(p, "base seed S: the episode is 'evaluate --seed S' episode K (tank (S, K), seed S + K; default 0)")
    p.add_argument("--tank", type=_int_at_least(0), default=0, metavar="K",
                   help="episode K of the scenario family (for random families: tank K; default 0)")
    p.add_argument("--from", dest="from_file", metavar="FILE.json",
                   help="replay an episode of a dogwalk evaluate --json or dogwalk study file (with --episode)")
    p.add_argument("--episode", type=_int_at_least(0), default=None, metavar="K",
                   help="with --from: the position of the episode in the file's 'episodes' list")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file ending in .png, .pdf, .svg (figure) or .gif, .mp4 (animation)")
    p.add_argument("--dpi", type=_int_at_least(1), default=None, metavar="N",
                   help="resolution of a .png figure in dots per inch (default 150; .pdf and .svg are vector)")
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser(
        "study", help="ablations and parameter sweeps with 95%% intervals (locally or on Ray)",
        description="Run a study (variants x scenario families x episodes) and write its JSON, CSV and figures.",
    )
    p.add_argument("spec", metavar="SPEC", help="a built-in study (dvl, honest, noise, paper_ablation, paper_presets, "
                   "sensitivity, stiffness; docs/study.md) or a YAML file")
    p.add_argument("--episodes", type=_int_at_least(1), metavar="N", help="episodes per variant and family "
                   "(default: the spec's)")
    p.add_argument("--seed", type=_int_at_least(0), metavar="S", help="base seed (default: the spec's)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/study/<name>)")
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                   help="fan the variants out over Ray: ADDRESS of a cluster ('auto' for `ray start --head` "
                        "here), or none to start Ray in this process; results equal the local run")
    p.add_argument("--no-figures", action="store_true", help="write the JSON and CSV only")
    p.set_defaults(func=_cmd_study)

    p = sub.add_parser(
        "train", help="train one robot with stable-baselines3 (ppo, sac), or both with RLlib (ippo, mappo)",
        description="Vectorised SB3 training of one agent beside a scripted partner (--algo ppo|sac, the rl "
                    "extra), or of both robots with RLlib's PPO on the batched engine (--algo ippo: a module per "
                    "robot; mappo: the same actors, critics on the global state; needs ray[rllib]); with held-out "
                    "evaluation, checkpoints, a CSV learning curve and its plot.",
    )
    p.add_argument("--agent", choices=("auv", "asv"), default="auv", help="the learner (default auv; ppo/sac)")
    p.add_argument("--algo", choices=("ppo", "sac", "ippo", "mappo"), default="ppo", help="algorithm (default ppo)")
    p.add_argument("--partner", default="dog_walking", metavar="NAME",
                   help="scripted controller of the other robot (default dog_walking; ppo/sac)")
    p.add_argument("--scenario", action="append", metavar="NAME_OR_FILE|random",
                   help="training scenario(s), repeatable (default: random single-obstacle tanks)")
    p.add_argument("--obstacles", type=_int_at_least(0), nargs=2, default=(1, 1), metavar=("MIN", "MAX"),
                   help="obstacles per random tank (default 1 1)")
    p.add_argument("--timesteps", type=_int_at_least(1), default=200_000, metavar="N", help="total steps")
    p.add_argument("--envs", type=_int_at_least(1), default=None, metavar="K",
                   help="tanks stepped together by the batched engine (default 8; ippo/mappo: 64 per runner)")
    p.add_argument("--vec-env", choices=("batched", "subproc", "dummy"), default="batched",
                   help="batched engine (default), or SB3's SubprocVecEnv / DummyVecEnv of single envs")
    _add_common(p, "seed (default 0)", learned=False)
    p.add_argument("--eval-every", type=_int_at_least(1), default=20_000, metavar="N",
                   help="held-out evaluation and checkpoint period in steps (default 20000)")
    p.add_argument("--eval-episodes", type=_int_at_least(1), default=10, metavar="N",
                   help="held-out episodes per evaluation (default 10)")
    p.add_argument("--gamma", type=float, default=0.99, metavar="G", help="discount factor (default 0.99)")
    p.add_argument("--learning-rate", type=float, default=3e-4, metavar="LR", help="learning rate (default 3e-4)")
    p.add_argument("--runners", type=_int_at_least(0), default=0, metavar="K",
                   help="ippo/mappo: remote RLlib env runners (default 0: sample in this process)")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="ippo/mappo: join a running Ray cluster (ADDRESS, or 'auto' for `ray start --head` here); "
                        "default: start Ray in this process")
    p.add_argument("--out", default="runs/train", metavar="DIR", help="output directory (default runs/train)")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last checkpoint "
                   "(its saved config is used; --timesteps sets the new total)")
    p.set_defaults(func=_cmd_train)
    return parser


# ---------------------------------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------------------------------
def _cmd_scenarios(args: argparse.Namespace) -> int:
    if args.export is not None or args.out is not None:
        return _export_scenario(args)
    rows = []
    for name in names():
        sc = load(name)
        tank = sc.tank
        rows.append((name, f"{len(sc.obstacles)} obstacle(s)", f"{tank.length:g}x{tank.width:g}x{tank.depth:g} m",
                     f"{sc.time_limit:g} s", " ".join(sc.description.split())))
    rows.append((families.RANDOM, "1-3 obstacle(s)", "5x4x2.5 m", "120 s",
                 "seeded random cluttered tank, feasible by construction; tank i of seed S is the same for every "
                 "policy; random:K or random:MIN-MAX sets the obstacle count; +current[=SPEED] adds a random current"))
    widths = [max(len(r[c]) for r in rows) for c in range(4)]
    for r in rows:
        print("  ".join(v.ljust(w) for v, w in zip(r[:4], widths)) + "  " + _shorten(r[4], 90))
    return 0


def _export_scenario(args: argparse.Namespace) -> int:
    """Write tank ``--index`` of ``--export`` (seed ``--seed``) as YAML: evaluating that file with
    ``--seed S+K`` replays evaluate's episode K exactly."""
    import yaml

    if args.export is None or args.out is None:
        raise EvaluationError("--export FAMILY and --out FILE go together")
    out = check_output_file(args.out, "--out", (".yaml", ".yml"))
    assert out is not None
    src = families.resolve_scenario(args.export)
    tank = families.scenario_for(src.source, args.seed, args.index)
    if families.parse_random(args.export) is not None:
        tank = tank.replace(name=f"{_safe_name(args.export)}_s{args.seed}_k{args.index}")
    text = yaml.safe_dump(tank.to_dict(), sort_keys=False)
    from dogwalk_env.scenarios import Scenario

    if Scenario.from_dict(yaml.safe_load(text)).to_dict() != tank.to_dict():  # pragma: no cover - round-trip bug
        raise EvaluationError("the exported YAML does not load back to the same tank")
    from dogwalk.study.report import _atomic_write

    _atomic_write(out, text)
    print(f"wrote {out}: tank {args.index} of {args.export} (seed {args.seed}); replay it with "
          f"{PROG} evaluate --scenario {out} --seed {args.seed + args.index}")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from dogwalk import study as study_pkg
    from dogwalk.study import report
    from dogwalk.study.run import run_study

    study = study_pkg.load_study(args.spec).with_episodes(args.episodes, args.seed)
    for warning in filter(None, (v.preset_warning() for v in study.variants)):
        print(f"{PROG} study: warning: {warning}", file=sys.stderr)
    out = check_output_dir(args.out or str(Path("runs") / "study" / _safe_name(study.name)), "--out")
    assert out is not None
    if not args.no_figures:
        from dogwalk import plotting

        plotting._figure((1.0, 1.0))  # fail before running anything if matplotlib is missing
    where = "locally" if args.ray is None else (f"on Ray at {args.ray}" if args.ray else "on Ray in this process")
    print(f"{study.name}: {len(study.variants)} variant(s) x {len(study.families)} family(ies) x {study.episodes} "
          f"episode(s) = {study.total_episodes} episodes, {where}", file=sys.stderr)
    result = run_study(study, ray_address=args.ray or None, local_ray=args.ray == "")
    rows = [{**r, "policy": r["variant"], "scenario": r["family"]} for r in result.summary]
    print(stats.format_table(rows))
    paths = report.write_all(result, out, figures=not args.no_figures)
    print(f"wrote {len(paths)} file(s) to {out} in {result.meta['wall_s']:.1f} s", file=sys.stderr)
    return 0


def _shorten(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 3].rstrip() + "..."


def _safe_name(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_") or "scenario"


def _cmd_evaluate(args: argparse.Namespace) -> int:
    json_path = check_output_file(args.json, "--json")
    plots_dir = check_output_dir(args.plots, "--plots")
    plotting = None
    if plots_dir is not None:
        from dogwalk import plotting

        plotting._figure((1.0, 1.0))  # fail before running anything if matplotlib is missing
    with Interrupt() as interrupt:
        try:
            ev = evaluation.evaluate(
                policies=args.policy or evaluation.DEFAULT_POLICIES,
                scenarios=args.scenario or evaluation.DEFAULT_SCENARIOS,
                episodes=args.episodes,
                seed=args.seed,
                noise=args.noise,
                workers=args.workers,
                keep_first_traces=plots_dir is not None and args.plots_episodes == "first",
                batch=not args.no_batch,
                cancel=interrupt,
                preset=args.preset,
                warn=lambda msg: print(f"{PROG} evaluate: warning: {msg}", file=sys.stderr),
            )
        except evaluation.EvaluationInterrupted as stop:
            partial = stop.partial
            kept = ""
            if json_path is not None and partial is not None and partial.episodes:
                evaluation.write_json(json_path, partial)
                kept = f"; the {len(partial.episodes)} finished episode(s) are in {json_path} (meta.partial = true)"
            print(f"{PROG} evaluate: interrupted{kept}", file=sys.stderr)
            return 130
    learned = [p for p in ev.meta["policies"] if registry.trained_preset(p) is not None]
    rows = [{**r, "policy": f"{r['policy']} ({r['preset']})"} if r["policy"] in learned else r for r in ev.summary]
    print(stats.format_table(rows, preset=ev.meta["preset"]))
    note = stats.collision_note(ev.episodes)
    if note is not None:
        print(note)
    if json_path is not None:
        evaluation.write_json(json_path, ev)
        print(f"wrote {json_path}", file=sys.stderr)
    if plotting is not None and plots_dir is not None:
        _write_plots(plotting, ev, args, plots_dir)
    return 0


def _write_plots(plotting: Any, ev: evaluation.Evaluation, args: argparse.Namespace, out_dir: Path) -> None:
    """The ``--plots`` figures: per scenario label, one comparison figure per chosen episode. Episode 0's
    traces were kept by the run; for ``--plots-episodes failures/all`` the chosen episodes are run again
    (same seeds, same records) with their traces, a few at a time."""
    which = args.plots_episodes
    out_dir.mkdir(parents=True, exist_ok=True)
    chosen = plotting.episodes_to_plot(ev.episodes, which)
    if not chosen:
        print(f"{PROG} evaluate: no episodes to plot (--plots-episodes {which}: every episode succeeded)",
              file=sys.stderr)
        return
    sources = {s.scenario: s.source for s in ev.specs}
    chunk = 16  # episodes re-run (and held in memory) at once
    for label, episodes in chosen.items():
        for lo in range(0, len(episodes), chunk):
            part = set(episodes[lo : lo + chunk])
            specs = [s for s in ev.specs if s.scenario == label and s.episode in part]
            if which == "first":
                traces = ev.traces
            else:
                _, traces = evaluation.run_specs(specs, workers=args.workers, keep_trace=lambda _s: True,
                                                 batch=not args.no_batch)
            for i in sorted(part):
                results = [traces[s.index] for s in specs if s.episode == i]
                scenario = families.scenario_for(sources[label], args.seed, i)
                fig = plotting.comparison_figure(results, scenario, label=label, episode=i)
                name = f"{_safe_name(label)}.png" if which == "first" else f"{_safe_name(label)}_ep{i}.png"
                path = plotting.save_figure(fig, out_dir / name)
                print(f"wrote {path}", file=sys.stderr)


def _cmd_show(args: argparse.Namespace) -> int:
    out = check_output_file(args.out, "--out", SHOW_SUFFIXES)
    assert out is not None  # --out is required
    suffix = out.suffix.lower()
    from dogwalk import animation, plotting, replay

    if suffix in FIGURE_SUFFIXES:
        plotting._figure((1.0, 1.0))  # fail early if matplotlib is missing
    if args.from_file is not None:
        if args.episode is None or args.preset is not None:
            raise EvaluationError("--from FILE needs --episode K (the episode's position in the file) and takes no "
                                  "--preset (the record's preset is used)")
        ep = replay.from_record(replay.load_record(args.from_file, args.episode))
    else:
        if args.episode is not None:
            raise EvaluationError("--episode goes with --from FILE; for a tank of a family use --tank K")
        policy = evaluation.resolve_policy(args.policy)
        preset, warning = registry.run_preset(policy, evaluation.check_preset(args.preset))
        if warning is not None:
            print(f"{PROG} show: warning: {warning}", file=sys.stderr)
        ep = replay.from_family(policy, args.scenario, args.tank, args.seed, args.noise, preset)
        evaluation.check_policy_builds(policy, ep.scenario, preset)
    spec, scenario, seed, noise = ep.policy, ep.scenario, ep.seed, ep.sensor_noise
    if suffix in FIGURE_SUFFIXES:
        result = ep.run()
        plotting.save_figure(plotting.episode_figure(result, scenario, label=ep.label), out, dpi=args.dpi)
        print(f"wrote {out}: {result.policy} on {ep.label}, {result.outcome} at t = {result.time_s:.1f} s")
    else:
        # The episode once through the runner (no trace: fast) gives the frames' clock, the robots' positions
        # for their labels and the outcome; the frames themselves come from render_frames.
        result = ep.run(keep_trace=False)
        title = f"{result.policy} on {ep.label}, seed {seed}, noise {'on' if noise else 'off'}"
        frames = animation.render_frames(spec, scenario, seed, noise, env_kwargs=ep.env_kwargs)
        n = animation.write_animation(animation.annotate_frames(frames, scenario, result, title=title), out)
        speed = animation.playback_speedup()
        print(f"wrote {out}: {n} frames, one per {animation.FRAME_EVERY_S:g} s at {animation.ANIMATION_FPS} "
              f"frames/s ({speed:g}x real time); {result.outcome} at t = {result.time_s:.1f} s")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from dogwalk_baselines.rl import sb3
    from dogwalk_policies.learned import require_rl
    from dogwalk_policies.learned_team import is_team_run, require_rllib

    if args.algo in ("ippo", "mappo") or (args.resume and is_team_run(args.resume)):  # both robots, on RLlib
        require_rllib()
        from dogwalk_baselines.rllib.train import TeamTrainConfig
        from dogwalk_baselines.rllib.train import train as train_team

        scenarios = sb3.parse_scenarios(args.scenario)
        for sc in scenarios:
            if sc != families.RANDOM:
                load(sc)
        config = TeamTrainConfig(
            algo=args.algo if args.algo in ("ippo", "mappo") else "mappo", scenarios=scenarios,
            n_obstacles=tuple(args.obstacles), timesteps=args.timesteps, n_envs=args.envs or 64, runners=args.runners,
            seed=args.seed, sensor_noise=args.noise, eval_every=args.eval_every, eval_episodes=args.eval_episodes,
            gamma=args.gamma, lr=args.learning_rate, out=args.out, **_preset_kw(args))
        out = train_team(config, resume=args.resume, ray_address=args.ray)
        print(f"wrote {out} (evaluate it with: {PROG} evaluate --policy {out})")
        return 0
    require_rl()
    scenarios = sb3.parse_scenarios(args.scenario)
    for sc in scenarios:
        if sc != families.RANDOM:
            load(sc)  # a bad name or file fails here, with the core's message
    if args.resume:
        saved = sb3.saved_config(args.resume)
        out = sb3.train(sb3.TrainConfig(timesteps=args.timesteps), resume=args.resume,
                        partner=_partner(saved.partner))
    else:
        config = sb3.TrainConfig(
            agent=args.agent, algo=args.algo, partner=args.partner, scenarios=scenarios,
            n_obstacles=tuple(args.obstacles), timesteps=args.timesteps, n_envs=args.envs or 8, vec_env=args.vec_env,
            seed=args.seed, sensor_noise=args.noise, eval_every=args.eval_every, eval_episodes=args.eval_episodes,
            out=args.out, gamma=args.gamma, learning_rate=args.learning_rate, **_preset_kw(args),
        )
        out = sb3.train(config, partner=_partner(args.partner))
    print(f"wrote {out / 'model.zip'} (evaluate it with: {PROG} evaluate --policy {out / 'model.zip'})")
    return 0


def _preset_kw(args: argparse.Namespace) -> dict[str, str]:
    return {} if args.preset is None else {"preset": args.preset}  # None: the config's default, EnvConfig's


def _partner(name: str) -> PolicySpec:
    """A scripted partner by name (a learned model cannot be a training partner)."""
    if name in registry.LEARNED or registry.is_model_path(name):
        raise EvaluationError(f"--partner must be a scripted policy, got {name!r}")
    try:
        return registry.get(name)
    except registry.UnknownPolicyError:
        raise registry.UnknownPolicyError(f"unknown partner {name!r}; known policies: "
                                          f"{', '.join(registry.policy_names())}") from None


# ---------------------------------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------------------------------
def _one_line(exc: BaseException) -> str:
    if isinstance(exc, KeyError) and exc.args:
        text = str(exc.args[0])
    elif isinstance(exc, OSError) and exc.filename and exc.strerror:
        text = f"{exc.strerror}: {exc.filename}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``dogwalk``; returns the exit status (0 ok, 1 bad input or failure, 2 bad command line)."""
    from dogwalk.plotting import VizDependencyError
    from dogwalk_env.env import PhysicsError

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a malformed command line (2)
        return exc.code if isinstance(exc.code, int) else 2
    try:
        if args.command in ("evaluate", "show", "study", "train"):
            from dogwalk_env._jit_cache import warn_if_cold

            warn_if_cold()  # the first run compiles for a minute or two: say so instead of sitting silent
        return _settled(int(args.func(args)))
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return _settled(130)
    except SystemError as exc:  # a KeyboardInterrupt raised while a compiled kernel returned
        if not isinstance(exc.__context__, KeyboardInterrupt) and "KeyboardInterrupt" not in repr(exc.__cause__):
            raise
        print(f"{PROG}: interrupted", file=sys.stderr)
        return _settled(130)
    except (ScenarioError, EvaluationError, VizDependencyError, PhysicsError, KeyError, OSError,
            ValueError, RuntimeError, ImportError) as exc:
        if os.environ.get("DOGWALK_DEBUG"):
            raise
        print(f"{PROG} {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 1


def _settled(code: int) -> int:
    """``code``; after an interrupted run (130) a further Ctrl-C is ignored, so that the process exits
    with 130 once its outputs are written instead of dying of SIGINT during interpreter shutdown."""
    if code == 130:
        import signal

        with contextlib.suppress(ValueError):  # not the main thread: nothing to do
            signal.signal(signal.SIGINT, signal.SIG_IGN)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
