"""Statistics of evaluated episodes: Wilson intervals, one summary row per (policy, scenario), the table.

The rows are the ``summary`` of the ``dogwalk evaluate --json`` schema (README, docs/cli.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Final

import numpy as np

#: Two-sided 95% normal quantile, Phi^-1(0.975), for the Wilson score interval.
Z_95: Final[float] = 1.959963984540054
#: Episode outcomes, in the order tables list them.
OUTCOME_KEYS: Final[tuple[str, ...]] = ("success", "collision", "formation_broken", "timeout", "physics_error")


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson 1927); (0, 1) when n = 0.

    centre = (p + z^2/2n) / (1 + z^2/n), half width = z sqrt(p(1-p)/n + z^2/4n^2) / (1 + z^2/n).
    """
    if n < 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got successes={successes}, n={n}")
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _mean(values: Sequence[float]) -> float | None:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return round(float(np.mean(vals)), 3) if vals else None


def summarize(records: Sequence[Mapping[str, Any]], by: tuple[str, str] = ("policy", "scenario")) -> list[dict[str, Any]]:
    """One row per (policy, scenario) -- or per the two record keys ``by`` -- in first-seen order."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for rec in records:
        groups.setdefault((rec[by[0]], rec[by[1]]), []).append(rec)
    rows = []
    for (pol, sc), recs in groups.items():
        n = len(recs)
        count = {o: sum(r["outcome"] == o for r in recs) for o in OUTCOME_KEYS}
        lo, hi = wilson_interval(count["success"], n)
        clearances = [r["min_clearance_m"] for r in recs if r["min_clearance_m"] is not None]
        rows.append({
            by[0]: pol,
            by[1]: sc,
            "episodes": n,
            "successes": count["success"],
            "success_rate": round(count["success"] / n, 4),
            "success_ci95": [round(lo, 4), round(hi, 4)],
            "collision_rate": round(count["collision"] / n, 4),
            "formation_break_rate": round(count["formation_broken"] / n, 4),
            "timeout_rate": round(count["timeout"] / n, 4),
            "physics_error_rate": round(count["physics_error"] / n, 4),  # wrench mode only
            "mean_time_to_target_s": _mean([r["time_s"] for r in recs if r["success"]]),
            "mean_asv_path_m": _mean([r["asv_path_m"] for r in recs]),
            "mean_auv_path_m": _mean([r["auv_path_m"] for r in recs]),
            "min_clearance_m": round(min(clearances), 3) if clearances else None,
            "mean_time_outside_safe_s": _mean([r["time_outside_safe_s"] for r in recs]),
        })
    return rows


_COLUMNS: Final[tuple[tuple[str, str], ...]] = (
    ("policy", "policy"),
    ("scenario", "scenario"),
    ("episodes", "n"),
    ("success", "success [95% CI]"),
    ("collision_rate", "collision"),
    ("formation_break_rate", "form.break"),
    ("timeout_rate", "timeout"),
    ("mean_time_to_target_s", "t_target s"),
    ("mean_asv_path_m", "ASV path m"),
    ("mean_auv_path_m", "AUV path m"),
    ("min_clearance_m", "min clear m"),
    ("mean_time_outside_safe_s", "out of S s"),
)


def _cell(row: Mapping[str, Any], key: str) -> str:
    if key == "success":
        lo, hi = row["success_ci95"]
        return f"{row['success_rate']:.2f} [{lo:.2f}, {hi:.2f}]"
    value = row[key]
    if value is None:
        return "-"
    if key.endswith("_rate"):
        return f"{value:.2f}"
    if isinstance(value, float):
        return f"{value:.2f}"
    return str(value)


def format_table(rows: Sequence[Mapping[str, Any]], preset: str | None = None,
                 heads: tuple[str, str] = ("policy", "scenario")) -> str:
    """The summary as a plain-text table (rates as fractions; '-' where undefined), under a line naming
    the EnvConfig ``preset`` when one is given (the rows stay as they were before presets existed);
    ``heads`` name the first two columns (a study's rows are variants and families)."""
    cells = [[*heads, *(head for _, head in _COLUMNS[2:])]] + [[_cell(r, k) for k, _ in _COLUMNS] for r in rows]
    widths = [max(len(line[c]) for line in cells) for c in range(len(_COLUMNS))]
    left = {0, 1}  # text columns

    def fmt(line: list[str]) -> str:
        return "  ".join(v.ljust(w) if c in left else v.rjust(w) for c, (v, w) in enumerate(zip(line, widths))).rstrip()

    rule = "  ".join("-" * w for w in widths)
    title = [] if preset is None else [f"preset: {preset}"]
    return "\n".join([*title, fmt(cells[0]), rule, *(fmt(line) for line in cells[1:])])


#: Record keys that differ between the episodes of one run repeated (what names the episode, not the run).
_EPISODE_KEYS: Final[frozenset[str]] = frozenset({"episode", "seed", "base_seed", "replay"})


def repeated_runs(records: Sequence[Mapping[str, Any]],
                  by: tuple[str, str] = ("policy", "scenario")) -> list[tuple[str, str, int]]:
    """``(by[0], by[1], n)`` of each group of ``n > 1`` episodes whose records are all alike but for the
    episode and seed: one run repeated (a fixed tank without sensor noise is deterministic), so its
    interval counts copies of one outcome as ``n`` independent ones."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for rec in records:
        groups.setdefault((rec[by[0]], rec[by[1]]), []).append(rec)
    out = []
    for (a, b), recs in groups.items():
        runs = {repr(sorted((k, v) for k, v in r.items() if k not in _EPISODE_KEYS)) for r in recs}
        if len(recs) > 1 and len(runs) == 1:
            out.append((a, b, len(recs)))
    return out


def repeat_note(records: Sequence[Mapping[str, Any]], by: tuple[str, str] = ("policy", "scenario")) -> str | None:
    """One line naming the rows whose episodes are one run repeated (:func:`repeated_runs`); None if none."""
    rows = repeated_runs(records, by)
    if not rows:
        return None
    named = ", ".join(f"{a} on {b}" for a, b, _ in rows[:4]) + (f" and {len(rows) - 4} more" if len(rows) > 4 else "")
    return (f"{len(rows)} row(s) repeat one run in every episode ({named}): a fixed tank without sensor noise is "
            f"deterministic, so n and the interval count copies of one outcome; sensor noise or a random family "
            f"makes the episodes differ")


def collision_note(records: Sequence[Mapping[str, Any]]) -> str | None:
    """One line saying what the collisions were with (the table's "min clear m" is the AUV's clearance to
    obstacles, so a wall or robot hit would otherwise look like a contradiction); None without any."""
    counts: dict[str, dict[str, int]] = {}
    for rec in records:
        for agent, hit in (rec.get("collision_with") or {}).items():
            key = f"{rec['policy']} on {rec['scenario']}"
            counts.setdefault(key, {})
            counts[key][f"{agent.upper()}-{hit}"] = counts[key].get(f"{agent.upper()}-{hit}", 0) + 1
    if not counts:
        return None
    parts = [f"{key}: " + ", ".join(f"{n} {what}" for what, n in sorted(hits.items())) for key, hits in counts.items()]
    return "collisions (robot-what it hit; 'min clear m' is to obstacles only): " + "; ".join(parts)
