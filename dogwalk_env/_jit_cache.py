"""Numba's on-disk cache, keyed by the package's source.

``cache=True`` keys a compiled function by its own file's timestamp only, so a kernel that inlines code
from another module (``engine.tank.step`` inlines the physics and sensor kernels) would keep running stale
machine code after that other module changed. Compiling into a directory named after a hash of the
kernel modules' sources makes any change to them start a fresh cache (edits elsewhere, e.g. the CLI,
keep it).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Iterator
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
#: The modules whose code or constants end up in compiled kernels (glob patterns under the package):
#: the engine's kernels, the layouts and NamedTuples they compile against, and what they inline.
KERNEL_SOURCES = ("engine/*.py", "layout.py", "physics/*.py", "geometry.py", "sensors.py", "hulls.py", "noise.py")


def source_hash() -> str:
    """Short hash of the kernel modules' sources (paths and contents)."""
    digest = hashlib.sha1()
    paths = {p for pattern in KERNEL_SOURCES for p in _PACKAGE.glob(pattern)}
    for path in sorted(paths):
        digest.update(str(path.relative_to(_PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/dogwalk_env/numba-<source hash>`` (``~/.cache`` by default)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "dogwalk_env" / f"numba-{source_hash()}"


#: Caches of other source versions unused for this long are removed (s).
STALE_AFTER_S = 7 * 24 * 3600.0


def _prune(current: Path) -> None:
    """Remove sibling caches of other source versions not touched for STALE_AFTER_S."""
    import shutil
    import time

    now = time.time()
    for other in current.parent.glob("numba-*"):
        if other != current and now - other.stat().st_mtime > STALE_AFTER_S:
            shutil.rmtree(other, ignore_errors=True)


@contextlib.contextmanager
def package_cache() -> Iterator[None]:
    """While importing the package's kernels, point numba's cache at :func:`cache_dir`.

    The user's own setting is restored afterwards (the directory is fixed per function when it is
    decorated). If ``NUMBA_CACHE_DIR`` is set, or the directory cannot be created, nothing changes.
    """
    import numba

    if os.environ.get("NUMBA_CACHE_DIR"):
        yield
        return
    try:
        target = cache_dir()
        target.mkdir(parents=True, exist_ok=True)
        os.utime(target)  # mark this version as in use
        _prune(target)
    except OSError:
        yield
        return
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(target)
    try:
        yield
    finally:
        numba.config.CACHE_DIR = previous
