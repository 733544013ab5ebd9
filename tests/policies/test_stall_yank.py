"""D17, the walker's yank when the pair makes no progress (docs/controllers.md, Round 9), and D15's
trust in its launch point only in still water.

The ASV localises itself with its LiDAR, so it knows when it has come no nearer its planner's waypoint
for a while: it then turns as Algorithm I does, away from the side the AUV is on, and the AUV's lambda
detector reads the turn and sends it round the other side of what blocks it.
"""

from __future__ import annotations

import numpy as np
import pytest

import dogwalk_env
from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_core as KC
from dogwalk_policies import kernels_nav as KN
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import ASVController
from tests.helpers import CONTROL_DT, SAFE_AREA, auv_at_rest

DT = CONTROL_DT


def test_stall_update_counts_steps_without_progress_and_restarts_on_a_new_waypoint() -> None:
    assert KC.stall_update(2.0, 0.0, 7, True, 0.5) == (2.0, 0)  # first step / planner moved on
    assert KC.stall_update(1.6, 2.0, 7, False, 0.5) == (2.0, 8)  # 0.4 m nearer: not yet progress
    assert KC.stall_update(1.4, 2.0, 7, False, 0.5) == (1.4, 0)  # 0.6 m nearer: progress
    assert KC.stall_update(2.5, 2.0, 7, False, 0.5) == (2.0, 8)  # further away counts as no progress


def _asv(cfg: DogWalkingConfig, level2: bool = True) -> tuple[ASVController, dict[str, slice], np.ndarray]:
    """An ASV controller and an observation: waypoint 2 m ahead, the AUV's tag decoded at the image centre,
    no wall within d_W's reach."""
    env = dogwalk_env.parallel_env(scenario="case1")
    f = env.observation_fields("asv")
    obs = np.zeros(env.observation_space("asv").shape, dtype=np.float32)
    obs[f["tag_detected"]] = 1.0
    obs[f["wall_distance"]] = env.config.lidar_max_range
    obs[f["waypoint"]] = (2.0, 0.0)
    return ASVController(f, DT, SAFE_AREA, cfg, level2=level2), f, obs


def _yaw_increments(asv: ASVController, obs: np.ndarray, steps: int, plain: ASVController) -> np.ndarray:
    """Per step, the yaw command beyond what the same controller without D17 commands."""
    return np.array([float(asv.act(obs)[2]) - float(plain.act(obs)[2]) for _ in range(steps)])


@pytest.mark.parametrize("pixel_x,mu", [(0.2, 1.0), (-0.2, -1.0)])
def test_a_stalled_asv_turns_away_from_the_side_the_auv_is_on(pixel_x: float, mu: float) -> None:
    """At rest with the waypoint 2 m ahead for stall_time: one turn of t_1 at turn_rate, CCW when the
    AUV's tag is to starboard (+x_n) and CW when to port; then the cooldown holds off another."""
    cfg = DogWalkingConfig(stall_time=3.0)
    asv, f, obs = _asv(cfg)
    plain, _, _ = _asv(cfg.replace(stall_time=0.0))
    obs[f["tag_pixel"]] = (pixel_x, 0.0)
    extra = _yaw_increments(asv, obs, 30 + 10 + 100, plain)
    n_stall, n_turn = round(cfg.stall_time / DT), round(cfg.t_1 / DT)
    turning = np.flatnonzero(np.abs(extra) > 1e-6)
    assert turning.tolist() == list(range(n_stall, n_stall + n_turn))  # n_stall steps after the first
    assert extra[turning] == pytest.approx(mu * cfg.turn_rate)
    assert asv.record.extra["stalls"] == 1.0 and asv.record.extra["turns"] == 1.0


@pytest.mark.parametrize("t_1", [None, DT])
def test_an_algorithm_i_turn_restarts_the_stall_count(t_1: float | None) -> None:
    """A wall turn (Algorithm I) already sends the AUV to its other side: the stall count starts again
    when it ends, so D17 yanks stall_time after that turn, not stall_time after the last progress (the
    noisy case 3 showed a yank undoing a wall turn); also for a turn of a single control step."""
    cfg = DogWalkingConfig(stall_time=3.0, turn_cooldown=0.5)
    cfg = cfg if t_1 is None else cfg.replace(t_1=t_1)
    asv, f, obs = _asv(cfg)
    n_stall, n_turn, n_cool = round(cfg.stall_time / DT), round(cfg.t_1 / DT), round(cfg.turn_cooldown / DT)
    wall_at = 20  # steps of no progress before the wall shows up beside the ASV
    mus = []
    for k in range(wall_at + n_turn + n_cool + n_stall + 30):
        near = k == wall_at
        obs[f["wall_distance"]] = 0.8 if near else 4.0  # Algorithm I: a wall on the right for one step
        obs[f["tag_pixel"]] = (0.0, 0.45) if near else (0.2, 0.0)  # ... with the tag in Omega_I then
        asv.act(obs)
        mus.append((asv.record.extra["turns"], asv.record.extra["stalls"]))
    first_stall = next(k for k, (_, st) in enumerate(mus) if st == 1.0)
    assert mus[wall_at][0] == 1.0 and mus[wall_at][1] == 0.0  # the wall turn fired, no yank yet
    assert first_stall >= wall_at + n_stall  # not n_stall steps after the start (at 30)
    assert first_stall == wall_at + n_turn - 1 + n_stall  # n_stall steps after the turn's last step


