"""D21, the current a flat wall beside the AUV shows (docs/controllers.md, Round 13): the fan's three
outer sectors on a side give the wall's line, and its normal distance closes at the sonar head's ground
velocity along the normal, across the heading, where D16's nearest return sees little.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env.layout import SONAR_SECTORS
from dogwalk_env.sensors import sonar_fan
from dogwalk_env.sonar_sectors import sector_of_beam
from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_core as KC
from dogwalk_policies import kernels_nav as KN
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.dog_walking import vehicle_config
from tests.helpers import CONTROL_DT, auv_at_rest

DT = CONTROL_DT
HFOV = math.radians(130.0)
NB = 64


def _sectors(dist: float, phi: float, far: float = 4.0, n_beams: int = NB) -> np.ndarray:
    """Each sector's nearest return of a flat wall at normal distance ``dist`` (m) from the sonar head,
    its normal at bearing ``phi`` (rad), over the fan's beams as the env casts them (4 m: nothing)."""
    fan = sonar_fan(n_beams, HFOV)
    out = np.full(SONAR_SECTORS, far)
    for i in range(n_beams):
        c = fan[i] * math.cos(phi) + fan[n_beams + i] * math.sin(phi)  # cos(beam - normal)
        if c > 1e-9:
            k = sector_of_beam(i, n_beams, SONAR_SECTORS)
            out[k] = min(out[k], dist / c, far)
    return out


def test_edge_beams_are_the_envs() -> None:
    """The bearings D21 reads are those of the env's own beams at each sector's edge on its side."""
    fan = sonar_fan(NB, HFOV)
    bearing = np.arctan2(fan[NB:], fan[:NB])
    for k, outer in ((8, True), (7, True), (6, True), (0, False), (1, False), (2, False)):
        beams = [i for i in range(NB) if sector_of_beam(i, NB, SONAR_SECTORS) == k]
        want = bearing[max(beams) if outer else min(beams)]
        assert KN.edge_bearing(k, outer, NB, HFOV, SONAR_SECTORS) == pytest.approx(want, abs=1e-12)
    assert KN.edge_bearing(8, True, NB, HFOV, SONAR_SECTORS) == pytest.approx(HFOV / 2)


def _run(side: float, c_across: float, v_water: float, n: int = 120, yaw_rate: float = 0.0,
         off: tuple[int, float] = (2, 0.0), slope: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Steps wall_update for a wall on ``side`` (+1 left) at 1.6 m, the AUV swaying at ``v_water`` (m/s
    through the water, toward +y) in a current ``c_across`` across its heading (+y), turning at
    ``yaw_rate``; ``off`` = (j, m) moves the side's j-th sector from the fan's edge (0-2) off the wall's line;
    ``slope``: D26's rate (else the window's ends). Returns (the fit's
    sums: A11, A12, A22, B1, B2, readings; the last body-frame estimate from them)."""
    cur = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    old = np.zeros(2 * KN.WALL_SIDE)
    y, psi = 0.0, 0.0  # the hull's centre (m, +y left of where it started) and its heading
    for _ in range(n):
        for _ in range(100):  # the kinematics, worked out here: through the water in the body, plus the current
            y += DT / 100 * (math.cos(psi) * v_water + c_across)
            psi += DT / 100 * yaw_rate
        cur[KN.C_PSI] = psi
        # the wall y = side * 1.6 seen from the sonar head (SONAR_X ahead of the centre): its normal at
        # bearing side * pi/2 - psi in the body
        dist = 1.6 - side * (y + KC.SONAR_X * math.sin(psi))
        sec = _sectors(dist, side * math.pi / 2 - psi)
        sec[SONAR_SECTORS - 1 - off[0] if side > 0 else off[0]] += off[1]
        new = old.copy()
        KN.wall_update(old, new, cur, sec, NB, HFOV, 0.0, v_water, yaw_rate, DT, slope)
        old = new
    sums = cur[[KN.C_A11, KN.C_A12, KN.C_A22, KN.C_B1, KN.C_B2, KN.C_READINGS]]
    return sums, np.array(KN.current_fit(cur, 1e-6, 0.0, 0.0))


@pytest.mark.parametrize("slope", [True, False])
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_side_wall_shows_the_current_across_the_heading(side: float, slope: bool) -> None:
    """Swaying at 0.05 m/s toward the wall in a 0.04 m/s current across the heading, the normal distance
    closes at 0.09 m/s: the readings are along the normal (across the heading), and the fit's across
    part is the current (its along part stays unknown: the sums there are zero); a steady rate, so D26's
    slope and the window's ends read it alike."""
    sums, est = _run(side, 0.04, 0.05 * side, slope=slope)
    a11, a12, a22, b1, b2, n_read = sums
    assert n_read == 120 - KN.CURRENT_WINDOW + 1
    assert a11 == pytest.approx(0.0, abs=1e-9) and a22 == pytest.approx(n_read)
    assert est[1] == pytest.approx(0.04, abs=1e-3)


