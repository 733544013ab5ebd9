"""Team runs reported as MARL papers report them: seeds, 95% intervals, IQM, a marl-eval export.

``python -m dogwalk_baselines.rllib.results RUN_DIR... --reference REF.json --out DIR`` reads each run's
per-episode held-out evaluations (``evaluations.jsonl``, written by ``dogwalk train --algo ippo|mappo``),
groups the runs by algorithm (one run per seed) and writes:

- ``DIR/summary.json``: per algorithm and evaluation step, the success rate (mean over seeds of each
  seed's held-out success rate) and the return's IQM (interquartile mean of the pooled episodes of all
  seeds, Agarwal et al. 2021), each with a 95% interval from a two-level bootstrap (seeds resampled,
  then each resampled seed's episodes; 2,000 draws); the mean training wall clock at that step; and the
  "absolute metric" (Gorsane et al. 2022): each run's best checkpoint (by held-out success, then return)
  evaluated on 10x the evaluation episodes on fresh tanks (seeds ``ABSOLUTE_SEED_OFFSET + k``).
- ``DIR/marl_eval.json``: the same episodes in marl-eval's raw-data format
  (``{env: {task: {algo: {run: {"step_i": {"step_count", metric: [per episode]}, "absolute_metrics"}}}}}``)
  with metrics ``success_rate`` (0/1 per episode) and ``episode_return``.
- ``DIR/curves.png`` (and ``curves.pdf``, vector): success rate and return against env steps and against wall-clock, with the
  intervals and the reference policies of ``--reference`` (a ``dogwalk evaluate --json`` file) as lines.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from dogwalk_baselines.rllib.train import EVAL_FILE, checkpoints, evaluate_checkpoint, saved_config
from dogwalk_env.atomic import atomic_output, write_json

#: Fresh tanks of the absolute metric (neither trained on nor used to pick the checkpoint).
ABSOLUTE_SEED_OFFSET = 2_000_000
#: Bootstrap draws of the intervals.
BOOTSTRAP = 2000


@dataclass
class Run:
    """One seed's evaluations: ``success`` / ``returns`` are ``[checkpoints, episodes]``."""

    path: Path
    algo: str
    seed: int
    steps: np.ndarray
    wall: np.ndarray
    success: np.ndarray
    returns: np.ndarray


def load_run(path: str | Path) -> Run:
    """A run directory's held-out evaluations."""
    path = Path(path)
    cfg = saved_config(path)
    rows = [json.loads(line) for line in (path / EVAL_FILE).read_text().splitlines() if line.strip()]
    if not rows:
        raise ValueError(f"{path / EVAL_FILE} holds no evaluation")
    return Run(path, cfg.algo, cfg.seed, np.array([r["timesteps"] for r in rows]), np.array([r["wall_s"] for r in rows]),
               np.array([r["success"] for r in rows], dtype=float), np.array([r["return"] for r in rows], dtype=float))


def iqm(x: np.ndarray) -> float:
    """Interquartile mean (the mean of the middle 50%)."""
    return float(stats.trim_mean(np.asarray(x, dtype=float).ravel(), 0.25))


def bootstrap_ci(per_seed: Sequence[np.ndarray], statistic: Callable[[list[np.ndarray]], float],
                 reps: int = BOOTSTRAP, seed: int = 0) -> tuple[float, float]:
    """95% percentile interval of ``statistic`` over a two-level bootstrap: seeds, then episodes."""
    rng = np.random.default_rng(seed)
    k = len(per_seed)
    draws = np.empty(reps)
    for b in range(reps):
        picked = [per_seed[int(i)] for i in rng.integers(0, k, k)]
        draws[b] = statistic([x[rng.integers(0, len(x), len(x))] for x in picked])
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return float(lo), float(hi)


def _success(per_seed: list[np.ndarray]) -> float:
    return float(np.mean([x.mean() for x in per_seed]))


def _return_iqm(per_seed: list[np.ndarray]) -> float:
    return iqm(np.concatenate(per_seed))


