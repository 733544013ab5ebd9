"""Numba's on-disk cache, keyed by the package's source.

``cache=True`` keys a compiled function by its own file's timestamp only, so a kernel that inlines code
from another module (``core.step`` inlines the physics and sensor kernels) would keep running stale
machine code after that other module changed. Compiling into a directory named after a hash of every
source file of the package makes any change start a fresh cache.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Iterator
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def source_hash() -> str:
    """Short hash of every ``.py`` file of the package (paths and contents)."""
    digest = hashlib.sha1()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(str(path.relative_to(_PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """``$XDG_CACHE_HOME/dogwalk_env/numba-<source hash>`` (``~/.cache`` by default)."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "dogwalk_env" / f"numba-{source_hash()}"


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
    except OSError:
        yield
        return
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(target)
    try:
        yield
    finally:
        numba.config.CACHE_DIR = previous
