"""A run's ``config.json`` read back (``train --resume``, ``evaluate --policy``): a damaged or edited one is
refused in one line naming the file and what is wrong (a list, a null, a wrong type gave tracebacks), a
team run without one is refused (it ran in the ``ideal`` preset, silently), and ``train``'s notes never
come before a refusal. Nothing here trains or starts Ray.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from dogwalk import cli
from dogwalk_baselines.rl.run_config import SEED_MAX
from dogwalk_baselines.rl.sb3 import TrainConfig

REPO = Path(__file__).resolve().parents[2]


def _refusal(argv: list[str], capsys: pytest.CaptureFixture[str], status: int = 1) -> str:
    """The one stderr line of a refused command (the cold-cache notice aside)."""
    capsys.readouterr()
    assert cli.main(argv) == status
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if "compiling the simulator" not in ln]
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("text, needle", [
    ("[1]", "a TrainConfig is a JSON object of its fields, got list"),
    ('{"net_arch": null}', "field 'net_arch' must be a list, got null"),
    ('{"n_obstacles": 5}', "field 'n_obstacles' must be a list, got 5"),
    ('{"n_obstacles": [5]}', "n_obstacles must be (min, max), got (5,)"),
    ('{"scenarios": ["random", 3]}', "field 'scenarios' must be a list like [\"random\"]"),
    ('{"agent": "fish"}', "agent must be 'auv' or 'asv', got 'fish'"),
    ('{"seed": 5000000000}', f"seed must be an integer from 0 to {2**32 - 1}"),
    ("{", "is not a readable JSON file (Expecting property name"),
])
def test_a_damaged_sb3_config_is_named_in_one_line_on_resume(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                             text: str, needle: str) -> None:
    pytest.importorskip("stable_baselines3")
    (tmp_path / "config.json").write_text(text)
    line = _refusal(["train", "--resume", str(tmp_path), "--timesteps", "5000"], capsys)
    assert str(tmp_path / "config.json") in line and needle in line, line


@pytest.mark.parametrize("edit, needle", [
    ({"hidden": None}, "field 'hidden' must be a list, got null"),
    ({"epochs": 2.5}, "field 'epochs' must be an integer, got 2.5"),
    ({"preset": "weird"}, "preset must be one of 'ideal', 'honest', got 'weird'"),
])
def test_a_damaged_team_config_is_named_in_one_line_on_resume(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                              edit: dict, needle: str) -> None:
    pytest.importorskip("ray.rllib")
    from dogwalk_baselines.rllib.train import TeamTrainConfig

    (tmp_path / "team.json").write_text("{}")
    (tmp_path / "config.json").write_text(json.dumps({**TeamTrainConfig().to_json(), **edit}))
    line = _refusal(["train", "--resume", str(tmp_path), "--timesteps", "5000"], capsys)
    assert str(tmp_path / "config.json") in line and needle in line, line


@pytest.mark.parametrize("team_json", [True, False])
def test_a_team_resume_with_no_checkpoint_prints_no_note_first(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                              team_json: bool) -> None:
    """--timesteps 10 is not a whole PPO batch: that note came before the refusal, two lines for one. A
    team run stopped before its first checkpoint has no team.json: it was read as an SB3 run's folder."""
    pytest.importorskip("ray.rllib")
    from dogwalk_baselines.rllib.train import TeamTrainConfig

    if team_json:
        (tmp_path / "team.json").write_text("{}")
    (tmp_path / "config.json").write_text(json.dumps(TeamTrainConfig().to_json()))
    line = _refusal(["train", "--resume", str(tmp_path), "--timesteps", "10"], capsys)
    assert "cannot resume: no checkpoints in" in line, line


