"""`dogwalk train`'s output folder: a new run refuses a folder that holds anything (an earlier run's model,
curve and checkpoints stay as they were, byte for byte), a run refused for its settings leaves no folder (or
an empty one empty), a resumed run still continues in its own folder, and the files are written whole.
SB3 runs are CI-sized (one 32-step rollout); the RLlib checks fail before Ray starts. No timing assertions.
"""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("stable_baselines3")

from dogwalk_baselines.rl.sb3 import TrainConfig, train, write_whole  # noqa: E402
from tests.helpers import write_short_scenario  # noqa: E402

#: One PPO rollout of 2 tanks x 16 steps, evaluated once on a short tank.
TINY = {"n_envs": 2, "n_steps": 16, "batch_size": 16, "eval_every": 32, "eval_episodes": 1}


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (relative path -> bytes)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished 32-step SB3 run, trained into a folder that existed empty (copy it before changing it)."""
    base = tmp_path_factory.mktemp("trained")
    short = write_short_scenario(base, 2.0)
    (base / "run").mkdir()  # an empty folder is a new run's to use
    return train(TrainConfig(scenarios=(short,), timesteps=32, out=str(base / "run"), **TINY))


@pytest.fixture
def run(trained: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(trained, copy)
    return copy


# ----------------------------------------------------------------------------------------------- SB3
def test_new_run_into_a_run_folder_is_refused_and_changes_nothing(run: Path) -> None:
    before = _snapshot(run)
    assert {"config.json", "model.zip", "learning_curve.csv", "checkpoints/step_32.zip"} <= set(before)
    # The audit's case: bad settings and another agent/algorithm into the old run's folder...
    refused = rf"{re.escape(str(run))} already exists and is not empty.*--resume {re.escape(str(run))}"
    with pytest.raises(FileExistsError, match=refused):
        train(TrainConfig(agent="asv", algo="sac", n_obstacles=(0, 50), out=str(run)))
    # ...and a run that would succeed: it must not replace the model or append to the curve either.
    short = write_short_scenario(run.parent, 2.0)
    with pytest.raises(FileExistsError, match="already exists and is not empty"):
        train(TrainConfig(scenarios=(short,), timesteps=32, out=str(run), **TINY))
    assert _snapshot(run) == before


def test_new_run_refuses_any_non_empty_folder_and_a_file(tmp_path: Path) -> None:
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "readme.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="pass a new folder as --out"):
        train(TrainConfig(timesteps=32, out=str(notes), **TINY))
    assert _snapshot(notes) == {"readme.txt": b"mine"}
    afile = tmp_path / "afile"
    afile.write_text("mine")
    with pytest.raises(NotADirectoryError, match=f"{re.escape(str(afile))} is a file"):
        train(TrainConfig(timesteps=32, out=str(afile), **TINY))
    assert afile.read_text() == "mine"


@pytest.mark.parametrize("vec_env", ["batched", "dummy"])
def test_bad_settings_leave_no_folder(tmp_path: Path, vec_env: str) -> None:
    """The env refuses 50 obstacles when the venv is built: by then nothing may have been written."""
    fresh = tmp_path / "fresh" / "run"
    with pytest.raises(ValueError, match=r"random_obstacles must be .*got \(0, 50\)"):
        train(TrainConfig(n_obstacles=(0, 50), vec_env=vec_env, timesteps=32, out=str(fresh), **TINY))
    assert not (tmp_path / "fresh").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="random_obstacles must be"):
        train(TrainConfig(n_obstacles=(0, 50), vec_env=vec_env, timesteps=32, out=str(empty), **TINY))
    assert list(empty.iterdir()) == []


def test_resume_continues_the_run_in_its_own_folder(run: Path) -> None:
    rows = list(csv.DictReader((run / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [32]
    out = train(TrainConfig(timesteps=64), resume=run)  # a non-empty folder, named by --resume: allowed
    assert out == run
    rows = list(csv.DictReader((run / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == [32, 64]  # its own curve, continued
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["step_32.zip", "step_64.zip"]
    assert json.loads((run / "config.json").read_text())["timesteps"] == 64
    assert [p.name for p in run.rglob(".*")] == []  # no temporary files left beside the outputs


def test_a_resume_draws_new_tanks_and_noise(run: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The resumed run's envs are seeded from the run's seed and the steps trained (the run's own seed
    replayed the tanks and noise of its start at every resume); the same for every resume from there."""
    from dogwalk_baselines.rl.sb3 import resume_seed
    from dogwalk_baselines.rl.vec_env import DogWalkVecEnv

    seeds: list[Any] = []
    reset = DogWalkVecEnv.reset

    def recording(self: DogWalkVecEnv) -> Any:
        seeds.append(self._batch_seed)
        return reset(self)

    monkeypatch.setattr(DogWalkVecEnv, "reset", recording)
    before = _snapshot(run)
    train(TrainConfig(timesteps=64), resume=run)
    assert seeds[0] == resume_seed(0, 32) != 0
    again = run.parent / "again"
    for name, data in before.items():  # the run as it was, resumed a second time: the same new seed
        (again / name).parent.mkdir(parents=True, exist_ok=True)
        (again / name).write_bytes(data)
    seeds.clear()
    train(TrainConfig(timesteps=64), resume=again)
    assert seeds[0] == resume_seed(0, 32)


