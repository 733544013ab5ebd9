r"""Figures for ``dogwalk show`` and ``dogwalk evaluate --plots`` (the ``viz`` extra).

Matplotlib and imageio are imported only when a figure or animation is made; when one is missing a
:class:`VizDependencyError` says which extra to install.

* :func:`episode_figure`: one episode as in the paper's Figs. 5/6: top-down trajectories of both robots
  over the obstacles and walls, coloured by the active level (0 green, 1 blue, 2 purple; paper Fig. 4
  colour code), start, end, target and collision markers, and beneath it the time series the controllers
  act on, with the Level 1/2 intervals shaded. Every kind of artist drawn has a legend entry; symbols
  are matplotlib mathtext ($K_P/K_V$, $d_O$, $\Omega_S$, $d_W$, $\lambda$) with their units.
* :func:`comparison_figure`: one scenario, one top-down panel per policy (baseline vs dog walking, as
  in Fig. 5(a-c)).
* :func:`save_figure`: ``.png`` (raster, ``dpi``), ``.pdf`` or ``.svg`` (vector; PDF fonts embedded as
  TrueType, not Type 3).
Animations (GIF, MP4) are in :mod:`dogwalk.animation`.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np

from dogwalk.figure_text import fit_titles
from dogwalk_env.atomic import atomic_output
from dogwalk_env.config import EnvConfig
from dogwalk_env.hulls import ASV_DRAFT, AUV_HULL
from dogwalk_env.scenarios import Box, Scenario

VIZ_HINT: Final[str] = "pip install -e \".[viz]\" (from the repository's folder)"
#: Level colours (paper Figs. 4 and 5: Level 0 green, 1 blue, 2 purple).
LEVEL_COLOURS: Final[dict[int, str]] = {0: "#2ca02c", 1: "#1f77b4", 2: "#8e44ad"}
#: What each level is (paper Section V).
LEVEL_NAMES: Final[dict[int, str]] = {0: "visual connection", 1: "obstacle avoidance", 2: "avoidance-side cue"}
#: Opacity of the Level 1/2 background spans in the time plots (and of their legend patches).
SPAN_ALPHA: Final[float] = 0.15
#: Figure suffixes ``save_figure`` writes: raster PNG, vector PDF and SVG.
FIGURE_SUFFIXES: Final[tuple[str, ...]] = (".png", ".pdf", ".svg")
#: Which episodes ``evaluate --plots`` draws (see :func:`episodes_to_plot`).
PLOT_EPISODES: Final[tuple[str, ...]] = ("first", "failures", "all")
_FIG_DPI: Final[int] = 110
#: Default resolution of saved PNGs (dots per inch).
DEFAULT_DPI: Final[int] = 150
_COLLISION_COLOUR: Final[str] = "#d62728"
#: Obstacle kinds: fill, hatch, legend label.
OBSTACLE_STYLES: Final[dict[str, dict[str, Any]]] = {
    "surface": {"fc": "#7a7f8c", "hatch": "////", "label": "surface-piercing obstacle\n(blocks both robots)"},
    "auv_band": {"fc": "#3d4049", "hatch": None,
                 "label": "submerged obstacle in the AUV's depth band\n(the ASV passes over)"},
    "below_auv": {"fc": "#c9d0da", "hatch": None, "label": "submerged obstacle below the AUV\n(both pass over)"},
    "above_auv": {"fc": "#e3d9c6", "hatch": None,
                  "label": "submerged obstacle above the AUV\n(the AUV passes under, the ASV over)"},
}


class VizDependencyError(ImportError):
    """A plotting or animation dependency is missing; the message says what to install."""


def _require(module: str, purpose: str, hint: str = VIZ_HINT) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError:
        raise VizDependencyError(f"{purpose} needs {module.split('.')[0]}, which is not installed: {hint}") from None


def _figure(figsize: tuple[float, float]) -> Any:
    # A bare Figure (no pyplot): no GUI backend, no global figure registry.
    figure = _require("matplotlib.figure", "drawing figures")
    return figure.Figure(figsize=figsize, dpi=_FIG_DPI, layout="constrained")


def step_levels(result: Any) -> np.ndarray:
    """Active level per action step: the max of the two controllers' record levels ([T - 1] int)."""
    recs = list(result.records.values())
    n = min((len(r) for r in recs), default=0)
    if n == 0:
        return np.zeros(0, dtype=int)
    return np.array([max(r[k].level for r in recs) for k in range(n)], dtype=int)


