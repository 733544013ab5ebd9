"""Helpers shared by the benchmark scripts: the row format and the JSON writer."""

from __future__ import annotations

import json
from typing import Any


def record(name: str, n_envs: int, ours: float, peer: str, peer_rate: float) -> dict[str, Any]:
    """One benchmark row: ``{name, n_envs, env_steps_per_s, peer, peer_env_steps_per_s, ratio}``."""
    return {
        "name": name,
        "n_envs": n_envs,
        "env_steps_per_s": round(ours, 1),
        "peer": peer,
        "peer_env_steps_per_s": round(peer_rate, 1),
        "ratio": round(ours / peer_rate, 2),
    }


def write_json(path: str | None, records: list[dict[str, Any]]) -> None:
    """Write the rows to ``path`` (nothing when it is None)."""
    if path:
        with open(path, "w", encoding="utf-8") as fh:
            json.dump(records, fh, indent=2)
