"""Issue 11: no ground truth in any onboard control loop under the "honest" preset.

The test perturbs the true linear velocity the physics integrates (two states equal but for nu's u, v, w)
and checks that neither robot's autopilot can tell: the thrusts it commands in the next substep, and
its integrators, come out bit for bit the same. Under "ideal" (the perfect velocity loop) they differ,
so the test can fail. Over a whole control step (test_no_truth_is_carried_from_one_substep_to_the_next)
the same holds for the pose and the ASV's velocity, which a substep could otherwise keep for the next.

What the onboard loops still read from the state, and why that is allowed (docs/model.md M9):
- the AUV's roll and pitch (eta) and its body rates p, q, r: its IMU (attitude envelope, g(eta), the
  roll, pitch and yaw loops, and their Coriolis terms);
- nothing of the AUV's heave rate w: its heave loop reads the depth's own rate, as its pressure sensor
  gives it (``heave_feedback="pressure"``, the default; docs/model.md M9), so a perturbed w changes
  nothing either. ``heave_feedback="w"`` keeps the ideal reading of w as an option
  (test_heave_from_pressure_cannot_tell_the_true_heave_rate);
- the thrusters' own actual thrust (the lag state): the physics of the thruster, not a reading;
- the held estimate in the state row's EST entries: the ASV's LiDAR-localisation velocity and the
  AUV's DVL reading, written by the sense step from noisy measurements (dogwalk_env.onboard).
Nothing else: without a DVL the AUV's surge and sway use its commanded speed as its belief. (The
integrator's choice between its planar, diagonal and dense loops looks at the state, but every loop
gives the same bits: test_dense_loop_matches_the_diagonal_loop_in_every_velocity_mode.)
The observations themselves (test_the_auv_s_observation_holds_no_position_heading_or_velocity): the
AUV's holds neither its position, its heading nor its velocity (but a DVL's reading when it carries one).
"""

from __future__ import annotations

import numpy as np
import pytest

import dogwalk_env
from dogwalk_env.engine.tank import PHYSICS_WORK, physics_step_into
from dogwalk_env.layout import ASV, AUV, EST, INTEGRAL, NU, STATE_DIM, THRUST
from dogwalk_env.physics import bluerov2_heavy, mallard, pack
from dogwalk_env.physics.actuation import (
    MODE_VELOCITY,
    MODE_VELOCITY_DVL,
    MODE_VELOCITY_ESTIMATE,
    MODE_VELOCITY_NO_DVL,
)
from dogwalk_env.physics.dense import substeps_dense
from dogwalk_env.physics.integrator import ROW_SIZE, substeps_row
from dogwalk_env.physics.vehicles import MAX_THRUSTERS, OFFSETS

COMMAND = np.array([0.6, -0.4, 0.3, 0.2, -0.3, 0.5])  # FRD, normalised


def _row(planar: bool) -> np.ndarray:
    """A moving vehicle's state row: some pose, velocity, thrust, integrators and onboard estimate."""
    rng = np.random.default_rng(4)
    st = np.zeros(ROW_SIZE)
    st[0:6] = [1.0, 2.0, 1.5, 0.05, -0.04, 0.3]
    st[6:12] = [0.2, -0.1, 0.05, 0.02, -0.03, 0.1]
    if planar:  # the ASV: heave, roll and pitch at rest
        st[[2, 3, 4, 8, 9, 10]] = 0.0
    st[12:12 + MAX_THRUSTERS] = rng.uniform(-5, 5, MAX_THRUSTERS)
    st[12 + MAX_THRUSTERS:12 + MAX_THRUSTERS + 6] = rng.uniform(-0.1, 0.1, 6)
    st[EST:EST + 3] = [0.15, -0.05, 0.08]
    return st


