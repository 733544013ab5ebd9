"""D16, the current the AUV's sonar shows (docs/controllers.md, Round 8), alone and in D8's model.

A static surface's nearest sonar return closes at the sonar's ground velocity along its bearing; what
the AUV's own motion through the water does not explain, over a window of one surface, is the current.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_core as KC
from dogwalk_policies import kernels_nav as KN
from dogwalk_policies.config import DogWalkingConfig
from tests.helpers import CONTROL_DT

DT = CONTROL_DT
N_STATE = KN.C_RING + KN.CURRENT_WINDOW  # heading, sums (5), accumulator, valid steps, head, estimate (2), bearing,
# D20's sum of squares and reading count, ring


def feed(ranges: Sequence[float], bearings: Sequence[float], u: float | Sequence[float] = 0.0,
         v: float | Sequence[float] = 0.0, rates: Sequence[float] | None = None, prior: float = 1e-3,
         state: np.ndarray | None = None, floor: float = 0.0, sig: float = 0.0,
         slope: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Steps D16 (current_readings, then current_fit) through the readings (u, v: m/s through the water,
    one value or one per step; rates: the gyro's, rad/s; sig: D20's significance, 0 = off; slope: D26's
    least-squares rate, False: the window's ends); returns (body-frame estimates per step, last state)."""
    st = np.zeros(N_STATE) if state is None else state.copy()
    out = []
    for k, (d, b) in enumerate(zip(ranges, bearings)):
        new = st.copy()
        r = 0.0 if rates is None else rates[k]
        uk, vk = (u if np.isscalar(u) else u[k]), (v if np.isscalar(v) else v[k])
        KN.current_readings(st, new, d, b, uk, vk, r, DT, KN.SONAR_HFOV_SET, slope)
        out.append(KN.current_fit(new, prior, floor, sig))
        st = new
    return np.array(out), st


def test_a_wall_ahead_shows_the_current_along_the_heading() -> None:
    """Surging at 0.2 m/s through the water with a 0.05 m/s following current, a wall ahead closes at
    0.25 m/s: the estimate converges on (0.05, 0) once a window of readings is in, and not before."""
    n = 200
    d = 3.0 - 0.25 * DT * np.arange(1, n + 1)
    est, _ = feed(d, np.zeros(n), u=0.2)
    assert np.all(est[: KN.CURRENT_WINDOW - 1] == 0.0)  # no full window yet: no reading, no current
    assert est[-1] == pytest.approx((0.05, 0.0), abs=1e-6)


def test_a_window_reads_a_steady_rate_the_same_either_way() -> None:
    """D26: on a surface closing at a steady rate the window's least-squares slope and its two ends'
    difference are the same reading (to round-off), so the choice matters only under noise."""
    d = 3.0 - 0.25 * DT * np.arange(1, 201)
    est_slope, _ = feed(d, np.zeros(200), u=0.2, slope=True)
    est_ends, _ = feed(d, np.zeros(200), u=0.2, slope=False)
    assert est_slope == pytest.approx(est_ends, abs=1e-12)
    assert est_slope[-1] == pytest.approx((0.05, 0.0), abs=1e-6)


def test_the_slope_reads_range_noise_at_about_half_the_ends_scatter() -> None:
    """D26: under independent range noise sigma the slope over k = CURRENT_WINDOW steps has standard error
    sigma sqrt(12 / (k (k^2 - 1))) / dt and the ends' difference sigma sqrt(2) / ((k - 1) dt): 0.0116
    against 0.0223 m/s at 0.03 m. Measured on the readings one window of a still wall gives."""
    k, sigma, n = KN.CURRENT_WINDOW, 0.03, 20000
    z = np.random.default_rng(3).normal(0.0, sigma, n)
    for slope, expected in ((True, sigma * math.sqrt(12.0 / (k * (k * k - 1))) / DT),
                            (False, sigma * math.sqrt(2.0) / ((k - 1) * DT))):
        buf, head, n_ok, readings = np.zeros(k), 0, 0, []
        for x in z:
            head, n_ok, full, m = KN.window_step(buf, 0, x, head, n_ok, DT, slope)
            if full:
                readings.append(m)
        assert np.std(readings) == pytest.approx(expected, rel=0.05)


def test_still_water_shows_no_current_and_a_cross_current_needs_a_return_abeam() -> None:
    """Closing exactly at its own speed: no current. A current across the heading does not change the
    range to a wall ahead, so the estimate does not see it; a return at 0.7 rad (inside the fan) does."""
    n = 200
    est, _ = feed(3.0 - 0.2 * DT * np.arange(1, n + 1), np.zeros(n), u=0.2)
    assert est[-1] == pytest.approx((0.0, 0.0), abs=1e-9)
    b = 0.7  # a point at bearing b, 2 m off, with the AUV drifting left at 0.05 m/s: range rate -0.05 sin b
    est, _ = feed(2.0 - 0.05 * math.sin(b) * DT * np.arange(1, n + 1), np.full(n, b))
    cx, cy = est[-1]
    assert cx * math.cos(b) + cy * math.sin(b) == pytest.approx(0.05 * math.sin(b), abs=1e-6)


