"""The compiled-kernel cache: damage is found and rebuilt, an unwritable cache is not fatal, and the cache
does not depend on where the checkout is (issue 14 items 1, 2 and 11)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import dogwalk_env  # noqa: F401  (sets the cache up)
from dogwalk_env import _jit_cache
from dogwalk_env.sensors import lidar_wall_distance

# A small kernel called from Python, so a subprocess that calls it reads its cache files.
PROBE = ("from dogwalk_env.sensors import lidar_wall_distance as f;"
         "print(f(1.0, 2.0, 0.3, 36, 10.0, 5.0, 4.0)[0])")


def _warm_copy(tmp_path: Path) -> tuple[Path, Path]:
    """A copy of this source version's warm cache under tmp_path (as XDG_CACHE_HOME); (home, its target)."""
    lidar_wall_distance(1.0, 2.0, 0.3, 36, 10.0, 5.0, 4.0)  # compiled and cached here
    src = _jit_cache.active_cache_dir()  # this process's folder (the sources on disk may have changed since)
    assert src is not None
    home = tmp_path / "xdg"
    dst = home / "dogwalk_env" / src.name
    shutil.copytree(src, dst)
    return home, dst


def _probe_files(target: Path) -> list[Path]:
    files = sorted((target / "dogwalk_env").glob("sensors.lidar_wall_distance-*.py*"))
    assert any(f.suffix == ".nbi" for f in files) and any(f.suffix == ".nbc" for f in files)
    return files


def _run(home: Path, temp: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "XDG_CACHE_HOME": str(home)}
    if temp is not None:
        env["TMPDIR"] = str(temp)
    env.pop("NUMBA_CACHE_DIR", None)
    return subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, timeout=300)


def _damage(path: Path, kind: str) -> None:
    data = path.read_bytes()
    if kind == "zero":
        path.write_bytes(b"")
    elif kind == "garbage":
        path.write_bytes(os.urandom(len(data)))
    elif kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "bitflip":
        k = len(data) // 2
        path.write_bytes(data[:k] + bytes([data[k] ^ 0x10]) + data[k + 1:])
    elif kind == "directory":
        path.unlink()
        path.mkdir()
        (path / "x").write_text("x")


@pytest.mark.parametrize("kind, suffix", [("zero", ".nbi"), ("garbage", ".nbi"), ("truncated", ".nbi"),
                                          ("bitflip", ".nbc"), ("truncated", ".nbc"), ("garbage", ".nbc"),
                                          ("directory", ".nbi")])
def test_a_damaged_cache_file_is_removed_with_one_warning(tmp_path: Path, kind: str, suffix: str) -> None:
    """check_cache finds each kind of damage and removes that function's files, nothing else."""
    _, target = _warm_copy(tmp_path)
    _jit_cache.record_manifest(target)  # as the process that wrote the files does at exit
    victim = next(f for f in _probe_files(target) if f.suffix == suffix)
    others = {p for p in target.rglob("*.nb?") if p not in _probe_files(target)}
    _damage(victim, kind)
    removed = _jit_cache.check_cache(target)
    assert removed and all("sensors.lidar_wall_distance-" in r for r in removed)
    assert not any(target.glob("dogwalk_env/sensors.lidar_wall_distance-*"))
    assert {p for p in target.rglob("*.nb?")} == others  # the rest of the cache is kept


def test_a_run_after_damage_warns_once_and_rebuilds(tmp_path: Path) -> None:
    home, target = _warm_copy(tmp_path)
    expected = repr(lidar_wall_distance(1.0, 2.0, 0.3, 36, 10.0, 5.0, 4.0)[0])
    index = next(f for f in _probe_files(target) if f.suffix == ".nbi")
    index.write_bytes(index.read_bytes()[:10])  # truncated: numba's own loader raised EOFError here
    out = _run(home)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == expected.strip("'")
    assert out.stderr.strip().splitlines() == [ln for ln in out.stderr.strip().splitlines() if "damaged" in ln]
    assert len(out.stderr.strip().splitlines()) == 1 and "dogwalk_env: warning: removed" in out.stderr
    again = _run(home)  # rebuilt: the next run is clean
    assert again.returncode == 0 and again.stderr.strip() == ""


def test_an_unwritable_cache_folder_is_not_fatal(tmp_path: Path) -> None:
    """XDG_CACHE_HOME names a file (nothing can be made there): the kernels compile into a temporary
    folder for the process, with a one-line warning, instead of numba's 'no locator available'."""
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("x")
    temp = tmp_path / "temp"
    temp.mkdir()
    out = _run(blocker, temp)
    assert out.returncode == 0, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "dogwalk_env: warning: cannot write the kernel cache" in lines[0]
    assert str(temp) in lines[0] and list(temp.iterdir()) == []  # the process's folder went with it
    assert out.stdout.strip() == repr(lidar_wall_distance(1.0, 2.0, 0.3, 36, 10.0, 5.0, 4.0)[0])


