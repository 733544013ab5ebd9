"""Issue 11, "honest robots": the ``EnvConfig.preset`` switch ("ideal", the default, is today's simulator bit
for bit; "honest" makes the sensors behave as the robots' real ones would)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env.config import EnvConfig, pack_sensors
from dogwalk_env.layout import ASV_OBSERVATION, PRESET_HONEST, PRESET_IDEAL, PRESETS, S_PRESET, X_TAG_SEEN
from dogwalk_env.honest import TAG_SIZE, lidar_side_wall, tag_yaw_sigma
from dogwalk_env.sensors import LIDAR_BEAMS, lidar_nearest_wall, lidar_wall_distance
from tests.helpers import compare_batched_with_single


# --------------------------------------------------------------------------------------------------
# Step 1: the preset and its plumbing
# --------------------------------------------------------------------------------------------------
def test_preset_default_is_honest_and_validated() -> None:
    assert PRESETS == ("ideal", "honest")
    assert EnvConfig().preset == "honest"
    with pytest.raises(ValueError, match=r"^preset must be one of 'ideal', 'honest', got 'perfect'$"):
        EnvConfig(preset="perfect")
    with pytest.raises(ValueError, match="preset must be one of"):
        EnvConfig(preset=1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="preset must be one of"):
        dogwalk_env.parallel_env(preset="Honest")


def test_preset_is_packed_in_the_sensor_row() -> None:
    ideal, honest = pack_sensors(EnvConfig(preset="ideal")), pack_sensors(EnvConfig(preset="honest"))
    assert ideal[S_PRESET] == PRESET_IDEAL and honest[S_PRESET] == PRESET_HONEST
    assert np.array_equal(pack_sensors(EnvConfig()), honest)
    differ = np.flatnonzero(ideal != honest)
    assert differ.tolist() == [S_PRESET]


def _rollout(steps: int = 60, **overrides) -> list[tuple[np.ndarray, np.ndarray]]:
    env = dogwalk_env.parallel_env(scenario="case1", sensor_noise=True, **overrides)
    obs, _ = env.reset(seed=3)
    out = [(obs["asv"].copy(), obs["auv"].copy())]
    action = {"asv": np.array([0.4, 0.1, 0.05], np.float32), "auv": np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.1], np.float32)}
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(action)
        out.append((obs["asv"].copy(), obs["auv"].copy()))
        if any(term.values()) or any(trunc.values()):
            break
    return out


def test_honest_preset_is_the_default_bit_for_bit() -> None:
    for (a0, u0), (a1, u1) in zip(_rollout(), _rollout(preset="honest"), strict=True):
        assert np.array_equal(a0, a1) and np.array_equal(u0, u1)


# --------------------------------------------------------------------------------------------------
# Step 2: d_W from the side walls only ("honest")
# --------------------------------------------------------------------------------------------------
# A corridor 10 m long (x) and 2 m wide (y); the ASV faces +x (left = +y).
CL, CW = 10.0, 2.0
TOL = 1.0 / math.cos(math.pi / LIDAR_BEAMS) - 1.0 + 1e-12  # nearest beam within half a step of the normal


def side(x: float, y: float, yaw: float, r_max: float = 10.0, length: float = CL, width: float = CW) -> float:
    return lidar_side_wall(x, y, yaw, LIDAR_BEAMS, r_max, length, width)


def test_end_wall_ahead_is_not_reported() -> None:
    # 0.3 m from the end wall x = 10, 0.7 m from the right wall y = 0, 1.3 m from the left one.
    assert lidar_nearest_wall(9.7, 0.7, 0.0, LIDAR_BEAMS, 10.0, CL, CW) == pytest.approx(-0.3)  # ideal: end wall
    assert side(9.7, 0.7, 0.0) == pytest.approx(0.7, rel=TOL)
    # The same spot facing -x: the end wall is behind, the right wall y = 0 is now on the left.
    assert side(9.7, 0.7, math.pi) == pytest.approx(-0.7, rel=TOL)


def test_wall_behind_is_not_reported() -> None:
    assert side(0.2, 1.4, 0.0) == pytest.approx(-0.6, rel=TOL)  # wall x = 0 at 0.2 behind; left y = 2 at 0.6


def test_left_wall_negative_right_wall_positive() -> None:
    assert side(5.0, 1.6, 0.0) == pytest.approx(-0.4, rel=TOL)  # left wall y = 2
    assert side(5.0, 0.4, 0.0) == pytest.approx(0.4, rel=TOL)  # right wall y = 0
    # Facing +y (yaw 90 deg) the corridor's end walls are the sides: x = 10 on the right, x = 0 on the left.
    assert side(9.5, 1.0, 0.5 * math.pi) == pytest.approx(0.5, rel=TOL)
    assert side(0.5, 1.0, 0.5 * math.pi) == pytest.approx(-0.5, rel=TOL)


def test_no_side_wall_in_range_reads_plus_r_max() -> None:
    # Wide tank, r_max 0.5: the end wall 0.2 m ahead is in range but not a side wall.
    assert side(9.8, 1.0, 0.0, r_max=0.5) == 0.5
    assert lidar_nearest_wall(9.8, 1.0, 0.0, LIDAR_BEAMS, 0.5, CL, CW) == pytest.approx(-0.2)


def test_window_is_45_degrees_around_the_lateral_axis() -> None:
    # Heading 40 deg: the wall y = 2's normal is at bearing 50 deg (a side, left); x = 10's at -40 deg (ahead).
    yaw = math.radians(40.0)
    assert side(9.9, 1.5, yaw) == pytest.approx(-0.5, rel=TOL)
    # Heading 50 deg: y = 2's normal at 40 deg is ahead; x = 10's at -50 deg is a side (right).
    yaw = math.radians(50.0)
    assert side(9.6, 1.9, yaw) == pytest.approx(0.4, rel=TOL)


def test_side_wall_matches_the_full_scan_when_it_is_the_nearest() -> None:
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(400):
        x, y, yaw = rng.uniform(0.5, 4.5), rng.uniform(0.5, 3.5), rng.uniform(-math.pi, math.pi)
        d_full, _ = lidar_wall_distance(x, y, yaw, LIDAR_BEAMS, 10.0, 5.0, 4.0)
        d_side = side(x, y, yaw, length=5.0, width=4.0)
        assert abs(d_side) >= abs(d_full) - 1e-12  # never nearer than the nearest wall
        walls = np.array([5.0 - x, 4.0 - y, x, y])
        w = int(np.argmin(walls))
        b = math.remainder(0.5 * math.pi * w - yaw, 2 * math.pi)
        if abs(abs(b) - 0.5 * math.pi) < math.radians(40.0) and np.sort(walls)[1] > walls[w] + 0.1:
            assert d_side == pytest.approx(d_full, rel=1e-12)  # same wall, same beam, same sign
            checked += 1
    assert checked > 50


def test_honest_env_reads_the_side_wall() -> None:
    env = dogwalk_env.parallel_env(scenario="case1", preset="honest")
    obs, infos = env.reset(seed=0)
    x, y, _, _, _, yaw = infos["asv"]["true_pose"]
    tank = env.scenario.tank
    expect = lidar_side_wall(x, y, yaw, LIDAR_BEAMS, env.config.lidar_max_range, tank.length, tank.width)
    assert obs["asv"][ASV_OBSERVATION["wall_distance"]][0] == pytest.approx(expect, abs=1e-6)


# --------------------------------------------------------------------------------------------------
# Step 3 (first part): the tag a square that decodes with its four corners in the image, and yaw
# noise growing with range and viewing angle ("honest")
# --------------------------------------------------------------------------------------------------
def _sense(preset: str, dy: float, z_auv: float = -1.5, noise_yaw: float = 0.0, **config: float):
    """Both robots' readings in case1's tank, the AUV below the ASV and ``dy`` to its left (tank y);
    ``config``: EnvConfig fields besides the preset."""
    from dogwalk_env.engine.tank import sense, start_state_into
    from dogwalk_env.env import make_scene
    from dogwalk_env.layout import N_DROPOUT, N_TAG_YAW, NOISE_DIM, STATE_DIM
    from dogwalk_env.scenarios import load

    scene = make_scene(load("case1"))
    start = np.array([[2.5, 2.0, 0.0, 0.0, 0.0, 0.0], [2.5, 2.0 + dy, z_auv, 0.0, 0.0, 0.0]])
    state = np.zeros((2, STATE_DIM))
    start_state_into(start, state)
    row = np.zeros(NOISE_DIM)
    row[N_DROPOUT:] = 0.5  # no dropout
    row[N_TAG_YAW] = noise_yaw  # the ASV camera's tag yaw noise, in standard deviations
    obs_asv, _, aux = sense(state, pack_sensors(EnvConfig(preset=preset, **config)), tuple(scene), 0, row,
                            noise_yaw != 0.0)
    return obs_asv, aux


def _asv_detected(obs: np.ndarray) -> bool:
    return bool(obs[ASV_OBSERVATION["tag_detected"]][0] > 0.5)


def test_tag_decodes_only_with_its_four_corners_in_the_image() -> None:
    # ASV camera 0.08 m under the hull, AUV tag 0.127 m over its origin: Z_c = 1.293 m. The image's half
    # width there is Z_c cx / f = 1.085 m. An AUV 1.05 m to starboard puts the tag centre at u = 630 px
    # (in the image) and its outer corners 8 cm further (out).
    for dy, ideal, honest in ((-1.05, True, False), (-0.9, True, True), (0.0, True, True), (-1.2, False, False)):
        obs_i, aux_i = _sense("ideal", dy)
        obs_h, aux_h = _sense("honest", dy)
        assert (_asv_detected(obs_i), _asv_detected(obs_h)) == (ideal, honest), dy
        assert aux_i[X_TAG_SEEN] == aux_h[X_TAG_SEEN] == float(ideal)  # ground truth (scoring) unchanged


def _both_detect(preset: str, dx: float, dy: float) -> tuple[bool, bool]:
    """(the ASV's camera decodes the AUV's tag, the AUV's camera the ASV's), the AUV ``dx`` ahead of and
    ``dy`` left of the ASV (tank frame), 1.5 m below it, both heading +x."""
    from dogwalk_env.engine.tank import sense, start_state_into
    from dogwalk_env.env import make_scene
    from dogwalk_env.layout import AUV_OBSERVATION, N_DROPOUT, NOISE_DIM, STATE_DIM
    from dogwalk_env.scenarios import load

    state = np.zeros((2, STATE_DIM))
    start_state_into(np.array([[2.5, 2.0, 0.0, 0.0, 0.0, 0.0], [2.5 + dx, 2.0 + dy, -1.5, 0.0, 0.0, 0.0]]), state)
    row = np.zeros(NOISE_DIM)
    row[N_DROPOUT:] = 0.5  # no dropout
    obs_asv, obs_auv, _ = sense(state, pack_sensors(EnvConfig(preset=preset)), tuple(make_scene(load("case1"))), 0,
                                row, False)
    return (bool(obs_asv[ASV_OBSERVATION["tag_detected"]][0] > 0.5),
            bool(obs_auv[AUV_OBSERVATION["tag_detected"]][0] > 0.5))


@pytest.mark.parametrize(("dx", "dy"), [(0.70, 0.0), (-0.70, 0.0), (0.0, 0.9), (0.0, -0.9)])
def test_both_cameras_need_the_four_corners_at_every_image_edge(dx: float, dy: float) -> None:
    """Ahead, behind, left and right (each image edge of both cameras): with the tag well inside both
    presets decode it; moved out until its centre is still in the image but its outer corners are not
    (0.78 m ahead or behind, 1.05 m to a side at 1.29 m range), only the ideal point tag is seen, by
    either robot's camera."""
    assert _both_detect("ideal", dx, dy) == _both_detect("honest", dx, dy) == (True, True)
    out = (dx * 0.78 / 0.70, dy * 1.05 / 0.9)
    assert _both_detect("ideal", *out) == (True, True)
    assert _both_detect("honest", *out) == (False, False)