def test_turning_beside_a_still_wall_is_no_current() -> None:
    """Turning at 0.05 rad/s (the wall's normal sweeping across the edge beams) in still water, at rest:
    the normal distance from the head changes only by the head's swing about the hull's centre, which its
    own gyro explains; the fit stays near no current."""
    sums, est = _run(1.0, 0.0, 0.0, n=100, yaw_rate=0.05)
    assert sums[5] > 0
    assert np.hypot(*est) < 2e-3


@pytest.mark.parametrize("off", [(2, -0.4), (1, -0.25)])
def test_a_return_off_the_line_is_not_a_wall(off: tuple[int, float]) -> None:
    """An obstacle in the third sector (its return 0.4 m nearer than the wall there: the chord turns
    off the wall) or the middle one (0.25 m nearer): not flat, no reading; nothing in the two outer
    sectors (4 m): none either."""
    sums, _ = _run(1.0, 0.04, 0.05, off=off)
    assert sums[5] == 0 and np.all(sums[:5] == 0.0)
    cur = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    old = np.zeros(2 * KN.WALL_SIDE)
    for _ in range(40):
        new = old.copy()
        KN.wall_update(old, new, cur, np.full(SONAR_SECTORS, 4.0), NB, HFOV, 0.2, 0.0, 0.0, DT, True)
        old = new
    assert cur[KN.C_READINGS] == 0


def test_a_wall_ahead_is_left_to_d16() -> None:
    """A wall square ahead (its normal inside the fan): the edge sectors' nearest returns are not their
    edge beams, so D21 reads nothing (D16's nearest return has it)."""
    cur = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    old = np.zeros(2 * KN.WALL_SIDE)
    for k in range(40):
        new = old.copy()
        KN.wall_update(old, new, cur, _sectors(2.0 - 0.01 * k, 0.0), NB, HFOV, 0.1, 0.0, 0.0, DT, True)
        old = new
    assert cur[KN.C_READINGS] == 0


def test_through_the_controller_only_when_on() -> None:
    """At rest beside a still wall on its left (the sectors read it), swaying toward it by its own command
    while the returns never close: with D21 the fit's across-heading sum fills (a current against the
    sway); off, only D16's readings (none: nothing ahead)."""
    cfg = DogWalkingConfig(memory_push=0.0, launch_clearance=0.0, sway_barrier=0.0, memory_range=0.0)
    on, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    off, _, _ = auv_at_rest(cfg.replace(current_walls=False), sonar_range=4.0)
    obs[f["sonar_sectors"]] = _sectors(1.6, math.pi / 2)
    obs[f["tag_pixel"]] = (-0.5, 0.0)  # the ASV's tag to one side: V u sways the AUV
    for _ in range(3 * KN.CURRENT_WINDOW):
        on.act(obs)
        off.act(obs)
    assert on._core.state[0, K.S_CUR + KN.C_READINGS] > 0
    assert on._core.state[0, K.S_CUR + KN.C_A22] > 0.5 * on._core.state[0, K.S_CUR + KN.C_READINGS]
    assert off._core.state[0, K.S_CUR + KN.C_READINGS] == 0


