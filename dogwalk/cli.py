"""The ``dogwalk`` command line (also ``python -m dogwalk``).

Commands:
    dogwalk scenarios                 the built-in scenarios, one line each
    dogwalk evaluate [options]        policies x scenarios x episodes -> table, JSON, comparison plots
    dogwalk show --out FILE [opts]    one episode as a Figs. 5/6-like PNG/PDF/SVG, or a GIF/MP4 animation
    dogwalk study NAME|FILE [opts]    ablations and sweeps: variants x families -> table, JSON, CSV, figures
    dogwalk train --agent auv ...     train a learned agent with stable-baselines3 (the rl extra), or both
                                      robots with RLlib (--algo ippo|mappo)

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
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dogwalk import arguments, evaluation, families, registry, stats
from dogwalk.arguments import FIGURE_SUFFIXES, PROG, SHOW_SUFFIXES, given, refuse_with
from dogwalk.errors import EvaluationError
from dogwalk.outputs import Interrupt, check_output_dir, check_output_file
from dogwalk_baselines.ray_cluster import check_reachable
from dogwalk_env.scenarios import ScenarioError, load, names
from dogwalk_env.scenarios.files import YAML_SUFFIXES
from dogwalk_policies.spec import PolicySpec

# ---------------------------------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------------------------------
def _cmd_scenarios(args: argparse.Namespace) -> int:
    if args.export is not None or args.out is not None:
        return _export_scenario(args)
    refuse_with(args, "scenarios without --export", ("index", "seed"),
                "--index and --seed choose the tank that --export FAMILY --out FILE writes")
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
    out = check_output_file(args.out, "--out", YAML_SUFFIXES)
    assert out is not None
    src = families.resolve_scenario(args.export)
    tank = families.scenario_for(src.source, args.seed, args.index)
    if families.parse_random(args.export) is not None:
        tank = tank.replace(name=f"{_safe_name(args.export)}_s{args.seed}_k{args.index}")
    text = yaml.safe_dump(tank.to_dict(), sort_keys=False)
    from dogwalk_env.scenarios import Scenario

    if Scenario.from_dict(yaml.safe_load(text)).to_dict() != tank.to_dict():  # pragma: no cover - round-trip bug
        raise EvaluationError("the exported YAML does not load back to the same tank")
    from dogwalk_env.atomic import write_text

    write_text(out, text)
    print(f"wrote {out}: tank {args.index} of {args.export} (seed {args.seed}); replay it with "
          f"{PROG} evaluate --scenario {out} --seed {args.seed + args.index}")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from dogwalk import study as study_pkg
    from dogwalk.study import report
    from dogwalk.study.run import StudyInterrupted, run_study
    from dogwalk.study.spec import CONFIGURABLE

    study = study_pkg.load_study(args.spec).with_episodes(args.episodes, args.seed)
    for warning in filter(None, (v.preset_warning() for v in study.variants)):
        print(f"{PROG} study: warning: {warning}", file=sys.stderr)
    default = str(Path("runs") / "study" / _safe_name(study.name))
    out = check_output_dir(default if args.out is None else args.out, "--out")  # "" is refused, not the default
    assert out is not None
    check_reachable(args.ray)  # before the run's header line, so that a wrong address is the only line
    first = families.resolve_scenario(study.families[0])
    for policy, preset in sorted({(v.policy, v.preset) for v in study.variants if v.policy not in CONFIGURABLE}):
        # A damaged model fails here, in one line, before any variant runs (not in a task, mid-study).
        evaluation.check_policy_builds(policy, families.scenario_for(first.source, study.seed, 0), preset)
    if not args.no_figures:
        from dogwalk import plotting

        plotting._figure((1.0, 1.0))  # fail before running anything if matplotlib is missing
    where = "locally" if args.ray is None else (f"on Ray at {args.ray}" if args.ray else "on Ray in this process")
    print(f"{study.name}: {len(study.variants)} variant(s) x {len(study.families)} family(ies) x {study.episodes} "
          f"episode(s) = {study.total_episodes} episodes, {where}", file=sys.stderr)
    # Ctrl-C stops between steps (raised inside a parallel kernel it crashed)
    stopping = f"{PROG} study: stopping at the next step, writing nothing; Ctrl-C again stops at once"
    with Interrupt(stopping) as interrupt:
        try:
            result = run_study(study, ray_address=args.ray or None, local_ray=args.ray == "", cancel=interrupt)
        except StudyInterrupted:
            print(f"{PROG} study: interrupted; nothing was written to {out}", file=sys.stderr)
            return 130
    rows = [{**r, "policy": r["variant"], "scenario": r["family"]} for r in result.summary]
    print(stats.format_table(rows, heads=("variant", "family")))
    repeats = stats.repeat_note(result.episodes, by=("variant", "family"))
    if repeats is not None:
        print(f"{PROG} study: note: {repeats}", file=sys.stderr)
    try:
        paths = report.write_all(result, out, figures=not args.no_figures)
    except KeyboardInterrupt:  # while the figures were drawn: write_all moves nothing in unless all are done
        print(f"{PROG} study: interrupted while writing; {out} is as it was", file=sys.stderr)
        return 130
    print(f"wrote {len(paths)} file(s) to {out} in {result.meta['wall_s']:.1f} s", file=sys.stderr)
    return 0


def _shorten(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 3].rstrip() + "..."


def _safe_name(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_") or "scenario"


def _cmd_evaluate(args: argparse.Namespace) -> int:
    json_path = check_output_file(args.json, "--json", (".json",))
    plots_dir = check_output_dir(args.plots, "--plots")
    if plots_dir is None:
        refuse_with(args, "evaluate without --plots", ("plots_episodes", "plots_format"),
                    "--plots-episodes and --plots-format choose what --plots DIR draws")
    plotting = None
    if plots_dir is not None:
        from dogwalk import plotting

        plotting._figure((1.0, 1.0))  # fail before running anything if matplotlib is missing
    # The first Ctrl-C is answered at once: the stop waits for a step (a worker still compiling, longer).
    starting = f" (a worker still starting: up to {evaluation.STOP_WAIT_S:.0f} s)" if args.workers > 1 else ""
    kept = f", keeping any finished episodes in {json_path}; Ctrl-C again stops at once and keeps none" \
        if json_path is not None else "; Ctrl-C again stops at once"
    stopping = f"{PROG} evaluate: stopping after the current step{starting}{kept}"
    with Interrupt(stopping) as interrupt:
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
    repeats = stats.repeat_note(ev.episodes)
    if repeats is not None:
        print(f"{PROG} evaluate: note: {repeats}", file=sys.stderr)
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
    chosen = plotting.episodes_to_plot(ev.episodes, which)
    if not chosen:  # nothing to write: no folder is made
        print(f"{PROG} evaluate: no episodes to plot (--plots-episodes {which}: every episode succeeded)",
              file=sys.stderr)
        return
    out_dir.mkdir(parents=True, exist_ok=True)
    sources = {s.scenario: s.source for s in ev.specs}
    # File names by label, made unique: two labels may shorten to one name ('random:1' and 'random_1').
    stems: dict[str, str] = {}
    for label in chosen:
        stem, k = _safe_name(label), 2
        while stem in stems.values():
            stem, k = f"{_safe_name(label)}_{k}", k + 1
        stems[label] = stem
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
                ext = args.plots_format
                name = f"{stems[label]}.{ext}" if which == "first" else f"{stems[label]}_ep{i}.{ext}"
                path = plotting.save_figure(fig, out_dir / name)
                print(f"wrote {path}", file=sys.stderr)


def _cmd_show(args: argparse.Namespace) -> int:
    out = check_output_file(args.out, "--out", SHOW_SUFFIXES)
    assert out is not None  # --out is required
    suffix = out.suffix.lower()
    from dogwalk import animation, plotting, replay

    if suffix in FIGURE_SUFFIXES:
        plotting._figure((1.0, 1.0))  # fail early if matplotlib is missing
    else:
        refuse_with(args, f"show --out {suffix}", ("dpi",), "an animation's frames have a fixed size")
    if args.from_file is not None:
        if args.episode is None:
            raise EvaluationError("--from FILE needs --episode K (the episode's position in the file)")
        refuse_with(args, "show --from FILE", ("policy", "scenario", "seed", "tank", "noise", "preset"),
                    "the record fixes the episode")
        ep = replay.load_episode(args.from_file, args.episode)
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
    result = ep.run(keep_trace=suffix in FIGURE_SUFFIXES)  # an animation's frames come from render_frames
    changed = [] if ep.record is None else replay.differences(ep.record, result)
    if changed:
        print(f"{PROG} show: warning: the replay differs from the record ({'; '.join(changed)}): the file was "
              "written by other code or on another machine, or a scenario or model file it names has changed; "
              "the output shows the replay", file=sys.stderr)
    if suffix in FIGURE_SUFFIXES:
        plotting.save_figure(plotting.episode_figure(result, scenario, label=ep.label), out, dpi=args.dpi)
        print(f"wrote {out}: {result.policy} on {ep.label}, {result.outcome} at t = {result.time_s:.1f} s")
    else:
        # The episode once through the runner (no trace: fast) gives the frames' clock, the robots' positions
        # for their labels and the outcome; the frames themselves come from render_frames.
        title = f"{result.policy} on {ep.label}, seed {seed}, noise {'on' if noise else 'off'}"
        frames = animation.render_frames(spec, scenario, seed, noise, env_kwargs=ep.env_kwargs)
        n = animation.write_animation(animation.annotate_frames(frames, scenario, result, title=title), out)
        speed = animation.playback_speedup()
        print(f"wrote {out}: {n} frames, one per {animation.FRAME_EVERY_S:g} s at {animation.ANIMATION_FPS} "
              f"frames/s ({speed:g}x real time); {result.outcome} at t = {result.time_s:.1f} s")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    try:
        return _train(args)
    except KeyboardInterrupt:  # say where the run can go on from
        folder = args.resume or args.out
        kept = folder is not None and any(Path(folder, "checkpoints").glob("step_*"))
        hint = f"; its checkpoints stay in {folder}: go on with {PROG} train --resume {folder} (to its own total)" \
            if kept else ""
        print(f"{PROG} train: interrupted{hint}", file=sys.stderr)
        return _settled(130)


def _train(args: argparse.Namespace) -> int:
    from dogwalk_baselines.rl import sb3
    from dogwalk_policies.learned import require_rl
    from dogwalk_policies.learned_team import require_rllib

    team = args.algo in ("ippo", "mappo") or bool(args.resume and _team_folder(args.resume))  # both, on RLlib
    if args.resume:
        refuse_with(args, "train --resume DIR",
                    ("agent", "algo", "partner", "scenario", "obstacles", "envs", "vec_env", "seed", "noise", "preset",
                     "eval_every", "eval_episodes", "gamma", "learning_rate", "runners", "out"),
                    "the run goes on with its saved settings; --timesteps sets the new total")
    else:
        check_output_dir(args.out, "--out")
    kind = "a team run" if team else "an SB3 run"
    what = f"train --resume DIR ({kind})" if args.resume else f"train --algo {args.algo}"
    if not team:
        refuse_with(args, what, ("runners", "ray"), "--runners and --ray are for ippo/mappo")
    else:
        refuse_with(args, what, ("agent", "partner", "vec_env"), "both robots learn, on RLlib's batched env")
        require_rllib()
        from dogwalk_baselines.rllib.config import train_batch_size
        from dogwalk_baselines.rllib.train import TeamTrainConfig
        from dogwalk_baselines.rllib.train import train as train_team

        scenarios = _training_scenarios(args.scenario)
        config = TeamTrainConfig(
            algo=args.algo if args.algo in ("ippo", "mappo") else "mappo", scenarios=scenarios,
            n_obstacles=tuple(args.obstacles), timesteps=args.timesteps, n_envs=args.envs or 64, runners=args.runners,
            seed=args.seed, sensor_noise=args.noise, eval_every=args.eval_every, eval_episodes=args.eval_episodes,
            gamma=args.gamma, lr=args.learning_rate, out=args.out, **_preset_kw(args))
        # A resume without --timesteps goes on to the run's own total (not the option's default).
        resumed = None if args.resume and "timesteps" not in args.given else config

        def warn(run: TeamTrainConfig) -> None:  # told once the run's checks have passed (a refusal is one line)
            batch = train_batch_size(run.runners, run.n_envs, run.fragment)  # PPO trains whole batches, as SB3
            if "timesteps" in args.given and args.timesteps % batch:
                print(f"{PROG} train: warning: an update takes {batch:,} steps ({max(run.runners, 1)} runner(s) x "
                      f"{run.n_envs} tanks x {run.fragment}), so --timesteps {args.timesteps} trains "
                      f"{-(-args.timesteps // batch) * batch:,}", file=sys.stderr)
            if args.ray is not None and run.runners == 0:  # joining a cluster to use none of it is worth a word
                print(f"{PROG} train: warning: --ray joins the cluster, but with --runners 0 this process samples "
                      "and learns alone; --runners K puts K env runners on the cluster", file=sys.stderr)

        out = train_team(resumed, resume=args.resume, ray_address=args.ray, warn=warn)
        print(f"wrote {out} (evaluate it with: {PROG} evaluate --policy {out})")
        return 0
    require_rl()
    scenarios = _training_scenarios(args.scenario)
    if args.resume:
        saved = sb3.saved_config(args.resume)
        total = sb3.TrainConfig(timesteps=args.timesteps) if "timesteps" in args.given else None  # None: its own
        out = sb3.train(total, resume=args.resume, partner=_partner(saved.partner))
    else:
        config = sb3.TrainConfig(
            agent=args.agent, algo=args.algo, partner=args.partner, scenarios=scenarios,
            n_obstacles=tuple(args.obstacles), timesteps=args.timesteps, n_envs=args.envs or 8, vec_env=args.vec_env,
            seed=args.seed, sensor_noise=args.noise, eval_every=args.eval_every, eval_episodes=args.eval_episodes,
            out=args.out, gamma=args.gamma, learning_rate=args.learning_rate, **_preset_kw(args),
        )
        # PPO's whole rollouts are worth a word when a number of steps was asked for, not for the default.
        warn = (lambda msg: print(f"{PROG} train: warning: {msg}", file=sys.stderr)) if "timesteps" in args.given \
            else None
        rollout = config.n_steps * config.n_envs
        partner = _partner(args.partner)  # these two before the note below: a refusal is then the only line
        sb3.check_new_out(Path(config.out))
        if config.algo == "ppo" and "eval_every" in args.given and config.eval_every < rollout:
            print(f"{PROG} train: warning: PPO updates every {rollout} steps ({config.n_steps} x {config.n_envs} "
                  f"envs) and evaluates at the first update past each --eval-every step, so --eval-every "
                  f"{config.eval_every} evaluates once per update", file=sys.stderr)
        out = sb3.train(config, partner=partner, warn=warn)
    print(f"wrote {out / 'model.zip'} (evaluate it with: {PROG} evaluate --policy {out / 'model.zip'})")
    return 0


def _team_folder(run: str) -> bool:
    """Whether ``run`` is a team run's folder: its team.json (written at the first checkpoint), or a
    config.json of ippo or mappo (a run stopped before its first checkpoint, refused as such on resume)."""
    from dogwalk_policies.learned import read_config
    from dogwalk_policies.learned_team import is_team_run

    if is_team_run(run):
        return True
    try:
        config = read_config(Path(run) / "config.json")
    except (OSError, ValueError):  # none, or unreadable: the resume names it
        return False
    return isinstance(config, dict) and config.get("algo") in ("ippo", "mappo")


def _training_scenarios(values: list[str] | None) -> tuple[str, ...]:
    """train's --scenario values (default random), each checked: a bad name or file fails here with the
    core's message; an evaluate family (random:K, +current) is named with train's own form."""
    from dogwalk_baselines.rl import sb3

    scenarios = sb3.parse_scenarios(values)
    for sc in scenarios:
        if sc != families.RANDOM and sc.startswith(families.RANDOM) and not Path(sc).suffix:
            raise EvaluationError(f"--scenario {sc!r}: train takes 'random' with --obstacles MIN MAX (random:K and "
                                  "+current are evaluate's families), a built-in name or a YAML file")
        if sc != families.RANDOM:
            load(sc)
    return scenarios


def _preset_kw(args: argparse.Namespace) -> dict[str, str]:
    return {} if args.preset is None else {"preset": args.preset}  # None: the config's default, EnvConfig's


def _partner(name: str) -> PolicySpec:
    """A scripted partner by name (a learned model cannot be a training partner)."""
    scripted = registry.scripted_names()
    if name in registry.LEARNED or registry.is_model_path(name):
        raise EvaluationError(f"--partner must be a scripted policy ({', '.join(scripted)}), got {name!r}")
    try:
        return registry.get(name)
    except registry.UnknownPolicyError:
        raise registry.UnknownPolicyError(f"unknown partner {name!r}; scripted policies: "
                                          f"{', '.join(scripted)}") from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dogwalk``, each command bound to its function (:mod:`dogwalk.arguments`)."""
    return arguments.build_parser({"scenarios": _cmd_scenarios, "evaluate": _cmd_evaluate, "show": _cmd_show,
                                   "study": _cmd_study, "train": _cmd_train})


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
        args.given = given(argv)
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
