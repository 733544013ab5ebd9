r"""Figures and animations for ``dogwalk show`` and ``dogwalk evaluate --plots`` (the ``viz`` extra).

Matplotlib and imageio are imported only when a figure or animation is made; when one is missing a
:class:`VizDependencyError` says which extra to install.

* :func:`episode_figure`: one episode as in the paper's Fig. 4/5: top-down trajectories of both robots
  over the obstacles and walls, coloured by the active level (0 green, 1 blue, 2 purple; paper Fig. 3
  colour code), start, end, target and collision markers, and beneath it the time series the controllers
  act on, with the Level 1/2 intervals shaded. Every kind of artist drawn has a legend entry; symbols
  are matplotlib mathtext ($K_P/K_V$, $d_O$, $\Omega_S$, $d_W$, $\lambda$) with their units.
* :func:`comparison_figure`: one scenario, one top-down panel per policy (baseline vs dog walking, as
  in Fig. 4(a-c)).
* :func:`save_figure`: ``.png`` (raster, ``dpi``), ``.pdf`` or ``.svg`` (vector; PDF fonts embedded as
  TrueType, not Type 3).
* :func:`write_animation`: a ``.gif`` or ``.mp4`` from the env's ``rgb_array`` frames, each passed through
  :func:`annotate_frame` (:func:`annotate_frames`): a title, a clock, the playback rate, a scale bar, ASV /
  AUV labels at the robots, the outcome and a legend of the renderer's colours.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np

from dogwalk_env.config import EnvConfig
from dogwalk_env.hulls import ASV_DRAFT, ASV_HULL, AUV_HULL
from dogwalk_env.scenarios import Box, Scenario

VIZ_HINT: Final[str] = "pip install -e \".[viz]\" (from the repository's folder)"
#: Level colours (paper Fig. 3 and Fig. 4: Level 0 green, 1 blue, 2 purple).
LEVEL_COLOURS: Final[dict[int, str]] = {0: "#2ca02c", 1: "#1f77b4", 2: "#8e44ad"}
#: What each level is (paper Section IV).
LEVEL_NAMES: Final[dict[int, str]] = {0: "visual connection", 1: "obstacle avoidance", 2: "avoidance-side cue"}
#: Animation: simulated seconds between frames, and frames per second of playback (5x real time).
FRAME_EVERY_S: Final[float] = 0.5
ANIMATION_FPS: Final[int] = 10
#: Animation frames are the env's 800 px wide image shrunk by this factor (keeps GIFs small).
ANIMATION_SHRINK: Final[int] = 2
#: Animation frame sides are padded to a multiple of this (video codecs' macro block; no resize warning).
MACRO_BLOCK: Final[int] = 16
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


def _level_handles(handles: _Handles) -> None:
    lines = _require("matplotlib.lines", "drawing figures")
    for k in sorted(LEVEL_COLOURS):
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
    for poses, lw, alpha, marker in robots.values():
        xy = poses[:, :2]
        n = min(len(xy) - 1, len(colours))
        if n > 0:
            segs = np.stack([xy[:n], xy[1 : n + 1]], axis=1)
            ax.add_collection(collections.LineCollection(segs, colors=colours[:n], linewidths=lw, alpha=alpha,
                                                         capstyle="round", zorder=4))
        ax.plot(xy[0, 0], xy[0, 1], marker=marker, ms=7, mfc="white", mec="black", ls="none", zorder=5)
        ax.plot(xy[-1, 0], xy[-1, 1], marker=marker, ms=7, mfc="black", mec="black", ls="none", zorder=5)
    _level_handles(handles)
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
    return "noise on" if getattr(result, "noise", False) else "noise off"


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
                       alpha=0.12, lw=0)
            shaded.add(int(levels[k]))
        k = j + 1
    return shaded


def episode_figure(result: Any, scenario: Scenario, config: EnvConfig | None = None, label: str | None = None) -> Any:
    """The Fig. 4/5-like figure of one episode (a matplotlib ``Figure``).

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
    for k, bound in enumerate((cx, cy)):
        ax.axhline(bound, color="0.4", ls=":", lw=0.8, label=r"image edge ($\Omega_I$ bound)" if k == 0 else None)
        ax.axhline(-bound, color="0.4", ls=":", lw=0.8)
    ax.set_ylabel("$u - c_x$, $v - c_y$ (px)")
    ax.set_title(f"ASV camera ({cfg.camera_width}x{cfg.camera_height} px): AUV tag offset from the image centre "
                 "(gaps: tag not detected)", fontsize=8)
    extra = [patches.Patch(color=LEVEL_COLOURS[k], alpha=0.25, lw=0,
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
    axes[2].axhline(0.0, color="0.5", lw=0.6)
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
    """One top-down panel per policy on the same scenario (as the paper's Fig. 4(a-c)).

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


def save_figure(fig: Any, path: str | Path, dpi: int | None = None) -> Path:
    """Save a figure (parents created) and return the path.

    ``.png`` is raster at ``dpi`` dots per inch (default :data:`DEFAULT_DPI`); ``.pdf`` and ``.svg`` are
    vector (lines, patches and text; PDF fonts embedded as TrueType, SVG text as paths).
    """
    matplotlib = _require("matplotlib", "drawing figures")
    p = Path(path)
    if p.suffix.lower() not in FIGURE_SUFFIXES:
        raise ValueError(f"figure file must end in {', '.join(FIGURE_SUFFIXES)}, got {p.name!r}")
    p.parent.mkdir(parents=True, exist_ok=True)
    with matplotlib.rc_context({"pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "path"}):
        fig.savefig(p, dpi=dpi or DEFAULT_DPI, metadata=_metadata(p.suffix.lower()))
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


# ---------------------------------------------------------------------------------------------------
# Animations
# ---------------------------------------------------------------------------------------------------
def render_frames(
    policy: Any, scenario: Scenario, seed: int = 0, sensor_noise: bool = False, frame_every_s: float = FRAME_EVERY_S,
    env_kwargs: dict[str, Any] | None = None,
) -> Iterator[np.ndarray]:
    """Run one episode as :func:`dogwalk_policies.runner.run_episode` does and yield ``rgb_array`` frames.

    Args:
        policy: The policy's spec (``dogwalk.registry.get(name)``).
        scenario: The scenario.
        seed: Env and policy seed.
        sensor_noise: Sensor noise on.
        frame_every_s: Simulated time between frames (the first and the last frame are always given).
    """
    import dogwalk_env
    from dogwalk_policies.runner import step_cap

    env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=sensor_noise, render_mode="rgb_array",
                                   **(env_kwargs or {}))
    try:
        pol = policy.make(env)
        obs, _ = env.reset(seed=seed)
        pol.reset(seed)
        every = max(1, round(frame_every_s / env.config.dt))
        cap = step_cap(env.scenario.time_limit, env.config.dt)
        yield env.render()
        for step in range(1, cap + 1):
            obs, *_ = env.step(pol.act(obs))
            done = not env.agents
            if done or step % every == 0:
                yield env.render()
            if done:
                break
    finally:
        env.close()


def playback_speedup(frame_every_s: float = FRAME_EVERY_S, fps: float = ANIMATION_FPS) -> float:
    """Simulated seconds per second of playback (0.5 s per frame at 10 frames/s: 5x)."""
    return float(frame_every_s) * float(fps)


_TEXT: Final[tuple[int, int, int]] = (232, 232, 232)
_BACKGROUND: Final[tuple[int, int, int]] = (18, 18, 22)
_STATUS: Final[dict[str, tuple[int, int, int]]] = {"success": (90, 230, 110), "collision": (240, 80, 80),
                                                    "formation_broken": (250, 170, 60), "timeout": (250, 170, 60)}
_CLOCK_CHARS: Final[int] = 12  # "t = 300.0 s" and a spare


def _legend_items() -> list[tuple[str, tuple[int, int, int], str]]:
    from dogwalk_env import render as r

    return [
        ("ASV (surface)", r.ASV_COLOUR, "box"), ("AUV (underwater)", r.AUV_COLOUR, "box"),
        ("ASV trail", r.ASV_TRAIL_COLOUR, "line"), ("AUV trail", r.AUV_TRAIL_COLOUR, "line"),
        ("planned path", r.PATH_COLOUR, "line"), ("target", r.TARGET_COLOUR, "box"),
        ("camera sees tag", r.FOOTPRINT_SEEN_COLOUR, "frame"), ("camera lost tag", r.FOOTPRINT_UNSEEN_COLOUR, "frame"),
        ("obstacle blocks auv", r.OBSTACLE_BLOCKING_COLOUR, "box"),
        ("obstacle below auv", r.OBSTACLE_BELOW_COLOUR, "box"),
        ("sonar beams", r.SONAR_RAY_COLOUR, "line"), ("sonar returns", r.SONAR_HIT_COLOUR, "dot"),
    ]


def frame_legend() -> list[tuple[str, tuple[int, int, int]]]:
    """(label, RGB colour) of each legend entry under an animation frame (the renderer's palette)."""
    return [(label, colour) for label, colour, _ in _legend_items()]


def frame_texts(t_s: float, speedup: float, scale_m: float = 1.0) -> list[str]:
    """The clock, the playback rate and the scale bar's label drawn in a frame's header."""
    return [f"t = {t_s:.1f} s", f"playback {speedup:g}x", f"{scale_m:g} m"]


def _font_scale(width: int) -> int:
    # Twice the renderer's status-bar font, and even: still 2 px per font pixel after the 2x shrink.
    return 2 * max(1, width // 400)


def _header_geometry(width: int) -> tuple[int, int, int, int]:
    """(font scale, padding, line pitch, header height) in pixels of a frame ``width`` wide."""
    fs = _font_scale(width)
    pad, line = 2 * fs, 8 * fs
    return fs, pad, line, 2 * pad + line + 5 * fs


def clock_box(width: int) -> tuple[int, int, int, int]:
    """(row0, row1, col0, col1), half-open, of the clock in an annotated frame ``width`` pixels wide."""
    fs, pad, line, _ = _header_geometry(width)
    return pad + line, pad + line + 5 * fs, pad, pad + _CLOCK_CHARS * 4 * fs


def _text(img: np.ndarray, row: int, col: int, text: str, fs: int, colour: tuple[int, int, int],
          box: tuple[int, int, int] | None = None) -> int:
    """Print ``text`` (3x5 pixel font, ``fs`` px per font pixel) at (row, col), clipped; returns its width."""
    from dogwalk_env.render import text_mask

    mask = np.repeat(np.repeat(text_mask(text), fs, axis=0), fs, axis=1)
    h, w = mask.shape
    if box is not None:
        r0, r1 = max(row - fs, 0), min(row + h + fs, img.shape[0])
        c0, c1 = max(col - fs, 0), min(col + w + fs, img.shape[1])
        if r0 < r1 and c0 < c1:
            img[r0:r1, c0:c1] = box
    r0, r1, c0, c1 = max(row, 0), min(row + h, img.shape[0]), max(col, 0), min(col + w, img.shape[1])
    if r0 < r1 and c0 < c1:
        img[r0:r1, c0:c1][mask[r0 - row : r1 - row, c0 - col : c1 - col]] = colour
    return w


def _even(v: float) -> int:
    return 2 * int(round(v / 2.0))


def _scale_metres(px_per_m: float, width: int) -> float:
    for metres in (1.0, 0.5, 0.2, 0.1):
        if metres * px_per_m <= width / 3.0:
            break
    while metres * px_per_m < width / 20.0:
        metres *= 2.0
    return metres


def _fit(text: str, chars: int) -> str:
    return text if len(text) <= chars else text[: max(chars - 3, 0)] + "..."


def _legend_strip(width: int, status: str, status_colour: tuple[int, int, int]) -> np.ndarray:
    fs, pad, line, _ = _header_geometry(width)
    items = _legend_items()
    rows = 1 + (len(items) + 1) // 2
    strip = np.empty((2 * pad + rows * line - 3 * fs, width, 3), dtype=np.uint8)
    strip[:] = _BACKGROUND
    adv = 4 * fs
    _text(strip, pad, pad, _fit(status, (width - 2 * pad) // adv), fs, status_colour)
    col_w = (width - 2 * pad) // 2
    for k, (label, colour, style) in enumerate(items):
        r = pad + (1 + k // 2) * line
        c = pad + (k % 2) * col_w
        sw, sh = 3 * adv - fs, 5 * fs
        if style == "box":
            strip[r : r + sh, c : c + sw] = _TEXT
            strip[r + fs // 2 : r + sh - fs // 2, c + fs // 2 : c + sw - fs // 2] = colour
        elif style == "frame":
            strip[r : r + sh, c : c + sw] = colour
            strip[r + fs // 2 : r + sh - fs // 2, c + fs // 2 : c + sw - fs // 2] = _BACKGROUND
        elif style == "dot":
            strip[r + 2 * fs - fs // 2 : r + 3 * fs + fs // 2, c + sw // 2 - fs : c + sw // 2 + fs] = colour
        else:
            strip[r + 2 * fs : r + 3 * fs, c : c + sw] = colour
        _text(strip, r, c + 3 * adv + fs, _fit(label, (col_w - 4 * adv) // adv), fs, _TEXT)
    return strip


def _label_robots(img: np.ndarray, lay: Any, asv_xy: Any, auv_xyz: Any, fs: int) -> None:
    """ASV / AUV beside each hull: in the top view on the far side from the other robot (the ASV sits above
    the AUV, so the hulls overlap), in the side view beneath each hull."""
    from dogwalk_env import render as r

    adv = 4 * fs
    text_w, text_h = 3 * adv - fs, 5 * fs
    reach = {"ASV": 0.5 * float(np.hypot(ASV_HULL[0], ASV_HULL[1])),  # half-diagonals: clear of the hull at any yaw
             "AUV": 0.5 * float(np.hypot(AUV_HULL[0], AUV_HULL[1]))}
    below = {"ASV": 0.5 * ASV_HULL[2], "AUV": 0.5 * AUV_HULL[2]}
    colours = {"ASV": r.ASV_COLOUR, "AUV": r.AUV_COLOUR}
    pos = {name: np.asarray(p, dtype=float) for name, p in (("ASV", asv_xy), ("AUV", auv_xyz)) if p is not None}
    top = {name: lay.top_px(p[:2]) for name, p in pos.items()}
    away = np.array([0.0, -1.0])  # ASV label up, AUV label down when only one is known or they coincide
    if len(top) == 2:
        d = top["ASV"] - top["AUV"]
        if float(np.hypot(*d)) > 1e-6 * lay.scale:
            away = d / float(np.hypot(*d))
    for name, centre in top.items():
        direction = away if name == "ASV" else -away
        extent = abs(direction[0]) * text_w / 2 + abs(direction[1]) * text_h / 2
        u, v = centre + direction * (reach[name] * lay.scale + fs + extent)
        _text(img, _even(v - text_h / 2), _even(u - text_w / 2), name, fs, colours[name], box=_BACKGROUND)
        z = 0.0 if name == "ASV" else (float(pos[name][2]) if len(pos[name]) > 2 else 0.0)
        su, sv = lay.side_px(np.array([pos[name][0], z]))
        _text(img, _even(sv + below[name] * lay.scale + 2 * fs), _even(su - text_w / 2), name, fs, colours[name],
              box=_BACKGROUND)


def annotate_frame(frame: np.ndarray, scenario: Scenario, t_s: float, *, speedup: float,
                   asv_xy: Sequence[float] | np.ndarray | None = None,
                   auv_xyz: Sequence[float] | np.ndarray | None = None,
                   title: str = "", status: str = "running") -> np.ndarray:
    """An env ``rgb_array`` frame with a header above it and a legend beneath it (a new array).

    The header holds ``title``, the clock ``t = 12.5 s``, the playback rate and a scale bar (same metres per
    pixel in the top and side views); the robots are labelled ASV / AUV beside their hulls in both views
    when their positions are given (``asv_xy`` [2+], ``auv_xyz`` [3]); the legend strip holds ``status``
    (the outcome on the last frame) and the colours the renderer uses.

    Args:
        frame: [H, W, 3] uint8 frame of :func:`dogwalk_env.render.render_rgb` for ``scenario``'s tank.
        scenario: The scenario (its tank sets where the world lands in the frame).
        t_s: Simulated time of the frame (s).
        speedup: Playback speed-up (:func:`playback_speedup`).
    """
    from dogwalk_env import render as r

    frame = np.asarray(frame)[..., :3]
    h, w = frame.shape[:2]
    fs, pad, line, head_h = _header_geometry(w)
    adv = 4 * fs
    tank = scenario.tank
    lay = r.render_layout((tank.length, tank.width, tank.depth), w)
    metres = _scale_metres(lay.scale, w)

    header = np.empty((head_h, w, 3), dtype=np.uint8)
    header[:] = _BACKGROUND
    _text(header, pad, pad, _fit(title, (w - 2 * pad) // adv), fs, _TEXT)
    clock, play, scale_label = frame_texts(t_s, speedup, metres)
    row = pad + line
    _text(header, row, pad, clock, fs, _TEXT)
    _text(header, row, pad + _CLOCK_CHARS * adv, play, fs, _TEXT)
    bar = _even(metres * lay.scale)
    c1 = w - pad
    c0 = c1 - bar
    header[row + 2 * fs : row + 3 * fs, c0:c1] = _TEXT
    header[row : row + 5 * fs, c0 : c0 + fs] = _TEXT
    header[row : row + 5 * fs, c1 - fs : c1] = _TEXT
    _text(header, row, c0 - fs - len(scale_label) * adv, scale_label, fs, _TEXT)

    body = frame.astype(np.uint8, copy=True)
    if lay.height == h:
        _label_robots(body, lay, asv_xy, auv_xyz, fs)

    colour = _STATUS.get(status.split(":")[0].split(" ")[0], _TEXT)
    return np.concatenate([header, body, _legend_strip(w, status, colour)], axis=0)


def annotate_frames(frames: Iterable[np.ndarray], scenario: Scenario, result: Any = None, *,
                    title: str = "", frame_every_s: float = FRAME_EVERY_S, fps: float = ANIMATION_FPS,
                    dt: float | None = None) -> Iterator[np.ndarray]:
    """:func:`annotate_frame` applied to each frame of :func:`render_frames`.

    Frame ``k`` shows step ``k * round(frame_every_s / dt)``, the last frame the last step. With ``result``
    (the same episode's :class:`~dogwalk_policies.runner.EpisodeResult`, trace not needed) the clock, the
    robot labels and the final outcome come from it; without it the clock counts ``frame_every_s`` per frame.
    """
    dt = dt or (float(np.median(np.diff(result.times))) if result is not None and len(result.times) > 1
                else EnvConfig().dt)
    every = max(1, round(frame_every_s / dt))
    speedup = playback_speedup(frame_every_s, fps)
    it = iter(frames)
    try:
        nxt = next(it)
    except StopIteration:
        return
    k = 0
    while True:
        cur = nxt
        try:
            nxt = next(it)
            last = False
        except StopIteration:
            last = True
        status = "running"
        if result is not None:
            i = len(result.times) - 1 if last else min(k * every, len(result.times) - 1)
            t, asv, auv = float(result.times[i]), result.asv_poses[i], result.auv_poses[i]
            if last:
                hits = collisions(result)
                status = "; ".join(collision_text(a, h) for a, h in hits) if hits else result.outcome
                status = f"{status} at t = {result.time_s:.1f} s"
        else:
            t, asv, auv = k * every * dt, None, None
        yield annotate_frame(cur, scenario, t, speedup=speedup, asv_xy=asv, auv_xyz=auv, title=title,
                             status=status)
        if last:
            return
        k += 1


def write_animation(frames: Iterator[np.ndarray] | Sequence[np.ndarray], path: str | Path,
                    fps: int = ANIMATION_FPS) -> int:
    """Write ``.gif`` or ``.mp4`` from RGB frames; returns the number of frames written.

    Frames are shrunk by :data:`ANIMATION_SHRINK` and padded (dark, right and bottom) to a multiple of
    :data:`MACRO_BLOCK` pixels, so video encoders take them as they are (no resize, no warning).

    Raises:
        VizDependencyError: imageio missing, or imageio-ffmpeg missing for ``.mp4``.
        ValueError: another suffix, or no frames.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation file must end in .gif or .mp4, got {p.name!r}")
    imageio = _require("imageio.v2", "writing animations")
    if suffix == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise VizDependencyError("writing .mp4 needs imageio-ffmpeg, which is not installed: "
                                 "pip install imageio-ffmpeg (or write a .gif)")
    p.parent.mkdir(parents=True, exist_ok=True)
    shrink = ANIMATION_SHRINK
    count = 0
    if suffix == ".gif":
        # imageio's pillow plugin takes the frame duration in ms; loop=0 repeats forever.
        writer = imageio.get_writer(p, mode="I", duration=1000.0 / fps, loop=0)
    else:
        writer = imageio.get_writer(p, mode="I", fps=fps, macro_block_size=MACRO_BLOCK)
    with writer:
        for frame in frames:
            small = np.asarray(frame)[::shrink, ::shrink, :3]
            h, w = small.shape[:2]
            padded = np.empty((-(-h // MACRO_BLOCK) * MACRO_BLOCK, -(-w // MACRO_BLOCK) * MACRO_BLOCK, 3),
                              dtype=np.uint8)
            padded[:] = _BACKGROUND
            padded[:h, :w] = small
            writer.append_data(padded)
            count += 1
    if count == 0:
        p.unlink(missing_ok=True)
        raise ValueError("no frames to write")
    return count
