"""`dogwalk train --algo ippo|mappo` end to end, CI-sized (skipped without ray[rllib]): train, checkpoint,
resume and evaluate the team (both learned, and the mixed pairs), in this process and against a local
Ray cluster the test starts. No timing assertions.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("ray.rllib", reason="needs ray[rllib]: pip install \"ray[rllib]==2.60.0\" (pins gymnasium 1.2.2)")
pytest.importorskip("torch", reason="needs torch (the rl extra)")

from dogwalk import registry  # noqa: E402
from dogwalk.cli import main  # noqa: E402
from dogwalk_env.layout import OBSERVATIONS  # noqa: E402
from dogwalk_policies.learned_team import TEAM_FILE, parse_team  # noqa: E402

#: One train iteration is 16 tanks x 128 steps = 2,048 env steps.
TRAIN = ["--scenario", "case1", "--envs", "16", "--eval-every", "2048", "--eval-episodes", "2", "--seed", "3"]


def _train(out: Path, algo: str, timesteps: int, *extra: str) -> None:
    assert main(["train", "--algo", algo, *TRAIN, "--timesteps", str(timesteps), "--out", str(out), *extra]) == 0


def _check_run(out: Path, algo: str, steps: list[int]) -> None:
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["algo"] == algo and cfg["scenarios"] == ["case1"] and cfg["seed"] == 3
    meta = json.loads((out / TEAM_FILE).read_text())
    assert meta["algo"] == algo and meta["checkpoint"] == f"checkpoints/step_{steps[-1]}"
    assert set(meta["observation_bounds"]) == {"asv", "auv"}
    for a in ("asv", "auv"):  # the fields each module reads, by name, and their bounds' sizes
        assert meta["observation_fields"][a] == list(OBSERVATIONS[a].names)
        assert len(meta["observation_bounds"][a][0]) == OBSERVATIONS[a].size
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [int(r["timesteps"]) for r in rows] == steps
    for r in rows:
        assert 0.0 <= float(r["eval_success_rate"]) <= 1.0
        assert float(r["wall_s"]) > 0
    assert [p.name for p in sorted((out / "checkpoints").iterdir())] == sorted(f"step_{s}" for s in steps)
    pytest.importorskip("matplotlib")
    assert (out / "learning_curve.png").stat().st_size > 0


def _evaluate(out: Path, tmp_path: Path) -> None:
    """Both robots learned and the two mixed pairs, in the evaluate schema."""
    report = tmp_path / f"{out.name}.json"
    policies = [str(out), f"{out}:auv", f"{out}:asv:ibvs"]
    args = ["evaluate", "--scenario", "case1", "--episodes", "2", "--json", str(report)]
    assert main([*args, *[x for p in policies for x in ("--policy", p)]]) == 0
    data = json.loads(report.read_text())
    assert [row["policy"] for row in data["summary"]] == policies
    assert {"success_rate", "success_ci95", "collision_rate", "timeout_rate"} <= set(data["summary"][0])
    assert len(data["episodes"]) == 6 and all(e["outcome"] in ("success", "collision", "formation_broken", "timeout")
                                              for e in data["episodes"])


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ippo", "mappo"])
def test_train_resume_evaluate_in_process(algo: str, tmp_path: Path, capfd: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    from dogwalk_baselines.rl.sb3 import resume_seed
    from dogwalk_baselines.rllib import config as rl_config

    seeds: list[int | None] = []  # RLlib's seed of each run: a resume draws new tanks and noise
    ppo_config = rl_config.ppo_config
    monkeypatch.setattr(rl_config, "ppo_config", lambda *a, **k: seeds.append(k["seed"]) or ppo_config(*a, **k))
    out = tmp_path / algo
    _train(out, algo, 2048)
    err = capfd.readouterr().err  # RLlib's notices that say nothing about the run are not shown
    assert "Install gputil" not in err and "RLModule(config=" not in err and "new API stack" not in err, err
    assert "deprecated" not in err, err  # the config's own calls are RLlib 2.60's current ones
    _check_run(out, algo, [2048])
    assert main(["train", "--resume", str(out), "--timesteps", "4096"]) == 0  # the saved config; new total
    _check_run(out, algo, [2048, 4096])
    assert seeds == [3, resume_seed(3, 2048)]
    config = (out / "config.json").read_bytes()
    assert main(["train", "--resume", str(out), "--timesteps", "4096"]) == 1  # nothing left to train: refused
    assert (out / "config.json").read_bytes() == config
    _check_run(out, algo, [2048, 4096])
    spec = registry.get(str(out))
    assert spec.compiled_batch and spec.name == f"{algo}:{out}"
    assert parse_team(f"{out}:auv") == (str(out), ("auv",), "dog_walking")
    _evaluate(out, tmp_path)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def ray_cluster(tmp_path_factory: pytest.TempPathFactory):
    """A one-node cluster of its own: `ray start --head --num-cpus 2 --disable-usage-stats --block`, stopped
    by ending that process (`ray stop` would stop every Ray on the machine, other users' too)."""
    ray_cli = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
    if not Path(ray_cli).exists():
        pytest.skip("the ray command is not installed (ray[rllib])")
    port = _free_port()
    temp = Path("/tmp") / f"dwray{os.getpid()}"  # short: Ray's socket paths live under it
    log = tmp_path_factory.mktemp("ray") / "ray.log"
    with log.open("w") as fh:
        head = subprocess.Popen([ray_cli, "start", "--head", "--num-cpus", "2", "--disable-usage-stats", "--port",
                                 str(port), "--include-dashboard", "false", "--temp-dir", str(temp), "--block"],
                                stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while "Ray runtime started" not in log.read_text():
            if head.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"ray start failed:\n{log.read_text()[-2000:]}")
            time.sleep(0.5)
        yield f"127.0.0.1:{port}"
    finally:
        head.send_signal(signal.SIGTERM)
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
        shutil.rmtree(temp, ignore_errors=True)


@pytest.mark.slow
def test_train_resume_evaluate_on_a_ray_cluster(ray_cluster: str, tmp_path: Path) -> None:
    import ray

    out = tmp_path / "mappo_cluster"
    _train(out, "mappo", 2048, "--ray", ray_cluster, "--runners", "1")
    _check_run(out, "mappo", [2048])
    assert not ray.is_initialized()  # the driver left the cluster
    assert main(["train", "--resume", str(out), "--timesteps", "4096", "--ray", ray_cluster]) == 0
    _check_run(out, "mappo", [2048, 4096])
    _evaluate(out, tmp_path)


def _module_weights(out: Path, step: int) -> dict[str, dict]:
    import pickle

    root = out / "checkpoints" / f"step_{step}" / "learner_group" / "learner" / "rl_module"
    return {a: pickle.loads((root / a / "module_state.pkl").read_bytes()) for a in ("asv", "auv")}


@pytest.mark.slow
def test_a_seeded_team_run_repeats_whatever_python_s_hash_seed(tmp_path: Path) -> None:
    """The same command in two processes whose string hashing differs gives the same weights and curve
    (RLlib ordered the modules by a set, then by its batch's dict: the two robots swapped their initial
    weights and their minibatch shuffles, so a run gave one of two results)."""
    import numpy as np

    runs = []
    for hash_seed in ("0", "4"):  # two seeds that ordered {'asv', 'auv'} differently
        out = tmp_path / f"hash{hash_seed}"
        args = ["train", "--algo", "ippo", "--scenario", "case1", "--envs", "4", "--timesteps", "512",
                "--eval-every", "512", "--eval-episodes", "1", "--seed", "3", "--out", str(out)]
        subprocess.run([sys.executable, "-c", f"from dogwalk.cli import main; raise SystemExit(main({args!r}))"],
                       check=True, env={**os.environ, "PYTHONHASHSEED": hash_seed}, capture_output=True, timeout=600)
        runs.append(out)
    curves = [[{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader((o / "learning_curve.csv").open())]
              for o in runs]
    assert curves[0] == curves[1]
    first, second = (_module_weights(o, 512) for o in runs)
    for agent in ("asv", "auv"):
        assert list(first[agent]) == list(second[agent])
        for name, value in first[agent].items():
            np.testing.assert_array_equal(np.asarray(value), np.asarray(second[agent][name]), err_msg=f"{agent} {name}")
