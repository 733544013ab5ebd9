"""First-principles tests of dogwalk_env.geometry; every expected value is derived in the comments."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dogwalk_env.geometry import (
    _rotate,
    _rotate_transpose,
    footprint_clearance,
    point_in_obstacles,
    ray_obstacle_2d,
    ray_walls_2d,
    rot_world_from_body,
    segment_blocked,
    wall_clearance,
    wrap_angle,
)

CYL = 0.0
BOX = 1.0
SQ2 = math.sqrt(2.0)


def cylinder(x: float, y: float, r: float, z_min: float = -3.0, z_max: float = 0.0) -> np.ndarray:
    return np.array([CYL, x, y, r, r, z_min, z_max, 0.0])


def box(x: float, y: float, hx: float, hy: float, yaw: float, z_min: float = -3.0, z_max: float = 0.0) -> np.ndarray:
    return np.array([BOX, x, y, hx, hy, z_min, z_max, yaw])


def pack(*rows: np.ndarray) -> np.ndarray:
    if not rows:
        return np.zeros((0, 8))
    return np.vstack(rows)


# ---------------------------------------------------------------------------------------------
# Rotations and angles
# ---------------------------------------------------------------------------------------------
def test_rotation_axes_and_order() -> None:
    h = math.pi / 2
    # Yaw 90 deg: body x (forward) -> world +y.
    np.testing.assert_allclose(rot_world_from_body(0.0, 0.0, h) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    # Pitch 90 deg: Ry(t) e_x = (cos t, 0, -sin t) -> world -z (nose down).
    np.testing.assert_allclose(rot_world_from_body(0.0, h, 0.0) @ [1, 0, 0], [0, 0, -1], atol=1e-12)
    # Roll 90 deg: Rx(t) e_y = (0, cos t, sin t) -> world +z.
    np.testing.assert_allclose(rot_world_from_body(h, 0.0, 0.0) @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    # Order Rz(yaw) Rx(roll): e_z -Rx(90)-> (0,-1,0) -Rz(90)-> (1,0,0). The reverse order would give
    # Rx(90) Rz(90) e_z = Rx(90) e_z = (0,-1,0), so this pins the order.
    np.testing.assert_allclose(rot_world_from_body(h, 0.0, h) @ [0, 0, 1], [1, 0, 0], atol=1e-12)


def test_rotation_orthonormal_and_helpers_match() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):  # step cap: 20 random attitudes
        roll, pitch, yaw = rng.uniform(-math.pi, math.pi, 3)
        r = rot_world_from_body(roll, pitch, yaw)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        v = rng.normal(size=3)
        np.testing.assert_allclose(_rotate(roll, pitch, yaw, *v), r @ v, atol=1e-12)
        np.testing.assert_allclose(_rotate_transpose(roll, pitch, yaw, *v), r.T @ v, atol=1e-12)


@pytest.mark.parametrize(
    "a, expected",
    [
        (0.0, 0.0),
        (1.5 * math.pi, -0.5 * math.pi),
        (-1.5 * math.pi, 0.5 * math.pi),
        (math.pi, -math.pi),  # half-open interval: +pi maps to -pi
        (-math.pi, -math.pi),
        (0.1 + 4.0 * math.pi, 0.1),
        (-0.1 - 6.0 * math.pi, -0.1),
    ],
)
def test_wrap_angle_values(a: float, expected: float) -> None:
    assert wrap_angle(a) == pytest.approx(expected, abs=1e-12)


def test_wrap_angle_range_and_equivalence() -> None:
    for a in np.linspace(-20.0, 20.0, 801):  # step cap: 801 samples
        w = wrap_angle(a)
        assert -math.pi <= w < math.pi
        # Same angle modulo 2 pi.
        assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)
        assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)


# ---------------------------------------------------------------------------------------------
# Ray casts
# ---------------------------------------------------------------------------------------------
def test_ray_circle_hits() -> None:
    # Head-on: centre 5 m ahead, radius 1 -> 5 - 1 = 4.
    assert ray_obstacle_2d(0.0, 0.0, 1.0, 0.0, cylinder(5.0, 0.0, 1.0)) == pytest.approx(4.0)
    # Offset 0.6 from the ray: (x - 5)^2 + 0.6^2 = 1 -> x = 5 - 0.8 = 4.2.
    assert ray_obstacle_2d(0.0, 0.0, 1.0, 0.0, cylinder(5.0, 0.6, 1.0)) == pytest.approx(4.2)
    # Diagonal ray to a centre at (3, 3): centre distance 3 sqrt 2, minus the radius 1.
    assert ray_obstacle_2d(0.0, 0.0, 1 / SQ2, 1 / SQ2, cylinder(3.0, 3.0, 1.0)) == pytest.approx(3 * SQ2 - 1)


def test_ray_circle_miss_behind_inside() -> None:
    assert ray_obstacle_2d(0.0, 0.0, 1.0, 0.0, cylinder(5.0, 1.5, 1.0)) == math.inf  # passes 1.5 > r
    assert ray_obstacle_2d(0.0, 0.0, 1.0, 0.0, cylinder(-5.0, 0.0, 1.0)) == math.inf  # behind
    assert ray_obstacle_2d(5.0, 0.2, 1.0, 0.0, cylinder(5.0, 0.0, 1.0)) == 0.0  # origin inside


def test_ray_rotated_box() -> None:
    # Box hx = 1, hy = 0.5 rotated 90 deg: world footprint x in [4.5, 5.5], y in [-1, 1].
    b = box(5.0, 0.0, 1.0, 0.5, math.pi / 2)
    assert ray_obstacle_2d(0.0, 0.0, 1.0, 0.0, b) == pytest.approx(4.5)
    assert ray_obstacle_2d(0.0, 0.8, 1.0, 0.0, b) == pytest.approx(4.5)  # |y| = 0.8 < 1 (not 0.5)
    assert ray_obstacle_2d(0.0, 1.2, 1.0, 0.0, b) == math.inf
    # Approach from +y going -y: hits the face y = 1 at distance 3 - 1 = 2.
    assert ray_obstacle_2d(5.0, 3.0, 0.0, -1.0, b) == pytest.approx(2.0)
    # Unit square rotated 45 deg is a diamond with a vertex sqrt(2)*1 from the centre along x.
    d = box(5.0, 0.0, 1.0, 1.0, math.pi / 4)
    assert ray_obstacle_2d(0.0, 0.0, 1.0, 0.0, d) == pytest.approx(5.0 - SQ2)
    assert ray_obstacle_2d(5.0, 0.0, 0.0, 1.0, d) == 0.0  # origin at the centre
    assert ray_obstacle_2d(0.0, 0.0, -1.0, 0.0, d) == math.inf  # pointing away


def test_ray_walls() -> None:
    length, width = 5.0, 4.0
    assert ray_walls_2d(1.0, 1.0, 1.0, 0.0, length, width) == pytest.approx(4.0)  # to x = 5
    assert ray_walls_2d(1.0, 1.0, -1.0, 0.0, length, width) == pytest.approx(1.0)  # to x = 0
    assert ray_walls_2d(1.0, 1.0, 0.0, -1.0, length, width) == pytest.approx(1.0)  # to y = 0
    assert ray_walls_2d(1.0, 1.0, 0.0, 1.0, length, width) == pytest.approx(3.0)  # to y = 4
    # Diagonal: x = 5 needs t = 4 sqrt 2, y = 4 needs t = 3 sqrt 2 -> the y wall first.
    assert ray_walls_2d(1.0, 1.0, 1 / SQ2, 1 / SQ2, length, width) == pytest.approx(3 * SQ2)


# ---------------------------------------------------------------------------------------------
# Occlusion segments
# ---------------------------------------------------------------------------------------------
def test_segment_cylinder_cases() -> None:
    obs = pack(cylinder(2.0, 0.0, 0.5, z_min=-2.0, z_max=-0.5))
    assert segment_blocked(np.array([0.0, 0.0, -1.0]), np.array([4.0, 0.0, -1.0]), obs)  # straight through
    assert not segment_blocked(np.array([0.0, 0.0, -0.3]), np.array([4.0, 0.0, -0.3]), obs)  # above z_max
    assert not segment_blocked(np.array([0.0, 1.0, -1.0]), np.array([4.0, 1.0, -1.0]), obs)  # beside
    assert not segment_blocked(np.array([0.0, 0.0, -1.0]), np.array([1.4, 0.0, -1.0]), obs)  # stops short
    # Sloped z = -1.5 + 0.5 x: inside the circle for x in [1.5, 2.5], below z_max = -0.5 for x <= 2,
    # so the intervals overlap on x in [1.5, 2].
    assert segment_blocked(np.array([0.0, 0.0, -1.5]), np.array([4.0, 0.0, 0.5]), obs)
    # Sloped z = -0.9 + 0.5 x: below z_max only for x <= 0.8, inside the circle only for x >= 1.5 ->
    # the xy and z intervals are disjoint although each is non-empty.
    assert not segment_blocked(np.array([0.0, 0.0, -0.9]), np.array([4.0, 0.0, 1.1]), obs)
    # Vertical segment straight down through the cylinder axis.
    assert segment_blocked(np.array([2.0, 0.0, 0.0]), np.array([2.0, 0.0, -1.5]), obs)
    assert not segment_blocked(np.array([0.0, 0.0, -1.0]), np.array([4.0, 0.0, -1.0]), pack())


def test_segment_rotated_box() -> None:
    # hx = 1, hy = 0.1 rotated 90 deg: world footprint x in [1.9, 2.1], y in [-1, 1]. Unrotated it would
    # be y in [-0.1, 0.1] and miss the y = 0.8 segment.
    obs = pack(box(2.0, 0.0, 1.0, 0.1, math.pi / 2, z_min=-2.0, z_max=-0.5))
    assert segment_blocked(np.array([0.0, 0.8, -1.0]), np.array([4.0, 0.8, -1.0]), obs)
    assert not segment_blocked(np.array([0.0, 1.2, -1.0]), np.array([4.0, 1.2, -1.0]), obs)
    assert not segment_blocked(np.array([0.0, 0.8, -0.4]), np.array([4.0, 0.8, -0.4]), obs)


def test_segment_does_not_mutate() -> None:
    obs = pack(cylinder(2.0, 0.0, 0.5), box(3.0, 1.0, 0.2, 0.3, 0.4))
    p0, p1 = np.array([0.0, 0.0, -1.0]), np.array([4.0, 0.0, -1.0])
    copies = obs.copy(), p0.copy(), p1.copy()
    segment_blocked(p0, p1, obs)
    for a, b in zip((obs, p0, p1), copies):
        np.testing.assert_array_equal(a, b)


def test_point_in_obstacles() -> None:
    obs = pack(cylinder(2.0, 0.0, 0.5, z_min=-2.0, z_max=-0.5), box(4.0, 2.0, 1.0, 0.1, math.pi / 2))
    assert point_in_obstacles(2.3, 0.3, -1.0, obs)  # 0.3^2 + 0.3^2 = 0.18 < 0.25
    assert not point_in_obstacles(2.4, 0.4, -1.0, obs)  # 0.32 > 0.25
    assert not point_in_obstacles(2.0, 0.0, -0.4, obs)  # above z_max
    assert point_in_obstacles(4.05, 2.9, -1.0, obs)  # rotated box spans y in [1, 3]
    assert not point_in_obstacles(4.5, 2.0, -1.0, obs)  # ... and x only in [3.9, 4.1]
    assert not point_in_obstacles(0.0, 0.0, 0.0, pack())


# ---------------------------------------------------------------------------------------------
# Clearances
# ---------------------------------------------------------------------------------------------
HL, HW = 0.5, 0.25  # robot half length / half width for the clearance tests


def test_clearance_rect_circle() -> None:
    # Circle ahead on the axis: 2 - r 0.5 - half length 0.5 = 1.0.
    assert footprint_clearance(0.0, 0.0, 0.0, HL, HW, -1.0, 0.0, pack(cylinder(2.0, 0.0, 0.5))) == pytest.approx(1.0)
    # Off the corner (0.5, 0.25): sqrt(1.5^2 + 0.75^2) - 0.5.
    got = footprint_clearance(0.0, 0.0, 0.0, HL, HW, -1.0, 0.0, pack(cylinder(2.0, 1.0, 0.5)))
    assert got == pytest.approx(math.sqrt(1.5**2 + 0.75**2) - 0.5)
    # Robot turned 90 deg: the side (half width 0.25) faces the circle: 2 - 0.25 - 0.5 = 1.25.
    got = footprint_clearance(0.0, 0.0, math.pi / 2, HL, HW, -1.0, 0.0, pack(cylinder(2.0, 0.0, 0.5)))
    assert got == pytest.approx(1.25)
    # Overlap -> 0.
    assert footprint_clearance(0.0, 0.0, 0.0, HL, HW, -1.0, 0.0, pack(cylinder(0.8, 0.0, 0.5))) == 0.0


def test_clearance_rect_rotated_rect() -> None:
    # Obstacle hx = 1, hy = 0.5 at (3, 0) rotated 30 deg. Its vertex nearest to the robot is
    # c - 1*(cos30, sin30) + 0.5*(-sin30, cos30) = (3 - cos30 - 0.5 sin30, -sin30 + 0.5 cos30)
    # = (1.884, -0.067); |y| < 0.25, so the gap to the robot's front face x = 0.5 is 1.884 - 0.5.
    c30, s30 = math.cos(math.pi / 6), math.sin(math.pi / 6)
    expected = 3.0 - c30 - 0.5 * s30 - HL
    got = footprint_clearance(0.0, 0.0, 0.0, HL, HW, -1.0, 0.0, pack(box(3.0, 0.0, 1.0, 0.5, math.pi / 6)))
    assert got == pytest.approx(expected, abs=1e-12)
    # Diamond (0.5 x 0.5 half sizes at 45 deg) at (2, 0): vertex at 2 - 0.5 sqrt 2 -> gap - 0.5.
    got = footprint_clearance(0.0, 0.0, 0.0, HL, HW, -1.0, 0.0, pack(box(2.0, 0.0, 0.5, 0.5, math.pi / 4)))
    assert got == pytest.approx(2.0 - 0.5 * SQ2 - HL)
    # Robot as a diamond (square half 0.5, yaw 45 deg): its vertex (0.5 sqrt 2, 0) against the
    # obstacle face x = 1.5 -> 1.5 - 0.5 sqrt 2 (vertex of the robot against an edge of the obstacle).
    got = footprint_clearance(0.0, 0.0, math.pi / 4, 0.5, 0.5, -1.0, 0.0, pack(box(2.0, 0.0, 0.5, 0.5, 0.0)))
    assert got == pytest.approx(1.5 - 0.5 * SQ2)
    # Corner to corner: (0.5, 0.25) to (1.5, 1.5) -> sqrt(1 + 1.5625).
    got = footprint_clearance(0.0, 0.0, 0.0, HL, HW, -1.0, 0.0, pack(box(2.0, 2.0, 0.5, 0.5, 0.0)))
    assert got == pytest.approx(math.sqrt(1.0 + 1.25**2))


def test_clearance_overlap_touch_and_cross() -> None:
    zl, zh = -1.0, 0.0
    assert footprint_clearance(0.0, 0.0, 0.0, HL, HW, zl, zh, pack(box(0.6, 0.0, 0.2, 0.2, 0.3))) == 0.0
    # Touching faces: robot front x = 0.5, obstacle back x = 1.0 - 0.5.
    assert footprint_clearance(0.0, 0.0, 0.0, HL, HW, zl, zh, pack(box(1.0, 0.0, 0.5, 0.5, 0.0))) == 0.0
    # A cross: no vertex of either inside the other, yet they overlap (needs the SAT test).
    assert footprint_clearance(0.0, 0.0, 0.0, 1.0, 0.1, zl, zh, pack(box(0.0, 0.0, 0.1, 1.0, 0.0))) == 0.0


def test_clearance_z_filter() -> None:
    deep = cylinder(1.0, 0.0, 0.2, z_min=-2.5, z_max=-1.0)
    # Robot at the surface, z in [-0.1, 0.1]: the deep obstacle does not count.
    assert footprint_clearance(0.0, 0.0, 0.0, HL, HW, -0.1, 0.1, pack(deep)) == math.inf
    assert footprint_clearance(0.0, 0.0, 0.0, HL, HW, -0.1, 0.1, pack()) == math.inf
    # With a farther surface-piercing obstacle present, that one sets the clearance: 3 - 0.3 - 0.5.
    far = cylinder(3.0, 0.0, 0.3, z_min=-2.5, z_max=0.5)
    assert footprint_clearance(0.0, 0.0, 0.0, HL, HW, -0.1, 0.1, pack(deep, far)) == pytest.approx(2.2)
    # A robot at depth sees the near one: 1 - 0.2 - 0.5.
    assert footprint_clearance(0.0, 0.0, 0.0, HL, HW, -1.6, -1.4, pack(deep, far)) == pytest.approx(0.3)


def _rect_boundary(cx: float, cy: float, yaw: float, hl: float, hw: float, n: int) -> np.ndarray:
    """n points per edge on the rectangle boundary (world frame)."""
    s = np.linspace(-1.0, 1.0, n)
    local = np.concatenate(
        [
            np.stack([s * hl, np.full(n, hw)], 1),
            np.stack([s * hl, np.full(n, -hw)], 1),
            np.stack([np.full(n, hl), s * hw], 1),
            np.stack([np.full(n, -hl), s * hw], 1),
        ]
    )
    c, sn = math.cos(yaw), math.sin(yaw)
    return local @ np.array([[c, sn], [-sn, c]]) + [cx, cy]


def test_clearance_rect_rect_matches_dense_sampling() -> None:
    # For disjoint rectangles the distance is the minimum over boundary pairs; sampling every edge at
    # spacing h overestimates it by at most h (nearest sample within h/2 on each body).
    rng = np.random.default_rng(1)
    n = 400
    checked = 0
    for _ in range(40):  # step cap: 40 random configurations
        yaw_a, yaw_b = rng.uniform(-math.pi, math.pi, 2)
        bx, by = rng.uniform(-2.5, 2.5, 2)
        hx, hy = rng.uniform(0.1, 0.8, 2)
        got = footprint_clearance(0.0, 0.0, yaw_a, HL, HW, -1.0, 0.0, pack(box(bx, by, hx, hy, yaw_b)))
        pa = _rect_boundary(0.0, 0.0, yaw_a, HL, HW, n)
        pb = _rect_boundary(bx, by, yaw_b, hx, hy, n)
        sampled = np.sqrt(((pa[:, None, :] - pb[None, :, :]) ** 2).sum(-1)).min()
        h = 2.0 * max(HL, HW, hx, hy) / (n - 1)
        if got == 0.0:
            # Overlap: some sample of one lies inside the other or the boundaries cross -> tiny gap.
            assert sampled <= h
        else:
            assert got <= sampled + 1e-12
            assert sampled <= got + h
            checked += 1
    assert checked >= 10  # the random draws must exercise the separated branch


def test_wall_clearance() -> None:
    length, width = 5.0, 4.0
    # Axis-aligned at (1, 2): nearest wall x = 0 at 1 - 0.5.
    assert wall_clearance(1.0, 2.0, 0.0, HL, HW, length, width) == pytest.approx(0.5)
    # Turned 90 deg: x extent becomes the half width 0.25 -> 0.75; y extent 0.5 -> 1.5 to either side.
    assert wall_clearance(1.0, 2.0, math.pi / 2, HL, HW, length, width) == pytest.approx(0.75)
    # Turned 45 deg: corner reach (0.5 + 0.25)/sqrt 2 along x.
    assert wall_clearance(1.0, 2.0, math.pi / 4, HL, HW, length, width) == pytest.approx(1.0 - 0.75 / SQ2)
    # Near the far wall y = 4, turned 90 deg: 4 - 3.7 - 0.5 = -0.2 (a corner is outside).
    assert wall_clearance(2.5, 3.7, math.pi / 2, HL, HW, length, width) == pytest.approx(-0.2)
    assert wall_clearance(0.2, 2.0, 0.0, HL, HW, length, width) == pytest.approx(-0.3)
