"""The library behind ``dogwalk evaluate``: run policies x scenarios x episodes and summarise them.

Seeding (stable; results depend only on these numbers, never on ``workers``):

* episode ``i`` of a run with seed ``S`` resets the env and the policy with ``S + i``;
* for ``--scenario random``, tank ``i`` is ``random_scenario(default_rng(SeedSequence([S, i])))``, the
  same tank for every policy, so policies are compared on one set of tanks.

Each episode builds its own env and policy, so episodes are independent and can run in any process;
the results are sorted back into spec order (policy, scenario, episode).

Batched path (``batch=True``, the default with ``workers == 1``): the episodes of one (policy,
scenario) pair whose policy has a batched implementation (``policies.batched.has_batched``: dog_walking,
ibvs) run as one :class:`~dogwalk_env.batched.BatchedDogWalkEnv` of up to ``BATCH_MAX`` tanks, one episode
per tank (``auto_reset=False``: a finished tank is frozen, no longer simulated): tank k runs episode i's
scenario (``scenario_for(source, S, i)``) with the batched controllers and the env generator
``default_rng(S + i)`` of the single path (``reset(seeds=[...])``, which sets the sensor-noise stream),
so its records equal the single path's bit for bit, with or without noise
(``tests/test_batched_controllers.py``). Other policies (random, learned models) and ``workers > 1``
take the single path.

JSON schema (``write_json``; keep it stable, documented in ``docs/cli.md``)::

    {"meta": {...}, "episodes": [episode record, ...], "summary": [summary row, ...]}
"""

from __future__ import annotations

import concurrent.futures
import math
import os
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from dogwalk_env.scenarios import Scenario, load, names, random_scenario

#: Defaults of ``dogwalk evaluate`` (the paper's comparison, Section V).
DEFAULT_POLICIES: Final[tuple[str, ...]] = ("dog_walking", "ibvs")
DEFAULT_SCENARIOS: Final[tuple[str, ...]] = ("case1", "case2", "case3", "obscured_tank")
RANDOM: Final[str] = "random"
#: Two-sided 95% normal quantile, Phi^-1(0.975), for the Wilson score interval.
Z_95: Final[float] = 1.959963984540054
#: Suffixes taken as learned-model files when given to ``--policy``.
MODEL_SUFFIXES: Final[tuple[str, ...]] = (".zip", ".pt", ".pth")
#: Most tanks per batched run: the traces kept for the records take ~60 kB per tank for a 120 s episode.
BATCH_MAX: Final[int] = 1024


class EvaluationError(ValueError):
    """A bad evaluation request (unknown policy, unusable model file, bad count); one-line message."""


# ---------------------------------------------------------------------------------------------------
# Policies and scenarios given on the command line
# ---------------------------------------------------------------------------------------------------
def _registry() -> Any:
    from policies import registry

    return registry


def _learned_loader_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("policies.learned") is not None


def resolve_policy(value: str) -> str:
    """Check a ``--policy`` value (a registered name or a model path) and return it.

    Raises:
        KeyError: an unknown name; the message lists the known names.
        EvaluationError: a model file exists but no loader for learned policies is available.
    """
    reg = _registry()
    if value in reg.policy_names():
        return value
    if os.path.exists(value):
        if _learned_loader_available():  # registry.make_policy loads model paths (policies/learned.py)
            return value
        raise EvaluationError(
            f"policy {value!r} is a file: loading learned policies needs the rl extra "
            "(pip install 'dogwalk-env[rl]') and is not available yet"
        )
    hint = " (no such file)" if Path(value).suffix.lower() in MODEL_SUFFIXES else ""
    raise KeyError(
        f"unknown policy {value!r}{hint}; known policies: {', '.join(reg.policy_names())}, or a path to a model file"
    )


def check_policy_builds(value: str, scenario: Scenario) -> None:
    """Build the policy once for ``scenario`` so a broken module or model fails before any episode runs.

    Raises:
        EvaluationError: the policy's module cannot be imported, or a model file cannot be loaded.
    """
    import dogwalk_env

    env = dogwalk_env.parallel_env(scenario=scenario)
    is_file = value not in _registry().policy_names()
    try:
        _registry().make_policy(value, env)
    except ImportError as exc:
        if is_file:
            raise EvaluationError(f"loading the learned policy {value!r} needs the rl extra "
                                  f"(pip install 'dogwalk-env[rl]'): {exc}") from None
        raise EvaluationError(f"policy {value!r} is registered but its module cannot be imported: {exc}") from None
    except Exception as exc:  # a user's model file can fail in many ways (zip, torch, config): name it
        if not is_file:
            raise
        raise EvaluationError(f"cannot load the learned policy {value!r}: {exc}") from None
    finally:
        env.close()


