"""D22, the side with more room (docs/controllers.md, Round 15): at the onset of an avoidance the AUV sets
lambda to the side of its sonar's fan with more lateral room, on its own sectors only; and Round 15's two
mends: the edge-relative bearings follow the env's aperture, D21's own displacement is turned by the
step's mid heading.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env.layout import SONAR_SECTORS
from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_nav as KN
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import EDGE_BEARINGS, AUVController, vehicle_config
from tests.helpers import CONTROL_DT, SAFE_AREA, auv_at_rest

HFOV = math.radians(130.0)
FAR = 4.0  # the sonar's "nothing"


def _sectors(left: float, right: float, ahead: float = FAR) -> np.ndarray:
    """Sector ranges: ``left`` in the four left sectors, ``right`` in the four right ones, ``ahead`` in
    the middle one (m)."""
    sec = np.full(SONAR_SECTORS, ahead)
    mid = SONAR_SECTORS // 2
    sec[mid + 1:], sec[:mid] = left, right
    return sec


@pytest.mark.parametrize("left,right,ahead,expected", [
    (0.5, FAR, 0.4, -1.0),  # a wall or obstacle close on the left: go right
    (FAR, 0.7, 0.4, 1.0),  # close on the right: go left
    (FAR, FAR, 0.4, 0.0),  # open both sides (beyond the cap): a tie, lambda kept
    (1.2, 3.0, 0.4, 0.0),  # both beyond the 1 m cap: open water both ways, a tie
    (0.9, 0.8, 0.4, 1.0),  # within the cap the nearer side loses
])
def test_room_side_is_the_side_with_more_lateral_room(left: float, right: float, ahead: float,
                                                      expected: float) -> None:
    assert KN.room_side(_sectors(left, right, ahead), HFOV, 1.0) == expected


def test_room_side_weighs_a_sector_by_its_lateral_reach() -> None:
    """A return at the fan's edge (abeam-most) blocks more of a sway than one near the bow at the same
    range: the same 0.5 m return loses its side more room in the outermost sector than in the innermost."""
    outer, inner = np.full(SONAR_SECTORS, FAR), np.full(SONAR_SECTORS, FAR)
    outer[-1], inner[SONAR_SECTORS // 2 + 1] = 0.5, 0.5  # left side
    outer[0] = inner[0] = 0.6  # right side: one return at its edge, a little further
    assert KN.room_side(outer, HFOV, 1.0) == -1.0  # the left edge return costs more than the right's
    assert KN.room_side(inner, HFOV, 1.0) == 1.0  # near the bow it costs less than the right edge's


def _meet(cfg: DogWalkingConfig, sec: np.ndarray, level2: bool = True, lam0_steps: int = 3
          ) -> tuple[AUVController, dict[str, slice], np.ndarray, np.ndarray]:
    """An AUV at rest in open water for a few steps, then a return 0.4 m dead ahead with the fan's sectors
    ``sec``; returns (controller, fields, observation, that step's action)."""
    auv, f, obs = auv_at_rest(cfg, sonar_range=FAR)
    if not level2:
        auv = AUVController(f, CONTROL_DT, SAFE_AREA, cfg, level2=False)
    for _ in range(lam0_steps):
        auv.act(obs)
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.4, 0.0
    obs[f["sonar_sectors"]] = sec
    return auv, f, obs, auv.act(obs)


def test_an_avoidance_goes_round_the_side_with_more_room() -> None:
    """lam0 is left; a close return dead ahead with the left sectors blocked: D22 sets lambda right, and
    eq. (4)'s sway goes right at once (nothing under way, so no held sway to defer); with D22 off it goes
    left, the paper's lam0; in the baseline (no lambda inference) lambda is lam0 whatever the room."""
    cfg = DogWalkingConfig(launch_clearance=0.0, reverse_room=0.0)
    sec = _sectors(0.5, FAR, 0.4)
    auv, _, _, a = _meet(cfg, sec)
    assert auv.lam == -1.0 and a[1] < 0.0 and auv.record.lam == -1.0
    off, _, _, a_off = _meet(cfg.replace(lambda_room=0.0), sec)
    assert off.lam == 1.0 and a_off[1] > 0.0
    base, _, _, _ = _meet(cfg, sec, level2=False)
    assert base.lam == 1.0
    tie, _, _, _ = _meet(cfg, _sectors(FAR, FAR, 0.4))
    assert tie.lam == 1.0  # open both ways: lambda as it was


def test_the_side_is_chosen_once_per_avoidance_not_while_one_is_under_way() -> None:
    """Once eq. (4) is active, the room changing sides does not flip lambda (that would sweep the AUV
    across what it is passing); the next avoidance, after the memory has let go, chooses again."""
    cfg = DogWalkingConfig(launch_clearance=0.0, reverse_room=0.0, memory_range=0.0)
    auv, f, obs, _ = _meet(cfg, _sectors(0.5, FAR, 0.4))
    assert auv.lam == -1.0
    obs[f["sonar_sectors"]] = _sectors(FAR, 0.5, 0.4)  # now the right is blocked: still the same pass
    for _ in range(20):
        auv.act(obs)
    assert auv.lam == -1.0
    # open water until the avoidance memory has let go (avoid_hold), then a new encounter
    obs[f["sonar_range"]], obs[f["sonar_sectors"]] = FAR, FAR
    for _ in range(round(cfg.avoid_hold / CONTROL_DT) + 2):
        auv.act(obs)
    assert int(auv._core.state[0, K.S_M_STATE]) == K.AVOID_OFF  # the kernel state row (test only)
    obs[f["sonar_range"]], obs[f["sonar_sectors"]] = 0.4, _sectors(FAR, 0.5, 0.4)
    auv.act(obs)
    assert auv.lam == 1.0


def test_no_choice_when_eq4_engages_again_during_the_hold() -> None:
    """The memory's hold (the return still within d_hold, beyond d_safe) is the same avoidance: eq. (4)
    engaging again from it keeps the side even where the room now lies the other way."""
    cfg = DogWalkingConfig(launch_clearance=0.0, reverse_room=0.0)
    auv, f, obs, _ = _meet(cfg, _sectors(0.5, FAR, 0.4))
    assert auv.lam == -1.0
    obs[f["sonar_range"]] = 0.5 * (cfg.d_safe + cfg.d_hold)  # beyond d_safe, within d_hold: the hold
    auv.act(obs)
    assert int(auv._core.state[0, K.S_M_STATE]) == K.AVOID_HOLD  # the kernel state row (test only)
    obs[f["sonar_range"]], obs[f["sonar_sectors"]] = 0.4, _sectors(FAR, 0.5, 0.4)  # eq. (4) again
    auv.act(obs)
    assert int(auv._core.state[0, K.S_M_STATE]) == K.AVOID_ACTIVE and auv.lam == -1.0


def test_the_chosen_side_reaches_eq4_at_once_even_at_the_fans_edge() -> None:
    """D2 defers a flip while eq. (4)'s return lies alongside (|bearing| >= flip_defer_bearing); a side
    chosen at an onset is not a flip of a sway under way, so eq. (4) takes it at once: a return at the
    left edge with the left blocked sways right (deferred, the old left would be zeroed by D3's guard)."""
    cfg = DogWalkingConfig(launch_clearance=0.0, reverse_room=0.0)
    auv, f, obs = auv_at_rest(cfg, sonar_range=FAR)
    auv.act(obs)
    bearing = cfg.flip_defer_bearing + 0.05
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 0.5, bearing  # beyond reverse_range: D6 leaves it
    obs[f["sonar_sectors"]] = _sectors(0.5, FAR, FAR)
    a = auv.act(obs)
    assert auv.lam == -1.0 and auv.record.extra["lam_o"] == -1.0 and a[1] < 0.0


def test_no_choice_while_a_level2_turn_is_being_read() -> None:
    """While the AUV reports Level 2 (a turn just read, level2_hold), the walker's side stands."""
    cfg = DogWalkingConfig(launch_clearance=0.0, reverse_room=0.0)
    auv, f, obs = auv_at_rest(cfg, sonar_range=FAR)
    auv.act(obs)
    auv._core.state[0, K.S_L2_LEFT] = 5  # as after a read turn (test only)
    obs[f["sonar_range"]], obs[f["sonar_sectors"]] = 0.4, _sectors(0.5, FAR, 0.4)
    auv.act(obs)
    assert auv.lam == 1.0


def test_lambda_room_is_checked() -> None:
    with pytest.raises(ValueError, match="lambda_room"):
        DogWalkingConfig(lambda_room=-1.0)


def test_edge_bearings_follow_the_envs_aperture() -> None:
    """Another aperture moves every edge-relative bearing, and D16's inner bearing, by half its change;
    the default fan leaves them bit for bit; applying it twice changes nothing more."""
    assert EDGE_BEARINGS == ("flip_defer_bearing", "side_guard_bearing", "memory_bearing", "memory_fan")
    base = DogWalkingConfig()
    same = vehicle_config(dogwalk_env.parallel_env(scenario="case1"), base)
    assert all(getattr(same, n) == getattr(base, n) for n in EDGE_BEARINGS)
    assert KN.inner_bearing(base.sonar_hfov) == KN.SONAR_INNER
    env = dogwalk_env.parallel_env(scenario="case1", sonar_hfov_deg=100.0)
    narrow = vehicle_config(env, base)
    shift = 0.5 * math.radians(-30.0)
    for n in EDGE_BEARINGS:
        assert getattr(narrow, n) == pytest.approx(getattr(base, n) + shift)
    assert vehicle_config(env, narrow) == narrow
    assert KN.inner_bearing(narrow.sonar_hfov) == pytest.approx(KN.SONAR_INNER + shift)


def test_d16_reads_a_return_by_the_fan_it_comes_from() -> None:
    """A return at 0.8 rad lies inside the default fan's inner bearing (a surface's nearest point), but
    at the edge of a 100 deg fan: read in the first, not in the second."""
    def readings(hfov: float) -> float:
        st = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
        for _ in range(KN.CURRENT_WINDOW + 2):
            new = st.copy()
            KN.current_readings(st, new, 1.0, 0.8, 0.0, 0.0, 0.0, CONTROL_DT, hfov, True)
            st = new
        return st[KN.C_READINGS]
    assert readings(HFOV) > 0.0
    assert readings(math.radians(100.0)) == 0.0


@pytest.mark.parametrize("hfov_deg,read", [(130.0, True), (100.0, False)])
def test_the_controller_gives_d16_its_envs_aperture(hfov_deg: float, read: bool) -> None:
    """Through the controller: the AUV of a 100 deg-fan env (vehicle_config) counts a still return at
    0.8 rad as the fan's edge, the default fan's AUV reads it as a surface."""
    env = dogwalk_env.parallel_env(scenario="case1", sonar_hfov_deg=hfov_deg)
    cfg = vehicle_config(env, DogWalkingConfig(launch_clearance=0.0, reverse_room=0.0))
    f = env.observation_fields("auv")
    auv = AUVController(f, CONTROL_DT, SAFE_AREA, cfg)
    obs = np.zeros(env.observation_space("auv").shape, dtype=np.float32)
    obs[f["tag_detected"]], obs[f["depth"]] = 1.0, cfg.depth_ref
    obs[f["sonar_sectors"]] = env.config.sonar_max_range
    obs[f["sonar_range"]], obs[f["sonar_bearing"]] = 1.0, 0.8
    for _ in range(KN.CURRENT_WINDOW + 2):
        auv.act(obs)
    assert (auv._core.state[0, K.S_CUR + KN.C_READINGS] > 0.0) == read  # the kernel state row (test only)


def test_wall_displacement_is_turned_by_the_mid_step_heading() -> None:
    """D21's own displacement in one step, surging at u while turning at r: its heading-frame direction
    is the step's mid heading, psi - r dt / 2 (the end heading leaked u r dt / 2 across the heading)."""
    u, r, dt, psi = 0.3, 0.2, CONTROL_DT, 0.4
    cur = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    cur[KN.C_PSI] = psi  # the step's end heading, as current_readings leaves it
    old, new = np.zeros(2 * KN.WALL_SIDE), np.zeros(2 * KN.WALL_SIDE)
    KN.wall_update(old, new, cur, np.full(SONAR_SECTORS, FAR), 64, HFOV, u, 0.0, r, dt, True)
    dx, dy = u * dt, KN.SONAR_X * r * dt  # the head, ahead of the centre, swings sideways as it turns
    def heading_frame(a: float) -> tuple[float, float]:
        return dx * math.cos(a) - dy * math.sin(a), dx * math.sin(a) + dy * math.cos(a)
    got = (new[KN.W_AX], new[KN.W_AY])
    assert got == pytest.approx(heading_frame(psi - 0.5 * r * dt), abs=1e-15)
    end = heading_frame(psi)
    assert math.hypot(got[0] - end[0], got[1] - end[1]) > 0.4 * u * r * dt * dt  # not the end heading's
