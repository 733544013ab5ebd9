"""The library behind ``dogwalk evaluate``: run policies x scenarios x episodes and summarise them.

Seeding (stable; results depend only on these numbers, never on ``workers`` or batching):

* episode ``i`` of a run with seed ``S`` resets the env and the policy with ``S + i``;
* for a random family, tank ``i`` is :func:`dogwalk.families.random_tank` ``(S, i)``, the same tank for
  every policy, so policies are compared on one set of tanks.

Every episode runs through the one runner, :func:`dogwalk_policies.runner.run_episodes`: the episodes of
one (policy, noise) pair share batched envs of up to ``BATCH_MAX`` tanks, one episode per tank, and a
record does not depend on which episodes share its batch. ``workers > 1`` splits each pair's episodes
over processes; ``batch=False`` runs one tank per env (the same records, slower).

JSON schema (:func:`write_json`; keep it stable, documented in ``docs/cli.md``)::

    {"meta": {...}, "episodes": [episode record, ...], "summary": [summary row, ...]}
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from dogwalk import registry
from dogwalk.errors import EvaluationError
from dogwalk.families import ScenarioSource, resolve_scenarios, scenario_for
from dogwalk.stats import summarize
from dogwalk_env.scenarios import Scenario
from dogwalk_policies.runner import BATCH_MAX, EpisodeResult, run_episodes

#: Defaults of ``dogwalk evaluate`` (the paper's comparison, Section V).
DEFAULT_POLICIES: Final[tuple[str, ...]] = ("dog_walking", "ibvs")
DEFAULT_SCENARIOS: Final[tuple[str, ...]] = ("case1", "case2", "case3", "obscured_tank")

__all__ = ["DEFAULT_POLICIES", "DEFAULT_SCENARIOS", "EpisodeSpec", "Evaluation", "EvaluationError", "evaluate",
           "make_specs", "resolve_policy", "run_specs", "write_json"]


def resolve_policy(value: str) -> str:
    """Check a ``--policy`` value (a registered name or an existing model file) and return it.

    Raises:
        UnknownPolicyError: anything else; the message lists the known names.
    """
    if value in registry.policy_names() or os.path.isfile(value):
        return value
    hint = " (no such file)" if Path(value).suffix.lower() in registry.MODEL_SUFFIXES else ""
    raise registry.UnknownPolicyError(f"unknown policy {value!r}{hint}; known policies: "
                                      f"{', '.join(registry.policy_names())}, or a path to a model file")


def check_policy_builds(value: str, scenario: Scenario) -> None:
    """Build the policy once for ``scenario`` so a broken model fails before any episode runs.

    Raises:
        EvaluationError: a learned model cannot be loaded (missing extra, bad file or config).
    """
    import dogwalk_env

    env = dogwalk_env.parallel_env(scenario=scenario)
    try:
        registry.get(value).make(env)
    except ImportError as exc:
        raise EvaluationError(f"cannot load the learned policy {value!r}: {exc}") from None
    except Exception as exc:  # a user's model file can fail in many ways (zip, torch, config): name it
        if value in registry.policy_names() and value not in registry.LEARNED:
            raise
        raise EvaluationError(f"cannot load the learned policy {value!r}: {exc}") from None
    finally:
        env.close()


@dataclass(frozen=True, kw_only=True, order=True)
class EpisodeSpec:
    """One episode to run. Specs sort by ``index`` (policy-major, then scenario, then episode).

    Attributes:
        index: Position in the run.
        policy: The ``--policy`` value (a registered name or a model path).
        scenario: The scenario label; ``source`` is what is loaded.
        episode: Episode number ``i`` within (policy, scenario).
        base_seed: The run's ``--seed`` S; the env and policy use ``S + i``.
        noise: Sensor noise on.
    """

    index: int
    policy: str = field(compare=False)
    scenario: str = field(compare=False)
    source: str = field(compare=False)
    episode: int = field(compare=False)
    base_seed: int = field(compare=False)
    noise: bool = field(compare=False)

    @property
    def seed(self) -> int:
        """Env and policy seed of this episode."""
        return self.base_seed + self.episode


def _check_int(name: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise EvaluationError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def make_specs(
    policies: Sequence[str], scenarios: Sequence[ScenarioSource], episodes: int, seed: int, noise: bool
) -> list[EpisodeSpec]:
    """Every (policy, scenario, episode) in a fixed order.

    Raises:
        EvaluationError: ``episodes`` < 1 or ``seed`` < 0, or nothing to run.
    """
    episodes, seed = _check_int("episodes", episodes, 1), _check_int("seed", seed, 0)
    if not policies or not scenarios:
        raise EvaluationError("need at least one policy and one scenario")
    specs = []
    for pol in policies:
        for sc in scenarios:
            for i in range(episodes):
                specs.append(EpisodeSpec(index=len(specs), policy=pol, scenario=sc.label, source=sc.source,
                                         episode=i, base_seed=seed, noise=bool(noise)))
    return specs


def episode_record(spec: EpisodeSpec, result: EpisodeResult) -> dict[str, Any]:
    """The JSON record of one episode: ``EpisodeResult.summary()`` labelled by the spec."""
    rec = result.summary()
    rec.update(policy=spec.policy, scenario=spec.scenario, episode=spec.episode)
    order = ("policy", "scenario", "episode", "seed")
    return {**{k: rec[k] for k in order}, **{k: v for k, v in rec.items() if k not in order}}


def run_group(specs: Sequence[EpisodeSpec], keep: Sequence[bool], batch_size: int = BATCH_MAX,
              on_done: Callable[[int], None] | None = None,
              scenarios: Sequence[Scenario] | None = None) -> list[tuple[dict[str, Any], EpisodeResult | None]]:
    """Run specs of one policy and one noise setting through the runner; (record, kept trace) each."""
    if not specs:
        return []
    if len({(s.policy, s.noise) for s in specs}) != 1:
        raise EvaluationError("a group needs one policy and one noise setting")
    tanks = list(scenarios) if scenarios is not None else [scenario_for(s.source, s.base_seed, s.episode) for s in specs]
    results = run_episodes(registry.get(specs[0].policy), tanks, [s.seed for s in specs],
                           sensor_noise=specs[0].noise, keep_trace=keep, on_done=on_done, batch_size=batch_size)
    return [(episode_record(s, r), r if k else None) for s, r, k in zip(specs, results, keep)]


def _progress(total: int, enabled: bool | None) -> Any:
    from tqdm import tqdm

    show = (total > 1 and sys.stderr.isatty()) if enabled is None else bool(enabled)
    return tqdm(total=total, desc="episodes", unit="ep", file=sys.stderr, disable=not show, leave=False)


def _chunks(items: list[Any], parts: int) -> list[list[Any]]:
    size = -(-len(items) // parts)
    return [items[i : i + size] for i in range(0, len(items), size)]


def run_specs(
    specs: Sequence[EpisodeSpec],
    workers: int = 1,
    progress: bool | None = None,
    keep_trace: Callable[[EpisodeSpec], bool] | None = None,
    batch: bool = True,
) -> tuple[list[dict[str, Any]], dict[int, EpisodeResult]]:
    """Run every spec, in ``workers`` processes; results are identical for any ``workers`` and ``batch``.

    Args:
        specs: What to run.
        workers: Processes (1 runs in this process).
        progress: Progress bar on stderr; None shows it for several episodes when stderr is a terminal.
        keep_trace: Which specs' full :class:`EpisodeResult` to return (for plots).
        batch: Step up to ``BATCH_MAX`` tanks together (False: one tank per env; same records).

    Returns:
        (records in spec order, {spec index: EpisodeResult} for the kept traces).
    """
    workers = _check_int("workers", workers, 1)
    keep = keep_trace or (lambda _spec: False)
    batch_size = BATCH_MAX if batch else 1
    groups: dict[tuple[str, bool], list[EpisodeSpec]] = {}
    for spec in specs:
        groups.setdefault((spec.policy, spec.noise), []).append(spec)
    records: dict[int, dict[str, Any]] = {}
    traces: dict[int, EpisodeResult] = {}

    def collect(chunk: Sequence[EpisodeSpec], out: Sequence[tuple[dict[str, Any], EpisodeResult | None]]) -> None:
        for spec, (rec, res) in zip(chunk, out):
            records[spec.index] = rec
            if res is not None:
                traces[spec.index] = res

    bar = _progress(len(specs), progress)
    try:
        if workers == 1:
            built: dict[tuple[str, int, int], Scenario] = {}  # each tank built once for every policy
            for group in groups.values():
                tanks = []
                for s in group:
                    key = (s.source, s.base_seed, s.episode)
                    if key not in built:
                        built[key] = scenario_for(*key)
                    tanks.append(built[key])
                collect(group, run_group(group, [keep(s) for s in group], batch_size, bar.update, tanks))
        else:
            chunks = [c for g in groups.values() for c in _chunks(g, workers)]
            # Spawned, not forked: a fork after numba's OpenMP threads started aborts the child. Workers look
            # policies up by name, so a policy registered at run time in this process is not seen there.
            ctx = multiprocessing.get_context("spawn")
            with concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, len(chunks)), mp_context=ctx) as pool:
                futures = {pool.submit(run_group, c, [keep(s) for s in c], batch_size): c for c in chunks}
                for fut in concurrent.futures.as_completed(futures):
                    collect(futures[fut], fut.result())
                    bar.update(len(futures[fut]))
    finally:
        bar.close()
    return [records[s.index] for s in sorted(specs)], traces


def write_json(path: str | os.PathLike[str], evaluation: Evaluation) -> None:
    """Write ``{"meta": ..., "episodes": [...], "summary": [...]}`` (parents created)."""
    import json

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    doc = {"meta": evaluation.meta, "episodes": evaluation.episodes, "summary": evaluation.summary}
    p.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")


@dataclass(kw_only=True)
class Evaluation:
    """What ``evaluate`` produced: JSON-ready records and rows, and traces of the episodes kept."""

    meta: dict[str, Any]
    episodes: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    specs: list[EpisodeSpec]
    traces: dict[int, EpisodeResult]


def evaluate(
    policies: Sequence[str] = DEFAULT_POLICIES,
    scenarios: Sequence[str] = DEFAULT_SCENARIOS,
    episodes: int = 1,
    seed: int = 0,
    noise: bool = False,
    workers: int = 1,
    progress: bool | None = None,
    keep_first_traces: bool = False,
    batch: bool = True,
) -> Evaluation:
    """Validate the request, run every episode and summarise.

    Args:
        policies: Registered names or model paths (repeats dropped).
        scenarios: Built-in names, random families or YAML paths (repeats dropped).
        episodes: Episodes per (policy, scenario).
        seed: Base seed S (episode i uses S + i).
        noise: Sensor noise on.
        workers: Processes.
        progress: See :func:`run_specs`.
        keep_first_traces: Keep episode 0's full result of every (policy, scenario), for plots.
        batch: See :func:`run_specs` (same records either way).
    """
    pols = list(dict.fromkeys(resolve_policy(p) for p in policies))
    scs = resolve_scenarios(scenarios)
    specs = make_specs(pols, scs, episodes, seed, noise)
    workers = _check_int("workers", workers, 1)
    first = scenario_for(scs[0].source, seed, 0)
    for pol in pols:
        check_policy_builds(pol, first)
    records, traces = run_specs(specs, workers, progress, (lambda s: s.episode == 0) if keep_first_traces else None,
                                batch=batch)
    from dogwalk_env import __version__

    meta = {
        "dogwalk_env_version": __version__,
        "policies": pols,
        "scenarios": [s.label for s in scs],
        "episodes_per_pair": int(episodes),
        "seed": int(seed),
        "noise": bool(noise),
    }
    return Evaluation(meta=meta, episodes=records, summary=summarize(records), specs=specs, traces=traces)
