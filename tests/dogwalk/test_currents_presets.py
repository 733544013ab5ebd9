"""Random currents for the random families, ``--preset``, and learned policies in their training preset.

Issue 11: "Currents that matter: ... a random-current option for the random family; outcomes change with
them"; "``dogwalk evaluate --preset ideal|honest``"; a learned model runs in the preset it was trained in
and is marked with it (the shipped ones are re-trained on the honest robots; models saved before presets
were recorded are ideal's).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from dogwalk import cli, evaluation, families, registry, replay
from dogwalk.errors import EvaluationError
from dogwalk.study import load_study, parse_study, run_study
from dogwalk_env.config import EnvConfig
from dogwalk_env.scenarios.random_tanks import DEFAULT_MAX_CURRENT
from dogwalk_policies.dog_walking import DOG_WALKING
from dogwalk_policies.runner import run_episodes

MEASURED = ("outcome", "success", "time_s", "asv_path_m", "auv_path_m", "min_clearance_m", "levels_used",
            "time_outside_safe_s", "reward", "collision_with", "min_wall_clearance_m")


def _measured(rec: dict) -> dict:
    return {k: rec[k] for k in MEASURED}


# ------------------------------------------------------------------------------------ the family grammar
@pytest.mark.parametrize("value, counts, top", [
    ("random:1+current", (1, 1), DEFAULT_MAX_CURRENT), ("random+current", (1, 3), DEFAULT_MAX_CURRENT),
    ("random:0-2+current=0.05", (0, 2), 0.05), ("random:1", (1, 1), None), ("random", (1, 3), None)])
def test_current_families_parse(value: str, counts: tuple[int, int], top: float | None) -> None:
    assert families.parse_family(value) == families.RandomFamily(counts, top)
    assert families.parse_random(value) == counts
    assert families.resolve_scenario(value).source == value  # the value is what a record replays


@pytest.mark.parametrize("value", ["random+curent", "random:1+current=", "random:1+current=0", "random+current=0.6",
                                   "random+current=nan", "random+current=x", "random:1+current+current", "random+"])
def test_bad_current_families_are_refused_in_one_line(value: str) -> None:
    with pytest.raises(EvaluationError) as exc:
        families.parse_family(value)
    msg = str(exc.value)
    assert "\n" not in msg and "+current or +current=SPEED" in msg and "random:MIN-MAX" in msg


def test_currents_leave_the_tanks_as_they_are() -> None:
    """Tank i of seed S is the same with and without a current: the current has its own stream."""
    speeds, headings = [], []
    for i in range(12):
        still = families.scenario_for("random:1-3", 10000, i)
        wet = families.scenario_for("random:1-3+current", 10000, i)
        assert still.current == (0.0, 0.0, 0.0)
        assert wet.replace(current=(0.0, 0.0, 0.0)) == still
        vx, vy, vz = wet.current
        assert vz == 0.0 and math.hypot(vx, vy) <= DEFAULT_MAX_CURRENT
        assert families.scenario_for("random:1-3+current", 10000, i) == wet  # seeded: the same every time
        half = families.scenario_for("random:1-3+current=0.05", 10000, i).current  # same draws, half the top speed
        assert half[:2] == pytest.approx((0.5 * vx, 0.5 * vy), abs=1e-15)
        speeds.append(math.hypot(vx, vy))
        headings.append(math.atan2(vy, vx))
    assert len(set(speeds)) == 12 and max(speeds) > 0.5 * DEFAULT_MAX_CURRENT  # drawn, not one value
    assert min(headings) < -1.0 and max(headings) > 1.0  # all around the compass, not one way


def test_a_current_tank_replays_from_its_record_its_family_and_its_yaml(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture) -> None:
    ev = evaluation.evaluate(["dog_walking"], ["random:1+current"], episodes=3, seed=21, noise=True,
                             progress=False, preset="honest")
    for k, rec in enumerate(ev.episodes):
        assert rec["preset"] == "honest" and rec["replay"]["variant"]["env"]["preset"] == "honest"
        ep = replay.from_record(json.loads(json.dumps(rec)))
        assert ep.scenario.current == families.scenario_for("random:1+current", 21, k).current != (0.0, 0.0, 0.0)
        assert _measured(ep.run(keep_trace=False).summary()) == _measured(rec)
    again = replay.from_family("dog_walking", "random:1+current", 2, 21, True, "honest")
    assert _measured(again.run(keep_trace=False).summary()) == _measured(ev.episodes[2])
    tank = tmp_path / "tank.yaml"
    assert cli.main(["scenarios", "--export", "random:1+current", "--index", "2", "--seed", "21",
                     "--out", str(tank)]) == 0
    assert "--seed 23" in capsys.readouterr().out
    exported = evaluation.evaluate(["dog_walking"], [str(tank)], episodes=1, seed=23, noise=True, progress=False,
                                   preset="honest")
    assert _measured(exported.episodes[0]) == _measured(ev.episodes[2])


def test_a_current_moves_the_honest_auv() -> None:
    """Under the honest preset the AUV has no DVL: the same episode in a current is a different episode."""
    still = families.random_tank(10000, 3, (1, 1))
    wet = still.replace(current=(0.0, 0.08, 0.0))  # across the tank, 0.08 m/s
    runs = run_episodes(DOG_WALKING, [still, wet], [10003, 10003], env_kwargs={"preset": "honest"})
    n = min(len(r.times) for r in runs)
    drift = np.hypot(*(runs[1].auv_poses[:n, :2] - runs[0].auv_poses[:n, :2]).T)
    assert drift.max() > 0.1, drift.max()


# ---------------------------------------------------------------------------------------------- presets
def test_preset_is_recorded_and_replayed(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run.json"
    assert cli.main(["evaluate", "--policy", "dog_walking", "--scenario", "random:1", "--episodes", "2",
                     "--preset", "honest", "--json", str(out)]) == 0
    title, header = capsys.readouterr().out.splitlines()[:2]
    assert title == "preset: honest" and header.startswith("policy ") and "success [95% CI]" in header
    doc = json.loads(out.read_text())
    assert doc["meta"]["preset"] == "honest" and doc["meta"]["presets"] == {"dog_walking": "honest"}
    assert doc["summary"][0]["preset"] == "honest" and {r["preset"] for r in doc["episodes"]} == {"honest"}
    ideal = evaluation.evaluate(["dog_walking"], ["random:1"], episodes=2, progress=False, preset="ideal")
    assert [_measured(r) for r in ideal.episodes] != [_measured(r) for r in doc["episodes"]]  # presets differ
    for rec, base in zip(doc["episodes"], ideal.episodes):
        assert _measured(replay.from_record(rec).run(keep_trace=False).summary()) == _measured(rec)
        old = json.loads(json.dumps(base))  # a record from before records carried a preset ran in "ideal"
        del old["replay"]["variant"]["env"]["preset"]
        assert replay.from_record(old).env_kwargs["preset"] == "ideal"
        assert _measured(replay.from_record(old).run(keep_trace=False).summary()) == _measured(base)
    default = evaluation.evaluate(["dog_walking"], ["random:1"], episodes=1, progress=False)
    assert default.meta["preset"] == EnvConfig().preset  # the default is EnvConfig's, not hard-coded
    with pytest.raises(EvaluationError, match="preset must be one of ideal, honest"):
        evaluation.evaluate(["dog_walking"], ["case1"], preset="real")
    assert cli.main(["show", "--from", str(out), "--episode", "0", "--preset", "ideal",
                     "--out", str(tmp_path / "x.png")]) == 1
    assert "takes no --preset" in capsys.readouterr().err


def test_learned_policies_keep_their_training_preset(tmp_path: Path) -> None:
    for name in ("learned_auv", "learned_team"):
        assert registry.trained_preset(name) == "honest"  # the shipped models, re-trained on the honest robots
        assert registry.run_preset(name) == ("honest", None)
        preset, warning = registry.run_preset(name, "ideal")
        assert preset == "ideal" and warning is not None and "\n" not in warning and "'honest'" in warning
        assert registry.run_preset(name, "honest") == ("honest", None)
    assert registry.trained_preset("dog_walking") is None
    assert registry.run_preset("ibvs", "honest") == ("honest", None)
    model = tmp_path / "run" / "model.zip"
    model.parent.mkdir()
    model.write_bytes(b"")
    (model.parent / "config.json").write_text(json.dumps({"agent": "auv", "preset": "honest"}))
    assert registry.trained_preset(str(model)) == "honest" and registry.run_preset(str(model))[0] == "honest"
    (model.parent / "config.json").write_text(json.dumps({"agent": "auv"}))  # saved before presets were recorded
    assert registry.trained_preset(str(model)) == registry.LEGACY_PRESET == "ideal"
    assert registry.run_preset(str(model)) == ("ideal", None)


def test_training_configs_record_their_preset(tmp_path: Path) -> None:
    from dogwalk_baselines.rl import sb3

    assert sb3.TrainConfig().preset == EnvConfig().preset
    assert sb3.TrainConfig.from_json(sb3.TrainConfig(preset="honest").to_json()).preset == "honest"
    old = {k: v for k, v in sb3.TrainConfig().to_json().items() if k != "preset"}
    (tmp_path / "config.json").write_text(json.dumps(old))
    assert sb3.saved_config(tmp_path).preset == "ideal"  # a run from before the field: trained in ideal
    with pytest.raises(ValueError, match="preset must be one of"):
        sb3.TrainConfig(preset="real")


def test_team_training_configs_record_their_preset(tmp_path: Path) -> None:
    pytest.importorskip("ray.rllib", reason="the rllib extra is not installed")
    from dogwalk_baselines.rllib import train

    assert train.TeamTrainConfig(preset="honest").env_config()["preset"] == "honest"
    old = {k: v for k, v in train.TeamTrainConfig().to_json().items() if k != "preset"}
    (tmp_path / "config.json").write_text(json.dumps(old))
    assert train.saved_config(tmp_path).preset == "ideal"


@pytest.mark.slow
def test_the_table_marks_a_learned_policy_with_its_preset(capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("stable_baselines3", reason="the rl extra is not installed")
    assert cli.main(["evaluate", "--policy", "learned_auv", "--scenario", "random:1", "--episodes", "1",
                     "--preset", "ideal"]) == 0
    captured = capsys.readouterr()
    assert "learned_auv (ideal)" in captured.out
    assert "warning: learned_auv was trained in preset 'honest'" in captured.err
    assert cli.main(["evaluate", "--policy", "learned_auv", "--scenario", "random:1", "--episodes", "1"]) == 0
    captured = capsys.readouterr()
    assert "learned_auv (honest)" in captured.out and "warning" not in captured.err


# ---------------------------------------------------------------------------------------------- studies
def test_study_variants_run_in_their_preset() -> None:
    study = parse_study({"families": ["random:1+current"], "episodes": 2, "seed": 3, "sweeps": [
        {"parameter": "config.path_kp", "values": [1.0, 2.5], "policies": ["ibvs"], "env": {"preset": p}}
        for p in ("honest", "ideal")]})
    assert [v.label for v in study.variants] == ["ibvs path_kp=1 (honest)", "ibvs path_kp=2.5 (honest)",
                                                 "ibvs path_kp=1 (ideal)", "ibvs path_kp=2.5 (ideal)"]
    result = run_study(study, progress=False)
    assert [r["preset"] for r in result.summary] == ["honest", "honest", "ideal", "ideal"]
    for rec in result.episodes:
        assert rec["replay"]["variant"]["env"]["preset"] == rec["preset"]
        assert _measured(replay.from_record(json.loads(json.dumps(rec))).run(keep_trace=False).summary()) == \
            _measured(rec)


@pytest.mark.parametrize("name", ["honest", "paper_presets", "stiffness"])
def test_measurement_specs_load_and_a_tiny_run_works(name: str) -> None:
    study = load_study(name)
    presets = {v.preset for v in study.variants}
    assert presets == {"honest", "ideal"} and {v.policy for v in study.variants} == {"dog_walking", "ibvs"}
    if name == "honest":
        assert study.episodes == 500 and study.seed == 10000
        assert set(study.families) == {"random:1", "random:1+current", "random", "random+current"}
    if name == "stiffness":
        swept = {(v.swept[0], v.swept[1]) for v in study.variants}
        assert {x for p, x in swept if p == "config.path_kp"} == {0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0}
        assert {x for p, x in swept if p == "config.p_max"} == {0.4, 0.5, 0.55, 0.6, 0.65, 0.75}
        assert "random:1" in study.families and "case2" in study.families
    tiny = dataclasses.replace(study, families=study.families[-1:], episodes=1,
                               variants=(study.variants[0], study.variants[-1]))
    result = run_study(tiny, progress=False)
    assert [r["preset"] for r in result.summary] == [study.variants[0].preset, study.variants[-1].preset]
    assert all(r["episodes"] == 1 for r in result.summary)