def test_a_wall_turn_due_in_the_same_step_wins_over_the_yank() -> None:
    """When the count runs out in the very step Algorithm I's cue appears, the wall decides the side:
    the turn is the wall's (mu = sign(d_W)), not D17's (away from the AUV's side), and the count starts
    again from that turn."""
    cfg = DogWalkingConfig(stall_time=3.0)
    asv, f, obs = _asv(cfg)
    plain, _, _ = _asv(cfg.replace(stall_time=0.0))
    n_stall, n_turn = round(cfg.stall_time / DT), round(cfg.t_1 / DT)
    obs[f["tag_pixel"]] = (0.0, 0.0)  # D17 alone would turn CCW (+x_n >= 0)
    extra = []
    for k in range(n_stall + n_turn + 5):
        due = k == n_stall  # the step D17's count runs out (test above)
        obs[f["wall_distance"]] = -0.8 if due else 4.0  # Algorithm I: mu = sign(d_W) = -1, CW
        obs[f["tag_pixel"]] = (0.0, 0.45) if due else (0.0, 0.0)  # ... with the tag in Omega_I
        yaw = float(asv.act(obs)[2])
        extra.append(yaw - float(plain.act(obs)[2]))
        if due:
            wall_yaw = yaw
    assert asv.record.extra["stalls"] == 0.0 and asv.record.extra["turns"] == 1.0
    assert np.allclose(extra, 0.0)  # the same turn as the controller without D17
    assert wall_yaw < 0.0  # clockwise: the wall's side, where D17 would have turned CCW
    assert asv._core.state[0, K.S_ST_COUNT] == 5  # counted afresh from the turn's last step


def test_a_new_waypoint_restarts_the_stall_count() -> None:
    """The planner moving on (the waypoint jumps by more than PathFollower.WP_JUMP) restarts the count:
    the yank comes n_stall steps after the jump, not after the first step."""
    cfg = DogWalkingConfig(stall_time=3.0)
    asv, f, obs = _asv(cfg)
    n_stall, jump_at = round(cfg.stall_time / DT), 20
    stalls = []
    for k in range(jump_at + n_stall + 10):
        obs[f["waypoint"]] = (2.0, 0.0) if k < jump_at else (2.0, 1.0)  # the next waypoint, 1 m to the left
        asv.act(obs)
        stalls.append(asv.record.extra["stalls"])
    assert stalls.index(1.0) == jump_at + n_stall


def test_progress_toward_the_waypoint_keeps_the_asv_from_yanking() -> None:
    """Coming 0.1 m nearer each second (stall_progress 0.25 m): never stalled; at 0.02 m/s it is."""
    for rate, expect in ((0.1, 0.0), (0.02, 1.0)):
        asv, f, obs = _asv(DogWalkingConfig(stall_time=3.0, stall_progress=0.25))
        for k in range(100):
            obs[f["waypoint"]] = (2.0 - rate * k * DT, 0.0)
            asv.act(obs)
        assert asv.record.extra["stalls"] == expect, rate


@pytest.mark.parametrize("case", ["off", "baseline", "tag lost"])
def test_no_yank_when_off_for_the_baseline_or_without_the_auvs_tag(case: str) -> None:
    cfg = DogWalkingConfig(stall_time=0.0 if case == "off" else 3.0)
    asv, f, obs = _asv(cfg, level2=case != "baseline")
    obs[f["tag_detected"]] = 0.0 if case == "tag lost" else 1.0
    for _ in range(100):
        asv.act(obs)
    assert asv.record.extra["stalls"] == 0.0 and asv.record.extra["turns"] == 0.0


def test_config_rejects_bad_stall_values_naming_the_field() -> None:
    for field, value in (("stall_time", -1.0), ("stall_progress", 0.0)):
        with pytest.raises(ValueError, match=field) as err:
            DogWalkingConfig(**{field: value})
        assert "\n" not in str(err.value)


