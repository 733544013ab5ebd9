"""Tests for the ``dogwalk`` command line: end to end by subprocess, figures, animations, bad input.

Episodes run on a copy of the ``empty`` tank with a 4.8 s time limit (48 control steps) and the
``random`` policy or stand-ins registered here, so nothing depends on a good controller.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from dogwalk import animation, cli, plotting, registry
from dogwalk_env.config import EnvConfig
from dogwalk_env.scenarios import load, names
from dogwalk_policies.base import Controller, ControllerRecord, MultiAgentPolicy
from dogwalk_policies.spec import PolicySpec
from tests.helpers import episode, write_short_scenario

SHORT_LIMIT_S = 4.8  # s: 48 steps at dt = 0.1 s, not a whole number of animation frames
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
TIMEOUT_S = 120  # per subprocess, a cap on a hung run


class LevelController(Controller):
    """Zero velocity command; reports level 0 for the first 10 steps, then ``level``."""

    def __init__(self, agent, fields, dt, size, level):  # noqa: ANN001 -- test stand-in
        super().__init__(agent, fields, dt)
        self.size, self.level, self.k = size, level, 0

    def reset(self, seed=None):  # noqa: ANN001
        self.k = 0

    def act(self, observation):  # noqa: ANN001
        self.record = ControllerRecord(level=self.level if self.k >= 10 else 0,
                                       lam=1.0 if self.agent == "auv" else float("nan"),
                                       k_ratio=1.5 if self.agent == "asv" else float("nan"))
        self.k += 1
        return np.zeros(self.size, dtype=np.float32)


def _make_levels(env):  # noqa: ANN001
    levels = {"asv": 1, "auv": 2}
    return MultiAgentPolicy({a: LevelController(a, env.observation_fields(a), env.config.dt,
                                                env.action_space(a).shape[0], levels[a])
                             for a in env.possible_agents}, name="test_levels")


registry.register(PolicySpec("test_levels", _make_levels))


@pytest.fixture(scope="module")
def short_yaml(tmp_path_factory: pytest.TempPathFactory) -> str:
    return write_short_scenario(tmp_path_factory.mktemp("scenarios"), SHORT_LIMIT_S)


def _run(*args: str, module: bool = False) -> subprocess.CompletedProcess:
    exe = [sys.executable, "-m", "dogwalk"] if module else [str(Path(sys.executable).with_name("dogwalk"))]
    if not module and not Path(exe[0]).exists():
        exe = [sys.executable, "-m", "dogwalk"]
    return subprocess.run([*exe, *args], capture_output=True, text=True, timeout=TIMEOUT_S, check=False)


# --------------------------------------------------------------------------------------- end to end
def test_scenarios_lists_builtins() -> None:
    proc = _run("scenarios", module=True)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert [ln.split()[0] for ln in lines] == [*names(), "random"]


def test_evaluate_end_to_end(short_yaml: str, tmp_path: Path) -> None:
    out = tmp_path / "res.json"
    proc = _run("evaluate", "--policy", "random", "--scenario", "empty", "--scenario", short_yaml,
                "--episodes", "2", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == f"preset: {EnvConfig().preset}" and "success [95% CI]" in lines[1]
    rows = [ln.split()[:3] for ln in lines[3:5]]
    assert rows == [["random", "empty", "2"], ["random", "short", "2"]]
    assert all(ln.startswith("collisions (") for ln in lines[5:])  # at most the line saying what was hit
    assert "\r" not in proc.stderr and "ep/s" not in proc.stderr  # no progress bar: stderr is not a terminal
    doc = json.loads(out.read_text())
    assert set(doc) == {"meta", "episodes", "summary"}
    assert len(doc["episodes"]) == 4 and len(doc["summary"]) == 2
    ep = doc["episodes"][2]
    assert (ep["policy"], ep["scenario"], ep["seed"]) == ("random", "short", 0)
    assert ep["outcome"] in {"success", "collision", "formation_broken", "timeout"}
    assert ep["success"] == (ep["outcome"] == "success")
    assert 0 < ep["time_s"] <= SHORT_LIMIT_S + 1e-9
    assert isinstance(ep["levels_used"], list) and ep["noise"] is False
    # The record matches an in-process rollout of the same seed (episode 1 of seed 0 uses seed 1).
    direct = episode("random", short_yaml, seed=1).summary()
    rec = doc["episodes"][3]
    for key in ("outcome", "time_s", "asv_path_m", "auv_path_m", "min_clearance_m", "levels_used"):
        assert rec[key] == direct[key], key
    row = doc["summary"][1]
    n = row["episodes"]
    outcomes = [e["outcome"] for e in doc["episodes"][2:]]
    assert row["success_rate"] == pytest.approx(outcomes.count("success") / n)
    assert row["collision_rate"] == pytest.approx(outcomes.count("collision") / n)
    assert row["formation_break_rate"] == pytest.approx(outcomes.count("formation_broken") / n)
    assert row["timeout_rate"] == pytest.approx(outcomes.count("timeout") / n)
    lo, hi = row["success_ci95"]
    assert 0.0 <= lo <= row["success_rate"] <= hi <= 1.0


def test_workers_2_equals_workers_1(short_yaml: str, tmp_path: Path) -> None:
    docs = []
    for k in ("1", "2"):
        out = tmp_path / f"w{k}.json"
        proc = _run("evaluate", "--policy", "random", "--scenario", short_yaml, "--scenario", "random",
                    "--episodes", "3", "--seed", "4", "--noise", "--workers", k, "--json", str(out))
        assert proc.returncode == 0, proc.stderr
        docs.append(json.loads(out.read_text()))
    assert docs[0]["episodes"] == docs[1]["episodes"]
    assert docs[0]["summary"] == docs[1]["summary"]
    assert [e["seed"] for e in docs[0]["episodes"]] == [4, 5, 6, 4, 5, 6]
    assert all(e["noise"] for e in docs[0]["episodes"])


@pytest.mark.slow
def test_default_policies_end_to_end() -> None:
    proc = _run("evaluate", "--scenario", "case1", "--episodes", "1")
    assert proc.returncode == 0, proc.stderr
    rows = [ln.split()[:3] for ln in proc.stdout.splitlines()[3:]]
    assert rows == [["dog_walking", "case1", "1"], ["ibvs", "case1", "1"]]


# --------------------------------------------------------------------------------------- figures
def test_show_png(short_yaml: str, tmp_path: Path) -> None:
    out = tmp_path / "fig" / "episode.png"
    proc = _run("show", "--policy", "random", "--scenario", short_yaml, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    data = out.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    import matplotlib.image

    img = matplotlib.image.imread(str(out))
    assert img.shape[0] > 300 and img.shape[1] > 400
    assert img.shape[0] > img.shape[1]  # the time series sit beneath the top view
    assert float(np.std(img[..., :3])) > 0.05  # not a blank canvas


def test_show_gif_frames(short_yaml: str, tmp_path: Path) -> None:
    out = tmp_path / "anim.gif"
    proc = _run("show", "--policy", "random", "--scenario", short_yaml, "--seed", "2", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    import imageio.v3 as iio

    frames = iio.imread(out, index=None)
    # One frame at reset, one every FRAME_EVERY_S of simulated time, and the last step.
    steps = round(episode("random", short_yaml, seed=2).time_s / 0.1)
    every = round(animation.FRAME_EVERY_S / 0.1)
    assert frames.shape[0] == 1 + steps // every + (1 if steps % every else 0)
    assert frames.shape[0] >= 3
    assert frames.shape[2] == math.ceil(800 / animation.ANIMATION_SHRINK)  # the env's 800 px frames, shrunk
    assert not np.array_equal(frames[0], frames[-1])  # the robots moved / the clock advanced


def test_step_levels_and_episode_figure(short_yaml: str) -> None:
    res = episode("test_levels", short_yaml, seed=0)
    levels = plotting.step_levels(res)
    assert len(levels) == len(res.times) - 1
    assert levels[:10].tolist() == [0] * 10 and set(levels[10:].tolist()) == {2}  # max(ASV 1, AUV 2)
    fig = plotting.episode_figure(res, load(short_yaml))
    top = fig.axes[0]
    colours = [tuple(np.round(c[:3], 3)) for coll in top.collections for c in coll.get_colors()]
    import matplotlib.colors as mcolors

    purple = tuple(np.round(mcolors.to_rgb(plotting.LEVEL_COLOURS[2]), 3))
    green = tuple(np.round(mcolors.to_rgb(plotting.LEVEL_COLOURS[0]), 3))
    assert colours.count(purple) == 2 * (len(levels) - 10) and colours.count(green) == 2 * 10


def test_evaluate_plots_in_process(short_yaml: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    rc = cli.main(["evaluate", "--policy", "random", "--policy", "test_levels", "--scenario", short_yaml,
                   "--scenario", "empty", "--plots", str(tmp_path / "plots")])
    assert rc == 0
    for name in ("short", "empty"):
        assert (tmp_path / "plots" / f"{name}.png").read_bytes()[:8] == PNG_SIGNATURE
    assert "test_levels" in capsys.readouterr().out


def test_evaluate_notes_rows_whose_episodes_repeat_one_run(short_yaml: str, capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["evaluate", "--policy", "test_levels", "--scenario", short_yaml, "--episodes", "2"]) == 0
    err = capsys.readouterr().err
    assert "note: 1 row(s) repeat one run" in err and "test_levels on short" in err
    assert cli.main(["evaluate", "--policy", "random", "--scenario", short_yaml, "--episodes", "2"]) == 0
    assert "repeat one run" not in capsys.readouterr().err  # a seeded random policy differs per episode


# ------------------------------------------------------------------------------------- bad input
def _one_line_error(proc: subprocess.CompletedProcess, rc: int, *needles: str) -> None:
    assert proc.returncode == rc, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def test_bad_option_values() -> None:
    _one_line_error(_run("evaluate", "--episodes", "0"), 2, "--episodes", "'0'")
    _one_line_error(_run("evaluate", "--workers", "two"), 2, "--workers", "'two'")
    _one_line_error(_run("evaluate", "--bogus"), 2, "--bogus")
    _one_line_error(_run("show", "--policy", "random"), 2, "--out")


def test_bad_policy_and_scenario(tmp_path: Path) -> None:
    _one_line_error(_run("evaluate", "--policy", "nosuch", "--scenario", "empty"), 1,
                    "unknown policy 'nosuch'", "random", "dog_walking")
    missing = tmp_path / "missing.yaml"
    _one_line_error(_run("evaluate", "--policy", "random", "--scenario", str(missing)), 1, "not found", str(missing))
    _one_line_error(_run("evaluate", "--policy", "random", "--scenario", "nosuch"), 1, "unknown scenario 'nosuch'")
    bad = load("empty").to_dict()
    bad["obstacles"] = [{"shape": "cylinder", "x": 2.5, "y": 1.0, "radus": 0.2, "z_min": -2.5, "z_max": -0.9}]
    bad_file = tmp_path / "bad.yaml"
    bad_file.write_text(yaml.safe_dump(bad), encoding="utf-8")
    _one_line_error(_run("show", "--policy", "random", "--scenario", str(bad_file), "--out", str(tmp_path / "x.png")),
                    1, str(bad_file), "obstacles[0].radus")
    model = tmp_path / "agent.zip"
    model.write_bytes(b"PK")
    for command in (["evaluate"], ["show", "--out", str(tmp_path / "x.png")]):  # named alike by both
        _one_line_error(_run(*command, "--policy", str(model), "--scenario", "empty"), 1,
                        f"cannot load the learned policy {str(model)!r}")


def test_bad_outputs_in_process(tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    def err(argv: list[str]) -> str:
        assert cli.main(argv) == 1
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1
        return lines[0]

    assert ".png" in err(["show", "--policy", "random", "--scenario", "empty", "--out", str(tmp_path / "x.jpg")])
    if importlib.util.find_spec("imageio_ffmpeg") is None:
        assert "imageio-ffmpeg" in err(["show", "--policy", "random", "--out", str(tmp_path / "x.mp4")])
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)  # as if matplotlib were not installed
    msg = err(["show", "--policy", "random", "--scenario", "empty", "--out", str(tmp_path / "x.png")])
    assert 'pip install -e ".[viz]"' in msg
    assert not (tmp_path / "x.png").exists()
    assert cli.main(["--version"]) == 0


def test_output_paths_are_checked_before_the_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A bad --json / --plots / --out fails at once with one line, before any episode runs."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    cases = [
        (["evaluate", "--json", ""], "--json needs a file name"),
        (["evaluate", "--json", str(tmp_path)], "is a folder"),
        (["evaluate", "--json", str(blocker / "out.json")], "cannot write in"),
        (["evaluate", "--plots", str(blocker)], "is a file"),
        (["show", "--out", str(blocker / "x.gif")], "cannot write in"),
    ]
    for argv, needle in cases:
        assert cli.main(argv) == 1, argv
        captured = capsys.readouterr()
        assert captured.out == ""  # no table: nothing ran
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], (argv, lines)
    assert blocker.read_text() == "x"  # nothing written where it was refused


def test_options_that_conflict_or_do_nothing_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """An option the command would silently ignore, or one out of its range, fails at once with one line
    naming it, and nothing is written (no folder made for a run that is refused)."""
    record = tmp_path / "record.json"
    record.write_text("{}")
    used = tmp_path / "used"  # a run folder with something in it
    used.mkdir()
    (used / "config.json").write_text("{}")
    cases = [
        (["scenarios", "--index", "3"], 1, "takes no --index"),
        (["scenarios", "--export", "nope", "--out", str(tmp_path / "new" / "sub" / "x.yaml")], 1, "unknown scenario"),
        (["evaluate", "--plots-episodes", "all"], 1, "takes no --plots-episodes"),
        (["evaluate", "--plots-format", "pdf"], 1, "takes no --plots-format"),
        (["evaluate", "--json", str(tmp_path / "out.csv")], 1, "must end in .json"),
        (["evaluate", "--scenario", "nope", "--json", str(tmp_path / "new" / "x.json")], 1, "random family"),
        (["evaluate", "--episodes", "100001"], 2, "from 1 to 100000"),
        (["show", "--out", str(tmp_path / "a.gif"), "--dpi", "100"], 1, "takes no --dpi"),
        (["show", "--out", str(tmp_path / "a.png"), "--dpi", "5000"], 2, "from 1 to 1200"),
        (["show", "--from", str(record), "--episode", "0", "--seed", "3", "--noise", "--out", str(tmp_path / "a.png")],
         1, "takes no --seed, --noise"),
        (["show", "--from", str(record), "--episode", "0", "--policy", "dog_walking", "--out", str(tmp_path / "a.png")],
         1, "takes no --policy"),  # given, though it is the default
        (["train", "--resume", str(tmp_path / "run"), "--algo", "sac", "--timesteps", "10"], 1, "takes no --algo"),
        (["train", "--obstacles", "0", "50", "--out", str(tmp_path / "new")], 2,
         "--obstacles: must be an integer from 0 to 10, got '50'"),
        (["train", "--ray", "auto", "--out", str(tmp_path / "new")], 1, "takes no --ray"),
        (["train", "--algo", "mappo", "--agent", "asv", "--out", str(tmp_path / "new")], 1, "takes no --agent"),
        (["train", "--resume", str(tmp_path / "run"), "--runners", "2"], 1, "takes no --runners"),
        (["train", "--timesteps", "100", "--out", str(used)], 1, "not empty"),  # the error alone, no PPO note
        (["train", "--scenario", "random:2", "--out", str(tmp_path / "new")], 1,
         "train takes 'random' with --obstacles MIN MAX"),
        (["train", "--resume", str(record), "--timesteps", "10"], 1, "is not a run folder (no config.json in it"),
        (["train", "--algo", "mappo", "--learning-rate", "0", "--out", str(tmp_path / "new")], 2,
         "argument --learning-rate: must be a number in (0, 1), got '0'"),
        (["train", "--gamma", "nan", "--out", str(tmp_path / "new")], 2, "--gamma: must be a number in (0, 1)"),
        (["train", "--obstacles", "3", "1", "--out", str(tmp_path / "new")], 2, "MIN must be at most MAX, got 3 1"),
    ]
    for argv, code, needle in cases:
        assert cli.main(argv) == code, argv
        captured = capsys.readouterr()
        assert captured.out == ""
        lines = [ln for ln in captured.err.strip().splitlines() if "compiling the simulator" not in ln]
        assert len(lines) == 1 and needle in lines[0], (argv, lines)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json", "used"]
    assert [p.name for p in used.iterdir()] == ["config.json"]


def test_outputs_go_into_new_folders(tmp_path: Path) -> None:
    """The output checks make no folder, so each writer makes the ones it needs."""
    out = tmp_path / "new" / "sub" / "tank.yaml"
    assert cli.main(["scenarios", "--export", "random:1", "--out", str(out)]) == 0
    assert load(str(out)).name == "random_1_s0_k0"


def test_plots_of_labels_with_one_file_name_do_not_overwrite_each_other(tmp_path: Path) -> None:
    """'random:1' and a scenario named 'random_1' shorten to one file name: each gets its own figure."""
    pytest.importorskip("matplotlib")
    short = write_short_scenario(tmp_path, 2.0, name="random_1")
    out = tmp_path / "plots"
    assert cli.main(["evaluate", "--policy", "dog_walking", "--scenario", "random:1", "--scenario", short,
                     "--plots", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["random_1.png", "random_1_2.png"]


@pytest.mark.parametrize("workers", ["1", "2"])
def test_interrupted_evaluate_exits_130_and_keeps_finished_episodes(tmp_path: Path, workers: str) -> None:
    """SIGINT during a run: one line on stderr, exit 130, and the JSON holds only whole episodes, every
    episode the bar counted among them (with worker processes too: they stop at a step and hand back what
    ended; they once lost every chunk still running).

    The signal goes once the run's progress bar (shown: stderr is a terminal here) counts an ended
    episode, so the partial file is always there to check, whatever the machine's speed."""
    import fcntl
    import os
    import pty
    import re
    import select
    import signal
    import struct
    import termios

    out = tmp_path / "partial.json"
    exe = [str(Path(sys.executable).with_name("dogwalk"))]
    if not Path(exe[0]).exists():
        exe = [sys.executable, "-m", "dogwalk"]
    main_fd, tty_fd = pty.openpty()
    fcntl.ioctl(tty_fd, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # a new pty is 0 columns wide
    proc = subprocess.Popen([*exe, "evaluate", "--policy", "dog_walking", "--scenario", "random:1", "--episodes",
                             "2000", "--workers", workers, "--json", str(out)], stdout=subprocess.PIPE, stderr=tty_fd, text=True)
    os.close(tty_fd)
    err = b""

    def read_more() -> bool:
        nonlocal err
        ready, _, _ = select.select([main_fd], [], [], TIMEOUT_S)
        try:
            chunk = os.read(main_fd, 4096) if ready else b""
        except OSError:  # the terminal's other end closed: the process has exited
            chunk = b""
        err += chunk
        return bool(chunk)

    try:
        ended = 0
        while ended == 0:
            assert read_more(), f"no progress from dogwalk evaluate: {err.decode(errors='replace')}"
            counts = re.findall(rb"(\d+)/2000", err)
            ended = int(counts[-1]) if counts else 0
        proc.send_signal(signal.SIGINT)
        stdout, _ = proc.communicate(timeout=TIMEOUT_S)
        while read_more():
            pass
    finally:
        proc.kill()
        os.close(main_fd)
    text = err.decode(errors="replace")
    assert proc.returncode == 130, text
    # The terminal gets the bar's redraws (carriage returns, erase codes), the Ctrl-C's answer at once (the
    # stop waits for a step), then the one message.
    lines = [ln.strip() for ln in re.split(r"[\r\n]+", re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", text))]
    message = [ln for ln in lines if ln and not ln.startswith("episodes:")]
    assert stdout == "" and "Traceback" not in text
    assert len(message) == 2, message
    assert message[0].startswith("dogwalk evaluate: stopping after the current step") and str(out) in message[0]
    assert ("a worker still starting" in message[0]) == (workers == "2"), message
    assert "interrupted" in message[1] and "meta.partial = true" in message[1], message
    doc = json.loads(out.read_text())
    assert doc["meta"]["partial"] is True and ended <= len(doc["episodes"]) < 2000
    assert not list(tmp_path.glob(".*.tmp"))


def test_the_first_ctrl_c_is_answered_at_once_and_the_second_stops(capsys: pytest.CaptureFixture) -> None:
    """The first SIGINT sets the flag and prints the notice (the run may take a step, or a worker's start,
    to stop); a second raises KeyboardInterrupt; leaving restores the previous handler."""
    import os
    import signal

    from dogwalk.outputs import Interrupt

    before = signal.getsignal(signal.SIGINT)
    with Interrupt("stopping at the next step") as interrupt:
        assert not interrupt()
        os.kill(os.getpid(), signal.SIGINT)
        assert interrupt() and capsys.readouterr().err == "\nstopping at the next step\n"
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
        assert capsys.readouterr().err == ""  # the second says nothing: main's "interrupted" line follows
    assert signal.getsignal(signal.SIGINT) is before


def test_a_ray_address_where_nothing_answers_is_refused_at_once(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture) -> None:
    """ray.init retries a dead address for minutes; the commands refuse it before any work, in one line."""
    import socket

    with socket.socket() as s:  # a port nothing listens on: bound, then closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    spec = tmp_path / "tiny.yaml"
    spec.write_text("families: [case1]\nvariants: [{name: a}]\nepisodes: 1\n")
    cases = [(["study", str(spec), "--ray", f"127.0.0.1:{port}", "--no-figures", "--out", str(tmp_path / "s")],
              "no Ray cluster answers there"),
             (["study", str(spec), "--ray", "nonsense", "--out", str(tmp_path / "s")], "HOST:PORT"),
             (["train", "--algo", "mappo", "--ray", f"127.0.0.1:{port}", "--out", str(tmp_path / "t")],
              "no Ray cluster answers there")]
    for argv, needle in cases:
        assert cli.main(argv) == 1, argv
        lines = [ln for ln in capsys.readouterr().err.strip().splitlines() if "compiling the simulator" not in ln]
        assert len(lines) == 1 and needle in lines[0], (argv, lines)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.yaml"]


def _stand_in(config, resume=None, ray_address=None, warn=None) -> Path:
    """The team train, its checks passed: the notes are given the run's config, and nothing trains."""
    if warn is not None:
        warn(config)
    return Path(config.out)


def test_joining_a_cluster_without_runners_is_worth_a_warning(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture) -> None:
    """--ray with --runners 0 joins the cluster and then samples and learns in this process alone."""
    pytest.importorskip("ray.rllib")
    from dogwalk_baselines.rllib import train

    monkeypatch.setattr(train, "train", _stand_in)  # as if a cluster answered there: the address is train's to check
    for runners, warned in (("0", True), ("1", False)):
        argv = ["train", "--algo", "ippo", "--ray", "127.0.0.1:6379", "--runners", runners,
                "--out", str(tmp_path / f"r{runners}")]
        assert cli.main(argv) == 0
        err = capsys.readouterr().err
        assert ("warning: --ray joins the cluster, but with --runners 0 this process samples and learns alone"
                in err) is warned, err


def test_ray_auto_without_a_cluster_is_said_in_this_tool_s_words(monkeypatch: pytest.MonkeyPatch) -> None:
    """Ray's own refusal names its --address flag, which dogwalk does not have (CI runs a cluster, so
    Ray's init is stood in for)."""
    ray = pytest.importorskip("ray")
    from dogwalk_baselines.ray_cluster import init_ray

    def no_cluster(**kwargs: object) -> None:
        raise ConnectionError("Could not find any running Ray instance. Please specify the one to connect to by "
                              "setting `--address` flag or `RAY_ADDRESS` environment variable.")

    monkeypatch.setattr(ray, "init", no_cluster)
    with pytest.raises(ConnectionError, match=r"^--ray auto: no Ray cluster runs on this machine; start one with "
                                              r"`ray start --head`, or give a head's HOST:PORT$"):
        init_ray("auto")
    with pytest.raises(ConnectionError, match="^Could not find"):  # another address: Ray's own words
        init_ray("127.0.0.1:6379")


def test_a_team_total_that_is_not_whole_updates_is_worth_a_warning(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                   capsys: pytest.CaptureFixture) -> None:
    """PPO trains whole batches (runners x tanks x 128 steps): --timesteps 600 with 4 tanks trains 1,024,
    which SB3 runs already said and team runs did not."""
    pytest.importorskip("ray.rllib")
    from dogwalk_baselines.rllib import train

    monkeypatch.setattr(train, "train", _stand_in)
    for total, warned in (("600", True), ("1024", False)):
        assert cli.main(["train", "--algo", "mappo", "--envs", "4", "--timesteps", total,
                         "--out", str(tmp_path / total)]) == 0
        err = capsys.readouterr().err
        assert ("warning: an update takes 512 steps (1 runner(s) x 4 tanks x 128), so --timesteps 600 trains 1,024"
                in err) is warned, err


def test_an_unknown_option_is_refused_by_its_command_with_the_closest_one(capsys: pytest.CaptureFixture) -> None:
    """argparse refused it at the top ('see dogwalk --help'); the command's own help has the option."""
    assert cli.main(["evaluate", "--episods", "5"]) == 2
    assert capsys.readouterr().err == ("dogwalk evaluate: error: unrecognized arguments: --episods 5; did you mean "
                                       "--episodes? (see 'dogwalk evaluate --help')\n")
