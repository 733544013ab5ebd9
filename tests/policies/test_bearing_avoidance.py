"""The AUV's bearing-aware avoidance on its own sonar (issue 11, docs/controllers.md D6-D7), each alone.

D6: eq. (4)'s sway is reversed when the close return lies on the sway's side. D7: a return seen near
the fan's edge is remembered per side, carried by the AUV's own commands and gyro once out of view,
and no sway goes toward it while it lies beside the hull.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_core as KC
from dogwalk_policies.config import MAX_MEMORY_POINTS, DogWalkingConfig
from tests.helpers import CONTROL_DT, SAFE_AREA, auv_at_rest

DT, SAFE = CONTROL_DT, SAFE_AREA


@pytest.mark.parametrize("d_o,bearing,expected", [
    (0.3, 0.5, -0.5),  # close, on lambda's (left) side: reversed, away from it
    (0.3, -0.5, 0.5),  # on the other side: eq. (4) as written
    (0.5, 0.5, 0.5),  # beyond reverse_range: as written
    (0.3, 0.1, 0.5),  # dead ahead (|bearing| < reverse_bearing): lambda decides
])
def test_eq4_sway_reversed_away_from_a_close_return_on_its_side(d_o: float, bearing: float, expected: float) -> None:
    # D13 and D15 off: at rest at its launch point they would stop or slow the backing
    cfg = DogWalkingConfig(memory_range=0.0, reverse_room=0.0, launch_clearance=0.0)
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = d_o, bearing
    a = auv.act(obs)
    assert auv.lam == 1.0 and a[1] == pytest.approx(expected) and a[0] < 0.0  # surge away from it (eq. (4))


def test_return_memory_stores_per_side_and_dead_reckons_out_of_view() -> None:
    cfg = DogWalkingConfig()
    n, d, b = round(cfg.memory_hold / DT), cfg.memory_range, cfg.memory_bearing
    # A return at the right edge is stored in the right memory only; one ahead is not stored.
    x, y, left = K.return_memory(0.7, -1.1, -1.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, DT, d, b, n, 0.8)
    assert (x, y, left) == pytest.approx((0.7 * math.cos(-1.1), 0.7 * math.sin(-1.1), n))
    assert K.return_memory(0.7, -1.1, 1.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, DT, d, b, n, 0.8)[2] == 0
    assert K.return_memory(0.5, -0.3, -1.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, DT, d, b, n, 0.8)[2] == 0
    # Out of view: surging at 0.1 m/s for 5 s carries it 0.5 m aft; turning CCW turns it CW.
    px, py, pl = x, y, left
    for _ in range(50):
        px, py, pl = K.return_memory(4.0, 0.0, -1.0, px, py, pl, 0.1, 0.0, 0.0, DT, d, b, n, 0.8)
    assert (px, py, pl) == pytest.approx((x - 0.5, y, n - 50))
    # The body yaws about its centre, 0.2 m behind the sonar: the point turns by -r dt about the centre.
    rx, ry, _ = K.return_memory(4.0, 0.0, -1.0, 0.0, -0.5, n, 0.0, 0.0, 0.1, DT, d, b, n, 0.8)
    cx = K.SONAR_X
    assert math.atan2(ry, rx + cx) == pytest.approx(math.atan2(-0.5, cx) - 0.01)
    assert math.hypot(rx + cx, ry) == pytest.approx(math.hypot(cx, -0.5))
    # Dropped once further behind than the box, and when the hold runs out.
    assert K.return_memory(4.0, 0.0, -1.0, -0.795, -0.5, n, 0.1, 0.0, 0.0, DT, d, b, n, 0.8)[2] == 0
    assert K.return_memory(4.0, 0.0, -1.0, 0.0, -0.5, 1, 0.0, 0.0, 0.0, DT, d, b, n, 0.8)[2] == 0


@pytest.mark.parametrize("mx,my,d_o,expected", [
    (0.0, -0.5, 4.0, -1.0),  # abeam right, out of the fan
    (-0.6, 0.5, 4.0, 1.0),  # behind left
    (0.0, -0.7, 4.0, 0.0),  # beyond the box's lateral 0.6 m
    (-1.3, -0.5, 4.0, 0.0),  # beyond the box's 1.2 m behind
    (0.35, -0.5, 4.0, 0.0),  # in the fan and the sonar sees nothing nearer: it is not there
    (0.35, -0.5, 0.3, -1.0),  # in the fan but behind a nearer return: still remembered
])
def test_memory_side_is_a_return_beside_the_hull_the_sonar_cannot_see(mx: float, my: float, d_o: float,
                                                                     expected: float) -> None:
    cfg = DogWalkingConfig()
    box = cfg.memory_box
    assert K.memory_side(mx, my, 10, d_o, box[0], box[1], box[2], cfg.memory_fan) == expected
    assert K.memory_side(mx, my, 0, d_o, box[0], box[1], box[2], cfg.memory_fan) == 0.0


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_no_sway_toward_a_remembered_return_beside_the_hull(side: float) -> None:
    """A return passes out of the fan on one side; V u then pulls the AUV that way (the ASV's tag off to
    that side): V u's sway toward it is scaled by memory_visual_gain (0 and the default) while it
    is beside the hull, and the AUV backs off (it lies ahead of the sonar; D13 off, which would stop a
    backing at rest); V u toward the other side is not touched, and without the memory the pull goes through. (Abeam extent 0.6 m: the point, 0.27 m
    off the hull, is beyond D11's push and beyond d_safe, so eq. (4) stays off.)"""
    pull = side * DogWalkingConfig().auv_rho * DogWalkingConfig().auv_xi_max[1] * 0.2 / SAFE[0]
    for gain in (0.0, DogWalkingConfig().memory_visual_gain):
        cfg = DogWalkingConfig(memory_visual_gain=gain, memory_box=(0.4, 1.2, 0.6), reverse_room=0.0,
                               launch_clearance=0.0)  # D15 off too: at its launch point it would cut the sway
        auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
        obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.62, side * 1.13  # at the fan's edge (no eq. (4))
        auv.act(obs)
        obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 4.0, 0.0  # out of view now
        obs[f["tag_pixel"]] = (side * 0.2, 0.0)  # +x_n = the AUV's left: V u sways toward side
        a = auv.act(obs)
        assert a[1] == pytest.approx(gain * pull) and a[0] == pytest.approx(-cfg.memory_surge)
        obs[f["tag_pixel"]] = (-side * 0.2, 0.0)
        assert auv.act(obs)[1] == pytest.approx(-pull)
    free, f2, obs2 = auv_at_rest(cfg.replace(memory_range=0.0), sonar_range=4.0)
    obs2[f2["sonar_range"]], obs2[f2["sonar_bearing"]] = 0.62, side * 1.13
    free.act(obs2)
    obs2[f2["sonar_range"]], obs2[f2["sonar_bearing"]] = 4.0, 0.0
    obs2[f2["tag_pixel"]] = (side * 0.2, 0.0)
    assert free.act(obs2)[1] == pytest.approx(pull)


@pytest.mark.parametrize("field,value", [("reverse_range", -0.1), ("reverse_bearing", 4.0), ("memory_range", -1.0),
                                         ("memory_hold", 0.0), ("memory_box", (0.4, 0.8)),
                                         ("memory_box", (0.4, 0.0, 0.6)), ("memory_visual_gain", 1.5),
                                         ("memory_surge", -0.1), ("auv_speed", (0.5,)), ("memory_fan", 4.0),
                                         ("memory_push", -0.1), ("memory_push_gain", 1.5), ("memory_map", 1)])
def test_config_rejects_bad_bearing_avoidance_values_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        DogWalkingConfig(**{field: value})


def test_model_dead_reckoning_tracks_the_honest_auv_where_its_commands_do_not() -> None:
    """D8: the AUV's own surge/sway model under its commands predicts the velocity the honest physics
    gives it (still water, no DVL): sway steps, a stop and a reversal. Taking the command as reached
    at once (D7's "command" reading) is off by a large part of the speed after each change."""
    import dogwalk_env
    from dogwalk_policies.batched import auv_params

    p, _ = auv_params(DogWalkingConfig(dead_reckoning="model"), DT, SAFE, True)
    assert p[K.U_DR_MODEL] == 1.0
    env = dogwalk_env.parallel_env(scenario="empty", preset="honest", terminate_on_formation_break=False)
    env.reset(seed=0)
    sway = [0.5] * 40 + [0.0] * 40 + [-0.4] * 40  # normalised; 0.45 m/s per unit
    u = v = fu = fv = 0.0
    err_model, err_command = [], []
    for c in sway:
        action = {"asv": np.zeros(3, np.float32), "auv": np.array([0.2, c, 0, 0, 0, 0], np.float32)}
        _, _, _, _, infos = env.step(action)
        u, fu, _ = K.model_velocity(u, fu, 0.2 * p[K.U_U_SCALE], p[K.U_DR_M_U], p[K.U_DR_DL_U], p[K.U_DR_DQ_U],
                                    p[K.U_DR_LAG], DT)
        v, fv, _ = K.model_velocity(v, fv, c * p[K.U_V_SCALE], p[K.U_DR_M_V], p[K.U_DR_DL_V], p[K.U_DR_DQ_V],
                                    p[K.U_DR_LAG], DT)
        true = infos["auv"]["true_velocity"]  # FLU body, ground truth (for the test only)
        err_model.append(abs(v - true[1]))
        err_command.append(abs(c * p[K.U_V_SCALE] - true[1]))
    assert max(err_model) < 1e-3  # in still water its model is the plant (m/s; measured 5e-5)
    assert max(err_command) > 0.15 and float(np.mean(err_command)) > 4 * float(np.mean(err_model))
    with pytest.raises(ValueError, match=r"^dead_reckoning must be 'command' or 'model', got 'dvl'$"):
        DogWalkingConfig(dead_reckoning="dvl")


@pytest.mark.parametrize("mode", ["command", "model"])
def test_the_return_memory_moves_by_the_chosen_dead_reckoning(mode: str) -> None:
    """Through the controller: a point stored at the right fan edge, then V u sways the AUV left (away
    from it) for 6 steps. "command" carries the point by the last command as if reached at once and
    leaves D8's state at 0; "model" by D8's predicted mean velocity, which lags the command."""
    cfg = DogWalkingConfig(dead_reckoning=mode)
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.62, -1.13
    auv.act(obs)
    state = auv._core.state
    y0 = state[0, K.S_R_Y]
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 4.0, 0.0
    obs[f["tag_pixel"]] = (0.2, 0.0)  # V u: sway left
    last, shift, v, fv = 0.0, 0.0, 0.0, 0.0
    from dogwalk_policies.batched import auv_params
    p, _ = auv_params(cfg, DT, SAFE, True)
    for _ in range(6):
        cmd = last * cfg.auv_speed[1]  # the kernel carries the point by the previous step's command
        if mode == "model":
            v, fv, mean = K.model_velocity(v, fv, cmd, p[K.U_DR_M_V], p[K.U_DR_DL_V], p[K.U_DR_DQ_V], p[K.U_DR_LAG], DT)
            shift += mean * DT
        else:
            shift += cmd * DT
        last = float(auv.act(obs)[1])
        state = auv._core.state
    assert last > 0.0
    assert state[0, K.S_R_Y] == pytest.approx(y0 - shift, abs=1e-12)
    if mode == "model":
        assert 0.0 < state[0, K.S_DR_V] < last * cfg.auv_speed[1]  # still accelerating toward the command
    else:
        assert state[0, K.S_DR_V] == 0.0 and state[0, K.S_DR_U] == 0.0


def test_point_memory_keeps_several_returns_per_side_and_blocks_on_any() -> None:
    """D9 at Round 5's spacing: returns at the right fan edge fill separate slots (one 0.3 m or more
    from every kept point takes a new slot, one within 0.3 m refreshes that point); all are carried by
    the motion; a kept point beside the hull and unseen blocks that side; with every slot live the one
    closest to expiring is replaced."""
    cfg = DogWalkingConfig(memory_box=(0.4, 1.2, 0.6))  # the first point lies 0.58 m abeam
    n, d, b, box = round(cfg.memory_hold / DT), cfg.memory_range, cfg.memory_bearing, cfg.memory_box
    old, new = np.zeros(3 * 3), np.zeros(3 * 3)

    def step(r1: float, b1: float, u: float = 0.0) -> tuple[float, float]:
        out = K.point_memory(old, new, r1, b1, -1.0, u, 0.0, 0.0, DT, d, b, n, box[1], 4.0, box[0],
                             box[2], cfg.memory_fan, 3, 0.3, 0.0)
        old[:] = new
        return out

    step(0.6, -1.2)
    step(1.0, -1.1)  # 0.41 m from the first: a second slot
    assert sorted(old[2::3]) == [0.0, n - 1, n]
    step(0.62, -1.2)  # within 0.3 m of the first: refreshed, no third slot
    assert sorted(old[2::3]) == [0.0, n - 1, n]
    step(0.8, 1.0)
    assert np.count_nonzero(old[2::3] > 0) == 2  # a left return does not enter the right memory
    for _ in range(10):  # out of view, surging 0.2 m/s: both move 0.2 m aft
        side, x = step(4.0, 0.0, u=0.2)
    live = old[2::3] > 0
    assert np.allclose(np.sort(old[0::3][live]), np.sort([0.62 * math.cos(-1.2), 1.0 * math.cos(-1.1)]) - 0.2)
    assert side == -1.0 and x == pytest.approx(0.62 * math.cos(-1.2) - 0.2)  # beside, out of the fan
    step(0.85, -0.85)  # a third point fills the empty slot
    step(0.5, -0.8)  # a fourth replaces the one closest to expiring (the second)
    assert sorted(old[2::3]) == [n - 13, n - 1, n]


def test_memory_points_must_be_a_small_integer() -> None:
    for bad in (-1, MAX_MEMORY_POINTS + 1, 2.0, True):
        with pytest.raises(ValueError, match=rf"^memory_points must be an integer in 0\.\.{MAX_MEMORY_POINTS}, got "):
            DogWalkingConfig(memory_points=bad)


@pytest.mark.parametrize("spacing,slots", [(0.3, 1), (0.1, 3)])
def test_memory_spacing_keeps_a_swept_face_as_points(spacing: float, slots: int) -> None:
    """D19: three returns 0.15 m apart along a face: at Round 5's 0.3 m each refreshes (moves) the one
    point, so the face's first part is lost; at 0.1 m each keeps a slot of its own, where it was seen."""
    new = np.zeros(3 * 4)
    face = [(-0.3, -0.6), (-0.15, -0.6), (0.0, -0.6)]  # (x, y) from the sonar, in sighting order
    for x, y in face:
        K.point_feed(new, math.hypot(x, y), math.atan2(y, x), 100, 4, spacing, 0.0)
    live = new.reshape(4, 3)[new[2::3] > 0]
    assert len(live) == slots
    expected = face if slots == 3 else face[-1:]
    assert sorted(map(tuple, live[:, :2].round(9))) == sorted(expected)


@pytest.mark.parametrize("blend", [0.0, 0.5])
def test_memory_blend_averages_a_surfaces_repeated_returns(blend: float) -> None:
    """D19: a return within memory_spacing of a kept point moves it to blend x its old place + (1 -
    blend) x the return (0: replaced, Round 5-10); one farther off takes a slot of its own, unblended."""
    new = np.zeros(3 * 4)
    K.point_feed(new, 1.0, 0.9, 100, 4, 0.1, blend)
    K.point_feed(new, 1.06, 0.9, 100, 4, 0.1, blend)  # 0.06 m farther on the same bearing: a refresh
    live = new.reshape(4, 3)[new[2::3] > 0]
    r = blend * 1.0 + (1.0 - blend) * 1.06
    assert len(live) == 1 and live[0, :2] == pytest.approx([r * math.cos(0.9), r * math.sin(0.9)])
    K.point_feed(new, 1.3, 0.9, 100, 4, 0.1, blend)  # 0.24 m beyond it: a new point where it was seen
    live = new.reshape(4, 3)[new[2::3] > 0]
    assert len(live) == 2 and sorted(np.hypot(*live[:, :2].T).round(9)) == pytest.approx(sorted([r, 1.3]))


def test_memory_spacing_and_push_pool_are_checked() -> None:
    with pytest.raises(ValueError, match=r"^memory_spacing must be > 0.0, got 0"):
        DogWalkingConfig(memory_spacing=0)
    with pytest.raises(ValueError, match=r"^memory_blend must be < 1.0, got 1.0"):
        DogWalkingConfig(memory_blend=1.0)
    with pytest.raises(ValueError, match=r"^memory_push_pool must be 'max' or 'sum', got 'mean'"):
        DogWalkingConfig(memory_push_pool="mean")


def test_pooled_push_is_the_strongest_per_side_not_the_count_of_points() -> None:
    """D19's pooling of D11: two points off the right side push the AUV left; pooled, the push is the
    stronger one's alone (the same wherever the memory holds one or several points of that face), summed,
    both; a point off the left side adds its own push either way; dead and in-view points push nothing."""
    cfg = DogWalkingConfig()
    c, g, fan = cfg.memory_push, cfg.memory_push_gain, cfg.memory_fan
    rows = [(-0.2, -0.3875, 10), (-0.1, -0.40, 10), (-0.2, 0.3775, 10), (-0.2, -0.3775, 0), (0.3, 0.0, 10)]
    pts = np.array(rows, dtype=float).ravel()
    each = [K.point_push(x, y, n, 4.0, fan, c, g) for x, y, n in rows]
    assert each[0][1] > each[1][1] > 0.0 > each[2][1] and each[3] == each[4] == (0.0, 0.0)
    pooled = K.memory_push(pts, 4.0, fan, c, g, True)
    assert pooled == pytest.approx((each[0][0] + each[2][0], each[0][1] + each[2][1]))
    summed = K.memory_push(pts, 4.0, fan, c, g, False)
    assert summed == pytest.approx(tuple(sum(p[i] for p in each) for i in range(2)))
    assert summed[1] > pooled[1]


@pytest.mark.parametrize("x,y,left,d_o,clearance,away", [
    (-0.2, -0.3875, 10, 4.0, 0.1, (0.0, 1.0)),  # 0.1 m off the right side: pushed left
    (-0.2, 0.3375, 10, 4.0, 0.05, (0.0, -1.0)),  # 0.05 m off the left side: pushed right
    (-0.5, 0.0, 10, 4.0, 0.5 - 0.2 - 0.2285, (1.0, 0.0)),  # behind the stern: pushed ahead
    (-0.5, -0.3875, 10, 4.0, math.hypot(0.0715, 0.1), (0.0715 / math.hypot(0.0715, 0.1),
                                                      0.1 / math.hypot(0.0715, 0.1))),  # off the corner
    (0.1, 0.0, 10, 4.0, None, None),  # ahead in the fan and nothing nearer in view: the sonar sees it
    (0.1, 0.0, 10, 0.02, 0.1 - 0.2285 + 0.2, (-1.0, 0.0)),  # ... behind a nearer return: pushed back
    (-0.2, -0.55, 10, 4.0, None, None),  # 0.26 m off: beyond memory_push
    (-0.2, -0.3875, 0, 4.0, None, None),  # dropped
])
def test_push_away_from_a_remembered_point_close_to_the_hull(x: float, y: float, left: int, d_o: float,
                                                             clearance: float | None,
                                                             away: tuple[float, float] | None) -> None:
    """D11: a remembered point out of view within memory_push of the hull's footprint (the sonar 0.2 m
    ahead of the centre of the 0.457 x 0.575 m hull) pushes the AUV straight away from it, gain x (1 -
    clearance / memory_push)."""
    cfg = DogWalkingConfig()
    push = K.point_push(x, y, left, d_o, cfg.memory_fan, cfg.memory_push, cfg.memory_push_gain)
    if away is None:
        assert push == (0.0, 0.0)
    else:
        size = cfg.memory_push_gain * (1.0 - clearance / cfg.memory_push)
        assert clearance < cfg.memory_push and push == pytest.approx((size * away[0], size * away[1]), abs=1e-9)


@pytest.mark.parametrize("memory_map,k,r,side", [
    (True, 6, 1.2, "left"),  # sector 6 of 9: +43 deg, inside memory_bearing: stored on the left
    (True, 2, 1.2, "right"),  # -43 deg: on the right
    (True, 4, 1.2, None),  # the middle sector looks straight ahead: no side, not stored
    (True, 6, DogWalkingConfig().memory_range + 0.1, None),  # beyond memory_range
    (False, 6, 1.2, None),  # D12 off: D7 and D9's nearest-return feed do not store it
])
def test_every_sector_return_on_a_side_is_remembered_with_memory_map(memory_map: bool, k: int, r: float,
                                                                     side: str | None) -> None:
    """D12: a return in a sector off the fan's edge (where D7 and D9's nearest-return feed do not store
    it) within memory_range enters that side's D9 points at its sector's centre bearing."""
    cfg = DogWalkingConfig(memory_map=memory_map)
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    bearing = -0.5 * cfg.sonar_hfov + (k + 0.5) * cfg.sonar_hfov / 9
    assert abs(bearing) < cfg.memory_bearing
    obs[f["sonar_sectors"].start + k] = r
    auv.act(obs)
    state = auv._core.state[0]  # the kernel state row (test only)
    m = MAX_MEMORY_POINTS
    points = {"left": state[K.S_PM:K.S_PM + 3 * m].reshape(m, 3),
              "right": state[K.S_PM + 3 * m:K.S_PM + 6 * m].reshape(m, 3)}
    for name, pts in points.items():
        live = pts[pts[:, 2] > 0]
        if name == side:
            assert len(live) == 1 and live[0, :2] == pytest.approx([r * math.cos(bearing), r * math.sin(bearing)])
        else:
            assert len(live) == 0


@pytest.mark.parametrize("memory_points", [0, 8])
def test_the_controller_pushes_once_off_a_remembered_point_close_to_the_hull(memory_points: int) -> None:
    """D11 through the controller: a return stored at the left fan edge, 0.12 m off the hull, then out of
    view: the AUV at rest is pushed away from it by point_push's amount once, whether D7 alone holds the
    point or D9 holds a copy too (D13 off: it would stop the push's backing at rest)."""
    cfg = DogWalkingConfig(d_safe=0.3, d_hold=0.3, memory_points=memory_points, reverse_room=0.0)  # no eq. (4) at 0.35 m
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    r, b = 0.35, 1.13
    push = K.point_push(r * math.cos(b), r * math.sin(b), 10, 4.0, cfg.memory_fan, cfg.memory_push,
                        cfg.memory_push_gain)
    assert push[0] < 0.0 and push[1] < 0.0  # back and to the right, away from it
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = r, b  # at the fan's edge, beyond memory_fan: pushed
    assert auv.act(obs)[:2] == pytest.approx(push, abs=1e-6)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 4.0, 0.0  # out of view (the push has moved it 1 mm)
    assert auv.act(obs)[:2] == pytest.approx(push, rel=0.02)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.3 * r, 0.0  # a nearer return ahead hides it too
    assert auv.act(obs)[:2] != pytest.approx([0.0, 0.0], abs=1e-3)


def test_reverse_room_counts_the_water_it_has_come_through() -> None:
    """D13's room: forward surge adds to it up to the cap, backing uses it up, a yaw takes the stern
    HULL_HALF_LENGTH |r| dt out of its track, and it never goes below 0."""
    cap = 1.2
    assert K.reverse_room(0.0, 0.2, 0.0, DT, cap) == pytest.approx(0.2 * DT)
    assert K.reverse_room(cap, 0.2, 0.0, DT, cap) == pytest.approx(cap)
    assert K.reverse_room(0.5, -0.2, 0.0, DT, cap) == pytest.approx(0.5 - 0.2 * DT)
    assert K.reverse_room(0.5, 0.0, 0.4, DT, cap) == pytest.approx(0.5 - K.HULL_HALF_LENGTH * 0.4 * DT)
    assert K.reverse_room(0.01, -0.2, 0.0, DT, cap) == 0.0


def test_the_auv_backs_only_into_water_it_has_come_through() -> None:
    """D13 through the controller: at rest, eq. (4)'s backing off a close return ahead is stopped (its
    sway is not); after surging forward (the ASV's tag ahead) it backs, until the room it made is used
    up by its own dead-reckoned backing; with D13 off (the default) it backs from the start. D13 alone:
    the observation is held still, which D16 reads as a current cancelling the backing, and D15 would
    brake the backing past the launch point."""
    cfg = DogWalkingConfig(reverse_room=1.2, current_prior=0.0, launch_clearance=0.0)
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.3, -0.1
    a = auv.act(obs)
    assert a[0] == 0.0 and a[1] != 0.0
    off, f0, obs0 = auv_at_rest(cfg.replace(reverse_room=0.0), sonar_range=4.0)
    obs0[f0["sonar_range"]], obs0[f0["sonar_bearing"]] = 0.3, -0.1
    assert off.act(obs0)[0] < 0.0
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    obs[f["tag_pixel"]] = (0.0, -0.5)  # the ASV's tag ahead (-y: forward): V u surges forward
    for _ in range(30):
        assert auv.act(obs)[0] > 0.0
    room = auv._core.state[0, K.S_ROOM]  # the kernel state row (test only)
    assert 0.0 < room < cfg.reverse_room
    obs[f["tag_pixel"]] = (0.0, 0.0)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.3, -0.1
    backing = [auv.act(obs)[0] for _ in range(200)]
    first_stop = next(i for i, u in enumerate(backing) if u == 0.0)
    assert first_stop > 0 and all(u < 0.0 for u in backing[:first_stop])


def test_sway_barrier_caps_and_brakes_by_the_clearance() -> None:
    """D14's rule: toward a side with an unseen point c m off, the command is capped at rate c (in
    normalised units of v_scale); moving toward it faster than that, the excess is commanded away; the
    other side and a side with nothing remembered are not touched; with points on both sides the
    bounds cross only when it must brake, and then it takes their midpoint, the same either way."""
    rate, vs, inf = 0.5, 0.45, math.inf
    assert KC.sway_barrier(0.4, 0.0, 0.1, inf, rate, vs) == pytest.approx(rate * 0.1 / vs)  # capped
    assert KC.sway_barrier(0.02, 0.0, 0.1, inf, rate, vs) == 0.02  # under the cap
    assert KC.sway_barrier(0.4, 0.08, 0.1, inf, rate, vs) == pytest.approx(-(0.08 - rate * 0.1) / vs)  # brakes
    assert KC.sway_barrier(-0.4, 0.0, 0.1, inf, rate, vs) == -0.4  # away from it
    assert KC.sway_barrier(-0.4, -0.1, inf, 0.05, rate, vs) == pytest.approx((0.1 - rate * 0.05) / vs)  # right side
    assert KC.sway_barrier(0.4, 0.2, inf, inf, rate, vs) == 0.4  # nothing remembered
    assert KC.sway_barrier(0.3, 0.0, 0.1, 0.1, rate, vs) == pytest.approx(rate * 0.1 / vs)  # both sides, at rest
    left = KC.sway_barrier(0.0, 0.3, 0.1, 0.1, rate, vs)  # moving left fast between two close points
    right = KC.sway_barrier(0.0, -0.3, 0.1, 0.1, rate, vs)
    assert left < 0.0 and right == pytest.approx(-left)  # brakes, mirror-symmetric


def test_side_clearances_take_the_nearest_unseen_point_abreast() -> None:
    """The clearance per side from the hull's footprint (the sonar 0.2 m ahead of its centre) to the
    nearest live point out of view abreast of the hull: a point in view, an expired one and one
    within the hull's beam ahead do not count."""
    half, bow, fan = KC.HULL_HALF_BEAM, KC.HULL_BOW, DogWalkingConfig().memory_fan
    ahead_x = bow + 0.02  # 0.02 m ahead of the bow within the beam: nearer than the others
    seen = (0.36 * math.cos(fan - 0.05), 0.36 * math.sin(fan - 0.05))  # in the fan at 0.36 m: in view
    assert seen[1] > half and KC.hull_offset(*seen)[2] < 0.2
    pts = np.array([-0.3, half + 0.30, 5,   # left, abeam, 0.30 m off
                    -0.3, half + 0.05, 0,   # expired
                    -0.3, -(half + 0.2), 5,  # right, abeam, 0.2 m off
                    ahead_x, -0.01, 5,       # ahead within the beam: sway does not close on it
                    seen[0], seen[1], 5])    # in view (no nearer return): the sonar has it
    c_l, c_r = KC.side_clearances(pts, 4.0, fan, 0.0)
    assert c_l == pytest.approx(0.30) and c_r == pytest.approx(0.2)
    assert KC.side_clearances(pts, 0.1, fan, 0.0)[0] == pytest.approx(KC.hull_offset(*seen)[2])  # hidden now
    assert KC.side_clearances(pts[:3] * np.array([1, 1, 0]), 4.0, 1.0, 0.0) == (math.inf, math.inf)
    # D18 (Round 10, opt-in): the clearance less barrier_margin, never below zero
    assert KC.side_clearances(pts, 4.0, fan, 0.25) == (pytest.approx(0.05), 0.0)
    assert KC.side_clearances(pts[:3] * np.array([1, 1, 0]), 4.0, 1.0, 0.25) == (math.inf, math.inf)


def test_barrier_margin_brakes_the_sway_sooner_and_is_checked() -> None:
    """With barrier_margin D14's cap on the sway toward a remembered point 0.2 m off the hull is what a
    point 0.2 - margin m off would allow (the kernels; the controller's is checked in the next test); a
    negative margin is refused naming the field."""
    with pytest.raises(ValueError, match="barrier_margin") as err:
        DogWalkingConfig(barrier_margin=-0.1)
    assert "\n" not in str(err.value)
    half, rate, vs = KC.HULL_HALF_BEAM, DogWalkingConfig().sway_barrier, DogWalkingConfig().auv_speed[1]
    pts = np.array([-0.3, half + 0.2, 5])
    for margin in (0.0, 0.1, 0.2):
        c_l, _ = KC.side_clearances(pts, 4.0, 1.0, margin)
        assert KC.sway_barrier(0.5, 0.0, c_l, math.inf, rate, vs) == pytest.approx(rate * (0.2 - margin) / vs)


def test_the_controller_brakes_its_sway_toward_a_remembered_point() -> None:
    """D14 through the controller: a return stored at the left fan edge, then out of view (0.36 m off
    the hull, outside memory_box's 0.5 m abeam, so V u is not scaled); the ASV's tag off to the left
    pulls V u left: with the barrier the sway command at rest is capped at sway_barrier x clearance,
    without it the pull goes through."""
    cmds = {}
    for rate in (0.0, DogWalkingConfig().sway_barrier):
        cfg = DogWalkingConfig(sway_barrier=rate, reverse_room=0.0, memory_push=0.0)
        auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
        obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.62, 1.13  # at the left fan edge
        auv.act(obs)
        obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 4.0, 0.0
        obs[f["tag_pixel"]] = (0.5, 0.0)  # V u sways left
        cmds[rate] = auv.act(obs)[1]
    x, y = 0.62 * math.cos(1.13), 0.62 * math.sin(1.13)
    clearance = KC.hull_offset(x, y)[2]
    cap = DogWalkingConfig().sway_barrier * clearance / DogWalkingConfig().auv_speed[1]
    assert cmds[0.0] > cap and cmds[DogWalkingConfig().sway_barrier] == pytest.approx(cap, rel=0.02)
    # D18 (Round 10, opt-in) through the controller: the same point counts barrier_margin nearer
    cfg = DogWalkingConfig(reverse_room=0.0, memory_push=0.0, barrier_margin=0.1)
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.62, 1.13
    auv.act(obs)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]], obs[f["tag_pixel"]] = 4.0, 0.0, (0.5, 0.0)
    assert auv.act(obs)[1] == pytest.approx(cap * (clearance - 0.1) / clearance, rel=0.02)


