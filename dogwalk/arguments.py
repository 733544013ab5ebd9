"""The ``dogwalk`` command line's arguments: the parser, its value types, and which options were given.

:func:`build_parser` builds every command's options (``dogwalk COMMAND --help``); :func:`given` tells an
option given on the command line from its default, so that :func:`refuse_with` can refuse one that the
command would ignore (docs/cli.md, "Errors").
"""

from __future__ import annotations

import argparse
import difflib
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NoReturn

from dogwalk import evaluation, families
from dogwalk.animation import ANIMATION_SUFFIXES
from dogwalk.errors import EvaluationError
from dogwalk.plotting import FIGURE_SUFFIXES, PLOT_EPISODES
from dogwalk_baselines.rl.run_config import SEED_MAX
from dogwalk_env import __version__

PROG = "dogwalk"
SHOW_SUFFIXES = FIGURE_SUFFIXES + ANIMATION_SUFFIXES  # what `dogwalk show --out` writes
MAX_DPI = 1200  # a page-wide figure at 1200 dpi is about 10,000 px across: print quality, and memory to spare


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage block), exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")

    def parse_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                   namespace: argparse.Namespace | None = None) -> argparse.Namespace:
        """argparse's, but an unknown option is refused by the command it was given to (argparse
        refuses it at the top, pointing at ``dogwalk --help``), with the closest option it has."""
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            command = (self.get_default("_commands") or {}).get(getattr(ns, "command", None), self)
            known = [o for a in command._actions for o in a.option_strings]  # no public list of them
            close = difflib.get_close_matches(extras[0].split("=")[0], known, n=1)
            hint = f"; did you mean {close[0]}?" if close else ""
            command.error(f"unrecognized arguments: {' '.join(extras)}{hint}")
        return ns