def _one_substep(p: np.ndarray, st: np.ndarray, mode: int, dense: bool,
                 current: tuple[float, float, float] = (0.05, -0.02, 0.0)) -> np.ndarray:
    """The state row after one substep from ``st`` in water moving at ``current``."""
    out = st.copy()
    if dense:
        substeps_dense(p, out, COMMAND, mode, 1, 0.01, np.array(current))
    else:
        substeps_row(p, out, COMMAND, mode, 1, 0.01, *current, np.empty(MAX_THRUSTERS))
    return out


def _written(row: np.ndarray) -> np.ndarray:
    """What the onboard loops wrote: the commanded thrusts (the thrusters' state) and the integrators."""
    return np.concatenate([row[THRUST:THRUST + MAX_THRUSTERS], row[INTEGRAL:INTEGRAL + 6]])


def _commanded(p: np.ndarray, mode: int, du: float, dv: float, dr: float = 0.0, dense: bool = False,
               planar: bool = False, dw: float = 0.0) -> np.ndarray:
    """Thrusts and integrators after one substep of a state whose true u, v (and w, r) are offset."""
    st = _row(planar)
    st[NU] += du
    st[NU + 1] += dv
    st[NU + 2] += dw
    st[NU + 5] += dr
    out = _one_substep(p, st, mode, dense)
    return _written(out)


@pytest.mark.parametrize(("vehicle", "mode", "perturb_r"), [
    ("asv", MODE_VELOCITY_ESTIMATE, True),  # the ASV reads u, v and r from its localisation
    ("auv", MODE_VELOCITY_NO_DVL, False),  # r is the AUV's gyro: a sensor it carries
    ("auv", MODE_VELOCITY_DVL, False),
])
@pytest.mark.parametrize("dense", [False, True])
@pytest.mark.parametrize("heave_feedback", ["pressure", "w"])
def test_onboard_loops_cannot_tell_the_true_velocity(vehicle: str, mode: int, perturb_r: bool, dense: bool,
                                                     heave_feedback: str) -> None:
    # The robots as the env packs them (honest): by default the heave loop on the pressure rate, so the
    # true w is perturbed too; with heave_feedback="w" the loop reads w by design and only u, v move.
    physics = dogwalk_env.parallel_env(scenario="case1", heave_feedback=heave_feedback)._physics
    p = physics.asv if vehicle == "asv" else physics.auv
    planar = vehicle == "asv"
    dr = 0.2 if perturb_r else 0.0
    dw = 0.1 if not planar and heave_feedback == "pressure" else 0.0
    base = _commanded(p, mode, 0.0, 0.0, dense=dense, planar=planar)
    moved = _commanded(p, mode, 0.3, -0.25, dr, dense=dense, planar=planar, dw=dw)
    assert base.tobytes() == moved.tobytes()
    # The ideal loop reads the true nu: the same perturbation changes its thrusts.
    ideal = _commanded(p, MODE_VELOCITY, 0.0, 0.0, dense=dense, planar=planar)
    ideal_moved = _commanded(p, MODE_VELOCITY, 0.3, -0.25, dr, dense=dense, planar=planar, dw=dw)
    assert not np.array_equal(ideal[:MAX_THRUSTERS], ideal_moved[:MAX_THRUSTERS])


@pytest.mark.parametrize("mode", [MODE_VELOCITY_NO_DVL, MODE_VELOCITY_DVL])
@pytest.mark.parametrize("dense", [False, True])
def test_heave_from_pressure_cannot_tell_the_true_heave_rate(mode: int, dense: bool) -> None:
    """With ``heave_from_pressure`` the heave loop reads the depth's rate, held in EST + 2 from the substep
    before: a perturbed true w changes no thrust and no integrator; the loop on w (``heave_feedback="w"``)
    sees it."""
    def commanded(p: np.ndarray, dw: float) -> np.ndarray:
        st = _row(False)
        st[NU + 2] += dw
        out = _one_substep(p, st, mode, dense)
        return _written(out)

    pressure = pack(bluerov2_heavy(t200=True, heave_from_pressure=True))
    assert commanded(pressure, 0.0).tobytes() == commanded(pressure, 0.1).tobytes()
    on_w = pack(bluerov2_heavy(t200=True))
    assert not np.array_equal(commanded(on_w, 0.0), commanded(on_w, 0.1))
    # What it holds for the next substep is the depth's change over this one, as a pressure sensor sees it.
    st = _row(False)
    out = _one_substep(pressure, st, mode, dense)
    assert out[EST + 2] == (out[2] - st[2]) / 0.01
    assert _one_substep(on_w, st, mode, dense)[EST + 2] == st[EST + 2]  # the loop on w leaves the slot alone