def test_with_the_latch_d15_stops_trusting_its_launch_point_once_its_sonar_shows_a_current() -> None:
    """With ``launch_latch`` (Rounds 9-13), D15 on and D16's estimate above its floor (and through D20's
    gate) the AUV latches D15 off (its launch point was dead-reckoned through moving water): the command
    is the unguarded one from then on, and stays so once the estimate is gone. In still water (estimate
    zero) the guard stays on."""
    cfg = DogWalkingConfig(launch_clearance=0.3, memory_push=0.0, current_compensation=0.0,
                           launch_latch=True)  # D15 alone
    free, f, obs = auv_at_rest(cfg.replace(launch_clearance=0.0), sonar_range=4.0)
    on, _, _ = auv_at_rest(cfg, sonar_range=4.0)
    obs[f["tag_pixel"]] = (0.0, 0.8)  # the ASV's tag far aft (+y) in the up camera: V u^U backs the AUV
    for _ in range(5):
        assert on.act(obs)[0] > free.act(obs)[0]  # the guard slows the backing behind the launch line
    assert on._core.state[0, K.S_LAUNCH_OFF] == 0.0
    row = on._core.state[0]
    row[K.S_CUR + KN.C_A11], row[K.S_CUR + KN.C_B1] = 100.0, 5.0  # 100 readings of 0.05 m/s along the heading
    on.act(obs)
    free.act(obs)
    assert on._core.state[0, K.S_LAUNCH_OFF] == 1.0
    row = on._core.state[0]
    row[K.S_CUR + KN.C_A11], row[K.S_CUR + KN.C_B1] = 0.0, 0.0  # the estimate gone again
    for _ in range(5):
        assert on.act(obs)[0] == pytest.approx(free.act(obs)[0])


def test_the_latch_also_ends_d15s_hold_on_eq4s_backing() -> None:
    """A return 0.50 m ahead (inside d_safe, 0.55 m, beyond launch_close, 0.45 m): behind the launch line D15 keeps eq. (4)
    from backing the AUV off; once latched off by a current (``launch_latch``, Rounds 9-13), eq. (4)
    backs it off as without D15."""
    cfg = DogWalkingConfig(launch_clearance=1.2, lam0=1, current_compensation=0.0, launch_latch=True)  # D15 alone
    free, f, obs = auv_at_rest(cfg.replace(launch_clearance=0.0), sonar_range=0.50)
    on, _, _ = auv_at_rest(cfg, sonar_range=0.50)
    assert on.act(obs)[0] >= 0.0 and free.act(obs)[0] < -0.1
    row = on._core.state[0]
    row[K.S_CUR + KN.C_A11], row[K.S_CUR + KN.C_B1] = 100.0, 5.0
    on.act(obs)
    free.act(obs)
    assert on._core.state[0, K.S_LAUNCH_OFF] == 1.0
    got, unguarded = float(on.act(obs)[0]), float(free.act(obs)[0])
    assert got == pytest.approx(unguarded) and unguarded < -0.1


def test_without_the_latch_d15_holds_in_a_current() -> None:
    """The default since Round 14 (no ``launch_latch``): D16 showing a current leaves D15 on (its launch
    point is dead-reckoned with that current): the guard still slows the backing behind the launch line
    and still keeps eq. (4) from backing off a return beyond launch_close."""
    cfg = DogWalkingConfig(launch_clearance=0.3, memory_push=0.0, current_compensation=0.0)
    assert cfg.launch_latch is False
    free, f, obs = auv_at_rest(cfg.replace(launch_clearance=0.0), sonar_range=4.0)
    on, _, _ = auv_at_rest(cfg, sonar_range=4.0)
    obs[f["tag_pixel"]] = (0.0, 0.8)  # V u^U backs the AUV
    for tank in (on, free):
        row = tank._core.state[0]
        row[K.S_CUR + KN.C_A11], row[K.S_CUR + KN.C_B1] = 100.0, 5.0  # a current along the heading
    for _ in range(5):
        assert on.act(obs)[0] > free.act(obs)[0]
    assert on._core.state[0, K.S_LAUNCH_OFF] == 0.0
    assert on._core.state[0, K.S_CUR + KN.C_CX] != 0.0  # the current is shown, and the guard holds
    cfg = DogWalkingConfig(launch_clearance=1.2, lam0=1, current_compensation=0.0)
    free, f, obs = auv_at_rest(cfg.replace(launch_clearance=0.0), sonar_range=0.50)
    on, _, _ = auv_at_rest(cfg, sonar_range=0.50)
    row = on._core.state[0]
    row[K.S_CUR + KN.C_A11], row[K.S_CUR + KN.C_B1] = 100.0, 5.0
    assert on.act(obs)[0] >= 0.0 and free.act(obs)[0] < -0.1
    assert on._core.state[0, K.S_LAUNCH_OFF] == 0.0


@pytest.mark.parametrize("value", [1, "no", None])
def test_config_rejects_a_bad_launch_latch(value: object) -> None:
    with pytest.raises(ValueError, match="launch_latch") as err:
        DogWalkingConfig(launch_latch=value)
    assert "\n" not in str(err.value)


def test_the_latch_is_in_the_params_row() -> None:
    from dogwalk_policies.batched import auv_params
    for latch in (False, True):
        row, _ = auv_params(DogWalkingConfig(launch_latch=latch), CONTROL_DT, SAFE_AREA, True)
        assert row[K.U_LAUNCH_LATCH] == float(latch)
