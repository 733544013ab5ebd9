"""Scenario files: reading a scenario YAML file, and the built-in scenarios by name.

The built-in YAML files live next to this module (package data ``scenarios/*.yaml``); the schema they
follow is described in :mod:`dogwalk_env.scenarios.schema`.

Built-ins (paper Section V, ERRATA "What the paper reports"): ``empty``, ``case1``, ``case2``,
``case3`` and ``obscured_tank``; see :func:`names` and each file's ``description``.
"""

from __future__ import annotations

import functools
import os
from importlib import resources
from pathlib import Path
from typing import Final

import yaml

from dogwalk_env.scenarios.fields import ScenarioError, _describe
from dogwalk_env.scenarios.schema import Scenario

__all__ = ["from_yaml", "load", "names"]

# Built-in scenario names, in the order the paper presents them (Section V).
_BUILTIN_NAMES: Final[tuple[str, ...]] = ("empty", "case1", "case2", "case3", "obscured_tank")
_YAML_SUFFIXES: Final[tuple[str, ...]] = (".yaml", ".yml")


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys instead of silently keeping the last one."""


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: set = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise ScenarioError(str(key), f"duplicate key {key!r} (line {key_node.start_mark.line + 1})")
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def _from_text(text: str, source: str) -> Scenario:
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 -- a SafeLoader subclass
    except ScenarioError as err:
        raise err.from_source(source) from None
    except yaml.YAMLError as err:
        raise ScenarioError("<yaml>", f"not valid YAML: {err}", source) from None
    return Scenario.from_dict(data, source=source)


def from_yaml(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario YAML file.

    Raises:
        FileNotFoundError: naming the path when the file does not exist.
        ScenarioError: naming the file and the field when the content is invalid.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(2, "scenario file not found", str(p))
    return _from_text(p.read_text(encoding="utf-8"), str(p))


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
    if path.suffix.lower() in _YAML_SUFFIXES:
        return from_yaml(path)
    raise ScenarioError(
        "scenario",
        f"unknown scenario {os.fspath(name_or_path)!r}: give a built-in name ({', '.join(_BUILTIN_NAMES)}) "
        f"or a path to a {'/'.join(_YAML_SUFFIXES)} file",
    )
