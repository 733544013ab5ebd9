"""Numba's on-disk cache for the package's kernels: keyed by source, shared by clones, checked, never fatal.

* **Keyed by the kernel sources.** A kernel that inlines code from another module (``engine.tank.step``
  inlines the physics and sensor kernels) would keep running stale machine code after that module
  changed, since numba stamps each function by its own file. The cache lives in a folder named after a
  hash of every kernel module's source, so any change to them starts a fresh cache.
* **The same for every clone.** Numba files a cache under a hash of the source file's absolute folder,
  so a second clone of the same sources compiled everything again (1-2 min). :class:`PackageCacheLocator`
  files it under the folder's path inside the package instead.
* **Checked.** A damaged cache file (truncated, zero-length, garbage, a flipped bit, a folder in its
  place) made every later run fail inside numba. :func:`check_cache` finds them (each file parses as a pickle,
  and matches the checksum recorded when it was written), removes them with a one-line warning, and
  numba rebuilds those kernels.
* **Never fatal.** With no writable cache folder (a read-only install and an unwritable home) the
  kernels are cached in a temporary folder for this process, with a one-line warning, instead of
  numba's ``no locator available`` error at import.
"""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import io
import json
import os
import pickletools
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from numba.core.caching import CacheImpl, _CacheLocator, _SourceFileBackedLocatorMixin

_PACKAGE = Path(__file__).resolve().parent
#: The modules whose code or constants end up in compiled kernels (glob patterns under the package):
#: the engine's kernels, the layouts and NamedTuples they compile against, and what they inline.
KERNEL_SOURCES = ("engine/*.py", "layout.py", "physics/*.py", "geometry.py", "sensors.py", "honest.py", "hulls.py",
                  "noise.py", "onboard.py", "sonar_sectors.py")
#: Caches of other source versions unused for this long are removed (s).
STALE_AFTER_S = 7 * 24 * 3600.0
#: Checksums of the data files as written (to catch a flipped bit that still unpickles). Only the
#: ``.nbc`` data files: numba writes each once (the folder is keyed by the sources, so a stamp never
#: goes stale), while it rewrites a function's ``.nbi`` index whenever it adds a signature.
MANIFEST = "manifest.json"
_CACHE_SUFFIXES = (".nbi", ".nbc")


