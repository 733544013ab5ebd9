"""Scenario files: reading a scenario YAML file, and the built-in scenarios by name.

The built-in YAML files live next to this module (package data ``scenarios/*.yaml``); the schema they
follow is described in :mod:`dogwalk_env.scenarios.schema`.

Built-ins (paper Section VI, docs/paper.md, "The outcome table"): ``empty``, ``case1``, ``case2``,
``case3`` and ``obscured_tank``; see :func:`names` and each file's ``description``.
"""

from __future__ import annotations

import functools
import os
from importlib import resources
from pathlib import Path
from typing import Final

import yaml

from dogwalk_env.scenarios.fields import ScenarioError, _describe, _key_text, _short
from dogwalk_env.scenarios.schema import Scenario

__all__ = ["MAX_FILE_BYTES", "YAML_SUFFIXES", "from_yaml", "load", "names", "parse_yaml"]

# Built-in scenario names, in the order the paper presents them (Section VI).
_BUILTIN_NAMES: Final[tuple[str, ...]] = ("empty", "case1", "case2", "case3", "obscured_tank")
#: What a scenario file's name ends in.
YAML_SUFFIXES: Final[tuple[str, ...]] = (".yaml", ".yml")


# Scenario files are a few kilobytes; a larger file is a mistake (or a hostile one) and is refused before
# it is parsed, which also bounds what an alias bomb can expand to.
MAX_FILE_BYTES: Final[int] = 1 << 20


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys instead of silently keeping the last one, and
    reports a scalar it cannot construct (a date 2001-13-45, a 5000-digit integer) with its line."""

    def construct_object(self, node: yaml.Node, deep: bool = False) -> object:
        try:
            return super().construct_object(node, deep=deep)
        except (yaml.YAMLError, ScenarioError, RecursionError):
            raise
        except (ValueError, OverflowError, TypeError) as err:
            kind = str(node.tag).rpartition(":")[2] or str(node.tag)
            value = node.value if isinstance(node.value, str) else ""
            what = f"{kind} {value!r}" if len(value) <= 40 else f"{len(value)}-character {kind}"
            text = " ".join(str(err).split())
            raise ScenarioError(
                "<yaml>",
                f"the {what}{_mark(node.start_mark)} cannot be read: "
                f"{text if len(text) <= 80 else text[:77] + '...'}",
            ) from None


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: set = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":  # "<<: *anchor": merged by construct_mapping below
            continue
        key = loader.construct_object(key_node, deep=deep)
        try:
            duplicate = key in seen
        except TypeError:  # a list or a mapping used as a key (``? [a, b]``)
            what = "a list" if isinstance(key_node, yaml.SequenceNode) else "a mapping"
            raise ScenarioError(
                "<yaml>",
                f"the mapping key{_mark(key_node.start_mark)} is {what}; "
                "keys must be plain names such as tank or radius",
            ) from None
        if duplicate:
            line = key_node.start_mark.line + 1
            raise ScenarioError(_key_text(key), f"duplicate key {_short(key)} (line {line})")
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _mark(mark: yaml.Mark | None) -> str:
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def _yaml_message(err: yaml.YAMLError, text: str) -> str:
    """PyYAML's error (problem, where, context) on one line, with 1-based lines and columns."""
    if isinstance(err, yaml.reader.ReaderError) and isinstance(err.character, int):
        line = text.count("\n", 0, err.position) + 1
        return f"unacceptable character #x{err.character:04x} at line {line}: {err.reason}"
    if isinstance(err, yaml.MarkedYAMLError) and err.problem:
        out = f"{err.problem}{_mark(err.problem_mark)}"
        if err.context:
            out += f" ({err.context}{_mark(err.context_mark)})"
        return out
    return " ".join(str(err).split())