def test_tag_yaw_noise_grows_with_range_and_viewing_angle() -> None:
    f = EnvConfig().focal_px
    base = tag_yaw_sigma(2.0, 1.0, f, TAG_SIZE, 1.0)
    assert base == pytest.approx(math.sqrt(2.0) * 2.0 / (f * TAG_SIZE))
    assert tag_yaw_sigma(2.0, 2.0, f, TAG_SIZE, 1.0) == pytest.approx(2 * base)
    assert tag_yaw_sigma(2.0, 1.0, f, TAG_SIZE, 0.5) == pytest.approx(2 * base)
    assert tag_yaw_sigma(2.0, 1.0, f, TAG_SIZE, 0.0) == pytest.approx(10 * base)  # floored


@pytest.mark.parametrize("dy", [0.0, -0.8])
def test_honest_tag_yaw_noise_in_the_kernel(dy: float) -> None:
    i_yaw = ASV_OBSERVATION["tag_yaw"]
    clean = _sense("ideal", dy)[0][i_yaw][0]
    ideal = _sense("ideal", dy, noise_yaw=1.0)[0][i_yaw][0]
    honest = _sense("honest", dy, noise_yaw=1.0)[0][i_yaw][0]
    assert ideal - clean == pytest.approx(EnvConfig().tag_yaw_noise, abs=1e-6)
    z = 1.5 - 0.08 - 0.127
    dist = math.hypot(z, dy)
    expect = tag_yaw_sigma(EnvConfig().pixel_noise_px, dist, EnvConfig().focal_px, TAG_SIZE, z / dist)
    assert honest - clean == pytest.approx(expect, abs=1e-6)
    # The honest yaw noise comes from the pixel noise alone (EnvConfig docstring): tag_yaw_noise is the
    # ideal preset's, and doubling pixel_noise_px doubles the honest yaw noise.
    assert _sense("honest", dy, noise_yaw=1.0, tag_yaw_noise=0.3)[0][i_yaw][0] == honest
    doubled = _sense("honest", dy, noise_yaw=1.0, pixel_noise_px=2 * EnvConfig().pixel_noise_px)[0][i_yaw][0]
    assert doubled - clean == pytest.approx(2 * expect, abs=1e-6)


