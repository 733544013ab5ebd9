"""D23, the dead-reckoned points re-carried by the current estimate's change (docs/controllers.md, Round 16).

A current is steady in the tank (D16's premise): a point the AUV carried for its age with the estimates
before is off by their difference from the latest. Moved each step by the estimate's change x its age,
every dead-reckoned point (D7's and D9's remembered returns, D15's launch point) ends where carrying it
with the latest estimate all along would have put it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dogwalk_env.scenarios import load
from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_core as KC
from dogwalk_policies import kernels_nav as KN
from dogwalk_policies.config import MAX_MEMORY_POINTS, DogWalkingConfig
from dogwalk_policies.dog_walking import dog_walking_spec
from dogwalk_policies.runner import run_episodes
from tests.helpers import CONTROL_DT, auv_at_rest

DT = CONTROL_DT
N_MEM = 10_000  # steps a point is kept: none expires here
RATE = 0.04  # rad/s: the body yaws, so the body-frame estimate turns with it
WATER = (0.12, -0.03)  # m/s through the water, body frame


def world_current(k: int) -> tuple[float, float]:
    """The estimate D16 holds at step k, in the tank's frame: none, then a jump, then a slow drift."""
    if k < 30:
        return 0.0, 0.0
    return 0.03 + 2e-4 * (k - 30), -0.02 + 1e-4 * (k - 30)


def to_body(c: tuple[float, float], k: int) -> tuple[float, float]:
    """A tank-frame vector in the body frame after k steps of yaw (the body started along the tank's x)."""
    psi = RATE * DT * k
    return math.cos(psi) * c[0] + math.sin(psi) * c[1], -math.sin(psi) * c[0] + math.cos(psi) * c[1]


def slots(c_body: tuple[float, float]) -> np.ndarray:
    st = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    st[KN.C_CX], st[KN.C_CY] = c_body
    return st


def test_no_shift_when_off_or_when_the_estimate_holds_in_the_tank() -> None:
    old, new = slots(to_body((0.05, 0.02), 0)), slots(to_body((0.05, 0.02), 1))
    assert KN.current_shift(old, new, RATE, DT, False) == (0.0, 0.0)
    # A steady estimate seen from a turning body is no change: the points already carry it.
    assert np.allclose(KN.current_shift(old, new, RATE, DT, True), 0.0, atol=1e-15)
    jump = KN.current_shift(slots((0.0, 0.0)), slots((0.04, -0.01)), 0.0, DT, True)
    assert jump == pytest.approx((0.04 * DT, -0.01 * DT))