@dataclass(frozen=True, kw_only=True)
class ScenarioSource:
    """A ``--scenario`` value: ``label`` names it in tables, ``source`` is what episodes load."""

    label: str
    source: str  # a built-in name, "random", or an absolute path to a YAML file


def parse_random(value: str) -> tuple[int, int] | None:
    """Obstacle counts of a random-family value: ``random`` (1-3), ``random:K`` or ``random:MIN-MAX``;
    None for any other value. Raises EvaluationError for a malformed count."""
    if value == RANDOM:
        return (1, 3)
    if not value.startswith(RANDOM + ":"):
        return None
    spec = value[len(RANDOM) + 1 :]
    try:
        lo, _, hi = spec.partition("-")
        counts = (int(lo), int(hi) if hi else int(lo))
    except ValueError:
        counts = (-1, -1)
    if not 0 <= counts[0] <= counts[1] <= 10:
        raise EvaluationError(f"bad random scenario {value!r}: use random, random:K or random:MIN-MAX with 0 <= MIN <= MAX <= 10")
    return counts


def resolve_scenario(value: str) -> ScenarioSource:
    """Check a ``--scenario`` value (built-in name, ``random`` or a YAML path) and load it once.

    Raises:
        ScenarioError: unknown name or invalid file (naming the file and the field).
        FileNotFoundError: the YAML file does not exist.
    """
    if parse_random(value) is not None:
        return ScenarioSource(label=value, source=value)
    if value in names():
        return ScenarioSource(label=value, source=value)
    scenario = load(value)
    return ScenarioSource(label=scenario.name, source=str(Path(value).resolve()))


def resolve_scenarios(values: Iterable[str]) -> list[ScenarioSource]:
    """Resolve each value, dropping repeats; labels are made unique (a file's path when names clash)."""
    out: list[ScenarioSource] = []
    for value in values:
        src = resolve_scenario(value)
        if any(s.source == src.source for s in out):
            continue
        if any(s.label == src.label for s in out):
            src = ScenarioSource(label=value, source=src.source)
        out.append(src)
    return out