# --------------------------------------------------------------------------------------------------
# Step 4: the AUV's velocity mode without a DVL ("honest")
# --------------------------------------------------------------------------------------------------
def _auv_run(mode: int, command: np.ndarray, current_ned: np.ndarray, seconds: float = 60.0):
    from dogwalk_env.physics import bluerov2_heavy, pack
    from dogwalk_env.physics.integrator import vehicle_step
    from dogwalk_env.physics.vehicles import MAX_THRUSTERS

    p = pack(bluerov2_heavy())
    eta, nu = np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0]), np.zeros(6)
    thrust, integral = np.zeros(MAX_THRUSTERS), np.zeros(6)
    for _ in range(int(round(seconds / 0.1))):
        eta, nu, thrust, integral = (a.copy() for a in vehicle_step(p, eta, nu, thrust, integral, command, mode, 10,
                                                                     0.01, current_ned))
    return eta, nu, p


def test_no_dvl_auv_drifts_with_the_current() -> None:
    from dogwalk_env.physics import MODE_VELOCITY
    from dogwalk_env.physics.actuation import MODE_VELOCITY_NO_DVL

    current = np.array([0.1, -0.05, 0.0])  # NED, m/s
    stop = np.zeros(6)
    _, nu_ideal, _ = _auv_run(MODE_VELOCITY, stop, current)
    _, nu_honest, _ = _auv_run(MODE_VELOCITY_NO_DVL, stop, current)
    assert np.abs(nu_ideal[:2]).max() < 1e-3  # the ideal loop holds the AUV against the current
    np.testing.assert_allclose(nu_honest[:2], current[:2], atol=2e-3)  # without a DVL it drifts with it
    assert abs(nu_honest[2]) < 1e-3  # heave keeps its (pressure) loop