def _record_series(result: Any, agent: str, attr: str) -> np.ndarray:
    return np.array([getattr(r, attr) for r in result.records.get(agent, [])], dtype=float)


def obstacle_kind(obstacle: Any, scenario: Scenario) -> str:
    """How an obstacle stands against the robots' depths (what :data:`OBSTACLE_STYLES` draws):

    ``"surface"``: its top is above the ASV's draft (it pierces the surface; the ASV hits it too);
    ``"auv_band"``: submerged, overlapping the AUV hull's z-extent at its start depth (the AUV must go round);
    ``"below_auv"`` / ``"above_auv"``: submerged, clear of the AUV's depth band (it passes over / under).
    """
    if obstacle.z_max > -ASV_DRAFT:
        return "surface"
    half = 0.5 * AUV_HULL[2]
    if obstacle.z_max <= scenario.auv.z - half:
        return "below_auv"
    if obstacle.z_min >= scenario.auv.z + half:
        return "above_auv"
    return "auv_band"


class _Handles:
    """Legend entries in drawing order, one per label."""

    def __init__(self) -> None:
        self.items: dict[str, Any] = {}

    def add(self, handle: Any) -> None:
        self.items.setdefault(handle.get_label(), handle)

    def merge(self, other: _Handles) -> None:
        for h in other.items.values():
            self.add(h)