@pytest.mark.parametrize("d_o,bearing", [(4.0, 0.0), (2.0, 1.0), (2.0, -1.0)])
def test_nothing_in_view_or_a_return_at_the_fans_edge_gives_no_reading(d_o: float, bearing: float) -> None:
    """The sonar's 'nothing' (its 4 m) or a return beyond SONAR_INNER (the fan's edge, not a surface's
    nearest point): the fit's sums stay zero however long it lasts."""
    _, st = feed(np.full(100, d_o), np.full(100, bearing), u=0.3)
    assert np.all(st[1:6] == 0.0)


def test_a_new_surface_starts_the_window_again() -> None:
    """A jump of the range (another surface) or of the bearing resets the valid steps, so no reading
    mixes two surfaces: a 1 m jump in an otherwise still scene leaves the estimate at zero."""
    n = 120
    d = np.full(n, 2.0)
    d[60:] = 1.0
    est, st = feed(d, np.zeros(n))
    assert np.all(np.abs(est) < 1e-12)
    b = np.zeros(65)
    b[60:] = 0.3  # the same range at another bearing: a different return
    _, st2 = feed(np.full(65, 2.0), b)
    assert st2[7] == 5  # counting again from the switch (at most CURRENT_WINDOW)
    assert st[7] == KN.CURRENT_WINDOW


def test_the_estimate_is_kept_in_the_gyros_frame_and_turned_into_the_body() -> None:
    """A fitted current (0.05, 0) in the frame the AUV started in, after it has turned 90 deg left, lies
    on its right: (0, -0.05) in the body frame."""
    st = np.zeros(N_STATE)
    big = 1e9
    st[0], st[1], st[3], st[4] = math.pi / 2, big, big, big * 0.05
    est, _ = feed([4.0], [0.0], state=st, prior=1.0)
    assert est[0] == pytest.approx((0.0, -0.05), abs=1e-6)


def test_the_model_takes_up_a_turning_current_and_zero_changes_nothing() -> None:
    """D8 with the current's turn in the body frame (accel, m/s^2): over one step the velocity through the
    water changes by about accel x dt more; accel = 0 gives the old model's numbers bit for bit."""
    args = (0.1, 5.0, 0.2, 20.0, 4.0, 18.0, 0.05, DT)
    base = KC.model_velocity(*args)
    assert KC.model_velocity(*args, 0.0) == base
    moved = KC.model_velocity(*args, 0.02)
    assert moved[0] - base[0] == pytest.approx(0.02 * DT, rel=0.05)


@pytest.mark.parametrize("field", ["current_prior", "current_floor"])
def test_config_rejects_negative_d16_values_naming_the_field(field: str) -> None:
    with pytest.raises(ValueError, match=field) as err:
        DogWalkingConfig(**{field: -1.0})
    assert "\n" not in str(err.value)
    assert (DogWalkingConfig().current_prior, DogWalkingConfig().current_floor) == (0.5, 0.01)  # Rounds 12, 8


def test_a_fit_slower_than_the_floor_counts_as_no_current() -> None:
    """The same readings as a 0.05 m/s following current: under a 0.06 m/s floor no current, under 0.04
    the whole of it (a floor, not a shrinkage: a current above it is not made smaller)."""
    n = 200
    d = 3.0 - 0.25 * DT * np.arange(1, n + 1)
    assert feed(d, np.zeros(n), u=0.2, floor=0.06)[0][-1] == pytest.approx((0.0, 0.0), abs=0.0)
    assert feed(d, np.zeros(n), u=0.2, floor=0.04)[0][-1] == pytest.approx((0.05, 0.0), abs=1e-6)


def test_through_the_controller_only_when_on() -> None:
    """A return 1.5 m dead ahead that never closes while the controller commands its own motion: with
    D16 on the fit reads a current against that motion (its sums fill, the estimate is nonzero and
    opposes the model's surge); off, its slots stay zero."""
    from tests.helpers import auv_at_rest

    base = DogWalkingConfig(current_prior=0.0)
    off, f, obs = auv_at_rest(base, sonar_range=1.5)
    on, _, _ = auv_at_rest(base.replace(current_prior=1.0, current_floor=0.0), sonar_range=1.5)
    obs[f["tag_pixel"]] = (0.0, -0.5)  # the ASV's tag ahead: V u surges forward
    for _ in range(3 * KN.CURRENT_WINDOW):
        off.act(obs)
        on.act(obs)
    assert np.all(off._core.state[0, K.S_CUR:K.S_CUR + KN.C_RING] == 0.0)
    row = on._core.state[0]
    assert row[K.S_CUR + 1] > 0.0  # readings along the heading were fitted
    assert row[K.S_DR_U] > 0.01 and row[K.S_CUR + 9] < -0.005  # surging, yet not closing: a head current


