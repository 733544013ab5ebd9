"""The AUV's ``sonar_sectors`` reading: the nearest return per bearing sector of the sonar's fan."""

from __future__ import annotations

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env.batched import BatchedDogWalkEnv, tank_seed
from dogwalk_env.geometry import OBS_HX, OBS_HY, OBS_SHAPE, OBS_X, OBS_Y, OBS_ZMAX, OBS_ZMIN, SHAPE_CYLINDER
from dogwalk_env.layout import AUV_OBSERVATION, SONAR_SECTORS
from dogwalk_env.scenarios import random_scenario
from dogwalk_env.sensors import SONAR_HFOV, SONAR_VFOV, sonar_nearest
from dogwalk_env.sonar_sectors import sector_of_beam, sonar_sectors

R_MIN, R_MAX, N_BEAMS = 0.1, 4.0, 64
MOUNT = np.zeros(3)
POSE = np.array([20.0, 20.0, -1.0, 0.0, 0.0, 0.0])  # mid-tank, heading +x: no wall within R_MAX


def _cylinder(x: float, y: float, radius: float = 0.3) -> np.ndarray:
    row = np.zeros(8)
    row[OBS_SHAPE], row[OBS_HX], row[OBS_HY], row[OBS_ZMIN], row[OBS_ZMAX] = SHAPE_CYLINDER, radius, radius, -5, 5
    row[OBS_X], row[OBS_Y] = x, y
    return row


def _scan(obstacles: np.ndarray) -> tuple[float, float, np.ndarray]:
    return sonar_sectors(POSE, MOUNT, N_BEAMS, SONAR_HFOV, SONAR_VFOV, R_MIN, R_MAX, obstacles, 40.0, 40.0)


def _sector(bearing: float) -> int:
    return min(int((bearing + SONAR_HFOV / 2) / SONAR_HFOV * SONAR_SECTORS), SONAR_SECTORS - 1)


def test_beams_split_evenly_right_to_left():
    counts = np.bincount([sector_of_beam(i, N_BEAMS, SONAR_SECTORS) for i in range(N_BEAMS)])
    assert len(counts) == SONAR_SECTORS and counts.min() >= N_BEAMS // SONAR_SECTORS - 1
    assert sector_of_beam(0, N_BEAMS, SONAR_SECTORS) == 0  # the rightmost beam (bearing -hfov/2)
    assert sector_of_beam(0, 1, SONAR_SECTORS) == SONAR_SECTORS // 2  # one beam looks ahead


def test_empty_fan_saturates_every_sector():
    r, b, sectors = _scan(np.zeros((0, 8)))
    assert r == R_MAX and b == 0.0 and np.all(sectors == R_MAX)


