"""Scenario errors and the field-level checks the schema classes share.

Every refusal is a :class:`ScenarioError` that names the field path (``obstacles[1].radius``), says what
is allowed, and names the source file when there is one. The helpers here turn one raw value (from YAML,
a dict or code) into a checked float, mapping or sequence, or refuse it with such an error.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["ScenarioError"]


class ScenarioError(ValueError):
    """A scenario field is missing, malformed or describes an impossible start.

    Attributes:
        field: dotted/indexed path of the offending field, e.g. ``"obstacles[1].radius"``.
        detail: what is wrong and what is allowed.
        source: the file (or ``"<dict>"``) the scenario came from, or ``None`` for code.
    """

    def __init__(self, field: str, detail: str = "", source: str | None = None) -> None:
        # Keep every constructor argument in ``args`` so the error pickles (multiprocessing workers).
        super().__init__(field, detail, source)
        self.field = field
        self.detail = detail
        self.source = source

    def __str__(self) -> str:
        where = f"{self.source}: " if self.source else ""
        body = f"{self.field}: {self.detail}" if self.detail else self.field
        return where + body

    def within(self, prefix: str) -> ScenarioError:
        """The same error with its field path nested under ``prefix`` (``"tank"`` -> ``"tank.length"``)."""
        if not prefix:
            return ScenarioError(self.field, self.detail, self.source)
        joined = prefix if not self.field else (
            f"{prefix}{self.field}" if self.field.startswith("[") else f"{prefix}.{self.field}"
        )
        return ScenarioError(joined, self.detail, self.source)

    def from_source(self, source: str | None) -> ScenarioError:
        """The same error, naming the file it came from."""
        return ScenarioError(self.field, self.detail, source)


def _describe(value: object) -> str:
    """Short ``type value`` text for error messages."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def _real(value: object, name: str, unit: str = "") -> float:
    """``value`` as a finite float; bools, strings and other types are refused."""
    unit_txt = f" ({unit})" if unit else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        hint = ""
        if isinstance(value, str):
            try:
                float(value)
                # PyYAML (YAML 1.1) reads "1e-3" as a string; "1.0e-3" is a float.
                hint = "; strings are not numbers (YAML reads 1e-3 as a string: write 1.0e-3)"
            except ValueError:
                pass
        raise ScenarioError(name, f"must be a number{unit_txt}, got {_describe(value)}{hint}")
    out = float(value)
    if not math.isfinite(out):
        raise ScenarioError(name, f"must be a finite number{unit_txt}, got {out!r}")
    return out


def _positive(value: object, name: str, unit: str = "m") -> float:
    """``value`` as a finite float > 0."""
    out = _real(value, name, unit)
    if out <= 0.0:
        raise ScenarioError(name, f"must be > 0 ({unit}), got {out!r}")
    return out


def _check_keys(data: object, where: str, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping:
    """Refuse a non-mapping, unknown keys or missing required keys; return the mapping."""
    if not isinstance(data, Mapping):
        raise ScenarioError(where or "<top level>", f"must be a mapping, got {_describe(data)}")
    allowed = (*required, *optional)
    prefix = f"{where}." if where else ""
    for key in data:
        if key not in allowed:
            raise ScenarioError(
                f"{prefix}{key}",
                f"unknown key {key!r}; allowed keys are {', '.join(allowed)}",
            )
    for key in required:
        if key not in data:
            raise ScenarioError(
                f"{prefix}{key}",
                f"missing required key {key!r} (required: {', '.join(required)}"
                + (f"; optional: {', '.join(optional)})" if optional else ")"),
            )
    return data


def _is_sequence(value: object) -> bool:
    """A list/tuple/array-like, but not a string, bytes or mapping."""
    return isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (str, bytes, Mapping))


def _set(obj: object, name: str, value: object) -> None:
    """Store a normalised value on a frozen dataclass from ``__post_init__``."""
    object.__setattr__(obj, name, value)


def _normalise_reals(obj: object, names_units: Mapping[str, str]) -> None:
    """Replace each named field of ``obj`` by its value as a finite float."""
    for name, unit in names_units.items():
        _set(obj, name, _real(getattr(obj, name), name, unit))
