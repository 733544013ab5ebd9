"""Output files and interrupts for the ``dogwalk`` commands: checked before any work, written whole.

* :func:`check_output_file` / :func:`check_output_dir`: a bad ``--json`` / ``--plots`` / ``--out`` fails at once
  with one line naming the option, before an episode runs (no run lost to an unwritable folder).
* :class:`Interrupt`: Ctrl-C sets a flag the run polls between steps, so it stops cleanly (exit 130) and
  keeps what finished, instead of a traceback from inside a compiled kernel.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dogwalk.errors import EvaluationError


def check_output_file(value: str | None, option: str, suffixes: Sequence[str] | None = None) -> Path | None:
    """Check an output file before any work is done: a name, an allowed suffix, not a folder, and a
    folder that exists (or can be made) and can be written. Raises EvaluationError naming the option."""
    if value is None:
        return None
    if not value.strip():
        raise EvaluationError(f"{option} needs a file name, got an empty string")
    path = Path(value)
    if path.is_dir():
        raise EvaluationError(f"{option} {value!r} is a folder; give a file name")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise EvaluationError(f"{option} must end in {', '.join(suffixes)}, got {value!r}")
    _check_writable_dir(path.parent, option, value)
    return path


def check_output_dir(value: str | None, option: str) -> Path | None:
    """As :func:`check_output_file`, for an output folder."""
    if value is None:
        return None
    if not value.strip():
        raise EvaluationError(f"{option} needs a folder name, got an empty string")
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise EvaluationError(f"{option} {value!r} is a file; give a folder")
    _check_writable_dir(path, option, value)
    return path


def _check_writable_dir(folder: Path, option: str, value: str) -> None:
    """Check that ``folder`` exists and takes a file, or can be made: its nearest existing ancestor is a
    folder that takes a probe file (os.access says yes to root everywhere). Makes nothing: a run refused
    for another reason leaves no empty folders behind; the writer makes the folders it needs."""
    import errno
    import tempfile

    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    try:
        if not existing.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, "Not a directory", str(existing))
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise EvaluationError(f"{option} {value!r}: cannot write in {folder} ({reason})") from None


class Interrupt:
    """While active, Ctrl-C sets a flag that the run polls between steps (no traceback from inside a
    compiled kernel); a second Ctrl-C stops at once.

    Args:
        notice: Printed on stderr at the first Ctrl-C, so that the wait for the step (up to
            :data:`~dogwalk.evaluation.STOP_WAIT_S` while workers still compile) is not silent.
    """

    def __init__(self, notice: str | None = None) -> None:
        self.requested = False
        self.notice = notice
        self._previous: Any = None

    def __enter__(self) -> Interrupt:
        import signal

        def handler(signum: int, frame: Any) -> None:
            if self.requested:
                raise KeyboardInterrupt
            self.requested = True
            if self.notice is not None:
                import sys

                print(f"\n{self.notice}", file=sys.stderr, flush=True)  # \n: off the progress bar's line

        try:
            self._previous = signal.signal(signal.SIGINT, handler)
        except ValueError:  # not the main thread: leave Ctrl-C as it is
            self._previous = None
        return self

    def __exit__(self, *exc: object) -> None:
        import signal

        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)

    def __call__(self) -> bool:
        return self.requested