def test_d19_settings_reach_the_kernel() -> None:
    """The config's memory_spacing, memory_blend and memory_push_pool land in the AUV kernel's parameter row by name."""
    from dogwalk_policies.batched import auv_params
    for spacing, blend, pool, flag in ((0.1, 0.5, "max", 1.0), (0.25, 0.0, "sum", 0.0)):
        row, _ = auv_params(DogWalkingConfig(memory_spacing=spacing, memory_blend=blend, memory_push_pool=pool),
                            DT, SAFE, True)
        assert row[K.U_MEM_SPACING] == spacing and row[K.U_MEM_BLEND] == blend and row[K.U_PUSH_POOL] == flag


@pytest.mark.parametrize("pool", ["max", "sum"])
def test_the_controller_pools_the_push_off_two_points_of_one_face(pool: str) -> None:
    """D19 through the controller: two remembered points 0.2 m apart beside the left side, 0.11 and 0.13 m
    off the hull and out of view: the AUV at rest is pushed right by the nearer one's push alone with
    "max", by both with "sum" (D13 off: it would stop the push's backing at rest). At D11's reach of
    Rounds 6-17, 0.15 m: at Round 18's 0.2 m the two pushes' sum would pass o_max's clip."""
    cfg = DogWalkingConfig(memory_push_pool=pool, reverse_room=0.0, memory_push=0.15)
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    rows = [(-0.1, 0.40), (-0.3, 0.42)]
    state = auv._core.state[0]  # the kernel state row (test only)
    for k, (x, y) in enumerate(rows):
        state[K.S_PM + 3 * k:K.S_PM + 3 * k + 3] = x, y, 100
    each = [K.point_push(x, y, 100, 4.0, cfg.memory_fan, cfg.memory_push, cfg.memory_push_gain) for x, y in rows]
    assert each[0][1] < each[1][1] < 0.0  # both push right, the nearer harder
    expected = each[0] if pool == "max" else (each[0][0] + each[1][0], each[0][1] + each[1][1])
    assert auv.act(obs)[:2] == pytest.approx(expected, abs=1e-6)


@pytest.mark.parametrize("spacing,slots", [(0.1, 2), (0.3, 1)])
def test_the_controller_keeps_two_sector_returns_apart_by_memory_spacing(spacing: float, slots: int) -> None:
    """D19 through the controller: a sector's return at 1.2 m, then at 1.35 m on the same bearing (the AUV
    at rest): 0.15 m apart, so with memory_spacing 0.1 m both are kept, with 0.3 m the second moves the
    first to their blend (memory_blend)."""
    cfg = DogWalkingConfig(memory_spacing=spacing)
    auv, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    for r in (1.2, 1.35):
        obs[f["sonar_sectors"].start + 6] = r
        auv.act(obs)
    m = MAX_MEMORY_POINTS
    left = auv._core.state[0, K.S_PM:K.S_PM + 3 * m].reshape(m, 3)
    live = left[left[:, 2] > 0]
    far = 1.35 if slots == 2 else cfg.memory_blend * 1.2 + (1.0 - cfg.memory_blend) * 1.35
    assert len(live) == slots and np.hypot(*live[:, :2].T).max() == pytest.approx(far, abs=1e-3)