def aggregate(runs: Sequence[Run]) -> list[dict[str, Any]]:
    """Per evaluation step common to the runs: success rate and return IQM with 95% intervals."""
    common = sorted(set.intersection(*[set(int(s) for s in r.steps) for r in runs]))
    rows = []
    for step in common:
        idx = [int(np.flatnonzero(r.steps == step)[0]) for r in runs]
        succ = [r.success[i] for r, i in zip(runs, idx)]
        rets = [r.returns[i] for r, i in zip(runs, idx)]
        rows.append({"timesteps": step, "wall_s_mean": float(np.mean([r.wall[i] for r, i in zip(runs, idx)])),
                     "success_rate": _success(succ), "success_ci95": bootstrap_ci(succ, _success),
                     "return_iqm": _return_iqm(rets), "return_ci95": bootstrap_ci(rets, _return_iqm),
                     "return_mean": float(np.mean(np.concatenate(rets)))})
    return rows


def best_checkpoint(run: Run) -> int:
    """The step of the run's best held-out evaluation (success rate, then mean return; earliest on ties)."""
    keys = [(run.success[k].mean(), run.returns[k].mean(), -int(run.steps[k])) for k in range(len(run.steps))]
    return int(run.steps[max(range(len(keys)), key=keys.__getitem__)])


def absolute(run: Run, episodes: int) -> dict[str, Any]:
    """The best checkpoint on ``episodes`` fresh tanks (seeds ABSOLUTE_SEED_OFFSET + k)."""
    step = best_checkpoint(run)
    ckpt = next(p for p in checkpoints(run.path) if p.name == f"step_{step}")
    out = evaluate_checkpoint(saved_config(run.path), run.path, ckpt, episodes, ABSOLUTE_SEED_OFFSET)
    return {"step": step, "success": out["success"], "return": out["return"]}


def marl_eval(runs: dict[str, list[Run]], absolutes: dict[str, list[dict]], task: str) -> dict[str, Any]:
    """The runs in marl-eval's raw-data JSON format."""
    algos: dict[str, Any] = {}
    for algo, group in runs.items():
        algos[algo] = {}
        seeds = [run.seed for run in group]
        repeated = sorted({x for x in seeds if seeds.count(x) > 1})
        if repeated:  # marl-eval keys runs by seed: a second run of one seed would overwrite the first
            raise ValueError(f"{algo}: runs of the same seed {repeated}; marl-eval keys each run by its seed, "
                             "so give each run its own --seed")
        for run, ab in zip(group, absolutes.get(algo, [{}] * len(group))):
            entry: dict[str, Any] = {
                f"step_{k}": {"step_count": int(run.steps[k]), "success_rate": run.success[k].tolist(),
                              "episode_return": run.returns[k].tolist()} for k in range(len(run.steps))}
            if ab:
                entry["absolute_metrics"] = {"success_rate": [float(x) for x in ab["success"]],
                                             "episode_return": ab["return"]}
            algos[algo][f"seed_{run.seed}"] = entry
    return {"dogwalk_env": {task: algos}}


def reference_lines(path: str | Path | None) -> dict[str, dict[str, float]]:
    """Success rate and mean return of each policy in a ``dogwalk evaluate --json`` file."""
    if path is None:
        return {}
    data = json.loads(Path(path).read_text())
    by: dict[str, list[dict]] = defaultdict(list)
    for ep in data["episodes"]:
        by[ep["policy"]].append(ep)
    return {p: {"success_rate": float(np.mean([e["success"] for e in eps])),
                "return_mean": float(np.mean([e["reward"] for e in eps])),
                "return_iqm": iqm(np.array([e["reward"] for e in eps])), "episodes": len(eps)} for p, eps in by.items()}


