"""Shared test helpers."""

from __future__ import annotations

from pathlib import Path

import yaml

from dogwalk_env.scenarios import load


def write_short_scenario(directory: Path, time_limit: float, base: str = "empty", name: str = "short") -> str:
    """A copy of a built-in scenario with a short time limit, written as YAML; returns its path."""
    data = load(base).to_dict()
    data["name"], data["time_limit"] = name, time_limit
    path = Path(directory) / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return str(path)
