"""Figures and animations for ``dogwalk show`` and ``dogwalk evaluate --plots`` (the ``viz`` extra).

Matplotlib and imageio are imported only when a figure or animation is made; when one is missing a
:class:`VizDependencyError` says which extra to install.

* :func:`episode_figure`: one episode as in the paper's Fig. 4/5: top-down trajectories of both robots
  over the obstacles and walls, coloured by the active level (0 green, 1 blue, 2 purple; paper Fig. 3
  colour code), and beneath it the time series the controllers act on.
* :func:`comparison_figure`: one scenario, one top-down panel per policy (baseline vs dog walking, as
  in Fig. 4(a-c)).
* :func:`write_animation`: a ``.gif`` or ``.mp4`` from the env's ``rgb_array`` frames.
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np

from dogwalk_env.config import EnvConfig
from dogwalk_env.hulls import AUV_HULL
from dogwalk_env.scenarios import Box, Scenario

VIZ_HINT: Final[str] = "pip install -e \".[viz]\" (from the repository's folder)"
#: Level colours (paper Fig. 3 and Fig. 4: Level 0 green, 1 blue, 2 purple).
LEVEL_COLOURS: Final[dict[int, str]] = {0: "#2ca02c", 1: "#1f77b4", 2: "#8e44ad"}
#: Animation: simulated seconds between frames, and playback rate (5x real time).
FRAME_EVERY_S: Final[float] = 0.5
ANIMATION_FPS: Final[int] = 10
#: Animation frames are the env's 800 px wide image shrunk by this factor (keeps GIFs small).
ANIMATION_SHRINK: Final[int] = 2
_FIG_DPI: Final[int] = 110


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


def _blocks_auv(obstacle: Any, scenario: Scenario) -> bool:
    """The obstacle overlaps the AUV hull's z-extent at its start depth (it must go round it)."""
    half = 0.5 * AUV_HULL[2]
    return obstacle.z_max > scenario.auv.z - half and obstacle.z_min < scenario.auv.z + half