def plot(summary: dict[str, list[dict]], refs: dict[str, dict[str, float]], png: Path, budget: str) -> bool:
    """Success and return against env steps and wall-clock into ``png`` (150 dpi) and, as a vector figure,
    the same name with ``.pdf`` (each written whole); False without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import EngFormatter
    except ImportError:
        return False
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharey="row", layout="constrained")
    colours = {"ippo": "tab:blue", "mappo": "tab:red"}
    for algo, rows in summary.items():
        for col, xkey in enumerate(("timesteps", "wall_s_mean")):
            x = np.array([r[xkey] for r in rows])
            for row, (key, ci, what) in enumerate((("success_rate", "success_ci95", "mean over seeds"),
                                                   ("return_iqm", "return_ci95", "IQM of all episodes"))):
                ax = axes[row, col]
                y = np.array([r[key] for r in rows])
                lo, hi = np.array([r[ci] for r in rows]).T
                ax.plot(x, y, marker="o", color=colours.get(algo), label=f"{algo.upper()} ({what})")
                ax.fill_between(x, lo, hi, color=colours.get(algo), alpha=0.2,
                                label=f"{algo.upper()}: 95% bootstrap interval")
    styles = {"dog_walking": ("black", "--"), "ibvs": ("grey", ":")}
    for name, ref in refs.items():
        colour, style = styles.get(name, ("green", "-."))
        label = f"{name} (scripted, {ref['episodes']} tanks)"
        for col in (0, 1):
            axes[0, col].axhline(ref["success_rate"], color=colour, ls=style, label=label)
            axes[1, col].axhline(ref["return_iqm"], color=colour, ls=style, label=label)
    axes[0, 0].set_ylabel("held-out success rate")
    axes[1, 0].set_ylabel("held-out return per episode (IQM)")
    axes[1, 0].set_xlabel("env steps (tank steps of 0.1 s)")
    axes[1, 1].set_xlabel("training wall-clock (s, mean over seeds)")
    for ax in axes[:, 0]:
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))  # 500k, 1M: no bare 1e6 offset
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylim(-0.02, 1.02)
    for row in (0, 1):
        axes[row, 1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False)
    fig.suptitle(f"Both robots learning on random single-obstacle tanks ({budget}), evaluated on held-out tanks\n"
                 "bands: 95% bootstrap intervals over seeds and episodes; lines: the scripted policies", fontsize=9)
    with atomic_output(png) as tmp:  # written whole: a crash part-way leaves no truncated figure
        fig.savefig(tmp, dpi=150, format="png")
    with matplotlib.rc_context({"pdf.fonttype": 42}), atomic_output(png.with_suffix(".pdf")) as tmp:
        fig.savefig(tmp, format="pdf", metadata={"CreationDate": None})  # fonts embedded, no creation date
    plt.close(fig)
    return True


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Aggregate team runs (seeds) into intervals, figures and "
                                     "marl-eval JSON.")
    parser.add_argument("runs", nargs="+", help="run directories of dogwalk train --algo ippo|mappo")
    parser.add_argument("--reference", help="a dogwalk evaluate --json file of the scripted policies")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--task", default="random_1_obstacle", help="marl-eval task name")
    parser.add_argument("--no-absolute", action="store_true", help="skip the 10x-episodes absolute metric")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, list[Run]] = defaultdict(list)
    for path in args.runs:
        run = load_run(path)
        runs[run.algo].append(run)
    for group in runs.values():
        group.sort(key=lambda r: r.seed)
    summary = {algo: aggregate(group) for algo, group in sorted(runs.items())}
    absolutes: dict[str, list[dict]] = {}
    if not args.no_absolute:
        for algo, group in runs.items():
            absolutes[algo] = [absolute(r, 10 * r.success.shape[1]) for r in group]
    refs = reference_lines(args.reference)
    budget = ", ".join(f"{a.upper()}: {len(g)} seeds x {int(max(g[0].steps)):,} steps" for a, g in sorted(runs.items()))
    report = {"runs": {a: [{"path": str(r.path), "seed": r.seed} for r in g] for a, g in runs.items()},
              "curves": summary, "reference": refs,
              "absolute": {a: [{"seed": r.seed, "step": ab["step"], "success_rate": float(np.mean(ab["success"])),
                                "return_mean": float(np.mean(ab["return"])), "episodes": len(ab["success"])}
                               for r, ab in zip(runs[a], abl)] for a, abl in absolutes.items()}}
    for algo, abl in absolutes.items():
        succ = [np.array(ab["success"], dtype=float) for ab in abl]
        report["absolute"][algo].append({"all_seeds_success_rate": _success(succ),
                                         "success_ci95": bootstrap_ci(succ, _success)})
    write_json(out / "summary.json", report)
    write_json(out / "marl_eval.json", marl_eval(runs, absolutes, args.task), indent=None)
    plot(summary, refs, out / "curves.png", budget)
    for algo, rows in summary.items():
        last = rows[-1]
        print(f"{algo}: {len(runs[algo])} seeds, step {last['timesteps']:,}: success {last['success_rate']:.2f} "
              f"[{last['success_ci95'][0]:.2f}, {last['success_ci95'][1]:.2f}], return IQM {last['return_iqm']:.2f}")
    for name, ref in refs.items():
        print(f"{name}: success {ref['success_rate']:.2f} over {ref['episodes']} episodes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
