"""The application's one error type for bad requests (the CLI prints its message as one line)."""

from __future__ import annotations


class EvaluationError(ValueError):
    """A bad request (unknown policy, unusable model file, bad count or family); one-line message."""