def random_tank(seed: int, episode: int, n_obstacles: tuple[int, int] = (1, 3)) -> Scenario:
    """Tank ``episode`` of a random-scenario run with seed ``seed`` (the same for every policy)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), int(episode)]))
    return random_scenario(rng, n_obstacles=n_obstacles, name=RANDOM)


def scenario_for(source: str, seed: int, episode: int) -> Scenario:
    """The scenario an episode runs on."""
    counts = parse_random(source)
    return random_tank(seed, episode, counts) if counts is not None else load(source)


# ---------------------------------------------------------------------------------------------------
# Episode specs and running them
# ---------------------------------------------------------------------------------------------------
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


def make_specs(
    policies: Sequence[str], scenarios: Sequence[ScenarioSource], episodes: int, seed: int, noise: bool
) -> list[EpisodeSpec]:
    """Every (policy, scenario, episode) in a fixed order.

    Raises:
        EvaluationError: ``episodes`` < 1 or ``seed`` < 0, or nothing to run.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise EvaluationError(f"episodes must be an integer >= 1, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise EvaluationError(f"seed must be an integer >= 0, got {seed!r}")
    if not policies or not scenarios:
        raise EvaluationError("need at least one policy and one scenario")
    specs = []
    for pol in policies:
        for sc in scenarios:
            for i in range(int(episodes)):
                specs.append(EpisodeSpec(index=len(specs), policy=pol, scenario=sc.label, source=sc.source,
                                         episode=i, base_seed=int(seed), noise=bool(noise)))
    return specs


def episode_record(spec: EpisodeSpec, result: Any) -> dict[str, Any]:
    """The JSON record of one episode: ``EpisodeResult.summary()`` labelled by the spec."""
    rec = result.summary()
    rec["policy"] = spec.policy
    rec["scenario"] = spec.scenario
    rec["episode"] = spec.episode
    rec["auv_time_outside_safe_s"] = round(result.time_outside_safe_s("auv"), 3)
    order = ("policy", "scenario", "episode", "seed")
    return {**{k: rec[k] for k in order}, **{k: v for k, v in rec.items() if k not in order}}


def run_episode(spec: EpisodeSpec, keep_trace: bool = False) -> tuple[int, dict[str, Any], Any]:
    """Run one spec; returns (index, record, the EpisodeResult if ``keep_trace`` else None)."""
    from policies.rollout import rollout

    scenario = scenario_for(spec.source, spec.base_seed, spec.episode)
    result = rollout(spec.policy, scenario, seed=spec.seed, sensor_noise=spec.noise)
    return spec.index, episode_record(spec, result), (result if keep_trace else None)


def _progress(total: int, enabled: bool | None) -> Any:
    from tqdm import tqdm

    show = (total > 1 and sys.stderr.isatty()) if enabled is None else bool(enabled)
    return tqdm(total=total, desc="episodes", unit="ep", file=sys.stderr, disable=not show, leave=False)


def batchable(spec: EpisodeSpec) -> bool:
    """Whether ``spec`` can run on the batched path with records equal to the single path's."""
    from policies.batched import has_batched

    return has_batched(spec.policy)  # any noise setting: tank k takes episode k's env seed


def run_batch(specs: Sequence[EpisodeSpec], on_done: Callable[[int], None] | None = None,
              scenarios: Sequence[Scenario] | None = None) -> list[dict[str, Any]]:
    """Run specs of one policy and noise setting as batched steps, one episode per tank.

    Tank k runs ``specs[k]``'s scenario (any scenarios; the time limits may differ) with the env seed
    ``specs[k].seed`` and the batched controllers until every tank's episode has ended (finished tanks
    are frozen, ``auto_reset=False``), under the single path's step cap
    (:func:`policies.rollout.rollout`). The records are those of :func:`run_episode` on each spec,
    computed from the same traces by the same code (:class:`policies.rollout.EpisodeResult`).

    Args:
        specs: One policy with a batched implementation, one noise setting (see :func:`batchable`).
        on_done: Called with the number of episodes that ended at each step (progress).
        scenarios: ``scenario_for`` of each spec when already built (random tanks take ~3 ms each).

    Returns:
        The records, in the order of ``specs``.
    """
    from dogwalk_env.batched import BatchedDogWalkEnv
    from policies.base import ControllerRecord
    from policies.batched import make_batched_policy
    from policies.rollout import EpisodeResult

    if not specs:
        return []
    policies_, noises = {s.policy for s in specs}, {s.noise for s in specs}
    if len(policies_) != 1 or len(noises) != 1:
        raise EvaluationError(f"a batch needs one policy and one noise setting, got {sorted(policies_)}, {sorted(noises)}")
    noise = noises.pop()
    if scenarios is None:
        scenarios = [scenario_for(s.source, s.base_seed, s.episode) for s in specs]
    n = len(specs)
    env = BatchedDogWalkEnv(n, scenario=scenarios, sensor_noise=noise, auto_reset=False)
    policy = make_batched_policy(specs[0].policy, env)
    # Tank k gets the generator of the single env reset with seed S + i (its noise stream).
    obs, infos = env.reset(seeds=[s.seed for s in specs])
    policy.reset()
    dt = env.config.dt
    caps = np.array([int(np.ceil(sc.time_limit / dt)) + 1 for sc in scenarios])  # rollout's step cap
    rows = int(caps.max()) + 1
    agents = env.possible_agents
    times = np.zeros((rows, n))
    xyz = {a: np.zeros((rows, n, 3)) for a in agents}
    clearance = np.zeros((rows, n))
    seen = {a: np.zeros((rows, n), dtype=bool) for a in agents}

    def store(t: int, info: Mapping[str, Any]) -> None:
        times[t] = info["time"]
        clearance[t] = info["clearance"]["auv"]
        for a in agents:
            xyz[a][t] = info["true_pose"][a][:, :3]
            seen[a][t] = info["tag_in_safe_area"][a]

    store(0, infos)
    active = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)  # actions taken in each tank's episode
    outcome = np.full(n, -1, dtype=np.int64)  # -1: capped (rollout's "timeout")
    levels = np.zeros(n, dtype=np.int64)  # bit l set: some controller was at level l
    total = np.zeros(n)
    for t in range(int(caps.max())):
        actions = policy.act(obs)
        for lv in policy.levels().values():
            levels[active] |= np.left_shift(1, lv[active])
        obs, rewards, _, _, infos = env.step(actions)
        final = infos["final_info"]  # this step's infos in every tank (frozen ones repeat their last)
        total[active] += rewards["asv"][active]
        steps[active] += 1
        store(t + 1, final)
        ended = active & infos["_final_obs"]
        outcome[ended] = final["outcome"][ended]
        stop = ended | (active & (steps >= caps))
        active &= ~stop
        if on_done is not None and stop.any():
            on_done(int(stop.sum()))
        if not active.any():
            break
    names_ = BatchedDogWalkEnv.outcome_names(outcome)
    records = []
    for k, spec in enumerate(specs):
        m = int(steps[k]) + 1
        used = [lvl for lvl in range(3) if levels[k] >> lvl & 1]
        result = EpisodeResult(
            policy=policy.name, scenario=scenarios[k].name, seed=spec.seed, noise=noise,
            outcome=names_[k] if names_[k] is not None else "timeout", time_s=float(times[m - 1, k]),
            times=times[:m, k].copy(), asv_poses=xyz["asv"][:m, k].copy(), auv_poses=xyz["auv"][:m, k].copy(),
            observations={}, records={"levels": [ControllerRecord(level=lvl) for lvl in used]},  # levels_used only
            clearance=clearance[:m, k].copy(), tag_in_safe={a: seen[a][:m, k].copy() for a in agents},
            reward=total[k])
        records.append(episode_record(spec, result))
    return records


