"""Unit tests of each mechanism of the paper's controllers (Section V), and decentralisation."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

import dogwalk_env
from dogwalk_baselines.ibvs import make_ibvs
from dogwalk_policies.blocks import (
    AVOID_ACTIVE,
    AVOID_HOLD,
    AVOID_OFF,
    ZONE_INTEGRATION,
    ZONE_LOST,
    ZONE_SAFE,
    LambdaDetector,
    LevelTwoIndicator,
    PathFollower,
    VisualConnection,
    AvoidanceMemory,
    WeightingTimer,
    classify_zone,
    depth_attitude_hold,
    held_repulsion,
    obstacle_repulsion,
    visual_axis,
)
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import ASVController, AUVController, make_dog_walking

DT = 0.1
SAFE = (0.375, 100.0 / 240.0)


# ----------------------------------------------------------------------------------------- config
def test_config_defaults_hold_paper_values() -> None:
    cfg = DogWalkingConfig()
    assert cfg.t_o == 4.0 and cfg.weighting_rate_hz == 1.0 and cfg.lam0 == 1 and cfg.depth_ref == 1.5
    assert 0.0 < cfg.beta < 1.0
    # P u^S_max = V u^S_max (balanced weights, Sec. V-A) and O u^U saturates at V u^U's Xi_max.
    assert cfg.asv_xi_max == (cfg.p_max, cfg.p_max)
    assert cfg.o_max == cfg.auv_xi_max


@pytest.mark.parametrize("field,value", [("beta", 1.0), ("beta", 0.0), ("t_o", -1.0), ("lam0", 0),
                                         ("weighting_mode", "x"), ("asv_xi_max", (0.5, 2.0)), ("alpha", float("nan")),
                                         ("avoid_hold", -1.0), ("d_hold", 0.5)])
def test_config_rejects_bad_values_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        DogWalkingConfig(**{field: value})


def test_config_is_frozen_and_keyword_only() -> None:
    cfg = DogWalkingConfig()
    with pytest.raises(AttributeError):
        cfg.beta = 0.5  # type: ignore[misc]
    with pytest.raises(TypeError):
        DogWalkingConfig(0.5)  # type: ignore[misc]


# ------------------------------------------------------------------------------------------ zones
def test_zone_classification() -> None:
    assert classify_zone(0.0, 0.0, True, SAFE) == ZONE_SAFE
    assert classify_zone(0.37, -0.41, True, SAFE) == ZONE_SAFE
    assert classify_zone(0.38, 0.0, True, SAFE) == ZONE_INTEGRATION
    assert classify_zone(0.0, -0.42, True, SAFE) == ZONE_INTEGRATION
    assert classify_zone(0.0, 0.0, False, SAFE) == ZONE_LOST


# ------------------------------------------------------------------------------- visual connection
def test_visual_axis_saturates_at_xi_max_in_integration_area() -> None:
    xi = 0.5
    for e in (0.376, 0.5, 0.8, 1.0):
        assert visual_axis(e, 0.375, xi) == xi
        assert visual_axis(-e, 0.375, xi) == -xi
    # Linear inside Omega_S, reaching rho * Xi_max at the edge.
    assert visual_axis(0.1875, 0.375, xi, rho=1.0) == pytest.approx(0.25)
    assert visual_axis(0.375, 0.375, xi, rho=0.6) == pytest.approx(0.3)
    assert visual_axis(0.0, 0.375, xi) == 0.0


def test_visual_connection_moves_each_robot_toward_the_tag() -> None:
    asv = VisualConnection("down", SAFE, (0.5, 0.5), 0.0, 0.1, 0.05, DT)
    auv = VisualConnection("up", SAFE, (0.5, 0.5), 0.0, 0.1, 0.05, DT)
    # ASV camera: +x_n = starboard, so the ASV sways right (negative); +y_n = aft, so it backs up.
    surge, sway, _ = asv.command(0.9, 0.9, True, 0.0)
    assert (surge, sway) == (-0.5, -0.5)
    # AUV camera: +x_n = the AUV's left, so the AUV sways left (positive); -y_n = ahead: forward.
    surge, sway, _ = auv.command(0.9, -0.9, True, 0.0)
    assert (surge, sway) == (0.5, 0.5)
    # Yaw alignment with the other robot's heading, capped.
    assert auv.command(0.0, 0.0, True, 1.0)[2] == pytest.approx(0.05)
    assert auv.command(0.0, 0.0, True, -0.2)[2] == pytest.approx(-0.02)
    # A lost tag holds the last translation command and stops the yaw alignment.
    auv.command(0.9, -0.9, True, 0.3)
    assert auv.command(0.0, 0.0, False, 0.0) == (0.5, 0.5, 0.0)


# ------------------------------------------------------------------------------- path following
def test_path_follower_heads_for_the_waypoint_and_saturates() -> None:
    pf = PathFollower(kp=1.0, kd=0.0, p_max=0.5, yaw_kp=0.5, yaw_max=0.1, heading="waypoint")
    surge, sway, yaw = pf.command(3.0, 0.2, 0.0, 0.0, 1.0, 2.0, 0.0)
    assert surge == 0.5 and sway == pytest.approx(0.2) and yaw == pytest.approx(0.5 * math.atan2(0.2, 3.0))
    surge, sway, _ = pf.command(-2.0, -2.0, 0.0, 0.0, 1.0, 2.0, 0.0)
    assert (surge, sway) == (-0.5, -0.5)


def test_path_follower_segment_heading_follows_the_new_segment() -> None:
    pf = PathFollower(kp=1.0, kd=0.0, p_max=0.5, yaw_kp=0.5, yaw_max=1.0, heading="segment")
    pf.command(5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # segment (0,0) -> (5,0): heading 0
    assert pf.heading_ref == pytest.approx(0.0)
    pf.command(0.0, -3.0, 0.0, 0.0, 5.0, 3.0, 0.0)  # new waypoint (5, 0) from (5, 3): heading -y
    assert pf.heading_ref == pytest.approx(0.0)  # segment start is the old waypoint (5, 0) -> still 0
    pf.command(0.0, -3.0, 0.0, 0.0, 5.0, 0.0, 0.0)  # waypoint moved to (5, -3): segment (5,0)->(5,-3)
    assert pf.heading_ref == pytest.approx(-math.pi / 2)


def test_segment_path_follower_is_laterally_stiff() -> None:
    """Tracking the planned segment (Groves 2019): the heading stays on the segment when the ASV is
    pulled off it, so the body lateral error is the cross-track error, corrected at path_kp per metre
    whatever the along-track distance. Facing the waypoint instead zeroes the lateral error (compliant)."""
    for along in (1.0, 3.0):
        stiff = PathFollower(kp=2.0, kd=0.0, p_max=0.5, yaw_kp=0.5, yaw_max=0.1, heading="segment")
        stiff.command(along + 0.5, 0.0, 0.0, 0.0, 0.5, 2.0, 0.0)  # on the line y = 2, heading +x
        # Pulled 0.2 m left of the line: waypoint 0.2 m to the right, heading held along +x.
        surge, sway, yaw = stiff.command(along, -0.2, 0.0, 0.0, 1.0, 2.2, 0.0)
        assert sway == pytest.approx(-0.4) and surge == 0.5
        assert stiff.heading_ref == pytest.approx(0.0) and yaw == pytest.approx(0.0)
    compliant = PathFollower(kp=2.0, kd=0.0, p_max=0.5, yaw_kp=0.5, yaw_max=1.0, heading="waypoint")
    compliant.command(3.0, -0.2, 0.0, 0.0, 1.0, 2.2, 0.0)
    assert compliant.heading_ref == pytest.approx(math.atan2(-0.2, 3.0))  # turns to face it instead


def test_depth_attitude_hold_signs() -> None:
    heave, roll, pitch = depth_attitude_hold(2.0, 0.1, -0.1, 1.5, 2.0, 1.0)
    assert heave > 0  # too deep -> up (+heave)
    assert roll == pytest.approx(-0.1) and pitch == pytest.approx(0.1)
    assert depth_attitude_hold(1.5, 0.0, 0.0, 1.5, 2.0, 1.0) == (0.0, 0.0, 0.0)


# ----------------------------------------------------------------------------------------- Level 1
def test_obstacle_repulsion_signs_per_errata_1_and_2() -> None:
    surge, sway = obstacle_repulsion(0.5, 0.6, 0.1, (0.5, 0.5), 1.0)
    assert surge == pytest.approx(-0.2) and sway == pytest.approx(0.2)  # back, and left for lambda = +1
    surge, sway = obstacle_repulsion(0.5, 0.6, 0.1, (0.5, 0.5), -1.0)
    assert surge == pytest.approx(-0.2) and sway == pytest.approx(-0.2)  # right for lambda = -1
    assert obstacle_repulsion(0.1, 0.6, 0.4, (0.5, 0.3), 1.0) == (-0.5, 0.3)  # min{alpha/d, Xi_max}
    assert obstacle_repulsion(0.61, 0.6, 0.4, (0.5, 0.5), 1.0) == (0.0, 0.0)  # beyond d^U_S


def test_avoidance_memory_holds_after_the_obstacle_leaves_the_sonar() -> None:
    d_s, d_hold, t_hold = 0.6, 1.0, 2.0
    mem = AvoidanceMemory(t_hold, d_hold, DT)
    # A return within d_hold does not engage the memory before the repulsion has fired.
    assert all(mem.update(0.8, d_s) == AVOID_OFF for _ in range(30))
    assert mem.update(0.55, d_s) == AVOID_ACTIVE  # eq. (4)
    # Sliding past: the return stays within d_hold, the memory stays engaged however long that takes.
    assert all(mem.update(0.8, d_s) == AVOID_HOLD for _ in range(100))
    # Abeam, out of the sonar's view (the next return is a far wall): held for exactly t_hold.
    states = [mem.update(3.0, d_s) for _ in range(40)]
    n = round(t_hold / DT)
    assert states[:n] == [AVOID_HOLD] * n and set(states[n:]) == {AVOID_OFF}
    # Once released, a return within d_hold no longer re-engages it.
    assert mem.update(0.8, d_s) == AVOID_OFF
    # t_hold = 0 and d_hold = d_S: eq. (4) alone.
    bare = AvoidanceMemory(0.0, d_s, DT)
    assert [bare.update(d, d_s) for d in (0.5, 0.7, 0.5, 3.0)] == [AVOID_ACTIVE, AVOID_OFF, AVOID_ACTIVE, AVOID_OFF]


def test_held_repulsion_is_lateral_only_and_saturated() -> None:
    assert held_repulsion((0.5, 0.4), 1.0) == (0.0, 0.4)
    assert held_repulsion((0.5, 0.4), -1.0) == (0.0, -0.4)


@pytest.mark.parametrize("lam0", [1, -1])
def test_auv_controller_keeps_avoiding_while_the_obstacle_is_abeam(lam0: int) -> None:
    env = dogwalk_env.parallel_env(scenario="case1")
    f = env.observation_fields("auv")
    cfg = DogWalkingConfig(lam0=lam0, avoid_hold=1.0, reverse_room=0.0)  # D13 would stop the backing at rest
    auv = AUVController(f, DT, SAFE, cfg)
    obs = np.zeros(env.observation_space("auv").shape, dtype=np.float32)
    obs[f["tag_detected"]] = 1.0  # ASV tag centred: V u^U = 0
    obs[f["depth"]] = cfg.depth_ref
    obs[f["sonar_sectors"]] = env.config.sonar_max_range  # nothing in any sector (0 m is below the sonar's r_min)

    def act(d_o: float) -> np.ndarray:
        obs[f["sonar_range"]] = d_o
        return auv.act(obs)

    a = act(0.4)  # active: back off and sway to lambda's side, both saturated (alpha / d > Xi_max)
    assert a[0] == pytest.approx(-cfg.o_max[0]) and a[1] == pytest.approx(lam0 * cfg.o_max[1])
    assert auv.record.level == 1 and auv.record.avoiding
    for _ in range(10):  # abeam: no surge term, the lateral avoidance held
        a = act(4.0)
        assert a[0] == pytest.approx(0.0) and a[1] == pytest.approx(lam0 * cfg.o_max[1])
        assert auv.record.avoiding and auv.record.extra["hold"] == 1.0
    a = act(4.0)  # t_hold = 1 s is over
    assert a[0] == a[1] == 0.0 and not auv.record.avoiding and auv.record.level == 0


@pytest.mark.parametrize("mode", ["window", "counter"])
def test_weighting_timer_enters_holds_and_releases(mode: str) -> None:
    t_o, n_o = 4.0, 40
    timer = WeightingTimer(t_o, DT, 1.0, mode)
    states = [timer.update(ZONE_INTEGRATION) for _ in range(n_o + 10)]
    # Evaluated at 1 Hz: not before t_o, on at the first evaluation with t_o in Omega_I.
    assert not any(states[: n_o - 1])
    assert states[n_o - 1] and all(states[n_o - 1:])
    # A lost tag keeps the last zone: the weighting holds.
    assert all(timer.update(ZONE_LOST) for _ in range(30))
    # Back in Omega_S: released at the next 1 Hz evaluation, and stays off.
    after = [timer.update(ZONE_SAFE) for _ in range(30)]
    first_off = after.index(False)
    assert first_off < 10 and not any(after[first_off:])


@pytest.mark.parametrize("t_o", [3.85, 4.04, 4.4])
def test_weighting_timer_window_engages_for_a_t_o_between_two_steps(t_o: float) -> None:
    # The window holds round(t_o / dt) samples; it used to be compared with the unrounded t_o, so a t_o
    # rounded down (3.85 s -> 38 slots, 4.04 -> 40, 4.4 -> 44 in float) could never be reached.
    timer = WeightingTimer(t_o, DT, 1.0, "window")
    assert any(timer.update(ZONE_INTEGRATION) for _ in range(100))
    assert timer.t_o == pytest.approx(timer.n_window * DT)


def test_weighting_timer_window_needs_the_whole_window_in_integration() -> None:
    timer = WeightingTimer(4.0, DT, 1.0, "window")
    pattern = ([ZONE_INTEGRATION] * 35 + [ZONE_SAFE]) * 4  # never 4 s in a row
    assert not any(timer.update(z) for z in pattern)


# ----------------------------------------------------------------------------------------- Level 2
@pytest.mark.parametrize("d_w,expected_sign", [(0.8, 1.0), (-0.8, -1.0)])
def test_algorithm_i_turns_away_from_the_nearest_wall(d_w: float, expected_sign: float) -> None:
    ind = LevelTwoIndicator(d_wall_safe=1.2, turn_rate=0.6, t_1=1.0, cooldown=5.0, dt=DT)
    out = [ind.step(d_w, True) for _ in range(10)]
    # d_W > 0: wall on the right -> +yaw (CCW, left); d_W < 0: wall on the left -> -yaw (docs/paper.md R4).
    assert out == [expected_sign * 0.6] * 10
    assert ind.mu == expected_sign
    # Then the cooldown: no turn for 5 s although the conditions still hold.
    assert all(ind.step(d_w, True) == 0.0 for _ in range(50))
    assert ind.step(d_w, True) == expected_sign * 0.6


def test_algorithm_i_needs_a_near_wall_and_the_tag_in_integration() -> None:
    ind = LevelTwoIndicator(d_wall_safe=1.2, turn_rate=0.6, t_1=1.0, cooldown=0.0, dt=DT)
    assert all(ind.step(-0.8, False) == 0.0 for _ in range(20))  # tag in Omega_S
    assert all(ind.step(-1.5, True) == 0.0 for _ in range(20))  # wall far
    assert ind.fired == 0


def _turn(det: LambdaDetector, rate: float, steps: int, yaw0: float = 0.0) -> float:
    yaw = yaw0
    for _ in range(steps):
        yaw += rate * DT
        det.update(yaw, True)
    return yaw


@pytest.mark.parametrize("lam0,rate,expected", [(1, -0.5, -1.0), (-1, 0.5, 1.0), (1, 0.5, 1.0)])
def test_lambda_detector_reads_the_turn_direction(lam0: int, rate: float, expected: float) -> None:
    det = LambdaDetector(t_1=1.0, threshold=0.3, dt=DT, lam0=lam0)
    for _ in range(15):
        det.update(0.0, True)
    _turn(det, rate, 10)  # 0.5 rad in t_1 = 1 s
    assert det.lam == expected


def test_lambda_detector_ignores_slow_turns_and_lost_tags() -> None:
    det = LambdaDetector(t_1=1.0, threshold=0.3, dt=DT, lam0=1)
    _turn(det, -0.2, 100)  # 0.2 rad per t_1: below the threshold
    assert det.lam == 1.0
    det.reset()
    for k in range(60):  # a change seen only across a detection gap longer than t_1 is not a turn
        det.update(0.0 if k < 10 else -1.0, k < 10 or k > 25)
    assert det.lam == 1.0


# ------------------------------------------------------------------------------ decentralisation
class _Spy(np.ndarray):
    pass


def test_each_controller_receives_only_its_own_observation() -> None:
    env = dogwalk_env.parallel_env(scenario="case1")
    for factory in (make_dog_walking, make_ibvs):
        policy = factory(env)
        seen: dict[str, list[int]] = {"asv": [], "auv": []}
        for agent, c in policy.controllers.items():
            orig = c.act
            c.act = (lambda o, _a=agent, _f=orig: (seen[_a].append(id(o)), _f(o))[1])  # type: ignore[method-assign]
        obs, _ = env.reset(seed=0)
        policy.reset(0)
        for _ in range(20):
            ids = {a: id(obs[a]) for a in obs}
            actions = policy.act(obs)
            assert seen["asv"][-1] == ids["asv"] and seen["auv"][-1] == ids["auv"]
            assert actions["asv"].shape == (3,) and actions["auv"].shape == (6,)
            obs, *_ = env.step(actions)


def test_controllers_share_no_mutable_state_and_ignore_the_other_agent() -> None:
    env = dogwalk_env.parallel_env(scenario="case1")
    policy = make_dog_walking(env)
    a, u = policy.controllers["asv"], policy.controllers["auv"]
    ids_a = {id(v) for v in vars(a).values() if not isinstance(v, (int, float, str, bool, tuple))}
    ids_u = {id(v) for v in vars(u).values() if not isinstance(v, (int, float, str, bool, tuple))}
    assert not ids_a & ids_u
    assert isinstance(a, ASVController) and isinstance(u, AUVController)
    # The ASV's actions depend only on its own observation stream: garbage AUV observations change nothing.
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    stream = [obs["asv"]]
    for _ in range(30):
        obs, *_ = env.step({"asv": np.array([0.3, 0.0, 0.0]), "auv": np.zeros(6)})
        stream.append(obs["asv"])
    runs = []
    for trial in range(2):
        policy.reset(0)
        out = []
        for o in stream:
            other = rng.normal(size=env.observation_space("auv").shape).astype(np.float32)
            out.append(policy.act({"asv": o, "auv": other})["asv"])
        runs.append(np.array(out))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_factories_read_only_static_metadata() -> None:
    real = dogwalk_env.parallel_env(scenario="case1")
    stub = SimpleNamespace(
        observation_fields=real.observation_fields, config=real.config, action_space=real.action_space,
        possible_agents=real.possible_agents,
    )
    obs, _ = real.reset(seed=0)
    stream = [obs]
    for _ in range(40):
        obs, *_ = real.step({"asv": np.array([0.4, 0.1, 0.0]), "auv": np.array([0.3, -0.2, 0.0, 0.0, 0.0, 0.1])})
        stream.append(obs)
    for factory in (make_dog_walking, make_ibvs):
        from_stub, from_env = factory(stub), factory(real)
        from_stub.reset(0)
        from_env.reset(0)
        for o in stream:  # built from the metadata alone, it acts exactly as the one built from the env
            a, b = from_stub.act(o), from_env.act(o)
            for agent in ("asv", "auv"):
                assert a[agent].tobytes() == b[agent].tobytes()
        assert any(np.any(from_env.act(o)["asv"] != 0) for o in stream[:3])  # it does act


def test_records_after_act() -> None:
    env = dogwalk_env.parallel_env(scenario="case1", preset="ideal")  # honest: no frame delivered at t = 0
    policy = make_dog_walking(env)
    obs, _ = env.reset(seed=0)
    policy.reset(0)
    policy.act(obs)
    rec = policy.records()
    assert rec["asv"].level == 0 and rec["asv"].k_ratio == 1.0 and rec["asv"].zone == "safe"
    assert rec["auv"].lam == 1.0 and math.isnan(rec["asv"].lam) and math.isnan(rec["auv"].k_ratio)