def test_through_the_controller_the_slope_reads_a_noisy_still_wall_steadier() -> None:
    """At rest beside a still wall on its left whose returns carry 0.03 m of range noise: both of D26's
    rates take readings (the same count), and the slope's scatter about no current is well under the
    window's ends' (in theory about 1 / 1.9 in rms; the mean square under half)."""
    cfg = DogWalkingConfig(memory_push=0.0, launch_clearance=0.0, sway_barrier=0.0, memory_range=0.0)
    base = _sectors(1.6, math.pi / 2)
    mean_square, readings = {}, {}
    for rate in ("slope", "ends"):
        ctl, f, obs = auv_at_rest(cfg.replace(current_rate=rate), sonar_range=4.0)
        rng = np.random.default_rng(3)
        for _ in range(8 * KN.CURRENT_WINDOW):
            obs[f["sonar_sectors"]] = np.where(base < 4.0, base + rng.normal(0.0, 0.03, base.shape), base)
            ctl.act(obs)
        st = ctl._core.state[0, K.S_CUR:]
        readings[rate] = st[KN.C_READINGS]
        mean_square[rate] = st[KN.C_MM] / st[KN.C_READINGS]
    assert readings["slope"] == readings["ends"] > 0
    assert mean_square["slope"] < 0.5 * mean_square["ends"]


def test_state_and_params() -> None:
    """D21's slots follow D16's ring; its switch and the beam count are in the params row; defaults."""
    names = K.AUV_STATE
    assert K.S_WALL == names.index("wall_0") == K.S_CUR + KN.C_RING + KN.CURRENT_WINDOW
    assert K.AUV_BUF == K.S_WALL + 2 * KN.WALL_SIDE
    cfg = DogWalkingConfig()
    assert (cfg.current_walls, cfg.sonar_beams, cfg.match_vehicle) == (True, 64, True)
    from dogwalk_policies.batched import auv_params
    from tests.helpers import SAFE_AREA
    row, _ = auv_params(cfg.replace(current_walls=False, sonar_beams=32), DT, SAFE_AREA, True)
    assert (row[K.U_CUR_WALLS], row[K.U_BEAMS]) == (0.0, 32.0)
    assert cfg.current_rate == "slope" and auv_params(cfg, DT, SAFE_AREA, True)[0][K.U_CUR_SLOPE] == 1.0
    assert auv_params(cfg.replace(current_rate="ends"), DT, SAFE_AREA, True)[0][K.U_CUR_SLOPE] == 0.0


@pytest.mark.parametrize("field,value", [("current_walls", 1), ("match_vehicle", "yes"), ("sonar_beams", 1),
                                         ("sonar_beams", 64.0), ("sonar_beams", True), ("current_rate", "median"),
                                         ("current_rate", True)])
def test_config_rejects_bad_values_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field) as err:
        DogWalkingConfig(**{field: value})
    assert "\n" not in str(err.value)


def test_the_vehicle_gives_the_beam_count_unless_told_not_to() -> None:
    """vehicle_config copies the env's sonar_beams and aperture (the sectors' edge beams depend on
    them); with match_vehicle=False the config is left as given, under any preset."""
    env = dogwalk_env.parallel_env(scenario="case1", sonar_beams=48, sonar_hfov_deg=120.0)
    matched = vehicle_config(env, DogWalkingConfig())
    assert (matched.sonar_beams, matched.sonar_hfov) == (48, pytest.approx(math.radians(120.0)))
    assert vehicle_config(dogwalk_env.parallel_env(scenario="case1"), DogWalkingConfig()).sonar_hfov == \
        DogWalkingConfig().sonar_hfov  # the default fan: the same bits
    as_given = DogWalkingConfig(match_vehicle=False, current_prior=20.0)
    assert vehicle_config(env, as_given) == as_given
    ideal = dogwalk_env.parallel_env(scenario="case1", preset="ideal")
    assert vehicle_config(ideal, as_given) == as_given
    assert vehicle_config(ideal, DogWalkingConfig()).dead_reckoning == "command"