def _carried(steps: int, recarry: bool, history: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """D9's points, D7's point and D15's launch point after ``steps`` steps of dead reckoning: with the
    estimate of each step and D23's shift (``recarry``), with the last step's estimate all along, or
    (``history``) with the estimate of each step and no shift (Rounds 8-15)."""
    pts = np.zeros(3 * MAX_MEMORY_POINTS)
    pts[0:3] = (1.2, 0.9, N_MEM)  # two points seen at step 0
    pts[3:6] = (0.4, 1.1, N_MEM)
    d7 = np.array([1.0, 0.8, N_MEM])
    launch = np.zeros(5)  # x, y, heading, age, (launch_off)
    bounds = np.zeros((4, 3))
    last = world_current(steps)
    each = recarry or history
    for k in range(1, steps + 1):
        est = to_body(world_current(k) if each else last, k)
        before = to_body(world_current(k - 1) if each else last, k - 1)
        sx, sy = KN.current_shift(slots(before), slots(est), RATE, DT, recarry)
        u, v = WATER[0] + est[0], WATER[1] + est[1]
        new = pts.copy()
        KC.point_memory(pts, new, 9.0, 0.0, 1.0, u, v, RATE, DT, 1.5, 0.8, N_MEM, 50.0, 9.0, 0.4, 0.5, 1.1,
                        MAX_MEMORY_POINTS, 0.1, 0.5, sx, sy)
        pts = new
        d7 = np.array(KC.return_memory(9.0, 0.0, 1.0, d7[0], d7[1], int(d7[2]), u, v, RATE, DT, 1.5, 0.8, N_MEM,
                                       50.0, sx, sy), dtype=float)
        nl = launch.copy()
        KN.launch_guard(launch, nl, 0.0, 0.0, u, v, RATE, DT, 1.2, 0.5, 0.25, 0.25, bounds, sx, sy)
        launch = nl
    return pts[:6], d7, launch


def test_recarried_points_end_where_the_latest_estimate_all_along_puts_them() -> None:
    steps = 400
    pts, d7, launch = _carried(steps, recarry=True)
    want_pts, want_d7, want_launch = _carried(steps, recarry=False)
    np.testing.assert_allclose(pts, want_pts, atol=1e-9)
    np.testing.assert_allclose(d7, want_d7, atol=1e-9)
    np.testing.assert_allclose(launch[:3], want_launch[:3], atol=1e-9)
    assert launch[3] == steps  # the launch point's age, in steps
    # Not vacuous: without the shift the estimates' history is kept, the first 3 s of none included.
    pts0 = _carried(steps, recarry=False, history=True)[0]
    assert np.abs(pts0 - want_pts).max() > 0.05


def test_a_point_just_seen_is_not_moved() -> None:
    """Age 0: the sonar placed it this step, with no estimate in it."""
    pts = np.zeros(3 * MAX_MEMORY_POINTS)
    pts[0:3] = (1.0, 0.9, N_MEM)
    a, b = pts.copy(), pts.copy()
    KC.point_memory(pts, a, 9.0, 0.0, 1.0, 0.1, 0.0, 0.0, DT, 1.5, 0.8, N_MEM, 50.0, 9.0, 0.4, 0.5, 1.1,
                    MAX_MEMORY_POINTS, 0.1, 0.5, 0.0, 0.0)
    KC.point_memory(pts, b, 9.0, 0.0, 1.0, 0.1, 0.0, 0.0, DT, 1.5, 0.8, N_MEM, 50.0, 9.0, 0.4, 0.5, 1.1,
                    MAX_MEMORY_POINTS, 0.1, 0.5, 0.3, -0.2)
    np.testing.assert_array_equal(a, b)


def test_the_launch_age_slot_is_the_kernels() -> None:
    names = K.AUV_STATE
    assert K.S_LAUNCH + KN.LAUNCH_AGE == names.index("launch_age") and K.S_LAUNCH_OFF == names.index("launch_off")


def test_nothing_changes_in_still_water_where_the_estimate_stays_none() -> None:
    """Case 2 has no current: D16 shows none there, so D23 moves nothing and the episode is the same (what
    users of the still-water tanks see; the controller test below is D23's own)."""
    runs = [run_episodes(dog_walking_spec(DogWalkingConfig(current_recarry=on)), [load("case2")], [0])[0]
            for on in (True, False)]
    assert runs[0].outcome == runs[1].outcome == "success"
    np.testing.assert_array_equal(runs[0].auv_poses, runs[1].auv_poses)


def test_in_a_current_the_points_move_and_the_run_differs() -> None:
    """Not vacuous: in a current D16's estimate changes, and the re-carried memory steers another run."""
    tank = load("case2").replace(current=(0.06, -0.03, 0.0))
    runs = [run_episodes(dog_walking_spec(DogWalkingConfig(current_recarry=on)), [tank], [0])[0]
            for on in (True, False)]
    n = min(len(runs[0].times), len(runs[1].times))
    assert not np.array_equal(runs[0].auv_poses[:n], runs[1].auv_poses[:n])


def test_the_controller_moves_each_point_by_the_estimates_change_times_its_age() -> None:
    """Through the AUV's kernel: when D16's estimate jumps, D7's and D9's points and D15's launch point
    of a controller with D23 lie the change x dt x their age from those of one without it, and the
    launch point's age counts the steps."""
    cfg = DogWalkingConfig()
    n_mem = round(cfg.memory_hold / DT)
    runs = {}
    for on in (True, False):
        auv, _, obs = auv_at_rest(cfg.replace(current_recarry=on), sonar_range=4.0)  # nothing in view
        auv.act(obs)
        row = auv._core.state[0]
        row[K.S_L_X:K.S_L_X + 3] = (-0.2, 0.8, n_mem - 30)  # D7's left point, carried for 30 steps
        row[K.S_PM:K.S_PM + 3] = (-0.3, 0.9, n_mem - 50)  # a D9 point, 50 steps
        row[K.S_LAUNCH:K.S_LAUNCH + 4] = (-1.0, 0.2, 0.0, 200.0)  # the launch point, 200 steps
        row[K.S_CUR + KN.C_A11], row[K.S_CUR + KN.C_B1] = 100.0, 5.0  # the fit now shows 0.05 m/s ahead
        auv.act(obs)
        runs[on] = auv._core.state[0].copy()
    on, off = runs[True], runs[False]
    c = on[K.S_CUR + KN.C_CX], on[K.S_CUR + KN.C_CY]
    assert c[0] > 0.04 and (c[0], c[1]) == (off[K.S_CUR + KN.C_CX], off[K.S_CUR + KN.C_CY])
    for slot, age in ((K.S_L_X, 30), (K.S_PM, 50), (K.S_LAUNCH, 200)):
        np.testing.assert_allclose(on[slot:slot + 2], off[slot:slot + 2] - np.array(c) * DT * age, atol=1e-12)
    assert on[K.S_LAUNCH + KN.LAUNCH_AGE] == off[K.S_LAUNCH + KN.LAUNCH_AGE] == 201.0


def test_the_config_field_is_a_bool() -> None:
    with pytest.raises(ValueError, match="current_recarry must be True or False"):
        DogWalkingConfig(current_recarry=1)
    assert DogWalkingConfig(current_recarry=np.bool_(False)).current_recarry == np.False_  # as EnvConfig's flags
