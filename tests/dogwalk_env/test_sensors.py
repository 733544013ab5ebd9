"""First-principles tests of dogwalk_env.sensors (pinhole tag camera, imaging sonar, wall LiDAR)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dogwalk_env.geometry import ray_obstacle_2d, ray_walls_2d
from dogwalk_env.sensors import (
    ASV_CAMERA_AXES,
    AUV_CAMERA_AXES,
    LIDAR_BEAMS,
    SONAR_HFOV,
    SONAR_VFOV,
    focal_length,
    lidar_wall_distance,
    sonar_nearest,
    tag_measurement,
)

W, H = 640.0, 480.0
CX, CY = W / 2, H / 2
FX = FY = focal_length(W, math.radians(60.0))  # 320 / tan 30 deg = 554.26 px (docs/model.md M3)
LENGTH, WIDTH = 5.0, 4.0  # tank of the single-obstacle cases (docs/paper.md, tank and experiment facts)
NO_OBS = np.zeros((0, 8))

# ASV camera 0.1 m below the ASV origin, tag on top of the AUV 0.1 m above its origin: with the ASV at
# z = 0 and the AUV at z = -1.5 the optical depth is Z_c = 1.5 - 0.1 - 0.1 = 1.3 m.
ASV_CAM = np.array([0.0, 0.0, -0.1])
AUV_TAG = np.array([0.0, 0.0, 0.1])
Z_DOWN = 1.3


def pose(x: float, y: float, z: float, yaw: float = 0.0, roll: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    return np.array([x, y, z, roll, pitch, yaw])


def cylinder(x: float, y: float, r: float, z_min: float, z_max: float) -> np.ndarray:
    return np.array([[0.0, x, y, r, r, z_min, z_max, 0.0]])


def asv_sees(asv: np.ndarray, auv: np.ndarray, obstacles: np.ndarray = NO_OBS, max_range: float = 5.0):
    return tag_measurement(asv, ASV_CAM, ASV_CAMERA_AXES, auv, AUV_TAG, FX, FY, CX, CY, W, H, max_range, obstacles)


# ---------------------------------------------------------------------------------------------
# Camera
# ---------------------------------------------------------------------------------------------
def test_focal_length() -> None:
    # 60 deg: 320 / tan(30 deg) = 320 sqrt 3; 90 deg: 320 / tan(45 deg) = 320.
    assert FX == pytest.approx(320.0 * math.sqrt(3.0))
    assert focal_length(640.0, math.pi / 2) == pytest.approx(320.0)


def test_camera_axes_right_handed() -> None:
    for axes in (ASV_CAMERA_AXES, AUV_CAMERA_AXES):
        np.testing.assert_allclose(np.cross(axes[:, 0], axes[:, 1]), axes[:, 2])
    # README "Frames": ASV optical axis is body -z, AUV optical axis body +z; both image-down = body -x.
    np.testing.assert_array_equal(ASV_CAMERA_AXES[:, 2], [0, 0, -1])
    np.testing.assert_array_equal(AUV_CAMERA_AXES[:, 2], [0, 0, 1])


def test_asv_camera_centre_right_behind() -> None:
    asv = pose(2.0, 2.0, 0.0)
    u, v, det, _ = asv_sees(asv, pose(2.0, 2.0, -1.5))
    assert det and u == pytest.approx(CX) and v == pytest.approx(CY)
    # 0.3 m to the ASV's right (-y for yaw 0): X_c = +0.3 (x_c = body -y) -> u = cx + fx 0.3 / Z.
    u, v, det, _ = asv_sees(asv, pose(2.0, 1.7, -1.5))
    assert det and u == pytest.approx(CX + FX * 0.3 / Z_DOWN) and v == pytest.approx(CY)
    # 0.3 m behind (-x): Y_c = +0.3 (y_c = body -x) -> v = cy + fy 0.3 / Z (image top = forward).
    u, v, det, _ = asv_sees(asv, pose(1.7, 2.0, -1.5))
    assert det and u == pytest.approx(CX) and v == pytest.approx(CY + FY * 0.3 / Z_DOWN)
    # ASV turned 90 deg (facing +y): its right is world +x.
    u, v, det, _ = asv_sees(pose(2.0, 2.0, 0.0, yaw=math.pi / 2), pose(2.3, 2.0, -1.5))
    assert det and u == pytest.approx(CX + FX * 0.3 / Z_DOWN) and v == pytest.approx(CY)


def test_asv_roll_shifts_pixel() -> None:
    # Zero offsets, target straight below at depth Z. Roll phi: body vector Rx(-phi)(0,0,-Z) =
    # (0, -Z sin phi, -Z cos phi) -> X_c = Z sin phi, Z_c = Z cos phi -> u = cx + fx tan phi.
    phi = 0.1
    zero = np.zeros(3)
    u, v, det, _ = tag_measurement(
        pose(2.0, 2.0, 0.0, roll=phi), zero, ASV_CAMERA_AXES, pose(2.0, 2.0, -1.5), zero,
        FX, FY, CX, CY, W, H, 5.0, NO_OBS,
    )
    assert det and u == pytest.approx(CX + FX * math.tan(phi)) and v == pytest.approx(CY)


def test_tag_leaves_view_at_half_width() -> None:
    # u = cx + fx X / Z reaches the edge u = W (= cx + 320) at X = Z (W/2) / fx.
    limit = Z_DOWN * (W / 2) / FX
    asv = pose(2.0, 2.0, 0.0)
    for side in (1.0, -1.0):  # right (-y) then left (+y)
        _, _, det_in, _ = asv_sees(asv, pose(2.0, 2.0 - side * 0.99 * limit, -1.5))
        u_out, _, det_out, _ = asv_sees(asv, pose(2.0, 2.0 - side * 1.01 * limit, -1.5))
        assert det_in and not det_out
        assert (u_out >= W) if side > 0 else (u_out < 0.0)


def test_tag_occlusion_and_range() -> None:
    asv, auv = pose(2.0, 2.0, 0.0), pose(2.0, 2.0, -1.5)
    between = cylinder(2.0, 2.0, 0.2, -1.0, -0.5)
    u, v, det, _ = asv_sees(asv, auv, between)
    assert not det and u == pytest.approx(CX) and v == pytest.approx(CY)  # pixel still reported
    below = cylinder(2.0, 2.0, 0.2, -2.5, -2.0)  # under the AUV, not on the line of sight
    assert asv_sees(asv, auv, below)[2]
    beside = cylinder(3.0, 2.0, 0.2, -2.5, 0.0)
    assert asv_sees(asv, auv, beside)[2]
    # |tag - cam| = 1.3 m > 1.0 m -> out of range, pixel still reported.
    u, v, det, _ = asv_sees(asv, auv, max_range=1.0)
    assert not det and u == pytest.approx(CX)
    assert asv_sees(asv, auv, max_range=1.31)[2]


def test_auv_up_camera_symmetric() -> None:
    # AUV camera 0.1 m above its origin, ASV tag 0.05 m below the ASV origin: Z_c = 1.5 - 0.15 = 1.35.
    cam, tag, z_up = np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, -0.05]), 1.35
    auv = pose(2.0, 2.0, -1.5)

    def auv_sees(asv: np.ndarray):
        return tag_measurement(auv, cam, AUV_CAMERA_AXES, asv, tag, FX, FY, CX, CY, W, H, 5.0, NO_OBS)

    # ASV 0.3 m to the AUV's left (+y): x_c = body +y -> u = cx + fx 0.3 / Z.
    u, v, det, _ = auv_sees(pose(2.0, 2.3, 0.0))
    assert det and u == pytest.approx(CX + FX * 0.3 / z_up) and v == pytest.approx(CY)
    # ASV ahead (+x): y_c = body -x -> v = cy - fy 0.3 / Z (image top = forward).
    u, v, det, _ = auv_sees(pose(2.3, 2.0, 0.0))
    assert det and u == pytest.approx(CX) and v == pytest.approx(CY - FY * 0.3 / z_up)
    # Symmetry: the same relative placement (AUV to the ASV's right = ASV to the AUV's left) puts each
    # robot at u > cx in the other's camera.
    assert asv_sees(pose(2.0, 2.3, 0.0), pose(2.0, 2.0, -1.5))[0] > CX
    # Target below an up-looking camera: Z_c < 0 -> (-1, -1, False).
    u, v, det, _ = auv_sees(pose(2.0, 2.0, -2.5))
    assert (u, v, det) == (-1.0, -1.0, False)


def test_rel_yaw_sign_and_wrap() -> None:
    *_, rel = asv_sees(pose(2.0, 2.0, 0.0, yaw=0.3), pose(2.0, 2.0, -1.5, yaw=0.5))
    assert rel == pytest.approx(0.2)  # target turned 0.2 rad CCW of the observer
    *_, rel = asv_sees(pose(2.0, 2.0, 0.0, yaw=3.0), pose(2.0, 2.0, -1.5, yaw=-3.0))
    assert rel == pytest.approx(-6.0 + 2 * math.pi)  # -6 wrapped into [-pi, pi)


def test_tag_measurement_does_not_mutate() -> None:
    asv, auv = pose(2.0, 2.0, 0.0, yaw=0.4), pose(2.1, 1.9, -1.5, yaw=-0.2)
    obs = cylinder(2.0, 2.0, 0.05, -1.0, -0.5)
    before = [a.copy() for a in (asv, auv, obs, ASV_CAM, AUV_TAG)]
    asv_sees(asv, auv, obs)
    for a, b in zip((asv, auv, obs, ASV_CAM, AUV_TAG), before):
        np.testing.assert_array_equal(a, b)


# ---------------------------------------------------------------------------------------------
# Sonar
# ---------------------------------------------------------------------------------------------
MOUNT = np.array([0.2, 0.0, -0.1])  # front bottom of the AUV (paper section on image sonar)
R_MIN, R_MAX = 0.1, 4.0


def sonar(p: np.ndarray, obstacles: np.ndarray, n_beams: int = 65, r_max: float = R_MAX):
    return sonar_nearest(p, MOUNT, n_beams, SONAR_HFOV, SONAR_VFOV, R_MIN, r_max, obstacles, LENGTH, WIDTH)


def test_sonar_cylinder_ahead() -> None:
    # 65 beams put beam 32 exactly at bearing 0. Range = centre distance 2 - radius 0.3 - mount 0.2.
    obs = cylinder(3.0, 2.0, 0.3, -2.5, 0.0)
    rng, bearing, ranges = sonar(pose(1.0, 2.0, -1.5), obs)
    assert rng == pytest.approx(1.5) and bearing == pytest.approx(0.0, abs=1e-12)
    assert ranges.shape == (65,) and ranges[32] == pytest.approx(1.5)
    # Same geometry with the AUV facing +y.
    rng, bearing, _ = sonar(pose(2.5, 1.0, -1.5, yaw=math.pi / 2), cylinder(2.5, 3.0, 0.3, -2.5, 0.0))
    assert rng == pytest.approx(1.5) and bearing == pytest.approx(0.0, abs=1e-12)


def test_sonar_bearing_sign() -> None:
    step = SONAR_HFOV / 64
    head = pose(1.0, 2.0, -1.5)  # sonar at (1.2, 2)
    for dy in (1.0, -1.0):  # left (+y) then right (-y)
        _, bearing, _ = sonar(head, cylinder(3.0, 2.0 + dy, 0.3, -2.5, 0.0))
        expected = math.atan2(dy, 1.8)  # direction to the centre from the sonar
        assert math.copysign(1.0, bearing) == dy
        assert abs(bearing - expected) <= 0.5 * step + 1e-12  # nearest beam to the centre direction


def test_sonar_vertical_aperture() -> None:
    # Sonar at z_s = -1.6; the nearest hit is at t = 1.5, where the half aperture is 1.5 tan 10 deg
    # = 0.264 -> the beam spans z in [-1.864, -1.336] there (farther hits span a little more, but the
    # cylinder's hits end at t = sqrt(1.8^2 - 0.3^2) = 1.775 -> [-1.913, -1.287]).
    head = pose(1.0, 2.0, -1.5)
    side_walls = 2.0 / math.sin(SONAR_HFOV / 2)  # outer beams reach y = 0 / y = 4 first
    for z_min, z_max in ((-2.5, -2.0), (-1.2, -1.0)):  # below, then above the aperture
        rng, bearing, _ = sonar(head, cylinder(3.0, 2.0, 0.3, z_min, z_max))
        assert rng == pytest.approx(side_walls)
        assert abs(bearing) == pytest.approx(SONAR_HFOV / 2)
    # Top at -1.75 lies inside [-1.864, -1.336] at t = 1.5 -> seen.
    rng, _, _ = sonar(head, cylinder(3.0, 2.0, 0.3, -2.5, -1.75))
    assert rng == pytest.approx(1.5)


def test_sonar_walls_only_and_clipping() -> None:
    # Facing the wall x = 5 from a sonar at x = 3.7: 1.3 m straight ahead; side walls 2/sin 65 = 2.2 m.
    rng, bearing, _ = sonar(pose(3.5, 2.0, -1.5), NO_OBS)
    assert rng == pytest.approx(1.3) and bearing == pytest.approx(0.0, abs=1e-12)
    # With 64 beams no beam is at 0; the two central beams at +-hfov/126 see 1.3 / cos(hfov/126).
    rng, bearing, _ = sonar(pose(3.5, 2.0, -1.5), NO_OBS, n_beams=64)
    assert rng == pytest.approx(1.3 / math.cos(SONAR_HFOV / 126))
    assert abs(bearing) == pytest.approx(SONAR_HFOV / 126)
    # Nothing within r_max = 1.0 -> range r_max, bearing 0, every beam r_max.
    rng, bearing, ranges = sonar(pose(2.5, 2.0, -1.5), NO_OBS, r_max=1.0)
    assert rng == 1.0 and bearing == 0.0 and np.all(ranges == 1.0)
    # Obstacle touching the sonar head -> clipped up to r_min.
    rng, _, _ = sonar(pose(1.0, 2.0, -1.5), cylinder(1.25, 2.0, 0.1, -2.5, 0.0))
    assert rng == pytest.approx(R_MIN)


def _sonar_reference(p, n_beams, hfov, vfov, r_min, r_max, obstacles):
    """The sonar spec beam by beam in plain Python (no angular culling), built on the geometry rays."""
    yaw = p[5]
    sx = p[0] + math.cos(yaw) * MOUNT[0] - math.sin(yaw) * MOUNT[1]
    sy = p[1] + math.sin(yaw) * MOUNT[0] + math.cos(yaw) * MOUNT[1]
    sz = p[2] + MOUNT[2]
    out = np.empty(n_beams)
    for i in range(n_beams):  # step cap: n_beams
        b = -hfov / 2 + hfov * i / (n_beams - 1) if n_beams > 1 else 0.0
        dx, dy = math.cos(yaw + b), math.sin(yaw + b)
        t_best = ray_walls_2d(sx, sy, dx, dy, LENGTH, WIDTH)
        for row in obstacles:  # step cap: number of obstacles
            t = ray_obstacle_2d(sx, sy, dx, dy, row)
            half = t * math.tan(vfov / 2)
            if t < t_best and row[6] >= sz - half and row[5] <= sz + half:
                t_best = t
        out[i] = min(max(t_best, r_min), r_max)
    return out


@pytest.mark.parametrize("n_beams, hfov", [(64, SONAR_HFOV), (65, SONAR_HFOV), (91, math.radians(350.0)), (1, 0.0)])
def test_sonar_matches_per_beam_reference(n_beams: int, hfov: float) -> None:
    # The kernel only casts the beams inside each obstacle's angular span; a brute-force cast of every
    # beam against every obstacle must give the same ranges.
    rng = np.random.default_rng(7)
    for _ in range(30):  # step cap: 30 random scenes
        n = 6
        shape = rng.integers(0, 2, n).astype(float)
        hx = rng.uniform(0.1, 0.6, n)
        hy = np.where(shape == 0.0, hx, rng.uniform(0.1, 0.6, n))
        z_min = rng.uniform(-2.5, -1.5, n)
        z_max = z_min + rng.uniform(0.1, 2.0, n)
        obs = np.column_stack(
            [shape, rng.uniform(0, LENGTH, n), rng.uniform(0, WIDTH, n), hx, hy, z_min, z_max,
             rng.uniform(-math.pi, math.pi, n)]
        )
        p = pose(*rng.uniform([0.5, 0.5, -2.0], [4.5, 3.5, -1.0]), yaw=rng.uniform(-math.pi, math.pi))
        _, _, ranges = sonar_nearest(p, MOUNT, n_beams, hfov, SONAR_VFOV, R_MIN, R_MAX, obs, LENGTH, WIDTH)
        np.testing.assert_allclose(ranges, _sonar_reference(p, n_beams, hfov, SONAR_VFOV, R_MIN, R_MAX, obs), atol=1e-9)


# ---------------------------------------------------------------------------------------------
# LiDAR
# ---------------------------------------------------------------------------------------------
def lidar_tol(d: float, n: int = LIDAR_BEAMS) -> float:
    # The nearest beam is within half a beam step of the wall normal: range <= d / cos(pi / n).
    return d * (1.0 / math.cos(math.pi / n) - 1.0) + 1e-9


def lidar(x: float, y: float, yaw: float, r_max: float = 10.0):
    return lidar_wall_distance(x, y, yaw, LIDAR_BEAMS, r_max, LENGTH, WIDTH)


def test_lidar_left_right_sign() -> None:
    d, ranges = lidar(2.5, 3.5, 0.0)  # heading +x, wall y = 4 on the left at 0.5
    assert d < 0.0 and abs(d + 0.5) <= lidar_tol(0.5)
    assert ranges.shape == (LIDAR_BEAMS,)
    d, _ = lidar(2.5, 0.4, 0.0)  # wall y = 0 on the right at 0.4
    assert d > 0.0 and abs(d - 0.4) <= lidar_tol(0.4)
    # Off-grid heading 0.3 rad: wall normal at bearing pi/2 - 0.3 (between beams), still left, 0.5 m.
    d, _ = lidar(2.5, 3.5, 0.3)
    assert d < 0.0 and abs(d + 0.5) <= lidar_tol(0.5)


def test_lidar_rotation_changes_side() -> None:
    # Wall x = 5 is 0.4 m away. Facing +y it is on the right; facing -y it is on the left.
    d, _ = lidar(4.6, 2.0, math.pi / 2)
    assert d > 0.0 and abs(d - 0.4) <= lidar_tol(0.4)
    d, _ = lidar(4.6, 2.0, -math.pi / 2)
    assert d < 0.0 and abs(d + 0.4) <= lidar_tol(0.4)
    # Straight ahead (bearing 0 lies in [0, pi]) counts as left -> negative.
    d, _ = lidar(4.6, 2.0, 0.0)
    assert d == pytest.approx(-0.4)


def test_lidar_ranges_and_out_of_range() -> None:
    _, ranges = lidar(1.0, 1.0, 0.0)
    # Beam i = 180 has bearing 0 -> wall x = 5 at 4; beam 0 (bearing -pi) -> x = 0 at 1;
    # beam 90 (bearing -pi/2) -> y = 0 at 1; beam 270 (pi/2) -> y = 4 at 3.
    np.testing.assert_allclose(ranges[[0, 90, 180, 270]], [1.0, 1.0, 4.0, 3.0], atol=1e-9)
    # Tank centre with r_max 0.3 < 2 m to every wall -> +r_max and all beams clipped.
    d, ranges = lidar(2.5, 2.0, 0.7, r_max=0.3)
    assert d == 0.3 and np.all(ranges == 0.3)
