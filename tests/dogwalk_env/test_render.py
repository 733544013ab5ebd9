"""Tests of dogwalk_env.render: layout geometry, pixels where the world puts things, purity, the window."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env import render
from dogwalk_env.hulls import ASV_HULL, AUV_HULL
from dogwalk_env.render import HumanViewer, RenderFrame, render_layout, render_rgb

TANK = (5.0, 4.0, 2.5)  # the paper's virtual tank, 5 m x 4 m x 2.5 m (paper Fig. single-obstacle caption)


def _square(centre: tuple[float, float], half: float) -> np.ndarray:
    return np.asarray(centre) + half * np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


def make_frame(**overrides: object) -> RenderFrame:
    """A quiet scene: robots in opposite corners, tiny footprints round them, nothing else drawn."""
    asv = np.array([4.4, 0.6, 0.0, 0.0, 0.0, 0.0])
    auv = np.array([0.6, 3.4, -1.0, 0.0, 0.0, 0.0])
    fields: dict[str, object] = dict(
        tank=TANK,
        obstacles=np.zeros((0, 8)),
        path=np.zeros((0, 2)),
        asv_pose=asv,
        auv_pose=auv,
        asv_trail=np.zeros((0, 2)),
        auv_trail=np.zeros((0, 3)),
        asv_footprint=_square((4.4, 0.6), 0.45),
        auv_footprint=_square((0.6, 3.4), 0.45),
        sonar_origin=auv[:3].copy(),
        sonar_bearings=np.zeros(0),
        sonar_ranges=np.zeros(0),
        sonar_max_range=3.0,
        asv_sees_tag=False,
        auv_sees_tag=False,
        time=0.0,
        status="running",
    )
    fields.update(overrides)
    return RenderFrame(**fields)  # type: ignore[arg-type]


def pixel(img: np.ndarray, uv: np.ndarray) -> tuple[int, int, int]:
    """Colour of the pixel containing image point (u, v)."""
    r, g, b = img[int(np.floor(uv[1])), int(np.floor(uv[0]))]
    return int(r), int(g), int(b)


def neighbourhood(img: np.ndarray, uv: np.ndarray, reach: int = 1) -> set[tuple[int, int, int]]:
    """Colours of the (2 reach + 1)^2 pixels round the one containing (u, v)."""
    r, c = int(np.floor(uv[1])), int(np.floor(uv[0]))
    block = img[r - reach : r + reach + 1, c - reach : c + reach + 1].reshape(-1, 3)
    return {tuple(int(x) for x in p) for p in block}


def colour_mask(img: np.ndarray, colour: tuple[int, int, int]) -> np.ndarray:
    """Boolean [H, W]: the pixels of exactly ``colour``."""
    return np.all(img == np.asarray(colour, dtype=np.uint8), axis=-1)


LAY = render_layout(TANK, 800)


def test_shape_dtype_and_layout_geometry() -> None:
    img = render_rgb(make_frame())
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[1:] == (800, 3)
    assert img.shape[0] == LAY.height == LAY.bar_rows[1]
    assert LAY.top_rows[1] == LAY.side_rows[0] and LAY.side_rows[1] == LAY.bar_rows[0]
    # Tank spans the width less equal margins; y grows upwards; one metre is the same in x, y and z.
    (u0, v0), (u1, v1), (u2, v2) = LAY.top_px(np.array([[0.0, 0.0], [TANK[0], 0.0], [0.0, TANK[1]]]))
    assert u0 == pytest.approx(LAY.margin) and u1 == pytest.approx(800 - LAY.margin)
    assert v1 == pytest.approx(v0) and v0 - v2 == pytest.approx(TANK[1] * LAY.scale)
    assert u1 - u0 == pytest.approx(TANK[0] * LAY.scale)
    (su, surface_v), (_, floor_v) = LAY.side_px(np.array([[0.0, 0.0], [0.0, -TANK[2]]]))
    assert su == pytest.approx(u0) and floor_v - surface_v == pytest.approx(TANK[2] * LAY.scale)
    assert LAY.top_rows[0] <= v2 < v0 < LAY.top_rows[1] and LAY.side_rows[0] < surface_v < floor_v < LAY.side_rows[1]
    # Water inside the tank, frame colour outside, air above the surface, ground below the floor.
    assert pixel(img, LAY.top_px(np.array([2.5, 2.0]))) == render.WATER_COLOUR
    assert pixel(img, np.array([2.0, 2.0])) == render.FRAME_COLOUR
    assert pixel(img, np.array([400.0, surface_v - 4.0])) == render.AIR_COLOUR
    assert pixel(img, LAY.side_px(np.array([2.5, -1.2]))) == render.WATER_COLOUR
    assert pixel(img, np.array([400.0, floor_v + 4.0])) == render.FLOOR_COLOUR
    assert render_rgb(make_frame(), width=400).shape[1] == 400


def test_different_poses_give_different_images() -> None:
    frame = make_frame()
    moved = dataclasses.replace(frame, auv_pose=frame.auv_pose + np.array([0.5, -0.3, -0.4, 0.0, 0.0, 0.7]))
    assert not np.array_equal(render_rgb(frame), render_rgb(moved))


def test_robots_drawn_at_their_projected_positions_and_headings() -> None:
    yaw = 0.6
    asv = np.array([1.0, 1.0, 0.0, 0.0, 0.0, -0.3])
    auv = np.array([3.6, 2.8, -1.3, 0.0, 0.0, yaw])
    img = render_rgb(make_frame(asv_pose=asv, auv_pose=auv))
    assert pixel(img, LAY.top_px(asv[:2])) == render.ASV_COLOUR
    assert pixel(img, LAY.top_px(auv[:2])) == render.AUV_COLOUR
    assert pixel(img, LAY.side_px(asv[[0, 2]])) == render.ASV_COLOUR
    assert pixel(img, LAY.side_px(auv[[0, 2]])) == render.AUV_COLOUR
    # Mirror images of the positions (y flipped) are plain water: the y axis points up.
    assert pixel(img, LAY.top_px(np.array([asv[0], TANK[1] - asv[1]]))) == render.WATER_COLOUR
    # The AUV hull is wider (beam) than long: 0.26 m sideways is inside it, 0.26 m ahead is past the
    # bow (length/2 = 0.2285 m) on the heading tick. This pins the yaw convention (CCW from +x).
    assert AUV_HULL[0] / 2 < 0.26 < AUV_HULL[1] / 2
    ahead = np.array([np.cos(yaw), np.sin(yaw)])
    left = np.array([-np.sin(yaw), np.cos(yaw)])
    assert pixel(img, LAY.top_px(auv[:2] + 0.26 * left)) == render.AUV_COLOUR
    assert pixel(img, LAY.top_px(auv[:2] - 0.26 * left)) == render.AUV_COLOUR
    assert render.HEADING_COLOUR in neighbourhood(img, LAY.top_px(auv[:2] + 0.3 * ahead))
    assert render.AUV_COLOUR not in neighbourhood(img, LAY.top_px(auv[:2] - 0.3 * ahead))
    # Side view: the hull spans its height about z, and no more.
    assert pixel(img, LAY.side_px(np.array([auv[0], auv[2] + 0.4 * AUV_HULL[2]]))) == render.AUV_COLOUR
    assert pixel(img, LAY.side_px(np.array([auv[0], auv[2] + 0.7 * AUV_HULL[2]]))) == render.WATER_COLOUR
    assert pixel(img, LAY.side_px(np.array([asv[0], asv[2] - 0.4 * ASV_HULL[2]]))) == render.ASV_COLOUR


def test_cylinder_drawn_as_disc_coloured_by_auv_depth() -> None:
    centre, radius = np.array([2.0, 2.5]), 0.4
    row = np.array([[0.0, *centre, radius, radius, -2.5, -0.5, 0.0]])
    img = render_rgb(make_frame(obstacles=row))  # AUV at z = -1 < z_max: it must go round
    for offset in ([0.0, 0.0], [0.3, 0.0], [-0.3, 0.0], [0.0, 0.3], [0.0, -0.3], [0.25, 0.25]):
        assert pixel(img, LAY.top_px(centre + offset)) == render.OBSTACLE_BLOCKING_COLOUR, offset
    for offset in ([0.5, 0.0], [-0.5, 0.0], [0.0, 0.5], [0.0, -0.5], [0.32, 0.32]):
        assert pixel(img, LAY.top_px(centre + offset)) == render.WATER_COLOUR, offset
    # Side view: its x-extent x [z_min, z_max] rectangle.
    assert pixel(img, LAY.side_px(np.array([2.3, -1.5]))) == render.OBSTACLE_BLOCKING_COLOUR
    assert pixel(img, LAY.side_px(np.array([2.0, -0.3]))) == render.WATER_COLOUR
    assert pixel(img, LAY.side_px(np.array([2.5, -1.5]))) == render.WATER_COLOUR
    # A low obstacle the AUV passes over is drawn lighter.
    low = row.copy()
    low[0, 6] = -2.2
    img = render_rgb(make_frame(obstacles=low))
    assert pixel(img, LAY.top_px(centre)) == render.OBSTACLE_BELOW_COLOUR
    assert pixel(img, LAY.side_px(np.array([2.0, -2.35]))) == render.OBSTACLE_BELOW_COLOUR
    assert pixel(img, LAY.side_px(np.array([2.0, -2.0]))) == render.WATER_COLOUR


def test_box_drawn_rotated_counter_clockwise() -> None:
    centre, hx, hy, yaw = np.array([2.5, 2.0]), 0.6, 0.1, np.pi / 4
    img = render_rgb(make_frame(obstacles=np.array([[1.0, *centre, hx, hy, -2.5, -0.2, yaw]])))
    along = np.array([np.cos(yaw), np.sin(yaw)])
    across = np.array([-np.sin(yaw), np.cos(yaw)])
    assert pixel(img, LAY.top_px(centre + 0.5 * along)) == render.OBSTACLE_BLOCKING_COLOUR
    assert pixel(img, LAY.top_px(centre - 0.5 * along)) == render.OBSTACLE_BLOCKING_COLOUR
    assert pixel(img, LAY.top_px(centre + 0.05 * across)) == render.OBSTACLE_BLOCKING_COLOUR
    assert pixel(img, LAY.top_px(centre + 0.2 * across)) == render.WATER_COLOUR
    # Clockwise rotation of the long axis is outside.
    assert pixel(img, LAY.top_px(centre + 0.5 * np.array([np.cos(yaw), -np.sin(yaw)]))) == render.WATER_COLOUR
    # Side view x half-extent = hx |cos yaw| + hy |sin yaw| = 0.495 m.
    assert pixel(img, LAY.side_px(np.array([centre[0] + 0.45, -1.0]))) == render.OBSTACLE_BLOCKING_COLOUR
    assert pixel(img, LAY.side_px(np.array([centre[0] + 0.55, -1.0]))) == render.WATER_COLOUR


def test_footprint_colour_follows_tag_visibility() -> None:
    asv_fp = _square((2.5, 2.0), 0.6)
    auv_fp = _square((1.0, 1.0), 0.3)
    edge_mid = LAY.top_px(np.array([2.5, 2.6]))  # middle of the ASV footprint's top edge
    auv_edge = LAY.top_px(np.array([1.0, 1.3]))
    seen = render_rgb(make_frame(asv_footprint=asv_fp, auv_footprint=auv_fp, asv_sees_tag=True))
    unseen = render_rgb(make_frame(asv_footprint=asv_fp, auv_footprint=auv_fp, asv_sees_tag=False))
    assert pixel(seen, edge_mid) == render.FOOTPRINT_SEEN_COLOUR
    assert pixel(unseen, edge_mid) == render.FOOTPRINT_UNSEEN_COLOUR
    assert pixel(seen, auv_edge) == pixel(unseen, auv_edge) == render.FOOTPRINT_UNSEEN_COLOUR
    assert pixel(seen, LAY.top_px(np.array([2.5, 2.0]))) == render.WATER_COLOUR  # outline, not filled
    auv_seen = render_rgb(make_frame(asv_footprint=asv_fp, auv_footprint=auv_fp, auv_sees_tag=True))
    assert pixel(auv_seen, auv_edge) == render.FOOTPRINT_SEEN_COLOUR


def test_sonar_endpoints_mark_returns_only() -> None:
    origin = np.array([2.0, 2.0, -1.0])
    bearings = np.array([0.0, np.pi / 2])
    ranges = np.array([1.0, 3.0])  # beam 0 hits at 1 m, beam 1 sees nothing (r_max)
    img = render_rgb(make_frame(sonar_origin=origin, sonar_bearings=bearings, sonar_ranges=ranges))
    assert pixel(img, LAY.top_px(np.array([3.0, 2.0]))) == render.SONAR_HIT_COLOUR
    assert pixel(img, LAY.top_px(np.array([2.0, 5.0 - 0.0]))) != render.SONAR_HIT_COLOUR
    # A ray is translucent: between water and the ray colour.
    mid = np.array(pixel(img, LAY.top_px(np.array([2.0, 3.0]))))
    water, ray = np.array(render.WATER_COLOUR), np.array(render.SONAR_RAY_COLOUR)
    assert np.all((mid - water) * (ray - water) >= 0) and not np.array_equal(mid, water)
    assert np.all(np.abs(mid - water) < np.abs(ray - water))


def test_empty_inputs_work() -> None:
    img = render_rgb(make_frame(obstacles=np.zeros((0, 8)), path=[], asv_trail=[], auv_trail=[]))
    assert img.shape == (LAY.height, 800, 3)
    # [] means "no rows": the same picture as [0, 2] / [0, 3] arrays.
    assert np.array_equal(img, render_rgb(make_frame(path=np.zeros((0, 2)), asv_trail=np.zeros((0, 2)))))
    # Nothing that needs a path, a trail, an obstacle or a sonar beam is drawn anywhere in the two views ...
    views = img[: LAY.bar_rows[0]]
    for colour in (
        render.PATH_COLOUR,
        render.TARGET_COLOUR,
        render.ASV_TRAIL_COLOUR,
        render.AUV_TRAIL_COLOUR,
        render.OBSTACLE_BLOCKING_COLOUR,
        render.OBSTACLE_BELOW_COLOUR,
        render.OBSTACLE_EDGE_COLOUR,
        render.SONAR_RAY_COLOUR,
        render.SONAR_HIT_COLOUR,
    ):
        assert not colour_mask(views, colour).any(), colour
    # ... while the rest of the scene still is: water, walls, both robots in both views, the status bar.
    assert pixel(img, LAY.top_px(np.array([2.5, 2.0]))) == render.WATER_COLOUR
    assert pixel(img, LAY.top_px(np.array([2.5, 0.0]))) == render.WALL_COLOUR
    asv, auv = make_frame().asv_pose, make_frame().auv_pose
    assert pixel(img, LAY.top_px(asv[:2])) == render.ASV_COLOUR
    assert pixel(img, LAY.top_px(auv[:2])) == render.AUV_COLOUR
    assert pixel(img, LAY.side_px(asv[[0, 2]])) == render.ASV_COLOUR
    assert pixel(img, LAY.side_px(auv[[0, 2]])) == render.AUV_COLOUR
    assert colour_mask(img[slice(*LAY.bar_rows)], render.TEXT_COLOUR).any()
    # The checks above can fail: one waypoint and a trail do put their colours in.
    drawn = render_rgb(make_frame(path=[[2.5, 2.0]], asv_trail=[[1.0, 2.0], [3.0, 2.0]]))
    assert colour_mask(drawn, render.TARGET_COLOUR).any() and colour_mask(drawn, render.ASV_TRAIL_COLOUR).any()


def test_path_and_trails_drawn() -> None:
    path = np.array([[0.5, 0.5], [2.5, 2.0], [4.5, 3.5]])
    trail = np.array([[1.0, 2.0], [3.0, 2.0]])
    img = render_rgb(make_frame(path=path, asv_trail=trail, auv_trail=np.zeros((0, 3))))
    assert pixel(img, LAY.top_px(path[-1])) == render.TARGET_COLOUR  # bullseye centre
    assert pixel(img, LAY.top_px(path[1])) == render.PATH_COLOUR
    assert pixel(img, LAY.top_px(np.array([2.0, 2.0]))) == render.ASV_TRAIL_COLOUR


def test_pure_function_identical_inputs_identical_frames() -> None:
    frame = make_frame(
        obstacles=np.array([[0.0, 2.0, 2.0, 0.3, 0.3, -2.5, -0.5, 0.0], [1.0, 3.5, 1.0, 0.4, 0.2, -2.5, -1.8, 0.4]]),
        path=np.array([[0.5, 0.5], [4.5, 3.5]]),
        auv_trail=np.array([[0.5, 3.0, -0.5], [0.6, 3.4, -1.0]]),
        sonar_bearings=np.linspace(-1.1, 1.1, 40),
        sonar_ranges=np.linspace(0.5, 3.0, 40),
        time=12.34,
    )
    before = {f.name: np.copy(getattr(frame, f.name)) for f in dataclasses.fields(frame)}
    first, second = render_rgb(frame), render_rgb(frame)
    assert np.array_equal(first, second) and first is not second
    for name, value in before.items():
        assert np.array_equal(np.asarray(getattr(frame, name)), value), name  # inputs untouched


def test_status_bar_prints_time() -> None:
    bar = slice(*LAY.bar_rows)
    img_a = render_rgb(make_frame(time=1.0))
    img_b = render_rgb(make_frame(time=12.3))
    assert np.any(np.all(img_a[bar] == render.TEXT_COLOUR, axis=-1))
    assert not np.array_equal(img_a[bar], img_b[bar])
    assert np.array_equal(img_a[: LAY.bar_rows[0]], img_b[: LAY.bar_rows[0]])  # only the bar changed
    eight = render.text_mask("8")
    assert eight.shape == (5, 3) and eight.sum() == 13 and not eight[1, 1] and not eight[3, 1]
    assert np.array_equal(render.text_mask("~"), render.text_mask("?"))
    assert render.text_mask("t=1.5s").shape == (5, 6 * 4 - 1)


def test_invalid_inputs_are_rejected_with_the_field_name() -> None:
    with pytest.raises(ValueError, match="obstacles"):
        make_frame(obstacles=np.zeros((2, 7)))
    with pytest.raises(ValueError, match="asv_footprint"):
        make_frame(asv_footprint=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="sonar_ranges"):
        make_frame(sonar_bearings=np.zeros(3), sonar_ranges=np.zeros(2))
    with pytest.raises(ValueError, match="tank"):
        make_frame(tank=(5.0, -1.0, 2.0))
    with pytest.raises(ValueError, match="width"):
        render_rgb(make_frame(), width=10)


def test_robot_outside_the_tank_is_clipped_not_an_error() -> None:
    far = np.array([40.0, -30.0, 5.0, 0.3, 0.2, 1.0])
    img = render_rgb(make_frame(asv_pose=far, asv_trail=np.array([[1.0, 1.0], [1e6, -1e6]])))
    assert img.shape == (LAY.height, 800, 3)
    # The ASV lies far outside the picture: none of its pixels show (no wrap-around of negative or
    # too-large indices), and where off-picture it is makes no difference to the image.
    assert not colour_mask(img, render.ASV_COLOUR).any()
    elsewhere = np.array([-40.0, 30.0, -5.0, -0.3, 0.1, -2.0])
    assert np.array_equal(render_rgb(make_frame(asv_pose=far)), render_rgb(make_frame(asv_pose=elsewhere)))
    # The trail heading off to (1e6, -1e6) is drawn from (1, 1) down-right to the bottom edge of the top
    # view and cut there: it runs on to the view's last row, but not into the side view below.
    assert pixel(img, LAY.top_px(np.array([1.5, 0.5]))) == render.ASV_TRAIL_COLOUR
    trail = colour_mask(img, render.ASV_TRAIL_COLOUR)
    rows = np.flatnonzero(trail.any(axis=1))
    assert rows.min() >= int(LAY.top_px(np.array([1.0, 1.0]))[1]) - LAY.line_width
    assert rows.max() == LAY.top_rows[1] - 1
    assert not trail[LAY.side_rows[0] :].any()


def test_moving_a_robot_moves_its_pixels() -> None:
    def auv_pixels_centre(img: np.ndarray) -> np.ndarray:
        """Mean (u, v) of the pixel centres of the AUV colour in the top view."""
        rows, cols = np.nonzero(colour_mask(img[slice(*LAY.top_rows)], render.AUV_COLOUR))
        return np.array([cols.mean(), rows.mean()]) + 0.5 + np.array([0.0, LAY.top_rows[0]])

    frame = make_frame()
    step = np.array([1.5, -1.0])  # metres in x and y; the AUV stays away from the footprints
    moved = dataclasses.replace(frame, auv_pose=frame.auv_pose + np.array([*step, 0.0, 0.0, 0.0, 0.0]))
    before, after = render_rgb(frame), render_rgb(moved)
    start, end = LAY.top_px(frame.auv_pose[:2]), LAY.top_px(moved.auv_pose[:2])
    assert np.allclose(auv_pixels_centre(before), start, atol=1.0)
    assert np.allclose(auv_pixels_centre(after), end, atol=1.0)
    assert end - start == pytest.approx(np.array([step[0], -step[1]]) * LAY.scale)  # y up: v down
    assert pixel(after, start) == render.WATER_COLOUR  # the old place is water again
    # The ASV, which did not move, is drawn on exactly the same pixels.
    assert np.array_equal(colour_mask(before, render.ASV_COLOUR), colour_mask(after, render.ASV_COLOUR))


# --------------------------------------------------------------------------------------------- window
def test_human_viewer_needs_a_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="display"):
        HumanViewer()


def test_a_human_env_without_a_display_is_refused_when_made(monkeypatch: pytest.MonkeyPatch) -> None:
    """Before any state exists: refused at the first reset, it had reset, and every step moved on, then raised."""
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="needs a display"):
        dogwalk_env.parallel_env(scenario="case1", render_mode="human")


def test_human_viewer_needs_matplotlib(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # makes `import matplotlib` raise ImportError
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(RuntimeError, match="pip install matplotlib"):
        HumanViewer()


def test_human_viewer_rejects_non_interactive_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    matplotlib = pytest.importorskip("matplotlib")
    monkeypatch.setenv("DISPLAY", ":0")
    matplotlib.use("agg", force=True)
    with pytest.raises(RuntimeError, match="backend"):
        HumanViewer()


@pytest.mark.filterwarnings("ignore::UserWarning")  # Agg cannot open a window and says so
def test_human_viewer_show_and_close_on_a_stand_in_backend(monkeypatch: pytest.MonkeyPatch) -> None:
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("agg", force=True)
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(matplotlib, "get_backend", lambda *a, **k: "tkagg")  # pretend a GUI exists
    import matplotlib.pyplot as plt

    viewer = HumanViewer()
    small = render_rgb(make_frame(), width=200)
    viewer.show(render_rgb(make_frame()))
    viewer.show(small)  # a new size updates the same window
    shown = viewer._image.get_array()
    assert shown.shape == small.shape and np.array_equal(np.asarray(shown), small)
    assert len(plt.get_fignums()) == 1
    with pytest.raises(ValueError, match="uint8"):
        viewer.show(np.zeros((4, 4, 3)))
    viewer.close()
    assert plt.get_fignums() == []
    viewer.close()  # closing twice is fine