def _draw_tank(ax: Any, scenario: Scenario, handles: _Handles) -> None:
    patches = _require("matplotlib.patches", "drawing figures")
    lines = _require("matplotlib.lines", "drawing figures")
    tank = scenario.tank
    ax.add_patch(patches.Rectangle((0.0, 0.0), tank.length, tank.width, fill=False, lw=3.0, ec="black", zorder=3))
    handles.add(lines.Line2D([], [], color="black", lw=3.0, label="tank wall"))
    kinds: set[str] = set()
    for ob in scenario.obstacles:
        kind = obstacle_kind(ob, scenario)
        kinds.add(kind)
        st = OBSTACLE_STYLES[kind]
        style = {"fc": st["fc"], "hatch": st["hatch"], "ec": "black", "lw": 1.0, "zorder": 2}
        if isinstance(ob, Box):
            ax.add_patch(patches.Polygon(np.array(ob.corners()), closed=True, **style))
        else:
            ax.add_patch(patches.Circle((ob.x, ob.y), ob.radius, **style))
    path = np.array([(scenario.asv.x, scenario.asv.y), *scenario.path])
    ax.plot(path[:, 0], path[:, 1], ls="--", color="0.55", lw=1.0, zorder=1)
    handles.add(lines.Line2D([], [], color="0.55", ls="--", lw=1.0, label="planned path (ASV)"))
    ax.plot(*scenario.target, marker="*", ms=14, color="#e132c8", mec="black", zorder=6, ls="none")
    handles.add(lines.Line2D([], [], color="#e132c8", marker="*", ms=12, mec="black", ls="none", label="target"))
    for kind in OBSTACLE_STYLES:
        if kind in kinds:
            st = OBSTACLE_STYLES[kind]
            handles.add(patches.Patch(fc=st["fc"], hatch=st["hatch"], ec="black", lw=1.0, label=st["label"]))
    ax.set_xlim(-0.1, tank.length + 0.1)
    ax.set_ylim(-0.1, tank.width + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")


def _level_handles(handles: _Handles, present: set[int]) -> None:
    """Legend entries of the levels the trajectories are coloured by (only those drawn)."""
    lines = _require("matplotlib.lines", "drawing figures")
    for k in sorted(set(LEVEL_COLOURS) & present):
        handles.add(lines.Line2D([], [], color=LEVEL_COLOURS[k], lw=3, label=f"Level {k}: {LEVEL_NAMES[k]}"))


def collisions(result: Any) -> list[tuple[str, str]]:
    """(robot, what it hit) of each robot that collided, ``[]`` unless the outcome is a collision."""
    if getattr(result, "outcome", None) != "collision":
        return []
    hits = getattr(result, "collision_with", {}) or {}
    return [(agent, hit) for agent, hit in hits.items() if hit and hit != "none"]


def collision_text(agent: str, hit: str) -> str:
    """``"collision: AUV with wall"``; a robot-robot hit names the other robot."""
    other = {"asv": "AUV", "auv": "ASV"}.get(agent, "robot")
    return f"collision: {agent.upper()} with {other if hit == 'robot' else hit}"


def _draw_trajectories(ax: Any, result: Any, handles: _Handles) -> None:
    collections = _require("matplotlib.collections", "drawing figures")
    lines = _require("matplotlib.lines", "drawing figures")
    levels = step_levels(result)
    colours = [LEVEL_COLOURS.get(int(lv), "black") for lv in levels]
    robots = {"asv": (result.asv_poses, 4.0, 0.45, "s"), "auv": (result.auv_poses, 1.6, 1.0, "o")}
    drawn: set[int] = set()  # the levels the segments are coloured by
    for poses, lw, alpha, marker in robots.values():
        xy = poses[:, :2]
        n = min(len(xy) - 1, len(colours))
        drawn.update(int(lv) for lv in levels[:n])
        if n > 0:
            segs = np.stack([xy[:n], xy[1 : n + 1]], axis=1)
            ax.add_collection(collections.LineCollection(segs, colors=colours[:n], linewidths=lw, alpha=alpha,
                                                         capstyle="round", zorder=4))
        ax.plot(xy[0, 0], xy[0, 1], marker=marker, ms=7, mfc="white", mec="black", ls="none", zorder=5)
        ax.plot(xy[-1, 0], xy[-1, 1], marker=marker, ms=7, mfc="black", mec="black", ls="none", zorder=5)
    _level_handles(handles, drawn)
    handles.add(lines.Line2D([], [], color="0.3", lw=4.0, alpha=0.45, marker="s", mfc="white", mec="black",
                             label="ASV (thick line, square)"))
    handles.add(lines.Line2D([], [], color="0.3", lw=1.6, marker="o", mfc="white", mec="black",
                             label="AUV (thin line, circle)"))
    handles.add(lines.Line2D([], [], marker="o", ms=7, mfc="white", mec="black", ls="none", label="start"))
    handles.add(lines.Line2D([], [], marker="o", ms=7, mfc="black", mec="black", ls="none", label="end"))
    for agent, hit in collisions(result):
        poses = robots[agent][0] if agent in robots else None
        if poses is None:
            continue
        text = collision_text(agent, hit)
        style = {"marker": "X", "ms": 13, "mfc": _COLLISION_COLOUR, "mec": "black", "mew": 1.0, "ls": "none"}
        ax.plot(poses[-1, 0], poses[-1, 1], zorder=7, label=text, **style)
        handles.add(lines.Line2D([], [], label=text, **style))


_LEGEND_ORDER: Final[tuple[str, ...]] = ("Level", "ASV", "AUV", "start", "end", "target", "planned path",
                                         "tank wall", "surface-piercing", "submerged", "collision")


def _legend(ax: Any, handles: _Handles, fontsize: float = 8) -> None:
    """The top view's legend, outside on the right: levels, robots, markers, tank, obstacles, collisions."""

    def rank(label: str) -> int:
        return next((k for k, p in enumerate(_LEGEND_ORDER) if label.startswith(p)), len(_LEGEND_ORDER))

    ordered = sorted(handles.items.values(), key=lambda h: rank(h.get_label()))  # stable within a rank
    ax.legend(handles=ordered, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=fontsize, frameon=False,
              borderaxespad=0.0)


def _noise(result: Any) -> str:
    """The episode's conditions for a title: its preset (where known) and the sensor noise."""
    preset = getattr(result, "preset", "")
    return (f"{preset} preset, " if preset else "") + ("noise on" if getattr(result, "noise", False) else "noise off")


def _outcome(result: Any) -> str:
    text = f"{result.outcome} at $t$ = {result.time_s:.1f} s"
    hits = collisions(result)
    if hits:
        text += " (" + "; ".join(collision_text(a, h) for a, h in hits) + ")"
    return text


def _title(result: Any, label: str | None) -> str:
    return (f"{result.policy} on {label or result.scenario}, seed {result.seed}, {_noise(result)}\n"
            f"{_outcome(result)}")


def _shade_levels(ax: Any, times: np.ndarray, levels: np.ndarray) -> set[int]:
    """Light background spans where Level 1 or 2 is active; returns the levels shaded."""
    shaded: set[int] = set()
    k = 0
    while k < len(levels):  # ends: every pass advances k by at least one
        j = k
        while j + 1 < len(levels) and levels[j + 1] == levels[k]:
            j += 1
        if levels[k] > 0:
            ax.axvspan(times[k], times[min(j + 1, len(times) - 1)], color=LEVEL_COLOURS.get(int(levels[k]), "0.5"),
                       alpha=SPAN_ALPHA, lw=0)
            shaded.add(int(levels[k]))
        k = j + 1
    return shaded


def episode_figure(result: Any, scenario: Scenario, config: EnvConfig | None = None, label: str | None = None) -> Any:
    """The Figs. 5/6-like figure of one episode (a matplotlib ``Figure``).

    Args:
        result: A :class:`dogwalk_policies.runner.EpisodeResult` with its trace.
        scenario: The scenario it ran on (for walls and obstacles).
        config: The env configuration (camera size and Omega_S); default :class:`EnvConfig()`.
        label: The scenario as the user named it (``random:1-3``, a file's name); default the scenario's name.
    """
    patches = _require("matplotlib.patches", "drawing figures")
    cfg = config or EnvConfig()
    fig = _figure((10.0, 12.5))
    grid = fig.add_gridspec(5, 1, height_ratios=[3.2, 1, 1, 1, 1])
    top = fig.add_subplot(grid[0])
    top.set_anchor("W")  # the equal-aspect top view sits left, its legend in the room on the right
    handles = _Handles()
    _draw_trajectories(top, result, handles)
    _draw_tank(top, scenario, handles)
    _legend(top, handles)
    top.set_title(_title(result, label), fontsize=10)

    t = result.times
    levels = step_levels(result)
    axes = [fig.add_subplot(grid[i]) for i in range(1, 5)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    shaded: set[int] = set()
    for a in axes:
        shaded |= _shade_levels(a, t, levels)
        a.grid(alpha=0.3)
    asv, auv = result.observations["asv"], result.observations["auv"]
    fa, fu = result.fields["asv"], result.fields["auv"]
    cx, cy = 0.5 * cfg.camera_width, 0.5 * cfg.camera_height
    small = {"fontsize": 7, "loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "frameon": False,
             "borderaxespad": 0.0}

    # (1) AUV tag in the ASV's down camera, pixels from the image centre; Omega_S and the image edge.
    ax = axes[0]
    seen = asv[:, fa["tag_detected"]][:, 0] > 0.5
    px = np.where(seen, asv[:, fa["tag_pixel"]][:, 0] * cx, np.nan)
    py = np.where(seen, asv[:, fa["tag_pixel"]][:, 1] * cy, np.nan)
    ax.plot(t, px, color="tab:blue", lw=1.2, label="$u - c_x$")
    ax.plot(t, py, color="tab:orange", lw=1.2, label="$v - c_y$")
    sx, sy = cfg.safe_area[0] * cx, cfg.safe_area[1] * cy
    for bound, colour, axis in ((sx, "tab:blue", "x"), (sy, "tab:orange", "y")):
        ax.axhline(bound, color=colour, ls="--", lw=0.8, label=rf"$\Omega_S$ bound in ${axis}$ ($\pm${bound:.0f} px)")
        ax.axhline(-bound, color=colour, ls="--", lw=0.8)
    # Colour by image axis as the Omega_S bounds; dotted: the image edge (two greys of two dash patterns
    # were one swatch in the legend).
    for bound, colour, axis in ((cx, "tab:blue", "x"), (cy, "tab:orange", "y")):
        ax.axhline(bound, color=colour, ls=":", lw=0.9,
                   label=rf"image edge in ${axis}$ ($\Omega_I$ bound, $\pm${bound:.0f} px)")
        ax.axhline(-bound, color=colour, ls=":", lw=0.9)
    ax.set_ylabel("$u - c_x$, $v - c_y$ (px)")
    ax.set_title(f"ASV camera ({cfg.camera_width}\u00d7{cfg.camera_height} px): AUV tag offset from the image centre "
                 "(gaps: tag not detected)", fontsize=8)
    extra = [patches.Patch(color=LEVEL_COLOURS[k], alpha=SPAN_ALPHA, lw=0,
                           label=f"Level {k} active (shaded, all time plots)") for k in sorted(shaded)]
    ax.legend(handles=ax.get_legend_handles_labels()[0] + extra, **small)

    # (2) AUV sonar range d_O; (3) ASV wall distance d_W (< 0 wall on the left).
    axes[1].plot(t, auv[:, fu["sonar_range"]][:, 0], color="tab:red", lw=1.2, label="$d_O$, nearest return")
    axes[1].axhline(cfg.sonar_max_range, color="0.5", ls=":", lw=0.8,
                    label=f"sonar max range ({cfg.sonar_max_range:g} m)")
    axes[1].set_ylabel("$d_O$ (m)")
    axes[1].set_title("AUV sonar: distance to the nearest obstacle ahead", fontsize=8)
    axes[1].legend(**small)
    axes[2].plot(t, asv[:, fa["wall_distance"]][:, 0], color="tab:brown", lw=1.2, label="$d_W$, nearest wall")
    axes[2].axhline(0.0, color="0.5", lw=0.6, label="$d_W = 0$ (left / right)")
    axes[2].set_ylabel("$d_W$ (m)")
    axes[2].set_title("ASV LiDAR: signed wall distance ($d_W < 0$: wall on the left, $> 0$: on the right)",
                      fontsize=8)
    axes[2].legend(**small)

    # (4) The AUV's lambda and the ASV's K_P / K_V (controller records, one per action).
    ax = axes[3]
    tr = t[: len(levels)]
    lam = _record_series(result, "auv", "lam")[: len(tr)]
    kr = _record_series(result, "asv", "k_ratio")[: len(tr)]
    if np.any(np.isfinite(lam)):
        ax.step(tr, lam, where="post", color="tab:purple", lw=1.2, label=r"$\lambda$ (AUV, left axis)")
    ax.set_ylabel(r"$\lambda$ (AUV)")
    ax.set_ylim(-1.5, 1.5)
    twin = ax.twinx()
    if np.any(np.isfinite(kr)):
        twin.plot(tr, kr, color="tab:green", lw=1.2, label="$K_P/K_V$ (ASV, right axis)")
        # Balanced weighting (1.0) sits in the lower half, clear of lambda's +-1 levels.
        twin.set_ylim(0.0, max(2.5, 1.1 * float(np.nanmax(kr))))
    twin.set_ylabel("$K_P/K_V$ (ASV)")
    if not (np.any(np.isfinite(lam)) or np.any(np.isfinite(kr))):
        ax.text(0.5, 0.5, rf"{result.policy} reports no $\lambda$ or $K_P/K_V$", transform=ax.transAxes,
                ha="center", va="center", fontsize=8, color="0.4")
    found = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
    if found:
        ax.legend(handles=found, **{**small, "bbox_to_anchor": (1.09, 1.0)})
    ax.set_title(r"AUV avoidance direction $\lambda$ ($+1$ left, $-1$ right) and ASV weighting $K_P/K_V$",
                 fontsize=8)
    ax.set_xlabel("$t$ (s)")
    axes[0].set_xlim(0.0, max(float(t[-1]), 1e-3))
    return fig


def comparison_figure(results: Sequence[Any], scenario: Scenario, label: str | None = None,
                      episode: int = 0) -> Any:
    """One top-down panel per policy on the same scenario (as the paper's Fig. 5(a-c)).

    Args:
        results: One :class:`~dogwalk_policies.runner.EpisodeResult` per policy, same episode.
        scenario: The tank they ran in.
        label: The scenario label as given (``random:1-3``); default the scenario's name.
        episode: The episode index ``i`` (its seed is the results' seed, ``S + i``).
    """
    if not results:
        raise ValueError("comparison_figure needs at least one episode result")
    n = len(results)
    fig = _figure((4.6 * n + 3.4, 4.6))
    axes = [fig.add_subplot(1, n, i + 1) for i in range(n)]
    handles = _Handles()
    for ax, res in zip(axes, results):
        _draw_trajectories(ax, res, handles)
        _draw_tank(ax, scenario, handles)
        ax.set_title(f"{res.policy}\n{_outcome(res)}", fontsize=9)
    _legend(axes[-1], handles, fontsize=7.5)
    fig.suptitle(f"{label or scenario.name}, episode {episode}, seed {results[0].seed}, {_noise(results[0])}",
                 fontsize=10)
    return fig


def save_figure(fig: Any, path: str | Path, dpi: int | None = None, *, fit: bool = True) -> Path:
    """Save a figure (parents created) and return the path.

    ``.png`` is raster at ``dpi`` dots per inch (default :data:`DEFAULT_DPI`); ``.pdf`` and ``.svg`` are
    vector (lines, patches and text; PDF fonts embedded as TrueType, SVG text as paths). With ``fit`` a
    title that would run past the figure's edge is broken into lines first (:func:`fit_titles`; pass False
    for a second format of a figure already fitted).
    """
    matplotlib = _require("matplotlib", "drawing figures")
    p = Path(path)
    if p.suffix.lower() not in FIGURE_SUFFIXES:
        raise ValueError(f"figure file must end in {', '.join(FIGURE_SUFFIXES)}, got {p.name!r}")
    if fit:
        fit_titles(fig)
    with (matplotlib.rc_context({"pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "path",
                                 "svg.hashsalt": "dogwalk"}),
          atomic_output(p) as tmp):
        fig.savefig(tmp, format=p.suffix[1:].lower(), dpi=dpi or DEFAULT_DPI, metadata=_metadata(p.suffix.lower()))
    return p


def _metadata(suffix: str) -> dict[str, Any] | None:
    # No creation date: the same figure gives the same file.
    if suffix == ".pdf":
        return {"CreationDate": None}
    if suffix == ".svg":
        return {"Date": None}
    return None


def episodes_to_plot(records: Iterable[Mapping[str, Any]], which: str) -> dict[str, list[int]]:
    """{scenario label: episode indices} that ``evaluate --plots-episodes which`` draws.

    ``first``: episode 0; ``failures``: every episode some policy did not succeed in; ``all``: every one.
    """
    if which not in PLOT_EPISODES:
        raise ValueError(f"which must be one of {', '.join(PLOT_EPISODES)}, got {which!r}")
    out: dict[str, set[int]] = {}
    for rec in records:
        chosen = out.setdefault(rec["scenario"], set())
        ep = int(rec["episode"])
        if which == "all" or (which == "first" and ep == 0) or (which == "failures" and not rec["success"]):
            chosen.add(ep)
    return {label: sorted(eps) for label, eps in out.items() if eps}
