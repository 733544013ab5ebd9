"""The controllers' robustness mechanisms for the honest robots (issue 11), each alone.

The lambda detector under realistic tag-yaw noise and a 5 Hz camera that holds its last detection
(no ASV turn: no flip; an Algorithm I turn: a flip), a flip that waits until the obstacle being passed
is clear, no avoidance sway toward a return alongside, and the weighting's hysteresis.
"""

from __future__ import annotations

import numpy as np
import pytest

import dogwalk_env
from dogwalk_policies import kernels as K
from dogwalk_policies.batched import BatchedAUVController
from dogwalk_policies.blocks import ZONE_INTEGRATION, ZONE_SAFE, LambdaDetector, WeightingTimer
from dogwalk_policies.config import DogWalkingConfig
from tests.helpers import CONTROL_DT, SAFE_AREA, auv_at_rest

DT, SAFE = CONTROL_DT, SAFE_AREA
#: The honest camera as the camera helper adds it (issue 11): frames at 5 Hz, held between frames.
FRAME_EVERY = 2


def _camera(true_yaw: np.ndarray, sigma: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(held relative yaw, tag_age) per control step: a noisy frame every FRAME_EVERY steps, held between."""
    rng = np.random.default_rng(seed)
    seen, age = np.empty_like(true_yaw), np.empty_like(true_yaw)
    for k in range(len(true_yaw)):
        if k % FRAME_EVERY == 0:
            frame = true_yaw[k] + rng.normal(0.0, sigma)
        seen[k], age[k] = frame, (k % FRAME_EVERY) * DT
    return seen, age


def _detector(cfg: DogWalkingConfig) -> LambdaDetector:
    return LambdaDetector(cfg.t_1, cfg.yaw_change_threshold, DT, cfg.lam0, cfg.yaw_rate_window, cfg.yaw_rate_samples)


def _feed(det: LambdaDetector, yaw: np.ndarray, age: np.ndarray | None) -> list[float]:
    lams = []
    for k, y in enumerate(yaw):
        det.update(float(y), True, age=None if age is None else float(age[k]))
        lams.append(det.lam)
    return lams


def _alignment(n: int) -> np.ndarray:
    """No ASV turn: the relative yaw wanders as the AUV aligns (up to 0.05 rad/s, its yaw-alignment cap
    ``auv_yaw_max``; an Algorithm I turn is 0.48 rad/s)."""
    t = np.arange(n) * DT
    return 0.1 * np.sin(0.5 * t)


@pytest.mark.parametrize("use_age", [False, True])
def test_lambda_detector_ignores_yaw_noise_without_a_turn(use_age: bool) -> None:
    """sigma = 0.06 rad (the honest camera at ~1.3 m): no flip in 10 x 300 s. sigma = 0.1 rad (the noise
    under which the two-sample reading flipped 19-26 times in case 2, issue 11): rare, far fewer flips
    than the two-sample reading's threshold crossings."""
    cfg = DogWalkingConfig()
    for sigma, seeds in ((0.06, range(10)), (0.1, range(10, 20))):
        flips, raw_crossings = 0, 0
        for seed in seeds:
            yaw, age = _camera(_alignment(3000), sigma, seed)  # 300 s, the longest built-in episode
            det = _detector(cfg)
            _feed(det, yaw, age if use_age else None)
            flips += det.flips
            raw_crossings += int((np.abs(yaw[10:] - yaw[:-10]) >= cfg.yaw_change_threshold).sum())
        if sigma == 0.06:
            assert flips == 0
        else:
            assert flips <= 5 and raw_crossings > 100 * max(flips, 1), (flips, raw_crossings)


@pytest.mark.parametrize("use_age", [False, True])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_lambda_detector_reads_an_algorithm_i_turn_through_noise(use_age: bool, direction: float) -> None:
    """An Algorithm I turn (C u_psi = 0.48 rad/s for t_1 = 1 s) through sigma = 0.06 rad at 5 Hz, with the
    AUV's alignment wander against or with it: read with the right sign in >= 85 % of 40 runs, within
    2 s, never before the turn (measured 90-100 %)."""
    cfg = DogWalkingConfig(lam0=1 if direction < 0 else -1)
    rate = cfg.turn_rate * 0.8  # C u_psi in rad/s (the ASV's 0.8 rad/s yaw limit)
    read = 0
    for seed in range(40):
        base = _alignment(400)
        turn = np.clip(np.arange(400) - 200, 0, round(cfg.t_1 / DT)) * DT * rate * direction  # t = 20-21 s
        yaw, age = _camera(base + turn, 0.06, seed)
        det = _detector(cfg)
        lams = _feed(det, yaw, age if use_age else None)
        assert all(lam == cfg.lam0 for lam in lams[:200]), f"seed {seed}: flipped before the turn"
        read += det.lam == direction and det.flips == 1 and lams.index(direction) < 200 + 20
    assert read >= 34, f"{read} of 40 turns read"


def test_lambda_detector_skips_held_frames_and_gaps() -> None:
    cfg = DogWalkingConfig()
    det = _detector(cfg)
    for k in range(30):  # the same held frame over and over: one sample, no decision
        det.update(0.7, True)
    assert det.lam == cfg.lam0 and det.last_change == 0.0
    det.reset()
    for k in range(60):  # a change seen only across a detection gap longer than the window is not a turn
        det.update(0.01 * (k % 3) + (0.0 if k < 10 else -1.0), k < 10 or k > 30)
    assert det.lam == cfg.lam0


def test_a_flip_waits_until_the_obstacle_being_passed_is_clear() -> None:
    cfg = DogWalkingConfig(avoid_hold=1.0, launch_clearance=0.0)  # D15 off: at its launch point it would cut the sway
    auv, f, obs = auv_at_rest(cfg)

    def act(d_o: float, bearing: float, yaw: float) -> np.ndarray:
        obs[f["sonar_range"]], obs[f["sonar_bearing"]], obs[f["tag_yaw"]] = d_o, bearing, yaw
        obs[f["tag_pixel"]] = (0.001 * (len(seen) % 2), 0.0)  # a new frame each step
        seen.append(1)
        return auv.act(obs)

    seen: list[int] = []
    assert act(0.4, 0.0, 0.0)[1] == pytest.approx(cfg.o_max[1])  # eq. (4): sway left (lambda = +1)
    yaw = 0.0
    for _ in range(20):  # sliding past on the left (return on the right, held); the ASV turns CW meanwhile
        yaw -= 0.05
        a = act(0.7, -1.1, yaw)
    assert auv.lam == -1.0  # the detector read the turn ...
    assert a[1] == pytest.approx(cfg.o_max[1]) and auv.record.extra["lam_o"] == 1.0  # ... the hold keeps left
    for _ in range(round(cfg.avoid_hold / DT)):  # out of view: still held left for t_hold
        a = act(4.0, 0.0, yaw)
        assert a[1] >= 0.0
    a = act(4.0, 0.0, yaw)  # clear: the memory is off, the next avoidance uses the new lambda
    assert not auv.record.avoiding
    assert act(0.4, 0.0, yaw)[1] == pytest.approx(-cfg.o_max[1])


def test_a_flip_applies_at_once_to_an_obstacle_ahead() -> None:
    """Case 3: the AUV is stuck in front of the obstacle when the flip comes; it goes round the other side."""
    cfg = DogWalkingConfig()
    auv, f, obs = auv_at_rest(cfg)
    yaw = 0.0
    for k in range(30):
        yaw -= 0.05 if k >= 10 else 0.0
        obs[f["sonar_range"]], obs[f["sonar_bearing"]], obs[f["tag_yaw"]] = 0.5, 0.1, yaw
        obs[f["tag_pixel"]] = (0.001 * (k % 2), 0.0)
        a = auv.act(obs)
    assert auv.lam == -1.0 and a[1] == pytest.approx(-cfg.o_max[1], abs=0.01)


@pytest.mark.parametrize("bearing,expected", [(1.1, 0.0), (-1.1, 0.5), (0.3, 0.5)])
def test_no_avoidance_sway_toward_a_return_alongside(bearing: float, expected: float) -> None:
    """lambda = +1 sways left: a return on the left at the sonar's edge (a wall, the obstacle being passed)
    stops the sway; one on the right, or ahead, does not."""
    cfg = DogWalkingConfig()
    auv, f, obs = auv_at_rest(cfg)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.5, bearing
    assert auv.act(obs)[1] == pytest.approx(expected)


def test_weighting_hysteresis_holds_through_omega_s() -> None:
    release = 3.0
    timer = WeightingTimer(4.0, DT, 1.0, "window", release=release)
    assert [timer.update(ZONE_INTEGRATION) for _ in range(40)][-1]  # engaged after t_o
    safe = [timer.update(ZONE_SAFE) for _ in range(60)]
    first_off = safe.index(False)
    # Held while the tag is back in Omega_S for less than the release time, released at the next evaluation.
    assert all(safe[: round(release / DT) - 1]) and first_off <= round(release / DT) + 10
    assert not any(safe[first_off:])
    # A brief return to Omega_S (shorter than the release) does not release it.
    timer.reset()
    pattern = [ZONE_INTEGRATION] * 40 + ([ZONE_SAFE] * 15 + [ZONE_INTEGRATION] * 5) * 5
    states = [timer.update(z) for z in pattern]
    assert all(states[39:])
    # release = 0 (WeightingTimer's own default; the config's is 0.5 s): released within 1 s, the pulses of eq. (5).
    bare = WeightingTimer(4.0, DT, 1.0, "window")
    states = [bare.update(z) for z in [ZONE_INTEGRATION] * 40 + [ZONE_SAFE] * 15]
    assert states[39] and not any(states[50:])


@pytest.mark.parametrize("field,value", [("yaw_rate_window", 0.0), ("yaw_rate_samples", 1), ("yaw_rate_samples", 2.5),
                                         ("flip_defer_bearing", -0.1), ("side_guard_bearing", 4.0),
                                         ("weighting_release", -1.0)])
def test_config_rejects_bad_robustness_values_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        DogWalkingConfig(**{field: value})


def test_the_auv_reads_tag_age_by_name_when_the_camera_has_it() -> None:
    """The env's observation has the field and the kernel reads it by name; without it (an observation
    from elsewhere) the kernel is told so (-1). Frames are timed by their age (a 5 Hz camera with 0.2 s
    latency) and the ASV's turn is read through the held detections."""
    env = dogwalk_env.parallel_env(scenario="case1")
    fields = dict(env.observation_fields("auv"))
    n = env.observation_space("auv").shape[0]
    cfg = DogWalkingConfig(lam0=1)
    age = fields["tag_age"].start
    assert fields["tag_age"] == slice(age, age + 1) and age < n
    without = {k: v for k, v in fields.items() if k != "tag_age"}
    assert BatchedAUVController(without, DT, SAFE, cfg)._ix[K.G_AGE] == -1
    auv = BatchedAUVController(fields, DT, SAFE, cfg)
    assert auv._ix[K.G_AGE] == age
    obs = np.zeros((1, n), dtype=np.float32)
    obs[0, fields["tag_detected"]] = 1.0
    obs[0, fields["depth"]] = cfg.depth_ref
    obs[0, fields["sonar_range"]] = 5.0
    true_yaw = -np.clip(np.arange(120) - 60, 0, 10) * DT * 0.48  # a CW turn at t = 6-7 s
    for k in range(120):
        frame = max(0, (k - 2) // FRAME_EVERY * FRAME_EVERY)  # the newest frame, taken 0.2 s ago or more
        obs[0, fields["tag_yaw"]] = true_yaw[frame]
        obs[0, fields["tag_age"]] = (k - frame) * DT
        auv.act(obs)
    assert auv.lam[0] == -1.0


def test_the_auv_reads_sonar_sectors_by_name_and_round_2_is_unchanged_without_them() -> None:
    """Round 3 (docs/controllers.md): the kernel reads the fan's sectors by name (-1 without them); the
    sectors split right to left; a sector guard stops eq. (4)'s sway toward a side blocked behind a
    nearer return, and with the guard and sector memory off (their defaults) the sectors change no
    command (D14 off: it brakes toward the points D12 stores from the sectors, a later round's)."""
    env = dogwalk_env.parallel_env(scenario="case1")
    fields = dict(env.observation_fields("auv"))
    n = env.observation_space("auv").shape[0]
    without = {k: v for k, v in fields.items() if k != "sonar_sectors"}
    assert BatchedAUVController(without, DT, SAFE, DogWalkingConfig())._ix[K.G_SECTORS] == -1
    sec = np.full(9, 4.0)
    sec[8], sec[0] = 0.5, 0.9  # the leftmost sector at 0.5 m, the rightmost at 0.9 m
    g_l, g_r, m_l, b_l, m_r, b_r = K.sector_sides(sec, np.radians(130.0), 0.8, 0.8)
    assert (g_l, g_r, m_l, m_r) == (0.5, 0.9, 0.5, 0.9) and b_l > 0.8 and b_r < -0.8

    def sway(cfg: DogWalkingConfig, sectors: np.ndarray) -> float:
        auv = BatchedAUVController(fields, DT, SAFE, cfg)
        obs = np.zeros((1, n), dtype=np.float32)
        obs[0, fields["tag_detected"]] = 1.0
        obs[0, fields["depth"]] = cfg.depth_ref
        obs[0, fields["sonar_range"]] = 0.3  # a return dead ahead: eq. (4) sways toward lambda = +1 (left)
        obs[0, fields["sonar_sectors"]] = sectors
        return float(auv.act(obs)[0, 1])

    blocked, clear = sec.copy(), np.full(9, 4.0)
    blocked[4] = clear[4] = 0.3
    base = DogWalkingConfig(lam0=1, sway_barrier=0.0, lambda_room=0.0)  # D22 off: it would go right, Round 15's
    assert sway(base, blocked) == sway(base, clear) > 0.0  # off by default: round 2's command
    guard = base.replace(sector_range=0.6)
    assert sway(guard, clear) > 0.0 and sway(guard, blocked) == 0.0  # the left is blocked behind d_O
    with pytest.raises(ValueError, match="sector_range"):
        DogWalkingConfig(sector_range=-1.0)
