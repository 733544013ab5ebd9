"""Running a study: every (variant, family) unit through the one episode runner, locally or on Ray.

Episode ``i`` of family ``F`` in a study with seed ``S`` is the evaluate episode ``i`` of
``dogwalk evaluate --scenario F --seed S``: the tank is :func:`dogwalk.families.scenario_for` ``(F, S, i)``
and the env and policy seed is ``S + i``. A unit depends on nothing but (variant, family, episodes,
seed), so units can run anywhere, in any order: a Ray run gives the same records bit for bit.
"""

from __future__ import annotations

import functools
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from dogwalk.families import resolve_scenario, scenario_for
from dogwalk.replay import replay_info
from dogwalk.stats import summarize
from dogwalk.study.spec import Study, Variant
from dogwalk_baselines.ray_cluster import check_reachable, init_ray
from dogwalk_env import __version__
from dogwalk_env.scenarios import Scenario
from dogwalk_policies.runner import EpisodesInterrupted, run_episodes


@dataclass(kw_only=True)
class StudyResult:
    """Records of every episode (spec order) and one summary row per (variant, family)."""

    study: Study
    episodes: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    meta: dict[str, Any] = field(default_factory=dict)


@functools.lru_cache(maxsize=16)
def _family_tanks(family: str, seed: int, episodes: int) -> tuple[Scenario, ...]:
    # Every variant runs the same tanks; a random tank takes ~3 ms to draw and check, so draw them once.
    return tuple(scenario_for(resolve_scenario(family).source, seed, i) for i in range(episodes))


def unit_tanks(family: str, seed: int, episodes: int, variant: Variant) -> list[Scenario]:
    """The tanks of one unit (the variant's current applied to each)."""
    tanks = list(_family_tanks(family, seed, episodes))
    if variant.current is not None:
        tanks = [t.replace(current=variant.current) for t in tanks]
    return tanks


class StudyInterrupted(Exception):
    """``cancel()`` returned True: the study stopped between steps (nothing is written for it)."""


def run_unit(variant: Variant, family: str, episodes: int, seed: int,
             on_done: Callable[[int], None] | None = None, threads: int | None = None,
             cancel: Callable[[], bool] | None = None) -> list[dict[str, Any]]:
    """The records of ``variant`` on ``episodes`` episodes of ``family`` (base seed ``seed``); ``threads``
    caps numba's threads (a Ray task holds one CPU: more threads than that only contend); ``cancel`` is
    polled between steps (:class:`~dogwalk_policies.runner.EpisodesInterrupted` when it returns True)."""
    if threads is not None:
        import numba

        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    tanks = unit_tanks(family, seed, episodes, variant)
    results = run_episodes(variant.policy_spec(), tanks, [seed + i for i in range(episodes)],
                           sensor_noise=variant.sensor_noise, env_kwargs=variant.env_kwargs(), on_done=on_done,
                           cancel=cancel)
    source = resolve_scenario(family).source
    records = []
    for i, res in enumerate(results):
        rec = res.summary()
        rec.update(policy=variant.policy, scenario=family, episode=i)
        records.append({
            "variant": variant.label, "family": family, "episode": i, "seed": seed + i, "base_seed": seed,
            "preset": variant.preset,
            # What replays the episode exactly (dogwalk show --from FILE --episode K).
            "replay": replay_info(family, source, i, seed, variant.overrides()),
            **{k: v for k, v in rec.items() if k not in ("episode", "seed")},
        })
    return records


def _units(study: Study) -> list[tuple[Variant, str]]:
    return [(v, f) for v in study.variants for f in study.families]


def run_study(study: Study, *, progress: bool | None = None, ray_address: str | None = None,
              local_ray: bool = False, cancel: Callable[[], bool] | None = None) -> StudyResult:
    """Run every unit and summarise.

    Args:
        study: What to run.
        progress: A progress bar over all episodes, with an ETA (None: when stderr is a terminal).
        ray_address: Fan the units out over this Ray cluster (``"auto"``: the one ``ray start`` made here).
        local_ray: Start a Ray runtime in this process instead of joining one (``--ray`` without address).
        cancel: Polled between steps (locally) or while waiting for Ray's tasks; when it returns True
            the run stops (Ray's tasks are cancelled) and raises :class:`StudyInterrupted`.

    Raises:
        StudyInterrupted: ``cancel()`` returned True.
    """
    from tqdm import tqdm

    units = _units(study)
    show = sys.stderr.isatty() if progress is None else bool(progress)
    bar = tqdm(total=study.total_episodes, desc=study.name, unit="ep", file=sys.stderr, disable=not show,
               smoothing=0.05)
    start = time.perf_counter()
    try:
        if ray_address is None and not local_ray:
            chunks = [run_unit(v, f, study.episodes, study.seed, bar.update, cancel=cancel) for v, f in units]
        else:
            chunks = _run_on_ray(units, study, ray_address, bar, cancel)
    except EpisodesInterrupted:
        raise StudyInterrupted("interrupted") from None
    finally:
        bar.close()
    records = [rec for chunk in chunks for rec in chunk]
    meta = {"dogwalk_env_version": __version__, "study": study.name, "description": study.description,
            "families": list(study.families),
            "episodes_per_unit": study.episodes, "seed": study.seed,
            "variants": {v.label: v.overrides() for v in study.variants},
            "wall_s": round(time.perf_counter() - start, 2), "ray": ray_address or ("local" if local_ray else None)}
    presets = {v.label: v.preset for v in study.variants}
    summary = [{**row, "preset": presets[row["variant"]]} for row in summarize(records, by=("variant", "family"))]
    return StudyResult(study=study, episodes=records, summary=summary, meta=meta)


def _run_on_ray(units: Sequence[tuple[Variant, str]], study: Study, address: str | None, bar: Any,
                cancel: Callable[[], bool] | None = None) -> list[list[dict]]:
    """One Ray task per unit; results gathered in unit order (the order does not change a record)."""
    try:
        import ray
    except ImportError:
        raise ImportError('--ray needs the ray extra: pip install -e ".[ray]" (from the repository\'s folder)') from None
    started_here = not ray.is_initialized()
    if started_here:
        check_reachable(address)
        # address None starts a Ray runtime in this process; "auto" joins the one `ray start --head` made.
        init_ray(address, log_to_driver=False, include_dashboard=False, configure_logging=False)
    try:
        task = ray.remote(num_cpus=1)(run_unit)
        refs = [task.remote(v, f, study.episodes, study.seed, None, 1) for v, f in units]
        out: list[list[dict]] = [[] for _ in refs]
        index = {ref: k for k, ref in enumerate(refs)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=0.25)
            if cancel is not None and cancel():
                for ref in pending:
                    ray.cancel(ref, force=True)
                raise StudyInterrupted("interrupted")
            if not ready:
                continue
            k = index[ready[0]]
            out[k] = ray.get(ready[0])
            bar.update(len(out[k]))
        return out
    finally:
        if started_here:
            ray.shutdown()
