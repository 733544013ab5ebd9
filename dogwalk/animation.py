"""Animations for ``dogwalk show --out x.gif|x.mp4`` (the ``viz`` extra): the env's frames, annotated.

* :func:`render_frames`: one episode's ``rgb_array`` frames, one every ``FRAME_EVERY_S`` of simulated time.
* :func:`annotate_frame` (:func:`annotate_frames`): a title, a clock, the playback rate, a scale bar,
  ASV / AUV labels at the robots, the outcome and a legend of the renderer's colours.
* :func:`write_animation`: a ``.gif`` or ``.mp4`` (frames padded to 16 px, so no encoder resize warning).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, Final

import numpy as np

from dogwalk.plotting import VizDependencyError, _require, collision_text, collisions
from dogwalk_env.atomic import atomic_output
from dogwalk_env.config import EnvConfig
from dogwalk_env.hulls import ASV_HULL, AUV_HULL
from dogwalk_env.scenarios import Scenario

#: The files :func:`write_animation` writes.
ANIMATION_SUFFIXES: Final[tuple[str, ...]] = (".gif", ".mp4")
#: Animation: simulated seconds between frames, and frames per second of playback (5x real time).
FRAME_EVERY_S: Final[float] = 0.5
ANIMATION_FPS: Final[int] = 10
#: Animation frames are the env's 800 px wide image shrunk by this factor (keeps GIFs small).
ANIMATION_SHRINK: Final[int] = 2
#: Animation frame sides are padded to a multiple of this (video codecs' macro block; no resize warning).
MACRO_BLOCK: Final[int] = 16


def render_frames(
    policy: Any, scenario: Scenario, seed: int = 0, sensor_noise: bool = False, frame_every_s: float = FRAME_EVERY_S,
    env_kwargs: dict[str, Any] | None = None,
) -> Iterator[np.ndarray]:
    """One episode, run by the one episode runner, as ``rgb_array`` frames: one at the reset, one every
    ``frame_every_s`` of simulated time and one at the end (the single env's frames, bit for bit).

    The episode runs in a worker thread that hands each frame over as it is drawn, so a long episode
    is streamed to the writer instead of held in memory.

    Args:
        policy: The policy's spec (``dogwalk.registry.get(name)``).
        scenario: The scenario.
        seed: Env and policy seed.
        sensor_noise: Sensor noise on.
        frame_every_s: Simulated time between frames.
        env_kwargs: Further env settings (EnvConfig fields, ...), as the runner takes them.
    """
    import queue
    import threading

    from dogwalk_policies.runner import run_episode

    every = max(1, round(frame_every_s / EnvConfig(**_config_fields(env_kwargs)).dt))
    frames: queue.Queue[Any] = queue.Queue(maxsize=4)
    stop = threading.Event()
    trails: dict[str, list[np.ndarray]] = {"asv": [], "auv": []}
    failure: list[BaseException] = []

    def observer(env: Any, _policy: Any, t: int, infos: Any) -> None:
        for a in trails:
            trails[a].append(np.array(infos["true_pose"][a][0, :3]))
        ended = t > 0 and int(infos["outcome"][0]) != -1
        if t == 0 or t % every == 0 or ended:
            frame = env.render_tank(0, trails["asv"], trails["auv"])
            while not stop.is_set():
                try:
                    frames.put(frame, timeout=0.1)
                    return
                except queue.Full:
                    continue

    def work() -> None:
        try:
            run_episode(policy, scenario, seed, sensor_noise=sensor_noise, keep_trace=False, observer=observer,
                        cancel=stop.is_set, env_kwargs=dict(env_kwargs or {}))
        except BaseException as exc:  # noqa: BLE001 -- handed to the consumer, which re-raises it
            if not stop.is_set():
                failure.append(exc)
        finally:
            frames.put(None)

    worker = threading.Thread(target=work, name="dogwalk-frames", daemon=True)
    worker.start()
    try:
        while (frame := frames.get()) is not None:
            yield frame
    finally:
        stop.set()  # the consumer stopped early (or finished): let the episode end
        while worker.is_alive():
            try:
                frames.get(timeout=0.1)
            except queue.Empty:
                pass
        worker.join()
    if failure:
        raise failure[0]


def _config_fields(env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    import dataclasses

    names = {f.name for f in dataclasses.fields(EnvConfig)}
    return {k: v for k, v in (env_kwargs or {}).items() if k in names}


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
    :data:`MACRO_BLOCK` pixels, so video encoders take them as they are (no resize, no warning). The file
    appears whole or not at all (see :func:`~dogwalk_env.atomic.atomic_output`).

    Raises:
        VizDependencyError: imageio missing, or imageio-ffmpeg missing for ``.mp4``.
        ValueError: another suffix, or no frames.
        OSError: the file could not be written (it names ``path``); a previous file there is kept.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in ANIMATION_SUFFIXES:
        raise ValueError(f"animation file must end in .gif or .mp4, got {p.name!r}")
    imageio = _require("imageio.v2", "writing animations")
    if suffix == ".mp4" and importlib.util.find_spec("imageio_ffmpeg") is None:
        raise VizDependencyError("writing .mp4 needs imageio-ffmpeg, which is not installed: "
                                 "pip install imageio-ffmpeg (or write a .gif)")
    shrink = ANIMATION_SHRINK
    count = 0
    # Written beside the target and renamed onto it only when whole: a failed or interrupted write (disk
    # full, Ctrl-C, an episode that raises) leaves the previous file as it was.
    with atomic_output(p) as tmp:
        if suffix == ".gif":
            # imageio's pillow plugin takes the frame duration in ms; loop=0 repeats forever.
            writer = imageio.get_writer(tmp, mode="I", duration=1000.0 / fps, loop=0)
        else:
            writer = imageio.get_writer(tmp, mode="I", fps=fps, macro_block_size=MACRO_BLOCK)
        try:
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
                raise ValueError("no frames to write")
            writer.close()
            if suffix == ".mp4":
                _check_video(tmp, count)
        except BaseException:
            _discard(writer)
            raise
    return count


def _check_video(path: Path, frames: int) -> None:
    """Raise OSError unless the video at ``path`` holds ``frames`` frames. imageio-ffmpeg does not look at
    ffmpeg's exit status, so a video ffmpeg could not finish (disk full, a file size limit) comes back as
    written; counting its frames (a stream copy, no decoding) catches that before it replaces anything."""
    import errno

    import imageio_ffmpeg

    try:
        n, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    except RuntimeError:
        n = 0
    if n != frames:
        raise OSError(errno.EIO, f"ffmpeg did not finish the video ({n} of {frames} frames readable)")


def _discard(writer: Any) -> None:
    """Close an imageio writer whose file is thrown away, quietly. The pillow (GIF) plugin holds every frame
    until close, and when that flush fails it tries again when collected, printing "Exception ignored in
    __del__" tracebacks; dropping the held frames first leaves close only releasing the file."""
    pending = getattr(getattr(writer, "instance", None), "images_to_write", None)
    if isinstance(pending, list):
        pending.clear()
    try:
        writer.close()
    except Exception:  # noqa: BLE001 -- the write already failed, and that error is the one reported
        pass
