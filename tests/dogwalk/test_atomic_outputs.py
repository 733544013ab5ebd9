"""Output files appear whole or not at all, with the umask's mode.

A figure, animation, JSON or CSV is written beside its target and renamed onto it once whole: a write
that fails (a file size limit, a full disk, an episode that raises) leaves the previous file byte for byte,
no temporary file behind, and one error line naming the target. Every output ends 0o666 less the umask,
as a plain ``open`` would make it (mkstemp's 0o600 is not kept).

The file size limit (RLIMIT_FSIZE) is set in a subprocess only around the write itself, so nothing else
that process writes (the compiled-kernel cache) is cut short.
"""

from __future__ import annotations

import errno
import gc
import importlib.util
import os
import stat
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("imageio")
resource = pytest.importorskip("resource")  # POSIX only

from dogwalk import animation, cli, evaluation, plotting  # noqa: E402
from dogwalk.study import report  # noqa: E402
from dogwalk_env import atomic  # noqa: E402
from tests.helpers import write_short_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
LIMIT = 16 * 1024  # bytes: far below any of the files written under it
OLD = b"the previous output, which a failed write must leave as it was\n"
SUBPROCESS_S = 600  # only a guard against a hang, not a timing

# Runs ``dogwalk ARGS`` with the figure / animation write under the file size limit; the episode (and any
# kernel compilation) runs before the limit is set.
_CLI = """
import resource, sys
from dogwalk import animation, cli, plotting

LIMIT = int(sys.argv[1])
real_figure, real_animation = plotting.save_figure, animation.write_animation

def limited(write, *args, **kwargs):
    old = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT, old[1]))
    try:
        return write(*args, **kwargs)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old)

plotting.save_figure = lambda fig, path, dpi=None: limited(real_figure, fig, path, dpi=dpi)
animation.write_animation = lambda frames, path, **kw: limited(real_animation, list(frames), path, **kw)
sys.exit(cli.main(sys.argv[2:]))
"""

# Writes an animation of noisy frames (megabytes) to argv[2] under the file size limit.
_ANIMATION = """
import resource, sys
import numpy as np
from dogwalk import animation, cli

rng = np.random.default_rng(0)
frames = [rng.integers(0, 256, (480, 640, 3), dtype=np.uint8) for _ in range(12)]
old = resource.getrlimit(resource.RLIMIT_FSIZE)
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[1]), old[1]))
try:
    animation.write_animation(frames, sys.argv[2])
except OSError as exc:
    resource.setrlimit(resource.RLIMIT_FSIZE, old)
    print(cli._one_line(exc))
    sys.exit(1)
resource.setrlimit(resource.RLIMIT_FSIZE, old)
"""


def _python(script: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script), *args], cwd=REPO, capture_output=True,
                          text=True, timeout=SUBPROCESS_S, env={**os.environ, "PYTHONPATH": str(REPO)})