def int_at_least(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer ``lo <= value`` (``<= hi`` too, if given)."""
    allowed = f"an integer >= {lo}" if hi is None else f"an integer from {lo} to {hi}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return value

    parse.__name__ = allowed
    return parse


def float_between(lo: float, hi: float) -> Callable[[str], float]:
    """An argparse type: a number strictly between ``lo`` and ``hi`` (nan and inf are not)."""
    allowed = f"a number in ({lo:g}, {hi:g})"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None
        if not lo < value < hi:  # False for nan too
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return value

    parse.__name__ = allowed
    return parse


class _Range(argparse.Action):
    """``MIN MAX`` with ``MIN <= MAX`` (each already parsed by the option's type)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        lo, hi = values
        if lo > hi:
            parser.error(f"argument {option_string}: MIN must be at most MAX, got {lo} {hi}")
        setattr(namespace, self.dest, tuple(values))


def add_common(p: argparse.ArgumentParser, seed_help: str, learned: bool = True, seed_max: int | None = None) -> None:
    """``--seed`` (at most ``seed_max``, if given), ``--noise`` and ``--preset``, shared by evaluate, show and
    train (``learned``: say how a learned policy's training preset is used)."""
    from dogwalk_env.config import PRESETS, EnvConfig

    p.add_argument("--seed", type=int_at_least(0, seed_max), default=0, metavar="S", help=seed_help)
    p.add_argument("--noise", action="store_true", help="turn on sensor noise and tag dropout")
    p.add_argument("--preset", choices=PRESETS, default=None, help=f"the EnvConfig preset (default "
                   f"{EnvConfig().preset}" + ("; a learned policy runs in the preset it was trained in unless "
                   "this is given, then with a warning)" if learned else ")"))


def build_parser(commands: Mapping[str, Callable[[argparse.Namespace], int]] | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``dogwalk``; ``commands`` (command name -> function) become each
    command's ``func`` default (None without them: the parser alone, for help and docs)."""
    commands = commands or {}
    parser = _Parser(prog=PROG, description="Evaluate, compare and show ASV-AUV 'dog walking' controllers.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="{scenarios,evaluate,show,study,train}", required=True)
    parser.set_defaults(_commands=sub.choices)  # each command's parser, for given()

    p = sub.add_parser("scenarios", help="list the built-in scenarios, or export a random tank as YAML",
                       description="List the built-in scenarios; with --export, write one tank as a YAML file.")
    p.add_argument("--export", metavar="FAMILY", help="a random family (random, random:K, random:MIN-MAX, each "
                   "with an optional +current or +current=SPEED), a built-in name or a YAML file to write as YAML")
    p.add_argument("--index", type=int_at_least(0), default=0, metavar="K",
                   help="tank K of the family (evaluate's episode K; default 0)")
    p.add_argument("--seed", type=int_at_least(0), default=0, metavar="S",
                   help="the run's base seed S (tank K of seed S; evaluate it with --seed S+K; default 0)")
    p.add_argument("--out", metavar="FILE", help="the YAML file to write (with --export)")
    p.set_defaults(func=commands.get("scenarios"))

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
    p.add_argument("--episodes", type=int_at_least(1, evaluation.MAX_EPISODES), default=1, metavar="N",
                   help=f"episodes per policy and scenario, at most {evaluation.MAX_EPISODES:,} (default 1)")
    add_common(p, "base seed: episode i uses seed S + i, and random tank i is fixed by (S, i) (default 0)")
    p.add_argument("--json", metavar="FILE", help="write {'meta', 'episodes', 'summary'} as JSON")
    p.add_argument("--plots", metavar="DIR",
                   help="write comparison figures (one panel per policy) to DIR: DIR/<scenario>.png for episode 0, "
                        "DIR/<scenario>_ep<i>.png with --plots-episodes failures or all (--plots-format: the type)")
    p.add_argument("--plots-format", choices=("png", "pdf", "svg"), default="png",
                   help="file type of the --plots figures: png (default) or vector pdf / svg")
    p.add_argument("--plots-episodes", choices=PLOT_EPISODES, default="first", metavar="{first,failures,all}",
                   help="which episodes --plots draws: first (episode 0, default), failures (every episode in which "
                        "some policy did not succeed) or all; failures and all re-run those episodes to keep "
                        "their traces")
    p.add_argument("--workers", type=int_at_least(1), default=1, metavar="K",
                   help="run episodes in K processes; results are identical to K = 1 (default 1)")
    p.add_argument("--no-batch", action="store_true",
                   help="run every episode in its own single env, even for policies with batched controllers "
                        "(dog_walking, dog_walking_paper, ibvs), which otherwise run as one batched env; results are "
                        "identical")
    p.set_defaults(func=commands.get("evaluate"))

    p = sub.add_parser(
        "show", help="draw one episode (PNG, PDF, SVG) or animate it (GIF, MP4)",
        description="Run one episode (episode K of 'evaluate --seed S', K from --tank, default 0; or a recorded one, "
                    "--from FILE --episode K) and draw it (.png raster; .pdf, .svg vector) or "
                    "animate it (.gif, .mp4; annotated with a clock, scale bar, robot labels and a legend).",
    )
    p.add_argument("--policy", default="dog_walking", metavar="NAME_OR_PATH", help="policy (default dog_walking)")
    p.add_argument("--scenario", default="case1", metavar="NAME_OR_FILE", help="scenario (default case1)")
    add_common(p, "base seed S: the episode is 'evaluate --seed S' episode K (tank (S, K), seed S + K; default 0)")
    p.add_argument("--tank", type=int_at_least(0), default=0, metavar="K",
                   help="episode K of the scenario family (for random families: tank K; default 0)")
    p.add_argument("--from", dest="from_file", metavar="FILE.json",
                   help="replay an episode of a dogwalk evaluate --json or dogwalk study file (with --episode)")
    p.add_argument("--episode", type=int_at_least(0), default=None, metavar="K",
                   help="with --from: the position of the episode in the file's 'episodes' list")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file ending in .png, .pdf, .svg (figure) or .gif, .mp4 (animation)")
    p.add_argument("--dpi", type=int_at_least(1, MAX_DPI), default=None, metavar="N",
                   help=f"resolution of a .png figure in dots per inch, at most {MAX_DPI} (default 150; .pdf and "
                        ".svg are vector; not for .gif or .mp4)")
    p.set_defaults(func=commands.get("show"))

    p = sub.add_parser(
        "study", help="ablations and parameter sweeps with 95%% intervals (locally or on Ray)",
        description="Run a study (variants x scenario families x episodes) and write its JSON, CSV and figures.",
    )
    p.add_argument("spec", metavar="SPEC", help="a built-in study (dvl, honest, noise, paper_ablation, paper_presets, "
                   "sensitivity, stiffness; docs/study.md) or a YAML file")
    p.add_argument("--episodes", type=int_at_least(1), metavar="N", help="episodes per variant and family "
                   "(default: the spec's)")
    p.add_argument("--seed", type=int_at_least(0), metavar="S", help="base seed (default: the spec's)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/study/<name>)")
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                   help="fan the variants out over Ray: ADDRESS of a cluster ('auto' for `ray start --head` "
                        "here), or none to start Ray in this process; results equal the local run")
    p.add_argument("--no-figures", action="store_true", help="write the JSON and CSV only")
    p.set_defaults(func=commands.get("study"))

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
    p.add_argument("--obstacles", type=int_at_least(0, families.MAX_RANDOM_OBSTACLES), nargs=2, default=(1, 1), action=_Range,
                   metavar=("MIN", "MAX"),
                   help="obstacles per random tank (default 1 1)")
    p.add_argument("--timesteps", type=int_at_least(1), default=200_000, metavar="N",
                   help="total steps (default 200000; with --resume the new total)")
    p.add_argument("--envs", type=int_at_least(1), default=None, metavar="K",
                   help="tanks stepped together by the batched engine (default 8; ippo/mappo: 64 per runner)")
    p.add_argument("--vec-env", choices=("batched", "subproc", "dummy"), default="batched",
                   help="batched engine (default), or SB3's SubprocVecEnv / DummyVecEnv of single envs")
    add_common(p, f"seed, 0 to {SEED_MAX} (default 0)", learned=False, seed_max=SEED_MAX)
    p.add_argument("--eval-every", type=int_at_least(1), default=20_000, metavar="N",
                   help="held-out evaluation and checkpoint period in steps (default 20000)")
    p.add_argument("--eval-episodes", type=int_at_least(1), default=10, metavar="N",
                   help="held-out episodes per evaluation (default 10)")
    p.add_argument("--gamma", type=float_between(0.0, 1.0), default=0.99, metavar="G", help="discount factor (default 0.99)")
    p.add_argument("--learning-rate", type=float_between(0.0, 1.0), default=3e-4, metavar="LR", help="learning rate (default 3e-4)")
    p.add_argument("--runners", type=int_at_least(0), default=0, metavar="K",
                   help="ippo/mappo: remote RLlib env runners (default 0: sample in this process)")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="ippo/mappo: join a running Ray cluster (ADDRESS, or 'auto' for `ray start --head` here); "
                        "default: start Ray in this process")
    p.add_argument("--out", default="runs/train", metavar="DIR", help="output directory (default runs/train)")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its last checkpoint "
                   "(its saved config is used; --timesteps sets the new total)")
    p.set_defaults(func=commands.get("train"))
    return parser


def given(argv: Sequence[str] | None) -> dict[str, str]:
    """The options given on the command line, told apart from defaults (the command line parsed again
    with every default of its command suppressed): dest -> the option as written in ``--help``."""
    parser = build_parser()
    options = {}
    for command in parser.get_default("_commands").values():
        for action in command._actions:  # argparse keeps no public list of a parser's actions
            action.default = argparse.SUPPRESS
            long = [o for o in action.option_strings if o.startswith("--")]
            options.setdefault(action.dest, long[0] if long else action.dest)
    return {dest: options[dest] for dest in vars(parser.parse_args(argv)) if dest in options}


def refuse_with(args: argparse.Namespace, what: str, dests: Sequence[str], why: str) -> None:
    """EvaluationError naming the options of ``dests`` that were given with ``what``."""
    clash = [args.given[dest] for dest in dests if dest in args.given]
    if clash:
        raise EvaluationError(f"{what} takes no {', '.join(clash)} ({why})")
