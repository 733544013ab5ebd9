"""Tests for dogwalk.evaluation (and dogwalk.families, dogwalk.stats): seeds and specs, random tanks, workers, statistics, JSON, table.

Expectations are computed here (the Wilson interval from its closed form at k = 0 and k = n, rates by
counting), never read back from the module under test. Episodes use a copy of the ``empty`` tank with
a 5 s time limit and tiny stand-in policies registered here, so nothing depends on a good controller.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dogwalk import evaluation, families, registry
from dogwalk.errors import EvaluationError
from dogwalk.evaluation import make_specs, resolve_policy, run_specs
from dogwalk.families import ScenarioSource, random_tank
from dogwalk.stats import format_table, repeat_note, repeated_runs, summarize, wilson_interval
from dogwalk_env.hulls import AUV_HULL, footprint_radius
from dogwalk_env.scenarios import corridor_exists, load
from dogwalk_policies.base import Controller, ControllerRecord, MultiAgentPolicy
from dogwalk_policies.spec import PolicySpec
from tests.helpers import write_short_scenario

Z = 1.959963984540054  # Phi^-1(0.975)
SHORT_LIMIT_S = 5.0  # time limit of the short test scenario (s): 50 control steps at dt = 0.1 s


class HoldController(Controller):
    """Commands zero velocity (the robots hold their start poses); reports a fixed level."""

    def __init__(self, agent: str, fields: Mapping[str, slice], dt: float, size: int, level: int) -> None:
        super().__init__(agent, fields, dt)
        self.size, self.level = size, level

    def reset(self, seed: int | None = None) -> None:
        pass

    def act(self, observation: np.ndarray) -> np.ndarray:
        self.record = ControllerRecord(level=self.level)
        return np.zeros(self.size, dtype=np.float32)


SEEN: list[tuple[str, list[dict[str, Any]]]] = []  # (policy, its env's scenario dicts) for every build


def _hold_factory(name: str, levels: Mapping[str, int]) -> Any:
    def make(env: Any) -> MultiAgentPolicy:
        tanks = env.scenarios if hasattr(env, "scenarios") else [env.scenario]  # batched env: one per tank
        SEEN.append((name, [sc.to_dict() for sc in tanks]))
        return MultiAgentPolicy(
            {a: HoldController(a, env.observation_fields(a), env.config.dt, env.action_space(a).shape[0], levels[a])
             for a in env.possible_agents},
            name=name,
        )

    return make


registry.register(PolicySpec("test_hold", _hold_factory("test_hold", {"asv": 0, "auv": 1})))
registry.register(PolicySpec("test_probe", _hold_factory("test_probe", {"asv": 2, "auv": 0})))


@pytest.fixture(scope="module")
def short_yaml(tmp_path_factory: pytest.TempPathFactory) -> str:
    return write_short_scenario(tmp_path_factory.mktemp("scenarios"), SHORT_LIMIT_S)


# ------------------------------------------------------------------------------------------ Wilson
@pytest.mark.parametrize("n", [1, 5, 10, 100])
def test_wilson_closed_form_at_the_ends(n: int) -> None:
    # k = 0: [0, z^2 / (n + z^2)];  k = n: [n / (n + z^2), 1]  (Wilson 1927, p = 0 and p = 1).
    assert wilson_interval(0, n) == pytest.approx((0.0, Z * Z / (n + Z * Z)), abs=1e-12)
    assert wilson_interval(n, n) == pytest.approx((n / (n + Z * Z), 1.0), abs=1e-12)


def test_wilson_symmetric_contains_estimate_and_shrinks() -> None:
    lo, hi = wilson_interval(5, 10)
    assert lo + hi == pytest.approx(1.0, abs=1e-12)  # p = 1/2: centred on 1/2
    assert lo < 0.5 < hi
    widths = [np.subtract(*wilson_interval(n // 4, n)[::-1]) for n in (8, 80, 800)]
    assert widths[0] > widths[1] > widths[2] > 0
    # Large n: close to the Wald interval p +- z sqrt(p(1-p)/n).
    lo, hi = wilson_interval(2500, 10000)
    half = Z * math.sqrt(0.25 * 0.75 / 10000)
    assert (lo, hi) == pytest.approx((0.25 - half, 0.25 + half), abs=2e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(3, 2)


# ------------------------------------------------------------------------------------- summary rows
def _rec(outcome: str, time_s: float, clearance: float | None, policy: str = "p", scenario: str = "s") -> dict:
    return {"policy": policy, "scenario": scenario, "outcome": outcome, "success": outcome == "success",
            "time_s": time_s, "asv_path_m": 2.0, "auv_path_m": 3.0, "min_clearance_m": clearance,
            "time_outside_safe_s": 1.0}


def test_summarize_counts_rates_and_means() -> None:
    recs = [_rec("success", 10.0, 0.5), _rec("success", 20.0, 0.3), _rec("collision", 3.0, 0.0),
            _rec("timeout", 120.0, None), _rec("formation_broken", 7.0, 0.9), _rec("success", 1.0, 0.1, policy="q")]
    rows = summarize(recs)
    assert [(r["policy"], r["scenario"], r["episodes"]) for r in rows] == [("p", "s", 5), ("q", "s", 1)]
    p = rows[0]
    assert p["successes"] == 2 and p["success_rate"] == pytest.approx(0.4)
    assert p["collision_rate"] == pytest.approx(0.2)
    assert p["formation_break_rate"] == pytest.approx(0.2)
    assert p["timeout_rate"] == pytest.approx(0.2)
    assert p["success_ci95"] == pytest.approx(list(wilson_interval(2, 5)), abs=1e-4)
    assert p["mean_time_to_target_s"] == pytest.approx(15.0)  # successful episodes only
    assert p["min_clearance_m"] == pytest.approx(0.0)
    assert rows[1]["success_ci95"] == pytest.approx([1 / (1 + Z * Z), 1.0], abs=1e-4)
    none = summarize([_rec("collision", 2.0, None)])[0]
    assert none["mean_time_to_target_s"] is None and none["min_clearance_m"] is None
    table = format_table(rows)
    lines = table.splitlines()
    assert len(lines) == 4 and "success [95% CI]" in lines[0]
    assert "0.40 [" in lines[2] and lines[2].split()[:3] == ["p", "s", "5"]


def test_one_run_repeated_is_named_and_different_runs_are_not() -> None:
    same = [{**_rec("success", 10.0, 0.5), "episode": i, "seed": 7 + i, "replay": {"seed": 7 + i}} for i in range(3)]
    differ = [{**r, "scenario": "t"} for r in same]
    differ[2]["time_s"] = 10.1
    alone = [{**same[0], "scenario": "u"}]
    assert repeated_runs(same + differ + alone) == [("p", "s", 3)]
    note = repeat_note(same + differ + alone)
    assert note is not None and "1 row(s)" in note and "p on s" in note and "p on t" not in note
    assert repeat_note(differ + alone) is None
    study = [{**r, "variant": "v", "family": "case1"} for r in same]
    assert repeated_runs(study, by=("variant", "family")) == [("v", "case1", 3)]


# -------------------------------------------------------------------------------- specs and seeds
def test_specs_order_and_seeds() -> None:
    scs = [ScenarioSource(label="a", source="empty"), ScenarioSource(label="b", source="case1")]
    specs = make_specs(["x", "y"], scs, episodes=3, seed=7, noise=True)
    assert len(specs) == 2 * 2 * 3
    assert [s.index for s in specs] == list(range(12))
    assert [(s.policy, s.scenario, s.episode) for s in specs[:4]] == [("x", "a", 0), ("x", "a", 1), ("x", "a", 2),
                                                                       ("x", "b", 0)]
    assert [s.seed for s in specs[:3]] == [7, 8, 9]  # episode i with seed S uses S + i
    assert all(s.noise for s in specs)
    assert sorted(reversed(specs)) == specs
    for bad in ({"episodes": 0, "seed": 0}, {"episodes": 1, "seed": -1}, {"episodes": 1.5, "seed": 0}):
        with pytest.raises(EvaluationError, match="episodes|seed"):
            make_specs(["x"], scs, noise=False, **bad)


def test_resolve_policy(tmp_path: Path) -> None:
    assert resolve_policy("random") == "random"
    with pytest.raises(KeyError, match=r"unknown policy 'nope'.*random"):
        resolve_policy("nope")
    model = tmp_path / "agent.zip"
    model.write_bytes(b"PK")  # not a real model
    assert resolve_policy(str(model)) == str(model)
    with pytest.raises(EvaluationError, match="agent.zip"):
        evaluation.check_policy_builds(str(model), load("empty"))
    with pytest.raises(KeyError, match=r"no such file"):
        resolve_policy(str(tmp_path / "missing.zip"))


def test_resolve_scenarios_dedupes_and_labels(short_yaml: str) -> None:
    scs = families.resolve_scenarios(["case1", short_yaml, "case1", "random"])
    assert [s.label for s in scs] == ["case1", "short", "random"]
    assert Path(scs[1].source).is_absolute()



def test_a_file_tank_named_like_a_built_in_or_a_family_is_labelled_by_its_path(tmp_path: Path) -> None:
    """Two different tanks never share a row (a file named case1 beside case1 made one row of n = 2), and
    a file's tank is not titled as a random family's tank K when replayed."""
    from dogwalk import replay

    named: dict[str, str] = {}
    for k, name in enumerate(("case1", "random", "random:2", "random+x")):  # names that are not file names
        folder = tmp_path / f"d{k}"
        folder.mkdir()
        path = write_short_scenario(folder, 2.0)
        Path(path).write_text(Path(path).read_text().replace("name: short", f"name: '{name}'"))
        named[name] = path
    scs = families.resolve_scenarios([named["case1"], "case1", *(named[n] for n in ("random", "random:2", "random+x"))])
    assert [s.label for s in scs] == [named["case1"], "case1", named["random"], named["random:2"], named["random+x"]]
    ev = evaluation.evaluate(["random"], [named["random"]], episodes=2, seed=4, progress=False)
    assert ev.episodes[1]["replay"]["tank"] is None
    assert replay.from_record(ev.episodes[1]).label == named["random"]


# ---------------------------------------------------------------------------------- random tanks
def test_random_tanks_feasible_and_deterministic() -> None:
    r_auv = footprint_radius(AUV_HULL)
    dicts = []
    for i in range(8):  # step cap: 8 tanks
        tank = random_tank(3, i)
        assert corridor_exists(tank, margin=0.1)
        assert random_tank(3, i).to_dict() == tank.to_dict()  # episode i of seed S is always the same tank
        # Robots start clear of every obstacle footprint (geometry computed here).
        for ob in tank.obstacles:
            if ob.z_max > tank.auv.z - 0.5 * AUV_HULL[2]:
                assert float(ob.footprint_distance(tank.auv.x, tank.auv.y)) > r_auv
        dicts.append(json.dumps(tank.to_dict(), sort_keys=True))
    assert len(set(dicts)) == len(dicts)  # different episodes, different tanks
    assert random_tank(4, 0).to_dict() != random_tank(3, 0).to_dict()


@pytest.mark.parametrize("value, counts", [("random", (1, 3)), ("random:1", (1, 1)), ("random:0-2", (0, 2))])
def test_random_family_obstacle_counts(value: str, counts: tuple[int, int]) -> None:
    assert families.parse_random(value) == counts
    assert families.resolve_scenario(value).label == value
    for i in range(6):  # step cap: 6 tanks
        n = len(families.scenario_for(value, 5, i).obstacles)
        assert counts[0] <= n <= counts[1]


@pytest.mark.parametrize("value", ["random:", "random:x", "random:3-1", "random:11", "random: 1", "random:1-",
                                   "random:-2", "random:1+current= 0.05"])
def test_bad_random_family_is_refused(value: str) -> None:
    with pytest.raises(EvaluationError, match="random:K or random:MIN-MAX"):
        families.parse_random(value)


def test_random_tanks_are_the_same_for_every_policy() -> None:
    SEEN.clear()
    ev = evaluation.evaluate(["test_hold", "test_probe"], ["random"], episodes=3, seed=11, workers=1)
    by_policy: dict[str, list[dict]] = {}
    for name, sc in SEEN:
        by_policy.setdefault(name, []).append(sc)
    expected = [random_tank(11, i).to_dict() for i in range(3)]
    for name in ("test_hold", "test_probe"):
        assert by_policy[name][-1] == expected  # the last build is the batch of the three episodes
    assert [r["seed"] for r in ev.episodes] == [11, 12, 13, 11, 12, 13]
    assert [r["outcome"] for r in ev.episodes] == ["timeout"] * 6  # holding still never arrives
    assert all(r["time_s"] == pytest.approx(120.0) for r in ev.episodes)  # random tanks: 120 s limit


# ------------------------------------------------------------------------------- running episodes
def test_workers_give_identical_results(short_yaml: str) -> None:
    scs = families.resolve_scenarios([short_yaml, "random"])
    specs = make_specs(["random", "ibvs"], scs, episodes=2, seed=5, noise=True)  # workers see registered names
    one, _ = run_specs(specs, workers=1, progress=False)
    two, _ = run_specs(list(reversed(specs)), workers=2, progress=False)
    assert one == two
    assert [(r["policy"], r["scenario"], r["episode"]) for r in one] == [
        (s.policy, s.scenario, s.episode) for s in specs]
    with pytest.raises(EvaluationError, match="workers"):
        run_specs(specs, workers=0)


def test_records_levels_and_json_schema(short_yaml: str, tmp_path: Path) -> None:
    ev = evaluation.evaluate(["test_hold", "test_probe"], [short_yaml], episodes=2, seed=0, keep_first_traces=True)
    hold, probe = ev.episodes[0], ev.episodes[2]
    assert hold["outcome"] == "timeout" and hold["time_s"] == pytest.approx(SHORT_LIMIT_S)
    assert hold["levels_used"] == [0, 1] and probe["levels_used"] == [0, 2]
    # Holding still: no path (the AUV may drift a little vertically but not metres).
    assert hold["asv_path_m"] < 0.05 and hold["auv_path_m"] < 0.2
    assert sorted(ev.traces) == [0, 2]  # episode 0 of each (policy, scenario)
    out = tmp_path / "sub" / "run.json"
    evaluation.write_json(out, ev)
    doc = json.loads(out.read_text())
    assert set(doc) == {"meta", "episodes", "summary"}
    assert doc["meta"]["seed"] == 0 and doc["meta"]["policies"] == ["test_hold", "test_probe"]
    for rec in doc["episodes"]:
        assert {"policy", "scenario", "seed", "outcome", "success", "time_s", "asv_path_m", "auv_path_m",
                "min_clearance_m", "levels_used"} <= set(rec)
    for row in doc["summary"]:
        assert {"policy", "scenario", "episodes", "success_rate", "success_ci95", "collision_rate",
                "formation_break_rate", "timeout_rate"} <= set(row)
        assert row["episodes"] == 2 and row["timeout_rate"] == 1.0 and row["success_ci95"][0] == 0.0


# ------------------------------------------------------------------------------------ interruption
def test_cancel_keeps_the_finished_episodes_as_they_are() -> None:
    """Ctrl-C (a cancel flag polled between steps) keeps exactly the episodes that had ended, each
    equal to its record in an uninterrupted run, and marks the evaluation partial."""
    full = evaluation.evaluate(["dog_walking"], ["random:1"], episodes=12, seed=2, progress=False)
    polls = iter(range(10_000))
    with pytest.raises(evaluation.EvaluationInterrupted) as caught:
        evaluation.evaluate(["dog_walking"], ["random:1"], episodes=12, seed=2, progress=False,
                            cancel=lambda: next(polls) >= 450)  # after 450 control steps (45 s)
    partial = caught.value.partial
    assert partial is not None and partial.meta["partial"] is True
    assert 0 < len(partial.episodes) < 12 == partial.meta["episodes_requested"]
    by_episode = {r["episode"]: r for r in full.episodes}
    for rec in partial.episodes:
        assert rec == by_episode[rec["episode"]]
        assert rec["time_s"] <= 45.0 + 1e-9


def test_episode_count_is_bounded() -> None:
    with pytest.raises(EvaluationError, match="at most"):
        make_specs(["random"], [ScenarioSource(label="case1", source="case1")], episodes=10**8, seed=0, noise=False)