@pytest.mark.parametrize("mode", [MODE_VELOCITY_NO_DVL, MODE_VELOCITY_DVL])
@pytest.mark.parametrize("dense", [False, True])
def test_heave_from_pressure_takes_the_tilt_off_with_the_believed_u_v(mode: int, dense: bool) -> None:
    """Tilted and moving, the depth's rate is -u sin(theta) + v cos(theta) sin(phi) + w cos(theta) cos(phi):
    given a depth rate made with the u, v the robot believes (its commanded speed without a DVL, its
    reading with one), the loop on the pressure rate commands what the loop on w does, to rounding.
    Without the u, v terms (the depth rate over cos(theta) cos(phi) alone) it would read w tens of mm/s off."""
    st = _row(False)
    st[3], st[4] = 0.4, 0.3  # roll, pitch: well tilted, inside the +-60 deg envelope
    phi, theta, w = st[3], st[4], st[NU + 2]
    if mode == MODE_VELOCITY_NO_DVL:
        vmax = pack(bluerov2_heavy(t200=True))[OFFSETS["VMAX"]:OFFSETS["VMAX"] + 2]
        u_b, v_b = COMMAND[0] * vmax[0], COMMAND[1] * vmax[1]
    else:
        u_b, v_b = st[EST], st[EST + 1]
    st[EST + 2] = (-u_b * np.sin(theta) + v_b * np.cos(theta) * np.sin(phi)
                   + w * np.cos(theta) * np.cos(phi))
    # The first form's error, the tilt terms over cos(theta) cos(phi), is not small here.
    assert abs((-u_b * np.sin(theta) + v_b * np.cos(theta) * np.sin(phi)) / (np.cos(theta) * np.cos(phi))) > 0.02

    def commanded(p: np.ndarray) -> np.ndarray:
        out = _one_substep(p, st, mode, dense)
        return _written(out)

    on_pressure = commanded(pack(bluerov2_heavy(t200=True, heave_from_pressure=True)))
    on_w = commanded(pack(bluerov2_heavy(t200=True)))
    np.testing.assert_allclose(on_pressure, on_w, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("heave_from_pressure", [False, True])
@pytest.mark.parametrize("mode", [MODE_VELOCITY_ESTIMATE, MODE_VELOCITY_NO_DVL, MODE_VELOCITY_DVL, MODE_VELOCITY])
def test_dense_loop_matches_the_diagonal_loop_in_every_velocity_mode(mode: int, heave_from_pressure: bool) -> None:
    p = pack(bluerov2_heavy(t200=True, heave_from_pressure=heave_from_pressure))
    st = _row(False)
    out_diag = st.copy()
    substeps_row(p, out_diag, COMMAND, mode, 10, 0.01, 0.05, -0.02, 0.0, np.empty(MAX_THRUSTERS))
    out_dense = st.copy()
    substeps_dense(p, out_dense, COMMAND, mode, 10, 0.01, np.array([0.05, -0.02, 0.0]))
    assert out_diag.tobytes() == out_dense.tobytes()


@pytest.mark.parametrize("dvl", [False, True])
def test_the_env_physics_step_cannot_tell_either_robot_s_true_velocity(dvl: bool) -> None:
    """Through the env's own Physics (its vehicles and mode), one substep: every commanded thrust of both
    robots is the same for two tanks that differ only in the robots' true u and v."""
    def thrusts(preset: str, du: float) -> np.ndarray:
        env = dogwalk_env.parallel_env(scenario="case2", preset=preset, dvl=dvl, sensor_noise=True)
        env.reset(seed=1)
        for _ in range(15):  # a moving state, with estimates the sense step has filled
            env.step({"asv": np.array([0.8, 0.2, 0.3], np.float32),
                      "auv": np.array([0.5, -0.3, 0.1, 0.0, 0.0, 0.4], np.float32)})
        state = env._state.copy()
        state[:, NU] += du
        state[:, NU + 1] -= du
        physics = env._physics._replace(n_substeps=1)
        out = np.empty((2, STATE_DIM))
        command = np.array([[0.6, 0.1, 0.0, 0.0, 0.0, 0.2], [0.4, -0.2, 0.1, 0.0, 0.0, -0.3]])
        physics_step_into(state, command, physics, np.array([0.04, 0.02, 0.0]), out, np.empty(PHYSICS_WORK))
        return out[:, THRUST:THRUST + MAX_THRUSTERS].copy()

    honest0, honest1 = thrusts("honest", 0.0), thrusts("honest", 0.2)
    assert honest0.tobytes() == honest1.tobytes()
    ideal0, ideal1 = thrusts("ideal", 0.0), thrusts("ideal", 0.2)
    for k in (ASV, AUV):
        assert not np.array_equal(ideal0[k], ideal1[k])



def _loops(row: np.ndarray) -> bytes:
    """:func:`_written`, as bytes to compare bit for bit."""
    return _written(row).tobytes()


@pytest.mark.parametrize(("vehicle", "mode"), [
    ("asv", MODE_VELOCITY_ESTIMATE),
    ("auv", MODE_VELOCITY_NO_DVL),
    ("auv", MODE_VELOCITY_DVL),
])
@pytest.mark.parametrize("dense", [False, True])
@pytest.mark.parametrize("pressure", [True, False])
def test_onboard_loops_cannot_tell_the_true_position_heading_or_current(vehicle: str, mode: int, dense: bool,
                                                                        pressure: bool) -> None:
    """Neither robot localises itself onboard beyond its sensors: moving the true x, y, depth or heading,
    or the water, changes no thrust and no integrator, while the same substep's physics does move with
    them (so the perturbations are ones the simulator integrates). The AUV with either heave loop."""
    p = pack(mallard() if vehicle == "asv" else bluerov2_heavy(t200=True, heave_from_pressure=pressure))
    st = _row(vehicle == "asv")
    still, other = (0.05, -0.02, 0.0), (-0.08, 0.06, 0.0)
    base = _one_substep(p, st, mode, dense, still)
    moved = st.copy()
    moved[0:2] += [1.3, -0.7]  # x, y
    moved[5] += 0.9  # heading
    if vehicle == "auv":
        moved[2] += 0.4  # depth: the loop holds a heave rate (w, or the depth's held rate), never the depth
    after_move = _one_substep(p, moved, mode, dense, still)
    after_current = _one_substep(p, st, mode, dense, other)
    assert _loops(after_move) == _loops(base)
    assert _loops(after_current) == _loops(base)
    # The physics sees both: the heading turns the step over the ground, the current the drag.
    assert not np.array_equal(after_move[0:2] - moved[0:2], base[0:2] - st[0:2])
    assert not np.array_equal(after_current[NU:NU + 6], base[NU:NU + 6])


def test_the_walker_s_planner_steps_on_its_own_pose_reading() -> None:
    """The ASV moves on to the next waypoint when the waypoint as it measures it (the observation's
    ``waypoint`` field, from its noisy LiDAR pose) is within ``waypoint_radius``, whatever its true pose
    says; with a coarse pose reading the two rules disagree at some step, so a planner on the truth fails."""
    from dogwalk import registry
    from dogwalk_env.layout import OA_WAYPOINT

    env = dogwalk_env.parallel_env(scenario="obscured_tank", sensor_noise=True, pose_xy_noise=0.15)
    policy = registry.get("dog_walking").make(env)
    obs, infos = env.reset(seed=3)
    policy.reset(3)
    path, radius = np.asarray(env.scenario.path), env.config.waypoint_radius
    waypoint, steps, disagree = infos["asv"]["waypoint_index"], 0, 0
    while env.agents:
        obs, _, _, _, infos = env.step(policy.act(obs))
        seen = obs["asv"][OA_WAYPOINT : OA_WAYPOINT + 2]  # float32, as the planner takes it
        by_reading = waypoint < len(path) - 1 and float(np.hypot(seen[0], seen[1])) <= radius
        x, y = infos["asv"]["true_pose"][:2]
        by_truth = waypoint < len(path) - 1 and float(np.hypot(x - path[waypoint][0], y - path[waypoint][1])) <= radius
        assert infos["asv"]["waypoint_index"] == waypoint + int(by_reading), steps
        disagree += by_reading != by_truth
        waypoint, steps = infos["asv"]["waypoint_index"], steps + 1
    assert waypoint > 0 and disagree > 0, (waypoint, disagree)


def _step(p: np.ndarray, st: np.ndarray, mode: int, dense: bool, n: int = 10) -> np.ndarray:
    """The state row after a whole control step (``n`` substeps) in still water."""
    out = st.copy()
    if dense:
        substeps_dense(p, out, COMMAND, mode, n, 0.01, np.zeros(3))
    else:
        substeps_row(p, out, COMMAND, mode, n, 0.01, 0.0, 0.0, 0.0, np.empty(MAX_THRUSTERS))
    return out


@pytest.mark.parametrize(("vehicle", "mode"), [
    ("asv", MODE_VELOCITY_ESTIMATE),
    ("auv", MODE_VELOCITY_NO_DVL),
    ("auv", MODE_VELOCITY_DVL),
])
@pytest.mark.parametrize("dense", [False, True])
def test_no_truth_is_carried_from_one_substep_to_the_next(vehicle: str, mode: int, dense: bool) -> None:
    """The one-substep tests above cannot see a truth value that a substep keeps for the next. Over a whole
    control step (10 substeps) in still water, where the body-frame dynamics do not depend on where the
    robot is or which way it heads, a moved x, y and heading (and the AUV's depth) must leave every thrust
    and integrator as it was; so must the ASV's true u, v and r, which its loop reads only as its LiDAR
    estimate, held over the step. (The AUV's true u, v would tilt it through the hull's coupling, which its
    IMU legitimately reads, so they are left to the one-substep test.)"""
    p = pack(mallard() if vehicle == "asv" else bluerov2_heavy(t200=True, heave_from_pressure=True))
    st = _row(vehicle == "asv")
    base = _step(p, st, mode, dense)
    moved = st.copy()
    moved[0:2] += [1.3, -0.7]
    moved[5] += 0.9
    if vehicle == "auv":
        moved[2] += 0.4
    assert _loops(_step(p, moved, mode, dense)) == _loops(base)
    if vehicle == "asv":
        fast = st.copy()
        fast[NU:NU + 2] += [0.3, -0.25]
        fast[NU + 5] += 0.2
        after = _step(p, fast, mode, dense)
        assert _loops(after) == _loops(base)
        assert not np.array_equal(after[NU:NU + 6], base[NU:NU + 6])  # the physics did integrate it
    # The test can fail: the ideal loop reads the true velocity, and carries its effect from substep to substep.
    ideal, ideal_fast = _step(p, st, MODE_VELOCITY, dense), st.copy()
    ideal_fast[NU:NU + 2] += [0.3, -0.25]
    assert _loops(_step(p, ideal_fast, MODE_VELOCITY, dense)) != _loops(ideal)


def _big_tank_env(dvl: bool):
    """A mid-episode env in a 40 m empty tank: every wall beyond the sonar's range, so moving both robots
    together changes nothing any AUV sensor can see."""
    import dataclasses

    from dogwalk_env.scenarios import load

    sc = load("empty")
    sc = dataclasses.replace(sc, tank=dataclasses.replace(sc.tank, length=40.0, width=40.0),
                             asv=dataclasses.replace(sc.asv, x=20.0, y=20.0),
                             auv=dataclasses.replace(sc.auv, x=20.0, y=20.0), path=[[30.0, 20.0]])
    env = dogwalk_env.parallel_env(scenario=sc, dvl=dvl, sensor_noise=True)
    env.reset(seed=2)
    for _ in range(20):
        env.step({"asv": np.array([0.6, 0.1, 0.2], np.float32),
                  "auv": np.array([0.5, -0.2, 0.1, 0.1, 0.0, 0.3], np.float32)})
    return env


def _observed(env, state: np.ndarray) -> dict[str, set[str]]:
    """Each agent's observation fields as the sense step reads them from ``state`` with one fixed noise row."""
    from dogwalk_env import noise
    from dogwalk_env.engine.tank import sense
    from dogwalk_env.layout import NOISE_DIM, OBSERVATIONS

    row = np.zeros(NOISE_DIM)
    noise.layout_row_into(env._noise_key, 7, row)
    obs = sense(state.copy(), env._sensor_params, tuple(env._scene), 0, row, True)[:2]
    return {agent: {name: o[OBSERVATIONS[agent][name]].tobytes() for name in OBSERVATIONS[agent].names}
            for agent, o in zip(("asv", "auv"), obs)}


def _changed(a: dict, b: dict, agent: str) -> set[str]:
    return {name for name in a[agent] if a[agent][name] != b[agent][name]}


@pytest.mark.parametrize("dvl", [False, True])
def test_the_auv_s_observation_holds_no_position_heading_or_velocity(dvl: bool) -> None:
    """The observations themselves (the sense step, not the loops): the AUV's observation is the same for
    two states that differ in its true u, v, w (but for its DVL's reading when it carries one), or in
    where both robots are and which way they head, moved together with nothing in sonar range. Moving
    the AUV alone changes what its camera sees, so the sense step does read the moved state."""
    from dogwalk_env.engine.tank import world_pose
    from dogwalk_env.layout import ETA
    from dogwalk_env.physics.frames import fossen_from_tank_into

    env = _big_tank_env(dvl)
    s0 = env._state.copy()
    base = _observed(env, s0)
    fast = s0.copy()
    fast[AUV, NU:NU + 3] += [0.3, -0.2, 0.1]
    assert _changed(base, _observed(env, fast), "auv") == ({"dvl_velocity"} if dvl else set())
    shifted = s0.copy()
    shifted[:, ETA] += 1.7
    shifted[:, ETA + 1] -= 2.3
    turned = s0.copy()  # both robots turned 0.9 rad about the AUV
    pivot, c, s = world_pose(s0, AUV), np.cos(0.9), np.sin(0.9)
    for k in (ASV, AUV):
        q = world_pose(s0, k).copy()
        dx, dy = q[0] - pivot[0], q[1] - pivot[1]
        q[0], q[1], q[5] = pivot[0] + c * dx - s * dy, pivot[1] + s * dx + c * dy, q[5] + 0.9
        fossen_from_tank_into(q, turned[k, ETA:ETA + 6])
    for moved in (shifted, turned):
        after = _observed(env, moved)
        assert _changed(base, after, "auv") == set()
        assert "pose" in _changed(base, after, "asv")  # the ASV localises itself: its reading moves
    alone = s0.copy()
    alone[AUV, ETA:ETA + 2] += [0.2, -0.1]
    assert _changed(base, _observed(env, alone), "auv")