def parse_yaml(text: str, levels: str = "a scenario needs 3 levels") -> object:
    """The YAML document in ``text``, read strictly (a repeated key is refused, not silently dropped), or a
    one-line ScenarioError (source not yet set) for anything that fails; ``levels`` says how deep the
    caller's documents nest (the study files read theirs here too)."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 -- a SafeLoader subclass
    except ScenarioError:
        raise
    except yaml.YAMLError as err:
        raise ScenarioError("<yaml>", f"not valid YAML: {_yaml_message(err, text)}") from None
    except RecursionError:  # PyYAML composes nested collections recursively
        raise ScenarioError(
            "<yaml>", f"lists or mappings are nested too deeply to read ({levels})"
        ) from None
    except Exception as err:  # noqa: BLE001 -- whatever else PyYAML lets through: still a content error
        raise ScenarioError("<yaml>", f"not valid YAML: {type(err).__name__}: {_short(str(err))}") from None


def _decode(raw: bytes) -> str:
    """File bytes as text: UTF-8 and at most MAX_FILE_BYTES (a leading byte-order mark is left for
    PyYAML, which skips it)."""
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(
            "<file>", f"is larger than {MAX_FILE_BYTES >> 20} MiB; a scenario file is a few kilobytes of YAML"
        )
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise ScenarioError(
            "<file>",
            f"is not UTF-8 text: byte 0x{raw[err.start]:02x} at offset {err.start} (line {line}) "
            "cannot be decoded; save the file as UTF-8",
        ) from None


def _from_text(text: str, source: str) -> Scenario:
    try:
        data = parse_yaml(text)
    except ScenarioError as err:
        raise err.from_source(source) from None
    return Scenario.from_dict(data, source=source)


def from_yaml(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario YAML file (UTF-8, at most :data:`MAX_FILE_BYTES`).

    Raises:
        FileNotFoundError: naming the path when the file does not exist (IsADirectoryError: a folder).
        ScenarioError: naming the file and the field when the content is invalid: whatever the bytes
            are (not UTF-8, not YAML, nested too deeply, a key that is a list, a 400-digit number...),
            nothing else is raised for the content.
    """
    p = Path(path)
    if p.is_dir():
        raise IsADirectoryError(21, "scenario path is a folder, not a YAML file", str(p))
    if not p.is_file():
        raise FileNotFoundError(2, "scenario file not found", str(p))
    with p.open("rb") as file:
        raw = file.read(MAX_FILE_BYTES + 1)
    try:
        text = _decode(raw)
    except ScenarioError as err:
        raise err.from_source(str(p)) from None
    return _from_text(text, str(p))


def names() -> list[str]:
    """Names of the built-in scenarios (paper Section V)."""
    return list(_BUILTIN_NAMES)


@functools.lru_cache(maxsize=None)
def _builtin(name: str) -> Scenario:
    # Scenarios are frozen, so one shared instance per built-in is safe. The YAML files are package data
    # of dogwalk_env.scenarios, the package this module sits in (``__name__`` would be this module).
    resource = resources.files(__package__).joinpath(f"{name}.yaml")
    return _from_text(resource.read_text(encoding="utf-8"), f"{name}.yaml (built-in)")


def load(name_or_path: str | os.PathLike[str] | Scenario) -> Scenario:
    """A built-in by name, a scenario YAML file by path (.yaml/.yml), or a Scenario passed through.

    Raises:
        ScenarioError: unknown name (the message lists :func:`names`) or invalid content.
        FileNotFoundError: a .yaml/.yml path that does not exist.
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(f"load() takes a scenario name, a path or a Scenario, got {_describe(name_or_path)}")
    if isinstance(name_or_path, str) and name_or_path in _BUILTIN_NAMES:
        return _builtin(name_or_path)
    path = Path(name_or_path)
    if path.suffix.lower() in YAML_SUFFIXES:
        return from_yaml(path)
    raise ScenarioError(
        "scenario",
        f"unknown scenario {os.fspath(name_or_path)!r}: give a built-in name ({', '.join(_BUILTIN_NAMES)}) "
        f"or a path to a {'/'.join(YAML_SUFFIXES)} file",
    )