def test_the_cache_does_not_depend_on_the_checkout_path() -> None:
    """Files are kept under the folder's path inside the package, so a second clone of the same sources
    finds them (numba's default keys them by a hash of the absolute path)."""
    disp = lidar_wall_distance
    locator = _jit_cache.PackageCacheLocator.from_function(disp.py_func, disp.py_func.__code__.co_filename)
    assert locator is not None
    path = Path(locator.get_cache_path())
    assert path == _jit_cache.active_cache_dir() / "dogwalk_env"
    assert str(Path(dogwalk_env.__file__).resolve().parent) not in str(path.relative_to(_jit_cache.cache_base()))


def test_cold_cache_is_announced(tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(_jit_cache._state, "target", str(tmp_path / "empty"))
    assert _jit_cache.is_cold() and _jit_cache.warn_if_cold()
    assert "compiling the simulator's kernels" in capsys.readouterr().err
    monkeypatch.setitem(_jit_cache._state, "target", str(tmp_path / "warm"))
    (tmp_path / "warm" / "dogwalk_env").mkdir(parents=True)
    (tmp_path / "warm" / "dogwalk_env" / "f-1.py311.nbi").write_bytes(b"x")
    assert not _jit_cache.warn_if_cold()


def test_manifest_records_checksums_of_written_files(tmp_path: Path) -> None:
    _, target = _warm_copy(tmp_path)
    (target / _jit_cache.MANIFEST).unlink(missing_ok=True)
    _jit_cache.record_manifest(target)
    manifest = _jit_cache._read_manifest(target)
    assert manifest and all((target / rel).is_file() for rel in manifest)


def test_a_data_file_rewritten_in_place_gets_its_new_checksum(tmp_path: Path) -> None:
    """numba rewrites a controller kernel's data file in place after its source changed (the folder is
    keyed by the simulator's sources): the writing process records the new checksum, so the next run
    does not take the rewritten file for a damaged one; a file it did not rewrite keeps its record."""
    _, target = _warm_copy(tmp_path)
    _jit_cache.record_manifest(target)
    files = sorted(p for p in target.rglob("*.nbc"))
    rewritten, untouched = files[0], files[1]
    old = _jit_cache._read_manifest(target)
    start = time.time()
    rewritten.write_bytes(rewritten.read_bytes())  # the same pickle, written again ...
    manifest = dict(old)
    manifest[str(rewritten.relative_to(target))] = "0" * 64  # ... after a version whose checksum differed
    _jit_cache._write_manifest(target, manifest)
    os.utime(untouched, (start - 10.0, start - 10.0))
    _jit_cache.record_manifest(target, since=start - 1.0)
    new = _jit_cache._read_manifest(target)
    assert new[str(rewritten.relative_to(target))] == old[str(rewritten.relative_to(target))]
    assert new[str(untouched.relative_to(target))] == old[str(untouched.relative_to(target))]
    assert _jit_cache.check_cache(target) == []


def test_a_root_registered_late_gets_a_folder_keyed_by_its_own_sources(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """The controllers register their kernel files after the simulator set its cache up: they get a
    folder of their own keyed by every registered source, so editing one of their files (not only the
    file of the kernel numba stamps: a kernel there may call the edited one) starts a fresh cache, and
    the simulator's folder stays where it is."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setattr(_jit_cache, "_ROOTS", dict(_jit_cache._ROOTS))
    monkeypatch.setitem(_jit_cache._state, "root_targets", {})
    monkeypatch.setitem(_jit_cache._state, "target", str(tmp_path / "xdg" / "dogwalk_env" / "numba-sim"))
    root = tmp_path / "ctrl"
    root.mkdir()
    (root / "a.py").write_text("x = 1\n")
    (root / "b.py").write_text("y = 1\n")
    _jit_cache.register_root(root, ("a.py", "b.py"))
    first = _jit_cache._state["root_targets"][root.resolve()]
    assert Path(first).is_dir() and first == str(_jit_cache.cache_dir())
    (root / "b.py").write_text("y = 2\n")  # an edit of the other file
    _jit_cache.register_root(root, ("a.py", "b.py"))
    second = _jit_cache._state["root_targets"][root.resolve()]
    assert second != first and Path(second).is_dir()
    assert _jit_cache.active_cache_dir() == tmp_path / "xdg" / "dogwalk_env" / "numba-sim"  # the simulator's
    assert _jit_cache._active_targets() == [str(tmp_path / "xdg" / "dogwalk_env" / "numba-sim"), second]