def test_the_learning_curve_is_written_as_png_and_vector_pdf(run: Path) -> None:
    assert (run / "learning_curve.png").read_bytes().startswith(b"\x89PNG")
    pdf = (run / "learning_curve.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and b"/FontFile2" in pdf  # fonts embedded as TrueType: text stays text


def test_the_final_evaluation_just_past_the_last_periodic_one_is_marked(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """The run's last evaluation, after the final update, 7,328 steps past the 1.5 M one, has its own
    legend entry (two close dots read as one evaluation drawn twice), hollow over the periodic dot; evenly
    spaced ones get none; a run of one periodic evaluation and a close final one too."""
    pytest.importorskip("matplotlib")
    import matplotlib.figure

    from dogwalk_baselines.rl.sb3 import plot_learning_curve

    figures = []
    real = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda fig, *a, **k: figures.append(fig) or real(fig, *a, **k))
    for name, steps in (("close", (1_300_000, 1_400_000, 1_500_000, 1_507_328)), ("even", (100, 200, 300)),
                        ("two", (100_000, 101_184))):
        csv_path = tmp_path / f"{name}.csv"
        csv_path.write_text("timesteps,wall_s,eval_success_rate,eval_return,eval_length\n"
                            + "".join(f"{s},1.0,0.5,1.0,100\n" for s in steps))
        assert plot_learning_curve(csv_path, tmp_path / f"{name}.png")
    labels = [[t.get_text() for t in fig.axes[0].get_legend().get_texts()] for fig in figures[::2]]
    assert labels == [["held-out success rate", "after the final update (1,507,328 steps)"],
                      ["held-out success rate"], ["held-out success rate", "after the final update (101,184 steps)"]]
    # The periodic dot beside the final one stays drawn (the same value would hide under a filled marker).
    line, final = figures[0].axes[0].get_lines()[:2]
    assert list(line.get_markevery()) == [0, 1, 2] and final.get_markerfacecolor() == "none"


def test_checkpoints_hold_their_rollouts_update(run: Path) -> None:
    """The checkpoint at a rollout's end is taken after that rollout's update, and a resume goes on from it."""
    ppo = pytest.importorskip("stable_baselines3").PPO
    epochs = ppo.load(run / "model.zip", device="cpu").n_epochs
    assert ppo.load(run / "checkpoints" / "step_32.zip", device="cpu")._n_updates == epochs  # one rollout: one update
    assert ppo.load(run / "model.zip", device="cpu")._n_updates == epochs
    train(TrainConfig(timesteps=64), resume=run)
    for name in ("checkpoints/step_64.zip", "model.zip"):
        assert ppo.load(run / name, device="cpu")._n_updates == 2 * epochs, name


def test_resume_without_timesteps_goes_on_to_the_runs_own_total(run: Path) -> None:
    """An interrupted run (its config asks for 64 steps, its last checkpoint is at 32): --resume alone goes
    on to 64, not to --timesteps's default of 200,000; a finished run is refused, naming --timesteps."""
    from dogwalk.cli import main

    config = json.loads((run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps({**config, "timesteps": 64}))
    assert main(["train", "--resume", str(run)]) == 0
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["step_32.zip", "step_64.zip"]
    assert json.loads((run / "config.json").read_text())["timesteps"] == 64
    assert main(["train", "--resume", str(run)]) == 1  # done: a new total is needed


def test_each_evaluation_prints_a_line(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Off a terminal (no progress bar) a run says how it goes, one line per held-out evaluation, as team
    runs do (a run logged to a file sat silent until its end)."""
    train(TrainConfig(timesteps=64), resume=run)
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and re.fullmatch(r"ppo auv step 64: held-out success \d\.\d\d, return -?\d+\.\d\d "
                                            r"\(\d+ s\)", lines[0]), lines


def test_an_interrupted_train_names_the_folder_to_resume(run: Path, monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    from dogwalk import cli

    def stopped(args: object) -> int:
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_train", stopped)
    assert cli.main(["train", "--resume", str(run)]) == 130
    err = capsys.readouterr().err.strip()
    assert err == f"dogwalk train: interrupted; its checkpoints stay in {run}: go on with dogwalk train --resume {run} " \
                  "(to its own total)"


@pytest.mark.parametrize("total", [32, 16])
def test_resume_to_a_total_already_trained_is_refused_and_changes_nothing(run: Path, total: int,
                                                                          capsys: pytest.CaptureFixture[str]) -> None:
    from dogwalk.cli import main

    before = _snapshot(run)
    with pytest.raises(ValueError, match=rf"{re.escape(str(run))} has trained 32 steps, not fewer than the total of "
                                         rf"{total} .*give --timesteps N above 32 to train on"):
        train(TrainConfig(timesteps=total), resume=run)
    assert main(["train", "--resume", str(run), "--timesteps", str(total)]) == 1
    err = capsys.readouterr().err
    assert "give --timesteps N above 32" in err and "Traceback" not in err and err.count("\n") == 1, err
    assert _snapshot(run) == before  # config.json keeps its total, the curve gains no row


def test_a_trained_models_records_replay_and_it_runs_in_a_study(run: Path, tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    """evaluate --policy RUN/model.zip writes records that show --from replays (the study variant check
    took registered names only), and a study names the model as evaluate does."""
    from dogwalk.cli import main

    short = write_short_scenario(tmp_path, 2.0)
    model = str(run / "model.zip")
    report = tmp_path / "ev.json"
    assert main(["evaluate", "--policy", model, "--scenario", short, "--episodes", "2", "--json", str(report)]) == 0
    capsys.readouterr()
    assert main(["show", "--from", str(report), "--episode", "1", "--out", str(tmp_path / "ep.png")]) == 0
    assert "warning" not in capsys.readouterr().err  # the replay gave the record's values
    spec = tmp_path / "study.yaml"
    spec.write_text(f"families: [{short}]\nepisodes: 1\nvariants: [{{policy: {model}}}]\n")
    assert main(["study", str(spec), "--out", str(tmp_path / "st"), "--no-figures"]) == 0
    rec = json.loads((tmp_path / "st" / "study.json").read_text())["episodes"][0]
    assert rec["replay"]["variant"]["policy"] == model
    spec.write_text(f"families: [{short}]\nepisodes: 1\nvariants: [{{policy: {tmp_path / 'gone.zip'}}}]\n")
    assert main(["study", str(spec), "--out", str(tmp_path / "st2")]) == 1
    assert "or the path of a trained model.zip or team run folder that exists" in capsys.readouterr().err


def test_write_whole_keeps_the_old_file_when_the_write_fails(tmp_path: Path) -> None:
    target = tmp_path / "model.zip"
    target.write_bytes(b"old")

    def half(tmp: Path) -> None:
        tmp.write_bytes(b"ne")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_whole(target, half)
    assert _snapshot(tmp_path) == {"model.zip": b"old"}
    write_whole(target, lambda tmp: tmp.write_bytes(b"new"))
    assert _snapshot(tmp_path) == {"model.zip": b"new"}


def test_cli_refusal_is_one_line(run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from dogwalk.cli import main

    before = _snapshot(run)
    args = ["--timesteps", "32", "--envs", "2", "--eval-every", "32", "--eval-episodes", "1", "--out", str(run)]
    assert main(["train", "--agent", "asv", "--algo", "sac", *args]) == 1  # good settings: the folder refuses
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{run} already exists and is not empty" in err, err
    assert f"--resume {run}" in err and "Traceback" not in err
    assert _snapshot(run) == before


# --------------------------------------------------------------------------------------------- RLlib
def _rllib_train() -> Any:
    """dogwalk_baselines.rllib.train (the test skips without ray[rllib])."""
    pytest.importorskip("ray.rllib", reason="needs ray[rllib]")
    from dogwalk_baselines.rllib import train as rllib_train

    return rllib_train


def test_team_run_refuses_a_non_empty_folder_before_ray(tmp_path: Path) -> None:
    rl = _rllib_train()
    import ray
    out = tmp_path / "team"
    (out / "checkpoints" / "step_2048").mkdir(parents=True)
    (out / "config.json").write_text('{"algo": "ippo"}')
    (out / "learning_curve.csv").write_text("timesteps\n2048\n")
    before = _snapshot(out)
    refused = rf"{re.escape(str(out))} already exists and is not empty.*--resume {re.escape(str(out))}"
    with pytest.raises(FileExistsError, match=refused):
        rl.train(rl.TeamTrainConfig(algo="mappo", n_obstacles=(0, 50), out=str(out)))
    assert _snapshot(out) == before and (out / "checkpoints" / "step_2048").is_dir()
    assert not ray.is_initialized()


def test_team_run_with_bad_settings_leaves_no_folder(tmp_path: Path) -> None:
    rl = _rllib_train()
    import ray
    fresh = tmp_path / "fresh" / "team"
    with pytest.raises(ValueError, match=r"random_obstacles must be .*got \(0, 50\)"):
        rl.train(rl.TeamTrainConfig(n_obstacles=(0, 50), out=str(fresh)))
    assert not (tmp_path / "fresh").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ValueError, match="random_obstacles must be"):
        rl.train(rl.TeamTrainConfig(n_obstacles=(0, 50), out=str(empty)))
    assert list(empty.iterdir()) == []
    assert not ray.is_initialized()


def test_a_damaged_model_is_named_in_one_line_by_show_from_and_study(run: Path, tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """Its zip whole, its weights garbage: evaluate named it; show --from and study printed tracebacks."""
    import subprocess
    import sys
    import zipfile

    from dogwalk.cli import main

    short = write_short_scenario(tmp_path, 2.0)
    folder = tmp_path / "dmg"
    shutil.copytree(run, folder)
    model = folder / "model.zip"
    report = tmp_path / "ev.json"
    assert main(["evaluate", "--policy", str(model), "--scenario", short, "--json", str(report)]) == 0
    with zipfile.ZipFile(model) as z:
        members = {name: z.read(name) for name in z.namelist()}
    with zipfile.ZipFile(model, "w") as z:
        for name, data in members.items():
            z.writestr(name, b"garbage" * 10 if name == "policy.pth" else data)
    capsys.readouterr()
    spec = tmp_path / "study.yaml"
    spec.write_text(f"families: [{short}]\nepisodes: 1\nvariants: [{{policy: {model}}}]\n")
    for argv in (["show", "--from", str(report), "--episode", "0", "--out", str(tmp_path / "x.png")],
                 ["study", str(spec), "--out", str(tmp_path / "st")]):
        # In a fresh process: this one holds the model loaded before the damage.
        done = subprocess.run([sys.executable, "-m", "dogwalk", *argv], capture_output=True, text=True, timeout=300)
        err = [ln for ln in done.stderr.strip().splitlines() if "compiling the simulator" not in ln]
        assert done.returncode == 1 and len(err) == 1, (argv, done.stderr)
        assert f"cannot load the learned policy {str(model)!r}" in err[0], (argv, err)
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "st").exists()