def run_specs(
    specs: Sequence[EpisodeSpec],
    workers: int = 1,
    progress: bool | None = None,
    keep_trace: Callable[[EpisodeSpec], bool] | None = None,
    batch: bool = True,
) -> tuple[list[dict[str, Any]], dict[int, Any]]:
    """Run every spec, in ``workers`` processes; results are identical for any ``workers`` and ``batch``.

    Args:
        specs: What to run.
        workers: Processes (1 runs in this process).
        progress: Progress bar on stderr; None shows it for several episodes when stderr is a terminal.
        keep_trace: Which specs' full :class:`EpisodeResult` to return (for plots).
        batch: With ``workers == 1``, run the :func:`batchable` specs of each (policy, scenario) pair as
            batched steps (:func:`run_batch`); kept traces still come from single rollouts.

    Returns:
        (records in spec order, {spec index: EpisodeResult} for the kept traces).
    """
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise EvaluationError(f"workers must be an integer >= 1, got {workers!r}")
    keep = keep_trace or (lambda _spec: False)
    records: dict[int, dict[str, Any]] = {}
    traces: dict[int, Any] = {}
    bar = _progress(len(specs), progress)
    try:
        if batch and workers == 1:
            groups: dict[tuple[str, str, bool], list[EpisodeSpec]] = {}
            for spec in specs:
                if batchable(spec):
                    groups.setdefault((spec.policy, spec.source, spec.noise), []).append(spec)
            built: dict[tuple[str, int, int], Scenario] = {}  # each tank built once for every policy
            for group in groups.values():
                for start in range(0, len(group), BATCH_MAX):
                    chunk = group[start : start + BATCH_MAX]
                    for s in chunk:
                        key = (s.source, s.base_seed, s.episode)
                        if key not in built:
                            built[key] = scenario_for(*key)
                    tanks = [built[(s.source, s.base_seed, s.episode)] for s in chunk]
                    for spec, rec in zip(chunk, run_batch(chunk, bar.update, tanks)):
                        records[spec.index] = rec
                for spec in group:
                    if keep(spec):  # the full trace, from the (identical) single path
                        traces[spec.index] = run_episode(spec, True)[2]
        todo = [s for s in specs if s.index not in records]
        if workers == 1 or len(todo) <= 1:
            for spec in todo:
                idx, rec, res = run_episode(spec, keep(spec))
                records[idx] = rec
                if res is not None:
                    traces[idx] = res
                bar.update(1)
        else:
            with concurrent.futures.ProcessPoolExecutor(max_workers=min(int(workers), len(todo))) as pool:
                futures = [pool.submit(run_episode, spec, keep(spec)) for spec in todo]
                for fut in concurrent.futures.as_completed(futures):
                    idx, rec, res = fut.result()
                    records[idx] = rec
                    if res is not None:
                        traces[idx] = res
                    bar.update(1)
    finally:
        bar.close()
    return [records[s.index] for s in sorted(specs)], traces