def _walk(psi0: float, u: float, v: float, c: tuple[float, float], yaw_rate: float, n: int,
          wall_jump: tuple[int, float, float] | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Steps wall_update beside the wall y = 1.6 (left) for an AUV starting at heading ``psi0`` in the tank,
    moving at (u, v) through the water (body) in a current ``c`` (tank frame), turning at ``yaw_rate``;
    its gyro's frame starts at ``psi0``. ``wall_jump`` = (step, distance offset m, normal turn rad): from
    that step the wall seen moves (another surface). Returns (the wall slots, the fit's slots, heading)."""
    cur = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    old = np.zeros(2 * KN.WALL_SIDE)
    y, psi = 0.0, psi0
    for k in range(n):
        for _ in range(100):
            y += DT / 100 * (math.sin(psi) * u + math.cos(psi) * v + c[1])
            psi += DT / 100 * yaw_rate
        cur[KN.C_PSI] = psi - psi0
        off, turn = (wall_jump[1], wall_jump[2]) if wall_jump is not None and k >= wall_jump[0] else (0.0, 0.0)
        dist = 1.6 + off - (y + KC.SONAR_X * math.sin(psi))
        new = old.copy()
        KN.wall_update(old, new, cur, _sectors(dist, math.pi / 2 - psi + turn), NB, HFOV, u, v, yaw_rate, DT, True)
        old = new
    return old, cur, psi


def test_surging_at_an_angle_to_the_wall_and_turning_in_a_current() -> None:
    """Surging at 0.3 m/s at 0.35 rad toward the wall (its normal at 70 deg, just outside the fan), turning
    away from it at 0.06 rad/s (to 111 deg), in a current of 0.04 m/s toward the wall: the fit (kept in the gyro's
    frame, turned into the body) has the current's part along the wall's normal; the surge's own closing
    is explained by D8's model velocity."""
    psi0, c = 0.35, (0.0, 0.04)
    _, cur, psi = _walk(psi0, 0.3, 0.0, c, -0.06, 120)
    assert cur[KN.C_READINGS] > 50
    a11, a12, a22 = cur[KN.C_A11], cur[KN.C_A12], cur[KN.C_A22]
    assert a11 * a22 - a12 * a12 < 1e-6 * (a11 + a22) ** 2  # one wall, one direction in the gyro's frame
    est = np.array(KN.current_fit(cur, 1e-3, 0.0, 0.0))  # body frame
    normal = np.array([math.cos(math.pi / 2 - psi), math.sin(math.pi / 2 - psi)])  # the wall's, in the body
    truth = np.array([math.cos(psi) * c[0] + math.sin(psi) * c[1], -math.sin(psi) * c[0] + math.cos(psi) * c[1]])
    assert est @ normal == pytest.approx(truth @ normal, abs=2e-3)


@pytest.mark.parametrize("jump", [(60, 0.5, 0.0), (60, 0.0, -0.4)])
def test_another_surface_starts_the_window_again(jump: tuple[int, float, float]) -> None:
    """The wall seen jumping 0.5 m farther (the range gate) or turning 0.4 rad (more than WALL_TURN)
    at step 60 (its normal still outside the fan): the window restarts there, so no reading spans the two
    surfaces."""
    n = 60 + KN.CURRENT_WINDOW - 1
    walls, cur, _ = _walk(0.0, 0.0, 0.0, (0.0, 0.0), 0.0, n, wall_jump=jump)
    assert walls[KN.W_N] == KN.CURRENT_WINDOW - 1  # counting again from the jump: not yet a full window
    steady, _, _ = _walk(0.0, 0.0, 0.0, (0.0, 0.0), 0.0, n)
    assert steady[KN.W_N] == KN.CURRENT_WINDOW


def test_the_controller_refits_with_the_walls_readings() -> None:
    """Through the controller the estimate after a step is the fit of all the sums, the walls' included
    (not the fit before D21 added its readings)."""
    cfg = DogWalkingConfig(memory_push=0.0, launch_clearance=0.0, sway_barrier=0.0, memory_range=0.0,
                           current_floor=0.0, current_z=0.0)
    ctrl, f, obs = auv_at_rest(cfg, sonar_range=4.0)
    obs[f["sonar_sectors"]] = _sectors(1.6, math.pi / 2)
    obs[f["tag_pixel"]] = (-0.5, 0.0)
    for _ in range(2 * KN.CURRENT_WINDOW):
        ctrl.act(obs)
    row = ctrl._core.state[0, K.S_CUR:K.S_CUR + KN.C_RING].copy()
    assert row[KN.C_READINGS] > 0
    want = KN.current_fit(row.copy(), cfg.current_prior, 0.0, 0.0)
    assert (row[KN.C_CX], row[KN.C_CY]) == pytest.approx(want, abs=1e-12) and abs(want[1]) > 1e-3


def _readings(n: int, wall: callable, u: float = 0.0, rng: np.random.Generator | None = None,
              noise: float = 0.0) -> list[float]:
    """Each step's D21 reading (m/s along the wall's normal, positive toward it; a step without one: no
    entry) for an AUV at heading 0 surging at ``u`` (m/s) in still water beside the wall ``wall(k, x)`` =
    (normal distance from the sonar head m, normal bearing rad) at step k with the hull's centre at x, the
    sectors' returns with Gaussian range noise ``noise`` (m) from ``rng``. The reading is the step's
    change of the fit's sums projected on the wall's known normal (the sums alone cannot tell e, m from
    -e, -m)."""
    cur = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    old = np.zeros(2 * KN.WALL_SIDE)
    out, x = [], 0.0
    for k in range(n):
        x += u * DT
        dist, phi = wall(k, x)
        sec = _sectors(dist, phi)
        if rng is not None:
            sec = np.minimum(sec + rng.normal(0.0, noise, sec.shape), 4.0)
        before = cur[[KN.C_B1, KN.C_B2, KN.C_READINGS]].copy()
        new = old.copy()
        KN.wall_update(old, new, cur, sec, NB, HFOV, u, 0.0, 0.0, DT, True)
        old = new
        if cur[KN.C_READINGS] > before[2]:  # m e added to B: m = dB . e for the wall's unit normal e
            out.append((cur[KN.C_B1] - before[0]) * math.cos(phi) + (cur[KN.C_B2] - before[1]) * math.sin(phi))
    return out


def _still_wall(k: int, x: float) -> tuple[float, float]:
    return 1.6, math.pi / 2


def test_a_window_reads_along_its_latest_normal() -> None:
    """Beside a still wall, at rest, the smoothed normal set 0.1 rad off once the window is full: the
    window's wall points are read along that one normal, so no current shows (Round 14; read as ranges
    along each step's own normal, the settling normal's turn showed as one)."""
    cur = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    old = np.zeros(2 * KN.WALL_SIDE)
    sec = _sectors(1.6, math.pi / 2)
    for _ in range(KN.CURRENT_WINDOW):
        new = old.copy()
        KN.wall_update(old, new, cur, sec, NB, HFOV, 0.0, 0.0, 0.0, DT, True)
        old = new
    assert cur[KN.C_READINGS] == 1
    old[KN.W_PHI] += 0.1  # the smoothed normal off (within WALL_TURN): the next reading is along it
    b_before = cur[[KN.C_B1, KN.C_B2]].copy()
    new = old.copy()
    KN.wall_update(old, new, cur, sec, NB, HFOV, 0.0, 0.0, 0.0, DT, True)
    assert cur[KN.C_READINGS] == 2
    assert cur[[KN.C_B1, KN.C_B2]] == pytest.approx(b_before, abs=1e-12)


def test_a_range_gate_restart_reads_the_new_wall_only() -> None:
    """The wall seen jumping 0.5 m farther and turning 0.12 rad (within WALL_TURN: the range gate
    restarts the window) at step 40, at rest in still water: every reading, before and after, is no
    current (no window spans the two walls; which normal the new window is read along shows only in
    motion, the next test)."""
    reads = _readings(40 + 3 * KN.CURRENT_WINDOW,
                      lambda k, x: (1.6, math.pi / 2) if k < 40 else (2.1, math.pi / 2 - 0.12))
    assert len(reads) == (40 - KN.CURRENT_WINDOW + 1) + (2 * KN.CURRENT_WINDOW + 1)
    assert max(abs(m) for m in reads) < 1e-9


def test_surging_past_a_restart_reads_no_current() -> None:
    """Surging at 0.3 m/s along a still wall, then (step 40) along another 0.5 m farther and turned 0.12
    rad, fixed in the tank (the range gate restarts the window): every reading, before and after, is no
    current. The new window is read along the new wall's normal, taken at the restart (kept from the old
    wall, the sliding wall point would show as about 0.004 m/s)."""
    def wall(k: int, x: float) -> tuple[float, float]:
        if k < 40:
            return 1.6, math.pi / 2
        turned = math.pi / 2 - 0.12  # the second wall passes through (x at step 40 + SONAR_X, 2.1)
        x40 = 41 * 0.3 * DT
        return (x40 - x) * math.cos(turned) + 2.1 * math.sin(turned), turned
    reads = _readings(40 + 3 * KN.CURRENT_WINDOW, wall, u=0.3)
    assert len(reads) > 2 * KN.CURRENT_WINDOW
    assert max(abs(m) for m in reads) < 1e-9


def test_under_the_sonars_range_noise_a_wall_still_reads() -> None:
    """With the env's sonar range noise (0.03 m) on every sector, a still wall beside the AUV at rest
    still gives readings on most steps (the long chord, from the outermost to the third sector's edge
    return, keeps its normal steady enough; Round 14; the short one did not), and they average to no
    current within their scatter."""
    rng = np.random.default_rng(0)
    n = 400
    reads = np.array(_readings(n, _still_wall, rng=rng, noise=0.03))
    assert len(reads) > 0.5 * n
    assert abs(reads.mean()) < 3.0 * reads.std() / math.sqrt(len(reads) / KN.CURRENT_WINDOW) + 1e-3
    assert reads.std() < 0.05


@pytest.mark.parametrize("off,restart", [(0.1, False), (0.2, False), (0.4, True)])
def test_a_normal_turned_past_wall_turn_is_another_wall(off: float, restart: bool) -> None:
    """At rest beside a still wall with a full window, the smoothed normal set ``off`` rad from the one
    the sectors show (the points themselves unmoved, so the range gate sees nothing): within WALL_TURN
    the window goes on, past it a new wall's window starts at the normal now seen."""
    old = np.zeros(2 * KN.WALL_SIDE)
    cur = np.zeros(KN.C_RING + KN.CURRENT_WINDOW)
    sec = _sectors(1.6, math.pi / 2)
    for _ in range(KN.CURRENT_WINDOW):
        new = old.copy()
        KN.wall_update(old, new, cur, sec, NB, HFOV, 0.0, 0.0, 0.0, DT, True)
        old = new
    old[KN.W_PHI] += off
    new = old.copy()
    KN.wall_update(old, new, cur, sec, NB, HFOV, 0.0, 0.0, 0.0, DT, True)
    assert new[KN.W_N] == (1 if restart else KN.CURRENT_WINDOW)
    if restart:
        assert new[KN.W_PHI] == pytest.approx(math.pi / 2, abs=1e-9)