def _draw_tank(ax: Any, scenario: Scenario) -> None:
    patches = _require("matplotlib.patches", "drawing figures")
    tank = scenario.tank
    ax.add_patch(patches.Rectangle((0.0, 0.0), tank.length, tank.width, fill=False, lw=3.0, ec="black", zorder=3))
    for ob in scenario.obstacles:
        blocking = _blocks_auv(ob, scenario)
        style = {"fc": "#4a4e5a" if blocking else "#b8c0cc", "ec": "black", "lw": 1.0, "zorder": 2, "alpha": 0.9}
        if isinstance(ob, Box):
            ax.add_patch(patches.Polygon(np.array(ob.corners()), closed=True, **style))
        else:
            ax.add_patch(patches.Circle((ob.x, ob.y), ob.radius, **style))
    path = np.array([(scenario.asv.x, scenario.asv.y), *scenario.path])
    ax.plot(path[:, 0], path[:, 1], ls="--", color="0.55", lw=1.0, zorder=1, label="planned path")
    ax.plot(*scenario.target, marker="*", ms=14, color="#e132c8", mec="black", zorder=6, ls="none", label="target")
    ax.set_xlim(-0.1, tank.length + 0.1)
    ax.set_ylim(-0.1, tank.width + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _draw_trajectories(ax: Any, result: Any) -> None:
    collections = _require("matplotlib.collections", "drawing figures")
    levels = step_levels(result)
    colours = [LEVEL_COLOURS.get(int(lv), "black") for lv in levels]
    for poses, lw, alpha, marker in ((result.asv_poses, 4.0, 0.45, "s"), (result.auv_poses, 1.6, 1.0, "o")):
        xy = poses[:, :2]
        n = min(len(xy) - 1, len(colours))
        if n > 0:
            segs = np.stack([xy[:n], xy[1 : n + 1]], axis=1)
            ax.add_collection(collections.LineCollection(segs, colors=colours[:n], linewidths=lw, alpha=alpha,
                                                         capstyle="round", zorder=4))
        ax.plot(xy[0, 0], xy[0, 1], marker=marker, ms=7, mfc="white", mec="black", ls="none", zorder=5)
        ax.plot(xy[-1, 0], xy[-1, 1], marker=marker, ms=7, mfc="black", mec="black", ls="none", zorder=5)


def _legend(ax: Any) -> None:
    lines = _require("matplotlib.lines", "drawing figures")
    handles = [lines.Line2D([], [], color=LEVEL_COLOURS[k], lw=3, label=f"Level {k}") for k in sorted(LEVEL_COLOURS)]
    handles += [
        lines.Line2D([], [], color="0.3", lw=4.0, alpha=0.45, marker="s", mfc="white", mec="black", label="ASV"),
        lines.Line2D([], [], color="0.3", lw=1.6, marker="o", mfc="white", mec="black", label="AUV"),
        lines.Line2D([], [], color="0.55", ls="--", label="planned path"),
        lines.Line2D([], [], color="#e132c8", marker="*", ms=12, mec="black", ls="none", label="target"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def _title(result: Any) -> str:
    return f"{result.policy} on {result.scenario} (seed {result.seed}): {result.outcome} at t = {result.time_s:.1f} s"


def _shade_levels(ax: Any, times: np.ndarray, levels: np.ndarray) -> None:
    """Light background spans where Level 1 or 2 is active."""
    k = 0
    while k < len(levels):  # ends: every pass advances k by at least one
        j = k
        while j + 1 < len(levels) and levels[j + 1] == levels[k]:
            j += 1
        if levels[k] > 0:
            ax.axvspan(times[k], times[min(j + 1, len(times) - 1)], color=LEVEL_COLOURS.get(int(levels[k]), "0.5"),
                       alpha=0.12, lw=0)
        k = j + 1


def episode_figure(result: Any, scenario: Scenario, config: EnvConfig | None = None) -> Any:
    """The Fig. 4/5-like figure of one episode (a matplotlib ``Figure``).

    Args:
        result: A :class:`dogwalk_policies.runner.EpisodeResult`.
        scenario: The scenario it ran on (for walls and obstacles).
        config: The env configuration (camera size and Omega_S); default :class:`EnvConfig()`.
    """
    cfg = config or EnvConfig()
    fig = _figure((9.0, 12.0))
    grid = fig.add_gridspec(5, 1, height_ratios=[3.2, 1, 1, 1, 1])
    top = fig.add_subplot(grid[0])
    _draw_tank(top, scenario)
    _draw_trajectories(top, result)
    _legend(top)
    top.set_title(_title(result), fontsize=10)

    t = result.times
    levels = step_levels(result)
    axes = [fig.add_subplot(grid[i]) for i in range(1, 5)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    asv, auv = result.observations["asv"], result.observations["auv"]
    fa, fu = result.fields["asv"], result.fields["auv"]
    cx, cy = 0.5 * cfg.camera_width, 0.5 * cfg.camera_height

    # (1) AUV tag in the ASV's down camera, pixels from the image centre; Omega_S and the image edge.
    ax = axes[0]
    seen = asv[:, fa["tag_detected"]][:, 0] > 0.5
    px = np.where(seen, asv[:, fa["tag_pixel"]][:, 0] * cx, np.nan)
    py = np.where(seen, asv[:, fa["tag_pixel"]][:, 1] * cy, np.nan)
    ax.plot(t, px, color="tab:blue", lw=1.2, label="x (u - c_x)")
    ax.plot(t, py, color="tab:orange", lw=1.2, label="y (v - c_y)")
    sx, sy = cfg.safe_area[0] * cx, cfg.safe_area[1] * cy
    for bound, colour in ((sx, "tab:blue"), (sy, "tab:orange")):
        ax.axhline(bound, color=colour, ls="--", lw=0.8)
        ax.axhline(-bound, color=colour, ls="--", lw=0.8)
    for bound in (cx, cy):
        ax.axhline(bound, color="0.4", ls=":", lw=0.8)
        ax.axhline(-bound, color="0.4", ls=":", lw=0.8)
    ax.set_ylabel("tag offset (px)")
    ax.set_title("ASV camera: AUV tag (dashed: Omega_S bounds, dotted: image edge = Omega_I bound)", fontsize=8)
    ax.legend(fontsize=7, loc="upper right", ncol=2)

    # (2) AUV sonar range d_O; (3) ASV wall distance d_W (< 0 wall on the left).
    axes[1].plot(t, auv[:, fu["sonar_range"]][:, 0], color="tab:red", lw=1.2)
    axes[1].axhline(cfg.sonar_max_range, color="0.5", ls=":", lw=0.8)
    axes[1].set_ylabel("d_O (m)")
    axes[1].set_title("AUV sonar: nearest return (dotted: max range)", fontsize=8)
    axes[2].plot(t, asv[:, fa["wall_distance"]][:, 0], color="tab:brown", lw=1.2)
    axes[2].axhline(0.0, color="0.5", lw=0.6)
    axes[2].set_ylabel("d_W (m)")
    axes[2].set_title("ASV LiDAR: signed wall distance (< 0 left, > 0 right)", fontsize=8)

    # (4) The AUV's lambda and the ASV's K_P / K_V (controller records, one per action).
    ax = axes[3]
    tr = t[: len(levels)]
    lam = _record_series(result, "auv", "lam")[: len(tr)]
    kr = _record_series(result, "asv", "k_ratio")[: len(tr)]
    if np.any(np.isfinite(lam)):
        ax.step(tr, lam, where="post", color="tab:purple", lw=1.2, label="lambda (AUV)")
    ax.set_ylabel("lambda")
    ax.set_ylim(-1.5, 1.5)
    twin = ax.twinx()
    if np.any(np.isfinite(kr)):
        twin.plot(tr, kr, color="tab:green", lw=1.2, label="K_P / K_V (ASV)")
        # Balanced weighting (1.0) sits in the lower half, clear of lambda's +-1 levels.
        twin.set_ylim(0.0, max(2.5, 1.1 * float(np.nanmax(kr))))
    twin.set_ylabel("K_P / K_V")
    if not (np.any(np.isfinite(lam)) or np.any(np.isfinite(kr))):
        ax.text(0.5, 0.5, f"{result.policy} reports no lambda or K_P/K_V", transform=ax.transAxes,
                ha="center", va="center", fontsize=8, color="0.4")
    handles = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
    if handles:
        ax.legend(handles=handles, fontsize=7, loc="upper right", ncol=2)
    ax.set_title("AUV avoidance direction and ASV weighting", fontsize=8)
    ax.set_xlabel("t (s)")
    for a in axes:
        _shade_levels(a, t, levels)
        a.grid(alpha=0.3)
    axes[0].set_xlim(0.0, max(float(t[-1]), 1e-3))
    return fig


def comparison_figure(results: Sequence[Any], scenario: Scenario) -> Any:
    """One top-down panel per policy on the same scenario (as the paper's Fig. 4(a-c))."""
    if not results:
        raise ValueError("comparison_figure needs at least one episode result")
    n = len(results)
    fig = _figure((4.6 * n + 1.6, 4.4))
    axes = [fig.add_subplot(1, n, i + 1) for i in range(n)]
    for ax, res in zip(axes, results):
        _draw_tank(ax, scenario)
        _draw_trajectories(ax, res)
        ax.set_title(f"{res.policy}: {res.outcome} at t = {res.time_s:.1f} s", fontsize=9)
    _legend(axes[-1])
    fig.suptitle(f"{scenario.name}: episode 0, seed {results[0].seed}", fontsize=10)
    return fig


def save_figure(fig: Any, path: str | Path) -> Path:
    """Save a figure (parents created) and return the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=_FIG_DPI)
    return p


# ---------------------------------------------------------------------------------------------------
# Animations
# ---------------------------------------------------------------------------------------------------
def render_frames(
    policy: Any, scenario: Scenario, seed: int = 0, sensor_noise: bool = False, frame_every_s: float = FRAME_EVERY_S,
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

    env = dogwalk_env.parallel_env(scenario=scenario, sensor_noise=sensor_noise, render_mode="rgb_array")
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


def write_animation(frames: Iterator[np.ndarray] | Sequence[np.ndarray], path: str | Path,
                    fps: int = ANIMATION_FPS) -> int:
    """Write ``.gif`` or ``.mp4`` from RGB frames; returns the number of frames written.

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
        writer = imageio.get_writer(p, mode="I", fps=fps, macro_block_size=16)
    with writer:
        for frame in frames:
            small = np.ascontiguousarray(frame[::shrink, ::shrink, :3])
            writer.append_data(small)
            count += 1
    if count == 0:
        p.unlink(missing_ok=True)
        raise ValueError("no frames to write")
    return count