def _readings(u: float, v: float, r: float, current: tuple[float, float], post: tuple[float, float],
              n: int) -> tuple[list[float], list[float], float]:
    """(ranges, bearings, final heading) of a post from the sonar head of an AUV moving at (u, v) through
    the water and turning at r in a current (the frame it started in), worked out here from the
    kinematics (100 substeps a step, sampled at each step's end as the env's sensors are)."""
    p, psi, d, b, c_w = np.zeros(2), 0.0, [], [], np.asarray(current)
    for _ in range(n):
        for _ in range(100):
            c, s = math.cos(psi), math.sin(psi)
            p = p + DT / 100 * (np.array([c * u - s * v, s * u + c * v]) + c_w)
            psi += DT / 100 * r
        c, s = math.cos(psi), math.sin(psi)
        w = np.asarray(post) - (p + KC.SONAR_X * np.array([c, s]))
        d.append(float(np.hypot(*w)))
        b.append(math.atan2(-s * w[0] + c * w[1], c * w[0] + s * w[1]))
    assert max(abs(x) for x in b) < KN.SONAR_INNER  # the post stays inside the fan: every reading counts
    return d, b, psi


def test_a_swaying_turning_auv_finds_the_current_of_the_tank() -> None:
    """Swaying left at 0.05 m/s, surging 0.03 m/s and turning at 0.03 rad/s in a current of (0.03, -0.04)
    m/s, a post ahead and to the left: the fit, turned into the body frame, is the current there, to the
    window's own smoothing of the turning bearing (a few mm/s; a sign slip in the sway or the heading is
    tens)."""
    n, r, c_w = 250, 0.03, (0.03, -0.04)
    d, b, psi = _readings(0.03, 0.05, r, c_w, (2.5, 1.0), n)
    est, _ = feed(d, b, u=0.03, v=0.05, rates=[r] * n)
    c, s = math.cos(psi), math.sin(psi)
    assert est[-1] == pytest.approx((c * c_w[0] + s * c_w[1], -s * c_w[0] + c * c_w[1]), abs=6e-3)


def test_turning_in_place_in_still_water_is_no_current() -> None:
    """Turning at 0.1 rad/s about the hull's centre swings the sonar head (SONAR_X ahead) across a post:
    its range changes though nothing moves over the ground; the fit stays at no current (the head's
    sweep explained; with its sign wrong it would read about 0.01 m/s)."""
    n, r = 90, 0.1
    d, b, _ = _readings(0.0, 0.0, r, (0.0, 0.0), (1.5 * math.cos(0.45), 1.5 * math.sin(0.45)), n)
    est, _ = feed(d, b, rates=[r] * n)
    assert np.hypot(*est[-1]) < 1.5e-3


def test_the_state_slots_are_where_the_names_say() -> None:
    """The kernels index the AUV state by position: D13's room, D15's launch point and D16's fit sit at
    the names' places, D16's ring after them and D21's walls last."""
    names = K.AUV_STATE
    assert (K.S_ROOM, K.S_LAUNCH, K.S_LAUNCH_OFF, K.S_CUR) == (names.index("room"), names.index("launch_x"),
                                                          names.index("launch_off"), names.index("cur_psi"))
    assert K.S_CUR + 9 == names.index("cur_cx") and K.S_CUR + 11 == names.index("cur_bearing")
    assert K.S_CUR + KN.C_MM == names.index("cur_mm") and K.S_CUR + KN.C_READINGS == names.index("cur_readings")
    assert K.S_CUR + 14 == K.S_CUR + KN.C_RING == names.index("cur_z0")
    assert K.S_WALL == K.S_CUR + KN.C_RING + KN.CURRENT_WINDOW == names.index("wall_0")
    assert K.AUV_BUF == K.S_WALL + 2 * KN.WALL_SIDE


def test_the_model_turns_the_current_with_the_body() -> None:
    """Through the controller, at rest with nothing commanded: a current (0, 0.05) m/s estimated last
    step and a gyro rate of 0.2 rad/s make D8's model velocity through the water take up -d(R^T v_c)/dt
    = (-r c_y, r c_x) dt over the step, (-0.001, 0): the body turning left under a current on its left
    meets it more from ahead."""
    from tests.helpers import auv_at_rest

    ctrl, f, obs = auv_at_rest(DogWalkingConfig(current_floor=0.0), sonar_range=4.0)
    obs[f["angular_rates"]] = (0.0, 0.0, 0.2)
    row = ctrl._core.state[0]
    row[K.S_CUR + 9], row[K.S_CUR + 10] = 0.0, 0.05
    ctrl.act(obs)
    row = ctrl._core.state[0]
    assert row[K.S_DR_U] == pytest.approx(-0.2 * 0.05 * DT, rel=0.1)
    assert abs(row[K.S_DR_V]) < 1e-4