def test_obstacle_on_the_left_shows_in_the_left_sectors_only():
    bearing = np.radians(45.0)  # CCW +: left
    r, b, sectors = _scan(_cylinder(20.0 + 2.0 * np.cos(bearing), 20.0 + 2.0 * np.sin(bearing))[None])
    seen = np.flatnonzero(sectors < R_MAX)
    assert seen.size >= 1 and np.all(seen > SONAR_SECTORS // 2)  # left of the middle sector
    assert _sector(bearing) in seen
    assert sectors.min() == r and 1.6 < r < 1.8 and b > 0.0


def test_farther_obstacle_hidden_from_the_nearest_return_is_in_its_sector():
    near = _cylinder(21.0, 20.0)  # dead ahead at 1 m
    far = _cylinder(20.0 + 3.0 * np.cos(-1.0), 20.0 + 3.0 * np.sin(-1.0))  # 3 m away, to the right
    r, b, sectors = _scan(np.stack([near, far]))
    r_near, b_near, _ = _scan(near[None])
    assert (r, b) == (r_near, b_near)  # sonar_range / sonar_bearing never see the farther one
    assert sectors[SONAR_SECTORS // 2] == pytest.approx(0.7, abs=0.01)
    k = _sector(-1.0)
    assert k < SONAR_SECTORS // 2 and 2.6 < sectors[k] < 2.8


def test_nearest_return_equals_the_sonar_nearest_scan():
    rng = np.random.default_rng(5)
    for k in range(300):
        sc = random_scenario(k, n_obstacles=int(rng.integers(0, 6)))
        length, width, depth = sc.tank.length, sc.tank.width, sc.tank.depth
        pose = np.array([rng.uniform(0, length), rng.uniform(0, width), rng.uniform(-depth, 0), 0, 0,
                         rng.uniform(-4, 4)])
        args = (pose, MOUNT, N_BEAMS, SONAR_HFOV, SONAR_VFOV, R_MIN, R_MAX, sc.obstacle_array(), length, width)
        r, b, ranges = sonar_nearest(*args)
        r2, b2, sectors = sonar_sectors(*args)
        assert (r, b) == (r2, b2), k
        for s in range(SONAR_SECTORS):  # each sector is the minimum of its beams
            beams = [i for i in range(N_BEAMS) if sector_of_beam(i, N_BEAMS, SONAR_SECTORS) == s]
            assert sectors[s] == ranges[beams].min(), (k, s)


@pytest.mark.parametrize("n_beams", [1, 2, 5, 8, 9, 10, 17, 63, 100])
@pytest.mark.parametrize("n_sectors", [1, 4, SONAR_SECTORS, 12])
def test_sectors_are_their_beams_minimum_for_any_count(n_beams, n_sectors):
    # The scan steps from sector to sector without sector_of_beam's division: the same beams per sector.
    rng = np.random.default_rng(n_beams * 100 + n_sectors)
    for k in range(20):
        sc = random_scenario(k, n_obstacles=3)
        pose = np.array([rng.uniform(0, sc.tank.length), rng.uniform(0, sc.tank.width), -1.0, 0, 0,
                         rng.uniform(-4, 4)])
        args = (pose, MOUNT, n_beams, SONAR_HFOV, SONAR_VFOV, R_MIN, R_MAX, sc.obstacle_array(), sc.tank.length,
                sc.tank.width)
        _, _, ranges = sonar_nearest(*args)
        _, _, sectors = sonar_sectors(*args, n_sectors=n_sectors)
        for s in range(n_sectors):
            beams = [i for i in range(n_beams) if sector_of_beam(i, n_beams, n_sectors) == s]
            assert sectors[s] == (ranges[beams].min() if beams else R_MAX), (k, s)


def test_bad_counts_are_one_line_value_errors():
    with pytest.raises(ValueError, match="n_sectors must be >= 1"):
        sonar_sectors(POSE, MOUNT, N_BEAMS, SONAR_HFOV, SONAR_VFOV, R_MIN, R_MAX, np.zeros((0, 8)), 40.0, 40.0,
                      n_sectors=0)


@pytest.mark.parametrize("preset", ["ideal", "honest"])
def test_env_reading_bounds_noise_and_single_equals_batched(preset):
    sl = AUV_OBSERVATION["sonar_sectors"]
    # Appended after tag_age (only dvl_velocity comes after it), so no older index moved.
    assert sl.stop == AUV_OBSERVATION["dvl_velocity"].start and sl.stop - sl.start == SONAR_SECTORS
    seen = {}
    for noise in (False, True):
        env = dogwalk_env.parallel_env(scenario="random", sensor_noise=noise, preset=preset)
        batch = BatchedDogWalkEnv(1, scenario="random", sensor_noise=noise, preset=preset)
        obs, _ = env.reset(seed=tank_seed(4, 0))
        bobs, _ = batch.reset(seed=4)
        fields = env.observation_fields("auv")
        rows = []
        for _ in range(40):
            assert obs["auv"].tobytes() == bobs["auv"][0].tobytes()
            s = obs["auv"][fields["sonar_sectors"]]
            lo, hi = env.observation_space("auv").low[sl], env.observation_space("auv").high[sl]
            assert np.all(s >= lo) and np.all(s <= hi)
            assert s.min() == pytest.approx(obs["auv"][fields["sonar_range"]], abs=0.0 if not noise else 1.0)
            rows.append(s.copy())
            act = {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
            obs, *_ = env.step(act)
            bobs, *_ = batch.step({a: act[a][None] for a in act})
            if not env.agents:
                break
        seen[noise] = np.array(rows)
    n = min(len(seen[False]), len(seen[True]))
    diff = seen[True][:n] - seen[False][:n]
    r_max = float(env.observation_space("auv").high[sl][0])
    inside = (seen[False][:n] < r_max - 0.2) & (seen[False][:n] > 0.3)  # away from the clipping bounds
    assert np.any(diff != 0.0) and np.all(np.abs(diff[inside]) < 0.2)  # sonar_range_noise 0.03 m per sector