def test_no_dvl_feed_forward_reaches_the_commanded_speed_in_still_water() -> None:
    from dogwalk_env.physics.actuation import MODE_VELOCITY_NO_DVL
    from dogwalk_env.physics.integrator import _VMAX

    for cmd in (0.5, -0.3):
        command = np.array([cmd, 0.5 * cmd, 0.0, 0.0, 0.0, 0.0])
        _, nu, p = _auv_run(MODE_VELOCITY_NO_DVL, command, np.zeros(3))
        # The steady state of D(u) u = tau_ff(u_d) is u = u_d: the model's steady speed.
        np.testing.assert_allclose(nu[:2], command[:2] * p[_VMAX : _VMAX + 2], rtol=2e-3, atol=1e-4)


def test_honest_env_uses_the_no_dvl_auv_and_the_asv_keeps_its_loop() -> None:
    from dogwalk_env.env import make_physics
    from dogwalk_env.physics import MODE_VELOCITY, MODE_WRENCH
    from dogwalk_env.physics.actuation import MODE_VELOCITY_HONEST

    env = dogwalk_env.parallel_env(scenario="case1")
    vehicles = env.vehicles
    assert make_physics(vehicles, "velocity", EnvConfig(preset="ideal")).mode == MODE_VELOCITY
    assert make_physics(vehicles, "velocity", EnvConfig(preset="honest")).mode == MODE_VELOCITY_HONEST
    assert make_physics(vehicles, "wrench", EnvConfig(preset="honest")).mode == MODE_WRENCH


@pytest.mark.parametrize("heave_feedback", ["w", "pressure"])
def test_batched_env_matches_the_single_env_under_honest(heave_feedback: str) -> None:
    compare_batched_with_single("case2", n=2, steps=40, scale=0.6, seed=5, action_seed=1, sensor_noise=True,
                                preset="honest", heave_feedback=heave_feedback)