def source_hash(roots: tuple[tuple[Path, tuple[str, ...]], ...] | None = None) -> str:
    """Short hash of the kernel modules' sources (paths and contents) of every registered root."""
    digest = hashlib.sha1()
    for root, patterns in roots or tuple(_ROOTS.items()):
        paths = {p for pattern in patterns for p in root.glob(pattern)}
        for path in sorted(paths):
            digest.update(f"{root.name}/{path.relative_to(root)}".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """``$XDG_CACHE_HOME/dogwalk_env`` (``~/.cache`` by default)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "dogwalk_env"


def cache_dir() -> Path:
    """``<cache_base>/numba-<source hash>``: this source version's cache."""
    return cache_base() / f"numba-{source_hash()}"


#: Package folders whose kernels this module caches -> the kernel source patterns under them.
_ROOTS: dict[Path, tuple[str, ...]] = {_PACKAGE: KERNEL_SOURCES}
_state: dict[str, Any] = {"target": None, "fallback": None, "warned": set(), "started": time.time(),
                          "root_targets": {}}


def register_root(root: Path, patterns: tuple[str, ...]) -> None:
    """Cache the kernels under ``root`` here too (the controllers' kernels register their package).

    Call before any of their functions is decorated. Their sources join the hash of the next
    :func:`package_cache`; registered after it (the controllers import the simulator first), they get a
    folder of their own keyed by every registered source, so an edit of any file of ``patterns`` (not
    only the file of the kernel numba stamps) starts a fresh cache for them: a kernel of one file that
    calls or inlines another's never runs stale machine code.
    """
    root = Path(root).resolve()
    _ROOTS[root] = tuple(patterns)
    if _state["target"] is not None and not os.environ.get("NUMBA_CACHE_DIR"):
        target = cache_dir()
        if _state["root_targets"].get(root) != str(target):
            with contextlib.suppress(OSError):
                _open_target(target)
            _state["root_targets"][root] = str(target)


def _warn_once(key: str, message: str) -> None:
    """One line on stderr, once per process (a Python warning would add a second line of source)."""
    if key not in _state["warned"]:
        _state["warned"].add(key)
        print(f"{message}", file=sys.stderr, flush=True)


def _fallback_dir() -> str:
    if _state["fallback"] is None:
        _state["fallback"] = tempfile.mkdtemp(prefix="dogwalk_env-numba-")
        # This process's alone (the warning says so): removed at exit, not left in the temp dir per run.
        atexit.register(shutil.rmtree, _state["fallback"], ignore_errors=True)
    return str(_state["fallback"])


class PackageCacheLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
    """Numba cache locator for the registered package folders: ``<target>/<package>/<subfolder>``."""

    def __init__(self, py_func: Any, py_file: str, root: Path, target: str) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        rel = Path(py_file).resolve().parent.relative_to(root)
        self._cache_path = os.path.join(target, root.name, *rel.parts)

    def get_cache_path(self) -> str:
        return self._cache_path

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> PackageCacheLocator | None:
        path = Path(py_file).resolve()
        root = next((r for r in _ROOTS if r in path.parents), None)
        if root is None or _state["target"] is None:
            return None  # not ours: numba's own locators take it
        target = _state["root_targets"].get(root, _state["target"])
        self = cls(py_func, py_file, root, target)
        try:
            self.ensure_cache_path()
        except OSError:
            _warn_once("fallback", f"dogwalk_env: warning: cannot write the kernel cache in {target}; compiling "
                                   f"into {_fallback_dir()} for this process only (set XDG_CACHE_HOME to a "
                                   "writable folder to keep the compiled kernels)")
            self = cls(py_func, py_file, root, _fallback_dir())
            try:
                self.ensure_cache_path()
            except OSError:
                return None
        return self


def _install_locator() -> None:
    # Numba picks the first locator whose from_function accepts a function; ours accepts only the
    # registered package folders, so numba's own order applies to everything else.
    if PackageCacheLocator not in CacheImpl._locator_classes:
        CacheImpl._locator_classes.insert(0, PackageCacheLocator)


def _unpickles(stream: Any) -> None:
    """Walk one pickle's opcodes to its STOP (pickletools.genops): a truncated or garbled pickle raises.
    Nothing it names is imported or called, so checking the cache loads none of the floors above the
    simulator (a controller kernel's data names dogwalk_policies) and runs no numba code."""
    for _ in pickletools.genops(stream):
        pass


def _file_ok(path: Path, expected: str | None) -> bool:
    """The file parses as the pickles numba wrote, or matches its recorded checksum."""
    try:
        data = path.read_bytes()
    except OSError:
        return False
    if not data:
        return False
    if expected is not None:
        return hashlib.sha256(data).hexdigest() == expected
    try:
        if path.suffix == ".nbi":
            stream = io.BytesIO(data)
            _unpickles(stream)  # the numba version
            _unpickles(io.BytesIO(stream.read()))  # (source stamp, overloads)
        else:
            _unpickles(io.BytesIO(data))
    except Exception:  # noqa: BLE001 -- any failure to unpickle means a damaged file
        return False
    return True


def _read_manifest(target: Path) -> dict[str, str]:
    try:
        data = json.loads((target / MANIFEST).read_text(encoding="utf-8"))
        return {str(k): str(v) for k, v in data.items()} if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def check_cache(target: Path) -> list[str]:
    """Remove damaged cache files under ``target`` (and every file of the same function); returns the
    removed paths, relative to ``target``. A folder where a cache file belongs counts as damaged."""
    import shutil

    manifest = _read_manifest(target)
    bad_stems: set[Path] = set()
    removed: list[str] = []
    for path in sorted(target.rglob("*")):
        if path.name == MANIFEST or path.suffix not in _CACHE_SUFFIXES:
            continue
        rel = str(path.relative_to(target))
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
            removed.append(rel)
            bad_stems.add(path.parent / path.name.split(".py")[0])
        elif not _file_ok(path, manifest.get(rel) if path.suffix == ".nbc" else None):
            bad_stems.add(path.parent / path.name.split(".py")[0])
    for stem in bad_stems:  # the index and every data file of that function go together
        for path in stem.parent.glob(f"{stem.name}.py*"):
            if path.suffix in _CACHE_SUFFIXES and path.is_file():
                path.unlink(missing_ok=True)
                removed.append(str(path.relative_to(target)))
    if removed:
        _write_manifest(target, {k: v for k, v in manifest.items() if k not in removed})
    return sorted(set(removed))


def _write_manifest(target: Path, manifest: dict[str, str]) -> None:
    try:
        fd, tmp = tempfile.mkstemp(prefix=".manifest.", dir=target)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(manifest, fh)
        os.replace(tmp, target / MANIFEST)
    except OSError:
        pass  # a read-only cache still works; its files are then only checked by unpickling


def record_manifest(target: Path | None = None, since: float | None = None) -> None:
    """Record the checksum of every cache file not yet in the manifest, and of every one written since
    ``since`` (a time.time(); this process's start by default), at exit of each process.

    A rewritten file: numba rewrites a kernel's data file in place when its own source stamp is stale
    (a folder is keyed by the sources' contents, a stamp by the file's time, so a file touched or edited
    and restored does it); its new checksum replaces the old one, or the next run would take the
    rewritten file for a damaged one. ``target`` None: every folder this process compiles into."""
    if target is None:
        for t in _active_targets():
            record_manifest(Path(t), since)
        return
    if not target.is_dir():
        return
    since = _state["started"] if since is None else since
    manifest = _read_manifest(target)
    changed = False
    for path in target.rglob("*"):
        rel = str(path.relative_to(target))
        if not (path.is_file() and path.suffix == ".nbc"):
            continue
        if rel in manifest and path.stat().st_mtime < since:
            continue  # recorded, and not rewritten by this process
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if manifest.get(rel) != digest and _file_ok(path, None):
            manifest[rel] = digest
            changed = True
    if changed:
        _write_manifest(target, manifest)


def _prune(current: Path) -> None:
    """Remove sibling caches of other source versions not touched for STALE_AFTER_S."""
    import shutil

    now = time.time()
    for other in current.parent.glob("numba-*"):
        if other != current and now - other.stat().st_mtime > STALE_AFTER_S:
            shutil.rmtree(other, ignore_errors=True)


def _open_target(target: Path) -> None:
    """Make ``target`` this process's cache folder on disk: created, marked in use, checked for damage
    (removed files named in one warning line). Raises OSError when it cannot be written."""
    target.mkdir(parents=True, exist_ok=True)
    os.utime(target)  # mark this version as in use
    removed = check_cache(target)
    if removed:
        _warn_once("damaged", f"dogwalk_env: warning: removed {len(removed)} damaged file(s) of the compiled-kernel cache "
                              f"in {target} ({removed[0]}{', ...' if len(removed) > 1 else ''}); those kernels are "
                              "compiled again")


def active_cache_dir() -> Path | None:
    """The cache folder this process compiles into (None when ``NUMBA_CACHE_DIR`` decides)."""
    return Path(_state["target"]) if _state["target"] else None


def _active_targets() -> list[str]:
    """Every cache folder this process compiles into: the simulator's, then the late-registered roots'."""
    main = [_state["target"]] if _state["target"] else []
    return main + [t for t in dict.fromkeys(_state["root_targets"].values()) if t not in main]


def is_cold() -> bool:
    """Whether this source version has no compiled kernels cached yet (the next run compiles them)."""
    targets = _active_targets()
    return not targets or any(not any(Path(t).rglob("*.nbi")) for t in targets)


@contextlib.contextmanager
def package_cache() -> Iterator[None]:
    """Set up the cache for the package's kernels while they are imported (decorated).

    ``NUMBA_CACHE_DIR`` set by the user wins (numba's own locator then files the kernels). Otherwise the
    kernels go to :func:`cache_dir`, checked for damage first.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        yield
        return
    target = cache_dir()
    try:
        _open_target(target)
        _prune(target)
    except OSError:
        pass  # unwritable: the locator falls back to a temporary folder, with a warning
    _state["target"] = str(target)
    _install_locator()
    import atexit

    atexit.register(record_manifest)
    yield


def warn_if_cold(stream: Any = None) -> bool:
    """Say on ``stream`` (stderr) that the first run compiles the kernels; True if it does."""
    if not is_cold():
        return False
    print("dogwalk_env: compiling the simulator's kernels for this source version (first run only, about "
          "a minute on 2 cores; cached for later runs and other clones of the same sources)",
          file=stream or sys.stderr, flush=True)
    return True