# ---------------------------------------------------------------------------------------------------
# Statistics and summary rows
# ---------------------------------------------------------------------------------------------------
def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927); (0, 1) when n = 0.

    centre = (p + z^2/2n) / (1 + z^2/n), half width = z sqrt(p(1-p)/n + z^2/4n^2) / (1 + z^2/n).
    """
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _mean(values: Sequence[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return round(float(np.mean(vals)), 3) if vals else None


def summarize(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per (policy, scenario), in first-seen order of the records."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for rec in records:
        groups.setdefault((rec["policy"], rec["scenario"]), []).append(rec)
    rows = []
    for (pol, sc), recs in groups.items():
        n = len(recs)
        count = {o: sum(r["outcome"] == o for r in recs) for o in ("success", "collision", "formation_broken", "timeout")}
        lo, hi = wilson_interval(count["success"], n)
        clearances = [r["min_clearance_m"] for r in recs if r["min_clearance_m"] is not None]
        rows.append({
            "policy": pol,
            "scenario": sc,
            "episodes": n,
            "successes": count["success"],
            "success_rate": round(count["success"] / n, 4),
            "success_ci95": [round(lo, 4), round(hi, 4)],
            "collision_rate": round(count["collision"] / n, 4),
            "formation_break_rate": round(count["formation_broken"] / n, 4),
            "timeout_rate": round(count["timeout"] / n, 4),
            "mean_time_to_target_s": _mean([r["time_s"] for r in recs if r["success"]]),
            "mean_asv_path_m": _mean([r["asv_path_m"] for r in recs]),
            "mean_auv_path_m": _mean([r["auv_path_m"] for r in recs]),
            "min_clearance_m": round(min(clearances), 3) if clearances else None,
            "mean_time_outside_safe_s": _mean([r["time_outside_safe_s"] for r in recs]),
        })
    return rows


# ---------------------------------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------------------------------
_COLUMNS: Final[tuple[tuple[str, str], ...]] = (
    ("policy", "policy"),
    ("scenario", "scenario"),
    ("episodes", "n"),
    ("success", "success [95% CI]"),
    ("collision_rate", "collision"),
    ("formation_break_rate", "form.break"),
    ("timeout_rate", "timeout"),
    ("mean_time_to_target_s", "t_target s"),
    ("mean_asv_path_m", "ASV path m"),
    ("mean_auv_path_m", "AUV path m"),
    ("min_clearance_m", "min clear m"),
    ("mean_time_outside_safe_s", "out of S s"),
)


def _cell(row: Mapping[str, Any], key: str) -> str:
    if key == "success":
        lo, hi = row["success_ci95"]
        return f"{row['success_rate']:.2f} [{lo:.2f}, {hi:.2f}]"
    value = row[key]
    if value is None:
        return "-"
    if key.endswith("_rate"):
        return f"{value:.2f}"
    if isinstance(value, float):
        return f"{value:.2f}"
    return str(value)


def format_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The summary as a plain-text table (rates as fractions; '-' where undefined)."""
    cells = [[head for _, head in _COLUMNS]] + [[_cell(r, k) for k, _ in _COLUMNS] for r in rows]
    widths = [max(len(line[c]) for line in cells) for c in range(len(_COLUMNS))]
    left = {0, 1}  # text columns

    def fmt(line: list[str]) -> str:
        return "  ".join(v.ljust(w) if c in left else v.rjust(w) for c, (v, w) in enumerate(zip(line, widths))).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([fmt(cells[0]), rule, *(fmt(line) for line in cells[1:])])


def write_json(path: str | os.PathLike[str], evaluation: Evaluation) -> None:
    """Write ``{"meta": ..., "episodes": [...], "summary": [...]}`` (parents created)."""
    import json

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    doc = {"meta": evaluation.meta, "episodes": evaluation.episodes, "summary": evaluation.summary}
    p.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")


# ---------------------------------------------------------------------------------------------------
# The whole job
# ---------------------------------------------------------------------------------------------------
@dataclass(kw_only=True)
class Evaluation:
    """What ``evaluate`` produced: JSON-ready records and rows, and traces of the episodes kept."""

    meta: dict[str, Any]
    episodes: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    specs: list[EpisodeSpec]
    traces: dict[int, Any]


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
        scenarios: Built-in names, ``"random"`` or YAML paths (repeats dropped).
        episodes: Episodes per (policy, scenario).
        seed: Base seed S (episode i uses S + i).
        noise: Sensor noise on.
        workers: Processes.
        progress: See :func:`run_specs`.
        keep_first_traces: Keep episode 0's full result of every (policy, scenario), for plots.
        batch: Run batchable episodes as batched steps (see :func:`run_specs`; same records).
    """
    pols = list(dict.fromkeys(resolve_policy(p) for p in policies))
    scs = resolve_scenarios(scenarios)
    specs = make_specs(pols, scs, episodes, seed, noise)
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise EvaluationError(f"workers must be an integer >= 1, got {workers!r}")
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
