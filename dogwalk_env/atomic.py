"""Files written whole: a file is written beside its target and renamed over it, so a failed or
interrupted write leaves the previous file (or none) as it was, never a truncated one passed off as whole.

The files the package writes in one piece go through :func:`atomic_output` (:func:`write_text` for text):
figures, animations, the JSON and CSV of ``dogwalk evaluate`` and ``dogwalk study``, exported scenarios, a
training run's config, model and checkpoints. Files that grow a line at a time (a learning curve, RLlib's
evaluation log) are appended to instead, each line whole.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_output", "umask", "write_json", "write_text"]


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str], suffix: str | None = None) -> Iterator[Path]:
    """A temporary file beside ``path`` (hidden, ending in ``suffix``: by default ``.tmp`` and ``path``'s
    own suffix, which writers that pick the format by the extension need) to write, renamed onto ``path``
    once the block succeeds; on any failure it is removed and ``path`` is left as it was.

    The file ends with the mode a plain ``open`` gives (0o666 less the umask), not mkstemp's 0o600. An
    OSError that names no file, or the temporary one, is raised again naming ``path``, so the one-line
    error says which output failed. The temporary name starts with a dot, so no glob of the outputs
    (checkpoints, figures) matches it.
    """
    path = Path(path)
    suffix = f".tmp{path.suffix}" if suffix is None else suffix
    prefix = f".{path.name}."
    tmp: Path | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)  # the output checks make no folders: the writer does
        fd, name = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
        os.close(fd)
        tmp = Path(name)
        yield tmp
        with contextlib.suppress(OSError):  # a file system without Unix modes (vfat) refuses; the file is whole
            os.chmod(tmp, 0o666 & ~umask())
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError) and (not exc.filename or os.path.basename(str(exc.filename)).startswith(prefix)):
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """``text`` as UTF-8 into ``path``, whole or not at all (:func:`atomic_output`); returns the path."""
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return Path(path)


def write_json(path: str | os.PathLike[str], data: object, *, indent: int | None = 2, end: str = "") -> Path:
    """``json.dumps(data, indent=indent) + end`` into ``path``, whole or not at all (:func:`write_text`)."""
    return write_text(path, json.dumps(data, indent=indent) + end)


def umask() -> int:
    """The process's umask, read without changing it where the system allows."""
    # os.umask can only be read by setting it, which for that moment applies to files other threads make
    # (the animation's frame worker); Linux reports it in /proc/self/status (4.7+), so read it there first.
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o077)  # elsewhere set it and put it back at once (0o077 meanwhile: nothing made looser)
    os.umask(mask)
    return mask