@pytest.mark.parametrize("damage, needle", [
    ("{", "config.json is not a training config (JSON: Expecting property name"),
    ("[1]", "config.json is not a training config: a JSON object of the run's settings, got list"),
    ('{"preset": "weird"}', "config.json: preset must be one of 'ideal', 'honest', got 'weird'"),
    (None, "no config.json in the team run"),
])
def test_a_team_run_without_a_sound_config_is_refused_not_run_in_ideal(tmp_path: Path, damage: str | None,
                                                                      needle: str,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    """The preset is read from config.json: a missing or broken one fell back to ``ideal`` and the team
    ran there, status 0, beside the intact copy's ``honest`` row."""
    team = tmp_path / "team"
    shutil.copytree(REPO / "policies" / "learned_team_mappo", team)
    if damage is None:
        (team / "config.json").unlink()
    else:
        (team / "config.json").write_text(damage)
    line = _refusal(["evaluate", "--policy", str(team), "--scenario", "case1"], capsys)
    assert needle in line, line


@pytest.mark.parametrize("edit, needle", [
    ({"agent": "fish"}, "config.json: agent must be one of 'asv', 'auv', got 'fish'"),
    ({"algo": "dqn"}, "config.json: algo must be one of 'ppo', 'sac', got 'dqn'"),
    ({"preset": "weird"}, "config.json: preset must be one of 'ideal', 'honest', got 'weird'"),
])
def test_an_edited_model_config_is_named_with_its_file(tmp_path: Path, edit: dict, needle: str,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown agent reached the env as a KeyError, quoted; an unknown preset named no file."""
    pytest.importorskip("stable_baselines3")
    model = tmp_path / "m"
    shutil.copytree(REPO / "policies" / "learned_auv", model)
    config = json.loads((model / "config.json").read_text())
    (model / "config.json").write_text(json.dumps({**config, **edit}))
    line = _refusal(["evaluate", "--policy", str(model / "model.zip"), "--scenario", "case1"], capsys)
    assert needle in line and '"' not in line, line


def test_a_damaged_zip_is_named_without_sb3_s_own_error_prefix(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("stable_baselines3")
    model = tmp_path / "m"
    shutil.copytree(REPO / "policies" / "learned_auv", model)
    (model / "model.zip").write_bytes((REPO / "policies" / "learned_auv" / "model.zip").read_bytes()[:500])
    line = _refusal(["evaluate", "--policy", str(model / "model.zip"), "--scenario", "case1"], capsys)
    assert line.endswith(f"cannot load the learned policy {str(model / 'model.zip')!r}: the file "
                         f"{model / 'model.zip'} wasn't a zip-file"), line


def test_train_seed_is_bounded_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """numpy's seeds stop at 2**32 and env i gets seed + i: a larger one failed after the run's start, in
    numpy's words, not naming --seed."""
    line = _refusal(["train", "--seed", str(SEED_MAX + 1), "--out", str(tmp_path / "r")], capsys, status=2)
    assert f"argument --seed: must be an integer from 0 to {SEED_MAX}" in line, line
    with pytest.raises(ValueError, match="seed must be an integer from 0"):
        TrainConfig(seed=-1)
    assert TrainConfig(seed=SEED_MAX + 1).seed == 2**31  # a run saved with one (it trained) still resumes
    assert not (tmp_path / "r").exists()


def test_ray_auto_is_checked_where_ray_would_look(monkeypatch: pytest.MonkeyPatch) -> None:
    """``--ray auto`` with no local cluster is refused before any note (Ray's own message, after two of
    ours and its own warning, named its --address flag); one that no longer answers is refused too."""
    services = pytest.importorskip("ray._private.services")
    from dogwalk_baselines.ray_cluster import check_reachable

    monkeypatch.delenv("RAY_ADDRESS", raising=False)

    def none(address: str) -> str:
        raise ConnectionError("Could not find any running Ray instance.")

    monkeypatch.setattr(services, "canonicalize_bootstrap_address_or_die", none)
    with pytest.raises(ConnectionError, match=r"--ray auto: no Ray cluster runs on this machine; start one"):
        check_reachable("auto")
    monkeypatch.setattr(services, "canonicalize_bootstrap_address_or_die", lambda address: "127.0.0.1:1")
    answers = r"--ray auto \(the cluster `ray start --head` recorded here, 127.0.0.1:1\): no Ray cluster answers"
    with pytest.raises(ConnectionError, match=answers):
        check_reachable("auto")
    # With RAY_ADDRESS set, ray.init's auto is that address (a ray:// client one too), not the local record.
    for env in ("127.0.0.1:1", "ray://127.0.0.1:1"):
        monkeypatch.setenv("RAY_ADDRESS", env)
        with pytest.raises(ConnectionError, match=rf"--ray auto \(RAY_ADDRESS={env}\): no Ray cluster answers"):
            check_reachable("auto")
    for env in ("local", "not an address"):  # Ray's own to resolve: passed on
        monkeypatch.setenv("RAY_ADDRESS", env)
        check_reachable("auto")


@pytest.mark.parametrize("value, hint", [
    ("learned_team:AUV", "(learned_team is a team run: :auv or :asv may follow it, then an optional :PARTNER)"),
    ("learned_team:auv:ibvs:x", "(learned_team is a team run: :auv or :asv may follow it"),
    (".", "(a folder with no team.json: not a team run)"),
])
def test_a_malformed_team_policy_is_named_as_one(value: str, hint: str, capsys: pytest.CaptureFixture[str]) -> None:
    """The message spoke of model files only, never of team runs or their RUN_DIR:agent form."""
    line = _refusal(["evaluate", "--policy", value, "--scenario", "case1"], capsys)
    assert f"unknown policy {value!r} {hint}" in line, line
    assert line.endswith("or a team run's folder (RUN_DIR, RUN_DIR:auv, RUN_DIR:asv:PARTNER)"), line