def _only(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _frames(n: int = 3) -> list[np.ndarray]:
    return [np.full((64, 96, 3), 40 * k, dtype=np.uint8) for k in range(n)]


@pytest.fixture(scope="module")
def short_yaml(tmp_path_factory: pytest.TempPathFactory) -> str:
    return write_short_scenario(tmp_path_factory.mktemp("atomic"), 4.8)


# -------------------------------------------------------------------- 1. a failed write loses nothing
@pytest.mark.parametrize("name, extra", [("c.gif", []), ("s1.png", ["--dpi", "600"])])
def test_show_that_cannot_write_keeps_the_previous_file(short_yaml: str, tmp_path: Path, name: str,
                                                        extra: list[str]) -> None:
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / name
    out.write_bytes(OLD)
    proc = _python(_CLI, str(LIMIT), "show", "--policy", "random", "--scenario", short_yaml, "--out", str(out),
                   *extra)
    assert proc.returncode == 1, proc.stderr
    assert out.read_bytes() == OLD
    assert _only(out_dir) == [name]  # no temporary file left behind
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr, proc.stderr
    errors = [ln for ln in proc.stderr.splitlines() if "error" in ln]
    assert errors == [f"dogwalk show: error: File too large: {out}"], proc.stderr


@pytest.mark.skipif(importlib.util.find_spec("imageio_ffmpeg") is None, reason="needs imageio-ffmpeg")
def test_mp4_that_ffmpeg_cannot_finish_is_not_kept(tmp_path: Path) -> None:
    # imageio-ffmpeg reports success when ffmpeg failed: the written video is checked before it is kept.
    out = tmp_path / "a.mp4"
    out.write_bytes(OLD)
    proc = _python(_ANIMATION, str(LIMIT), str(out))
    assert proc.returncode == 1, proc.stderr
    assert out.read_bytes() == OLD and _only(tmp_path) == ["a.mp4"]
    assert proc.stdout.strip().endswith(f": {out}") and "ffmpeg" in proc.stdout, proc.stdout
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr, proc.stderr


def test_animation_whose_episode_fails_keeps_the_previous_file(tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    unraisable: list[object] = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)

    def failing() -> Iterator[np.ndarray]:
        yield from _frames(2)
        raise RuntimeError("the episode failed")

    out = tmp_path / "c.gif"
    out.write_bytes(OLD)
    with pytest.raises(RuntimeError, match="the episode failed"):
        animation.write_animation(failing(), out)
    with pytest.raises(ValueError, match="no frames"):
        animation.write_animation([], out)
    gc.collect()  # a writer left unclosed would flush (and fail) here
    assert out.read_bytes() == OLD and _only(tmp_path) == ["c.gif"]
    assert unraisable == []


@pytest.mark.parametrize("suffix", plotting.FIGURE_SUFFIXES)
def test_figure_write_that_fails_names_the_target(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  suffix: str) -> None:
    fig = plotting._figure((2.0, 2.0))

    def half_written(fname: str, **_kw: object) -> None:
        Path(fname).write_bytes(b"half a figure")
        raise OSError(errno.ENOSPC, "No space left on device")  # as a full disk reports it: no file name

    monkeypatch.setattr(fig, "savefig", half_written)
    out = tmp_path / f"fig{suffix}"
    out.write_bytes(OLD)
    with pytest.raises(OSError) as info:
        plotting.save_figure(fig, out)
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(out)
    assert cli._one_line(info.value) == f"No space left on device: {out}"
    assert out.read_bytes() == OLD and _only(tmp_path) == [out.name]


@pytest.mark.parametrize("module", [evaluation, report], ids=["evaluate --json", "study / scenarios --export"])
def test_text_write_that_fails_keeps_the_previous_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                       module: object) -> None:
    real_open = open

    def full_disk(file: str, *args: object, **kwargs: object) -> object:
        with real_open(file, *args, **kwargs) as fh:  # type: ignore[call-overload]
            fh.write("half a record")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic, "open", full_disk, raising=False)  # both write through atomic.write_text
    out = tmp_path / "out.json"
    out.write_bytes(OLD)
    doc = SimpleNamespace(meta={}, episodes=[], summary=[])
    with pytest.raises(OSError) as info:
        if module is evaluation:
            evaluation.write_json(out, doc)  # type: ignore[arg-type]
        else:
            report.write_json(doc, out)  # type: ignore[arg-type]
    assert info.value.filename == str(out)
    assert out.read_bytes() == OLD and _only(tmp_path) == ["out.json"]


# ----------------------------------------------------------------------- 2. modes follow the umask
@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077], ids=lambda m: f"umask {m:03o}")
def test_outputs_follow_the_umask(tmp_path: Path, umask: int) -> None:
    fig = plotting._figure((2.0, 2.0))
    old = os.umask(umask)
    try:
        written = [plotting.save_figure(fig, tmp_path / f"f{suffix}") for suffix in plotting.FIGURE_SUFFIXES]
        animation.write_animation(_frames(), tmp_path / "a.gif")
        doc = SimpleNamespace(meta={}, episodes=[], summary=[])
        evaluation.write_json(tmp_path / "e.json", doc)  # type: ignore[arg-type]
        atomic.write_text(tmp_path / "s.csv", "a,b\n1,2\n")  # study.json, summary.csv, scenarios --export
        stale = tmp_path / "stale.json"
        stale.write_text("{}")
        stale.chmod(0o600)  # as the mkstemp writers left it: written again, it takes the umask's mode
        atomic.write_text(stale, "{}\n")
    finally:
        os.umask(old)
    written += [tmp_path / n for n in ("a.gif", "e.json", "s.csv", "stale.json")]
    assert {p.name: oct(_mode(p)) for p in written} == {p.name: oct(0o666 & ~umask) for p in written}
    assert _only(tmp_path) == sorted(p.name for p in written)


@pytest.mark.parametrize("proc_status", [True, False])
def test_umask_is_read_without_changing_it(monkeypatch: pytest.MonkeyPatch, proc_status: bool) -> None:
    if not proc_status:  # a system without /proc/self/status: set and put back
        def no_proc(*_args: object, **_kw: object) -> None:
            raise FileNotFoundError(errno.ENOENT, "No such file or directory", "/proc/self/status")

        monkeypatch.setattr(atomic, "open", no_proc, raising=False)
    old = os.umask(0o027)
    try:
        assert atomic.umask() == 0o027
        assert os.umask(0o027) == 0o027  # still in force afterwards
    finally:
        os.umask(old)
