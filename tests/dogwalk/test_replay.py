"""Any evaluated episode can be run again exactly: from its JSON record, from (family, tank, seed), or
from a random tank exported as YAML."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dogwalk import cli, evaluation, replay
from dogwalk.study import parse_study, run_study

MEASURED = ("outcome", "success", "time_s", "asv_path_m", "auv_path_m", "min_clearance_m", "levels_used",
            "time_outside_safe_s", "reward", "auv_time_outside_safe_s", "collision_with", "min_wall_clearance_m")


def _measured(rec: dict) -> dict:
    return {k: rec[k] for k in MEASURED}


def test_an_evaluate_record_replays_to_itself(tmp_path: Path) -> None:
    ev = evaluation.evaluate(["dog_walking", "random"], ["random:1", "case2"], episodes=3, seed=40, noise=True,
                             progress=False)
    for rec in ev.episodes:
        again = replay.from_record(json.loads(json.dumps(rec))).run(keep_trace=False).summary()
        assert _measured(again) == _measured(rec), rec["replay"]


def test_a_study_record_with_overrides_replays_to_itself() -> None:
    study = parse_study({"families": ["random:1-2"], "episodes": 2, "seed": 11, "variants": [
        {"name": "odd", "policy": "dog_walking", "without": ["avoidance_memory"], "config": {"t_o": 2.0},
         "env": {"sensor_noise": True, "noise_scale": 2.0, "current": [0.05, 0.0, 0.0]}},
        {"name": "base", "policy": "ibvs", "env": {"safe_area": [0.3, 0.333]}}]})
    result = run_study(study, progress=False)
    for rec in result.episodes:
        again = replay.from_record(json.loads(json.dumps(rec))).run(keep_trace=False).summary()
        assert _measured(again) == _measured(rec), rec["variant"]


def test_show_tank_k_is_evaluates_episode_k() -> None:
    ev = evaluation.evaluate(["dog_walking"], ["random:1"], episodes=3, seed=5, progress=False)
    ep = replay.from_family("dog_walking", "random:1", 2, 5, False)
    assert _measured(ep.run(keep_trace=False).summary()) == _measured(ev.episodes[2])


def test_cli_show_from_a_record_and_bad_requests(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run.json"
    assert cli.main(["evaluate", "--policy", "random", "--scenario", "random:1", "--episodes", "2", "--seed", "3",
                     "--json", str(out)]) == 0
    capsys.readouterr()
    png = tmp_path / "ep1.png"
    assert cli.main(["show", "--from", str(out), "--episode", "1", "--out", str(png)]) == 0
    line = capsys.readouterr().out
    record = json.loads(out.read_text())["episodes"][1]
    assert png.read_bytes()[:4] == b"\x89PNG" and record["outcome"] in line
    assert "random on random:1 tank 1," in line  # titled with its tank, as show --scenario random:1 --tank 1 is
    for argv, needle in ((["show", "--from", str(out), "--out", str(png)], "needs --episode"),
                         (["show", "--from", str(out), "--episode", "9", "--out", str(png)], "0..1"),
                         (["show", "--from", str(tmp_path / "none.json"), "--episode", "0", "--out", str(png)],
                          "no such file"),
                         (["show", "--episode", "0", "--out", str(png)], "goes with --from")):
        assert cli.main(argv) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], (argv, err)


def test_exported_tank_evaluates_to_the_same_record(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    tank = tmp_path / "tank.yaml"
    assert cli.main(["scenarios", "--export", "random:1", "--index", "4", "--seed", "9", "--out", str(tank)]) == 0
    assert "--seed 13" in capsys.readouterr().out
    family = evaluation.evaluate(["dog_walking"], ["random:1"], episodes=5, seed=9, noise=True, progress=False)
    exported = evaluation.evaluate(["dog_walking"], [str(tank)], episodes=1, seed=13, noise=True, progress=False)
    assert _measured(exported.episodes[0]) == _measured(family.episodes[4])
    assert cli.main(["scenarios", "--export", "random:1"]) == 1  # --out missing
    assert "go together" in capsys.readouterr().err


def test_a_replay_that_differs_from_its_record_is_said(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """show --from compares the replay with the record: the same episode says nothing, a record from other
    code (here: edited) gets one warning naming what moved, and the figure is still drawn."""
    pytest.importorskip("matplotlib")
    js = tmp_path / "e.json"
    assert cli.main(["evaluate", "--policy", "ibvs", "--scenario", "case1", "--json", str(js)]) == 0
    capsys.readouterr()
    assert cli.main(["show", "--from", str(js), "--episode", "0", "--out", str(tmp_path / "same.png")]) == 0
    assert "warning" not in capsys.readouterr().err
    doc = json.loads(js.read_text())
    doc["episodes"][0]["time_s"] += 1.0
    js.write_text(json.dumps(doc))
    assert cli.main(["show", "--from", str(js), "--episode", "0", "--out", str(tmp_path / "moved.png")]) == 0
    warnings = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "time_s 39.7 -> 38.7" in warnings[0], warnings
    assert (tmp_path / "moved.png").stat().st_size > 0


def test_a_policy_given_as_a_path_is_recorded_absolute(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Replayed from another folder, a relative model path would name another file or none."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "m.zip").write_bytes(b"")
    (tmp_path / "team").mkdir()
    (tmp_path / "team" / "team.json").write_text("{}")
    assert replay.replay_policy("m.zip") == str(tmp_path / "m.zip")
    assert replay.replay_policy("team") == str(tmp_path / "team")
    assert replay.replay_policy("team:auv:ibvs") == f"{tmp_path / 'team'}:auv:ibvs"
    assert replay.replay_policy("dog_walking") == "dog_walking"
    info = replay.replay_info("case1", "case1", 0, 0, {"policy": "m.zip", "without": [], "config": {}, "env": {}})
    assert info["variant"]["policy"] == str(tmp_path / "m.zip")
