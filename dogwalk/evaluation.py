"""The library behind ``dogwalk evaluate``: run policies x scenarios x episodes and summarise them.

Seeding (stable; results depend only on these numbers, never on ``workers`` or batching):

* episode ``i`` of a run with seed ``S`` resets the env and the policy with ``S + i``;
* for a random family, tank ``i`` is :func:`dogwalk.families.random_tank` ``(S, i)``, the same tank for
  every policy, so policies are compared on one set of tanks.

Every episode runs in one :class:`~dogwalk_env.EnvConfig` preset: the requested one (``--preset``; default
``EnvConfig().preset``), except that a learned policy runs in the preset it was trained in unless one is
asked for explicitly (:func:`dogwalk.registry.run_preset`). Records, summary rows and ``meta`` say which.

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
import queue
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
from dogwalk_env import atomic
from dogwalk_env.config import PRESETS, EnvConfig
from dogwalk_env.scenarios import Scenario
from dogwalk_policies.runner import BATCH_MAX, EpisodeResult, EpisodesInterrupted, run_episodes

#: Defaults of ``dogwalk evaluate`` (the paper's comparison, Section VI).
DEFAULT_POLICIES: Final[tuple[str, ...]] = ("dog_walking", "ibvs")
DEFAULT_SCENARIOS: Final[tuple[str, ...]] = ("case1", "case2", "case3", "obscured_tank")

#: Most episodes per (policy, scenario): beyond this a run takes days and its records gigabytes.
MAX_EPISODES: Final[int] = 100_000

__all__ = ["DEFAULT_POLICIES", "DEFAULT_SCENARIOS", "EpisodeSpec", "Evaluation", "EvaluationError",
           "EvaluationInterrupted", "evaluate", "make_specs", "resolve_policy", "run_specs", "write_json"]


class EvaluationInterrupted(Exception):
    """The run was cancelled (Ctrl-C); ``partial`` is the :class:`Evaluation` of the episodes that ended."""

    def __init__(self, partial: Evaluation | None, records: list[dict[str, Any]] | None = None) -> None:
        super().__init__("interrupted")
        self.partial = partial
        self.records = records or []

    def __reduce__(self) -> tuple[Any, ...]:  # from a worker process, with its records
        return type(self), (self.partial, self.records)


def resolve_policy(value: str) -> str:
    """Check a ``--policy`` value (a registered name, an existing model file or a team run) and return it.

    Raises:
        UnknownPolicyError: anything else; the message lists the known names.
    """
    from dogwalk_policies.learned_team import TEAM_FILE, is_team_run

    if value in registry.policy_names() or os.path.isfile(value) or is_team_run(value):  # team: a run folder
        return value
    model = Path(value).suffix.lower() in registry.MODEL_SUFFIXES
    head = value.partition(":")[0]
    if model:
        hint = " (a folder, not a model file)" if os.path.isdir(value) else " (no such file)"
    elif ":" in value and is_team_run(head):
        hint = f" ({head} is a team run: :auv or :asv may follow it, then an optional :PARTNER)"
    elif os.path.isdir(value):
        hint = f" (a folder with no {TEAM_FILE}: not a team run)"
    else:
        hint = ""
    raise registry.UnknownPolicyError(f"unknown policy {value!r}{hint}; known policies: "
                                      f"{', '.join(registry.policy_names())}, a model file's path, or a team run's "
                                      "folder (RUN_DIR, RUN_DIR:auv, RUN_DIR:asv:PARTNER)")


def check_preset(preset: str | None) -> str | None:
    """Check a ``--preset`` value (None: each policy's default, see :func:`dogwalk.registry.run_preset`)."""
    if preset is not None and preset not in PRESETS:
        raise EvaluationError(f"preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    return preset


def check_policy_builds(value: str, scenario: Scenario, preset: str | None = None) -> None:
    """Build the policy once for ``scenario`` (in ``preset``; None: the default) so a broken model fails
    before any episode runs.

    Raises:
        EvaluationError: a learned model cannot be loaded (missing extra, bad file or config).
    """
    import dogwalk_env

    env = dogwalk_env.parallel_env(scenario=scenario, preset=preset or EnvConfig().preset)
    try:
        with registry.load_errors(value):
            registry.get(value).make(env)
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
        preset: The :class:`~dogwalk_env.EnvConfig` preset the episode runs in.
    """

    index: int
    policy: str = field(compare=False)
    scenario: str = field(compare=False)
    source: str = field(compare=False)
    episode: int = field(compare=False)
    base_seed: int = field(compare=False)
    noise: bool = field(compare=False)
    preset: str = field(compare=False, default_factory=lambda: EnvConfig().preset)

    @property
    def seed(self) -> int:
        """Env and policy seed of this episode."""
        return self.base_seed + self.episode


def _check_int(name: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise EvaluationError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def make_specs(
    policies: Sequence[str], scenarios: Sequence[ScenarioSource], episodes: int, seed: int, noise: bool,
    presets: dict[str, str] | None = None,
) -> list[EpisodeSpec]:
    """Every (policy, scenario, episode) in a fixed order; ``presets[policy]`` is the policy's preset
    (default: :func:`dogwalk.registry.run_preset` of None).

    Raises:
        EvaluationError: ``episodes`` < 1 or ``seed`` < 0, or nothing to run.
    """
    episodes, seed = _check_int("episodes", episodes, 1), _check_int("seed", seed, 0)
    if episodes > MAX_EPISODES:
        raise EvaluationError(f"episodes must be at most {MAX_EPISODES} per policy and scenario, got {episodes}")
    if not policies or not scenarios:
        raise EvaluationError("need at least one policy and one scenario")
    specs = []
    for pol in policies:
        preset = (presets or {}).get(pol) or registry.run_preset(pol)[0]
        for sc in scenarios:
            for i in range(episodes):
                specs.append(EpisodeSpec(index=len(specs), policy=pol, scenario=sc.label, source=sc.source,
                                         episode=i, base_seed=seed, noise=bool(noise), preset=preset))
    return specs


def episode_record(spec: EpisodeSpec, result: EpisodeResult) -> dict[str, Any]:
    """The JSON record of one episode: ``EpisodeResult.summary()`` labelled by the spec, with what replays
    it (``dogwalk show --from FILE --episode K``; :mod:`dogwalk.replay`)."""
    from dogwalk.replay import replay_info

    rec = result.summary()
    rec.update(policy=spec.policy, scenario=spec.scenario, episode=spec.episode, preset=spec.preset)
    env: dict[str, Any] = {"sensor_noise": True} if spec.noise else {}
    rec["replay"] = replay_info(spec.scenario, spec.source, spec.episode, spec.base_seed,
                                {"policy": spec.policy, "without": [], "config": {},
                                 "env": {**env, "preset": spec.preset}})
    order = ("policy", "scenario", "episode", "seed")
    return {**{k: rec[k] for k in order}, **{k: v for k, v in rec.items() if k not in order}}


def run_group(specs: Sequence[EpisodeSpec], keep: Sequence[bool], batch_size: int = BATCH_MAX,
              on_done: Callable[[int], None] | None = None, scenarios: Sequence[Scenario] | None = None,
              cancel: Callable[[], bool] | None = None) -> list[tuple[dict[str, Any], EpisodeResult | None]]:
    """Run specs of one policy and one noise setting through the runner; (record, kept trace) each.

    Raises:
        EvaluationInterrupted: ``cancel()`` returned True; its ``records`` are those of the ended episodes.
    """
    if not specs:
        return []
    if len({(s.policy, s.noise, s.preset) for s in specs}) != 1:
        raise EvaluationError("a group needs one policy, one noise setting and one preset")
    tanks = list(scenarios) if scenarios is not None else [scenario_for(s.source, s.base_seed, s.episode) for s in specs]
    try:
        results = run_episodes(registry.get(specs[0].policy), tanks, [s.seed for s in specs],
                               sensor_noise=specs[0].noise, keep_trace=keep, on_done=on_done, batch_size=batch_size,
                               cancel=cancel, env_kwargs={"preset": specs[0].preset})
    except EpisodesInterrupted as stop:
        raise EvaluationInterrupted(None, [episode_record(specs[k], r) for k, r in sorted(stop.done.items())]) from None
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
    cancel: Callable[[], bool] | None = None,
) -> tuple[list[dict[str, Any]], dict[int, EpisodeResult]]:
    """Run every spec, in ``workers`` processes; results are identical for any ``workers`` and ``batch``.

    Args:
        specs: What to run.
        workers: Processes (1 runs in this process).
        progress: Progress bar on stderr; None shows it for several episodes when stderr is a terminal.
        keep_trace: Which specs' full :class:`EpisodeResult` to return (for plots).
        batch: Step up to ``BATCH_MAX`` tanks together (False: one tank per env; same records).
        cancel: Polled between steps; True stops the run (worker processes stop at their next step and
            hand back the episodes they ended).

    Returns:
        (records in spec order, {spec index: EpisodeResult} for the kept traces).

    Raises:
        EvaluationInterrupted: ``cancel()`` returned True; ``records`` holds the ended episodes, in spec order.
    """
    workers = _check_int("workers", workers, 1)
    keep = keep_trace or (lambda _spec: False)
    batch_size = BATCH_MAX if batch else 1
    groups: dict[tuple[str, bool, str], list[EpisodeSpec]] = {}
    for spec in specs:
        groups.setdefault((spec.policy, spec.noise, spec.preset), []).append(spec)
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
                try:
                    collect(group, run_group(group, [keep(s) for s in group], batch_size, bar.update, tanks, cancel))
                except EvaluationInterrupted as stop:
                    by_episode = {(r["episode"], r["scenario"]): r for r in stop.records}
                    for s in group:
                        if (s.episode, s.scenario) in by_episode:
                            records[s.index] = by_episode[(s.episode, s.scenario)]
                    raise
        else:
            _run_in_processes(groups, keep, batch_size, workers, collect, bar, cancel)
    except EvaluationInterrupted:
        done = [records[s.index] for s in sorted(specs) if s.index in records]
        raise EvaluationInterrupted(None, done) from None
    finally:
        bar.close()
    return [records[s.index] for s in sorted(specs)], traces


#: Seconds a cancelled run waits for its worker processes to stop at a step; one still building its tanks
#: or compiling the kernels by then is terminated, and its chunk's episodes are lost (a second Ctrl-C
#: stops at once, and keeps nothing).
STOP_WAIT_S: Final[float] = 30.0
#: In a worker process: the parent's stop event (set on Ctrl-C) and the queue of ended-episode counts
#: (its progress bar), from :func:`_init_worker`.
_STOP: Any = None
_ENDED: Any = None


def _init_worker(stop: Any, ended: Any) -> None:
    import signal

    global _STOP, _ENDED
    _STOP, _ENDED = stop, ended
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what an interrupt does


def _ended(n: int) -> None:
    _ENDED.put(n)


def _stopped() -> bool:
    return _STOP is not None and _STOP.is_set()


def _run_chunk(specs: Sequence[EpisodeSpec], keep: Sequence[bool],
               batch_size: int) -> list[tuple[dict[str, Any], EpisodeResult | None]]:
    """:func:`run_group` in a worker, stopping between steps once the parent sets the stop event (its
    EvaluationInterrupted carries the chunk's ended episodes back)."""
    return run_group(specs, keep, batch_size, on_done=_ended, cancel=_stopped)


def _run_in_processes(groups: dict[tuple[str, bool, str], list[EpisodeSpec]], keep: Callable[[EpisodeSpec], bool],
                      batch_size: int, workers: int, collect: Callable[..., None], bar: Any,
                      cancel: Callable[[], bool] | None) -> None:
    """Each (policy, noise, preset) group split into ``workers`` chunks, one chunk per task."""
    chunks = [c for g in groups.values() for c in _chunks(g, workers)]
    # Spawned, not forked: a fork after numba's OpenMP threads started aborts the child. Workers look
    # policies up by name, so a policy registered at run time in this process is not seen there.
    ctx = multiprocessing.get_context("spawn")
    stop, ended = ctx.Event(), ctx.Queue()
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, len(chunks)), mp_context=ctx,
                                                  initializer=_init_worker, initargs=(stop, ended))

    def count_ended() -> None:
        while True:
            try:
                bar.update(ended.get_nowait())
            except queue.Empty:
                return

    futures = _submit_ignoring_sigint(pool, [(c, [keep(s) for s in c], batch_size) for c in chunks])
    pending = set(futures)
    try:
        while pending:
            finished, pending = concurrent.futures.wait(pending, timeout=0.2,
                                                        return_when=concurrent.futures.FIRST_COMPLETED)
            count_ended()
            for fut in finished:
                try:
                    collect(futures[fut], fut.result())
                except concurrent.futures.process.BrokenProcessPool:
                    if cancel is None or not cancel():  # a worker killed by the interrupt: one line, as any
                        raise
                    pending.add(fut)
            if pending and cancel is not None and cancel():
                break
        else:
            return
        # Cancelled: the running chunks stop at their next step and hand back the episodes they ended (a
        # chunk not started yet is dropped); a chunk that ended meanwhile is kept whole.
        stop.set()
        for fut in pending:
            fut.cancel()
        ended_chunks, pending = concurrent.futures.wait(pending, timeout=STOP_WAIT_S)  # the rest are terminated
        for fut in ended_chunks:
            if fut.cancelled():
                continue
            error = fut.exception()
            if isinstance(error, EvaluationInterrupted):
                by_episode = {(r["episode"], r["scenario"]): r for r in error.records}
                ended = [s for s in futures[fut] if (s.episode, s.scenario) in by_episode]
                collect(ended, [(by_episode[(s.episode, s.scenario)], None) for s in ended])
            elif error is None:
                collect(futures[fut], fut.result())
        raise EvaluationInterrupted(None)
    finally:
        for proc in list(getattr(pool, "_processes", {}).values()):  # chunks still running are dropped
            if pending:
                proc.terminate()
        pool.shutdown(wait=True, cancel_futures=True)


def _submit_ignoring_sigint(pool: concurrent.futures.ProcessPoolExecutor,
                            calls: list[tuple[Any, ...]]) -> dict[concurrent.futures.Future[Any], list[EpisodeSpec]]:
    """Submit the chunks with SIGINT ignored here meanwhile: the pool spawns its workers as chunks are
    submitted, and a spawned worker starts with this process's disposition, so a Ctrl-C while it still
    imports (before :func:`_init_worker`) cannot kill it with a traceback of its own."""
    import signal
    import threading

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return {pool.submit(_run_chunk, *call): call[0] for call in calls}
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


def write_json(path: str | os.PathLike[str], evaluation: Evaluation) -> None:
    """Write ``{"meta": ..., "episodes": [...], "summary": [...]}`` (parents created). The file appears
    whole or not at all (written beside it, then renamed), so no reader sees a half-written record."""
    doc = {"meta": evaluation.meta, "episodes": evaluation.episodes, "summary": evaluation.summary}
    atomic.write_json(path, doc, end="\n")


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
    cancel: Callable[[], bool] | None = None,
    preset: str | None = None,
    warn: Callable[[str], None] | None = None,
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
        cancel: See :func:`run_specs`.
        preset: The :class:`~dogwalk_env.EnvConfig` preset for every policy; None: ``EnvConfig().preset``,
            and each learned policy in the preset it was trained in.
        warn: Called with a one-line warning for each learned policy run outside its training preset
            (default: printed to stderr).

    Raises:
        EvaluationInterrupted: ``cancel()`` returned True; ``partial`` holds the episodes that ended, with
            ``meta["partial"] = True``.
    """
    pols = list(dict.fromkeys(resolve_policy(p) for p in policies))
    scs = resolve_scenarios(scenarios)
    check_preset(preset)
    presets: dict[str, str] = {}
    for pol in pols:
        presets[pol], warning = registry.run_preset(pol, preset)
        if warning is not None:
            (warn or (lambda msg: print(f"warning: {msg}", file=sys.stderr)))(warning)
    specs = make_specs(pols, scs, episodes, seed, noise, presets)
    workers = _check_int("workers", workers, 1)
    first = scenario_for(scs[0].source, seed, 0)
    for pol in pols:
        check_policy_builds(pol, first, presets[pol])
    from dogwalk_env import __version__

    meta: dict[str, Any] = {
        "dogwalk_env_version": __version__,
        "policies": pols,
        "scenarios": [s.label for s in scs],
        "episodes_per_pair": int(episodes),
        "seed": int(seed),
        "noise": bool(noise),
        "preset": preset or EnvConfig().preset,
        "presets": presets,
    }
    try:
        records, traces = run_specs(specs, workers, progress,
                                    (lambda s: s.episode == 0) if keep_first_traces else None, batch=batch,
                                    cancel=cancel)
    except EvaluationInterrupted as stop:
        meta.update(partial=True, episodes_completed=len(stop.records), episodes_requested=len(specs))
        partial = Evaluation(meta=meta, episodes=stop.records, summary=_summary(stop.records, presets), specs=specs,
                             traces={})
        raise EvaluationInterrupted(partial, stop.records) from None
    return Evaluation(meta=meta, episodes=records, summary=_summary(records, presets), specs=specs, traces=traces)


def _summary(records: Sequence[dict[str, Any]], presets: dict[str, str]) -> list[dict[str, Any]]:
    """The summary rows, each with the preset its policy ran in."""
    return [{**row, "preset": presets[row["policy"]]} for row in summarize(records)]
