"""Fossen model against analysis: mass/Coriolis structure, terminal speeds, buoyant rise, energy, step size."""

from __future__ import annotations

import numpy as np
import pytest

from dogwalk_env.physics import MODE_VELOCITY, MODE_WRENCH, allocate, bluerov2_heavy, mallard, pack, vehicle_step
from dogwalk_env.physics.fossen import (
    acceleration,
    coriolis,
    gvect,
    kinematics,
    m2c,
    rzyx,
    tzyx,
)
from dogwalk_env.physics.actuation import ATTITUDE_LIMIT, ENVELOPE_GAIN, attitude_envelope
from dogwalk_env.physics.vehicles import MAX_THRUSTERS

MODELS = {"auv": bluerov2_heavy, "asv": mallard}


def _neutral_auv():
    """BlueROV2 with W = B and CB = CG: no restoring forces at all."""
    m = bluerov2_heavy()
    return m.replace(buoyancy=m.weight, r_b=m.r_g.copy())


def _run(model, command, seconds, *, mode=MODE_WRENCH, dt=0.01, substeps=10, nu0=None, current=(0.0, 0.0, 0.0)):
    """Simulate from rest at the origin; returns eta, nu histories per control step."""
    p = pack(model)
    eta, nu = np.zeros(6), (np.zeros(6) if nu0 is None else np.asarray(nu0, float))
    thrust, integral = np.zeros(MAX_THRUSTERS), np.zeros(6)
    cmd = np.asarray(command, dtype=float)
    etas, nus = [eta], [nu]
    for _ in range(int(round(seconds / (dt * substeps)))):
        eta, nu, thrust, integral = vehicle_step(p, eta, nu, thrust, integral, cmd, mode, substeps, dt, np.asarray(current, float))
        etas.append(eta)
        nus.append(nu)
    return np.array(etas), np.array(nus)


@pytest.mark.parametrize("name", ["auv", "asv"])
def test_mass_matrix_symmetric_positive_definite(name):
    m = MODELS[name]().mass_matrix
    np.testing.assert_allclose(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)


@pytest.mark.parametrize("seed", range(5))
def test_coriolis_matrix_is_skew_symmetric(seed):
    rng = np.random.default_rng(seed)
    m = bluerov2_heavy().mass_matrix
    nu = rng.normal(size=6)
    c = m2c(m, nu)
    np.testing.assert_allclose(c, -c.T, atol=1e-12)
    assert abs(nu @ c @ nu) < 1e-9  # C does no work
    np.testing.assert_allclose(coriolis(m, nu), c @ nu, atol=1e-12)


def test_kinematics_match_rotation_and_euler_rate_transform():
    rng = np.random.default_rng(3)
    eta = np.array([1.0, 2.0, 3.0, 0.2, -0.3, 1.1])
    nu = rng.normal(size=6)
    expected = np.concatenate([rzyx(*eta[3:]) @ nu[:3], tzyx(eta[3], eta[4]) @ nu[3:]])
    np.testing.assert_allclose(kinematics(eta, nu), expected, atol=1e-12)
    r = rzyx(0.3, -0.2, 2.0)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)


def test_heavy_auv_sinks_and_rights_itself():
    m = bluerov2_heavy()
    assert m.weight > m.buoyancy  # [vB] mass 13.5 kg vs 0.0134 m^3 of fresh water
    g = gvect(m.weight, m.buoyancy, 0.0, 0.3, m.r_g, m.r_b)
    assert g[2] < 0  # net force is +z (down, NED) on the left-hand side -> sinks
    assert g[3] > 0  # roll +0.3 rad gives a restoring moment (CB above CG)


@pytest.mark.parametrize("dof", [0, 1, 2])
def test_auv_terminal_speed_is_root_of_thrust_drag_balance(dof):
    # W = B, CB 1 cm above CG as [vB]. Open loop, the BlueROV2 is Munk-unstable in pitch and yaw at
    # high surge speed (Z_wdot > X_udot), so the test uses a moderate thrust (stable) for 15 s.
    m = bluerov2_heavy()
    model = m.replace(buoyancy=m.weight)
    command = np.zeros(6)
    command[dof] = 0.3
    _, nus = _run(model, command, 15.0)
    force = 0.3 * model.wrench_max[dof]
    dl, dq = model.damping_linear[dof], model.damping_quadratic[dof]
    expected = (-dl + np.sqrt(dl * dl + 4 * dq * force)) / (2 * dq)  # dq u^2 + dl u = X
    assert nus[-1][dof] == pytest.approx(expected, rel=1e-3)
    others = np.delete(nus[-1], dof)
    assert np.all(np.abs(others) < 1e-6)


def test_asv_terminal_surge_speed_quadratic_damping():
    model = mallard()
    _, nus = _run(model, [1.0, 0, 0, 0, 0, 0], 30.0)
    force = model.wrench_max[0]  # 2 surge thrusters at their common limit
    assert force == pytest.approx(14.0)  # limited by the -7 N reverse thrust of the symmetric bound
    assert nus[-1][0] == pytest.approx(np.sqrt(force / model.damping_quadratic[0]), rel=1e-3)


def test_slightly_buoyant_auv_rises_at_predicted_speed():
    m = bluerov2_heavy()
    net = 2.0  # N of positive buoyancy
    model = m.replace(buoyancy=m.weight + net, r_b=np.zeros(3))
    etas, nus = _run(model, np.zeros(6), 20.0)
    dl, dq = model.damping_linear[2], model.damping_quadratic[2]
    expected = (-dl + np.sqrt(dl * dl + 4 * dq * net)) / (2 * dq)
    assert -nus[-1][2] == pytest.approx(expected, rel=1e-3)  # FRD: rising is negative w
    assert etas[-1][2] < 0  # NED z decreased: it went up


@pytest.mark.parametrize("name", ["auv", "asv"])
def test_kinetic_energy_never_increases_with_thrusters_off(name):
    model = _neutral_auv() if name == "auv" else mallard()
    nu0 = np.array([0.4, -0.3, 0.2, 0.5, -0.4, 0.8]) if name == "auv" else np.array([0.3, 0.2, 0, 0, 0, 0.9])
    _, nus = _run(model, np.zeros(6), 10.0, substeps=1, nu0=nu0)
    m = model.mass_matrix
    energy = 0.5 * np.einsum("ti,ij,tj->t", nus, m, nus)
    assert energy[0] > 0
    assert np.all(np.diff(energy) <= 1e-12)
    assert energy[-1] < 0.05 * energy[0]  # and it really decays


def test_halving_the_step_changes_a_10s_trajectory_by_less_than_2cm():
    model = bluerov2_heavy()
    command = np.array([0.8, -0.5, 0.3, 0.0, 0.0, 0.6])
    coarse, _ = _run(model, command, 10.0, mode=MODE_VELOCITY, dt=0.01, substeps=10)
    fine, _ = _run(model, command, 10.0, mode=MODE_VELOCITY, dt=0.005, substeps=20)
    assert np.abs(coarse[:, :3] - fine[:, :3]).max() < 0.02  # m; semi-implicit Euler is first order
    assert np.abs(coarse[:, 3:] - fine[:, 3:]).max() < 0.01  # rad
    assert np.linalg.norm(np.diff(coarse[:, :3], axis=0), axis=1).sum() > 3.0  # it went somewhere (m)


@pytest.mark.parametrize("name", ["auv", "asv"])
def test_velocity_autopilot_tracks_each_commanded_dof(name):
    model = MODELS[name]()
    for j, dof in enumerate(model.controlled_dofs):
        command = np.zeros(6)
        command[dof] = 0.8
        # Roll and pitch rates are checked after 1.5 s, before the attitude envelope (60 deg) limits them;
        # the restoring moment and the 0.1 s thruster lag leave a few per cent of tracking error there.
        _, nus = _run(model, command, 1.5 if dof in (3, 4) else 8.0, mode=MODE_VELOCITY)
        assert nus[-1][dof] == pytest.approx(0.8 * model.max_velocity[j], rel=0.05 if dof in (3, 4) else 0.01), (name, dof)


def test_velocity_autopilot_rejects_a_current():
    model = mallard()
    current = np.array([0.1, 0.05, 0.0])  # NED
    _, nus = _run(model, [0.5, 0, 0, 0, 0, 0], 30.0, mode=MODE_VELOCITY, current=current)
    assert nus[-1][0] == pytest.approx(0.5 * model.max_velocity[0], abs=2e-3)
    assert abs(nus[-1][1]) < 2e-3


@pytest.mark.parametrize("name", ["auv", "asv"])
def test_allocation_respects_thruster_limits_and_keeps_the_wrench_direction(name):
    model = MODELS[name]()
    p = pack(model)
    rng = np.random.default_rng(0)
    n = model.n_thrusters
    for _ in range(20):
        tau = rng.normal(size=6) * 500.0
        tau[[i for i in range(6) if i not in model.controlled_dofs]] = 0.0
        f = allocate(p, tau)
        assert np.all(f[:n] <= model.thrust_max + 1e-9) and np.all(f[:n] >= model.thrust_min - 1e-9)
        achieved = model.thruster_matrix @ f[:n]
        # Same direction as the demand (the saturating demand is scaled down as a whole).
        cos = achieved @ tau / (np.linalg.norm(achieved) * np.linalg.norm(tau))
        assert cos > 0.999
    # A feasible wrench is produced exactly.
    tau = np.zeros(6)
    tau[model.controlled_dofs[0]] = 0.5 * model.wrench_max[model.controlled_dofs[0]]
    np.testing.assert_allclose(model.thruster_matrix @ allocate(p, tau)[:n], tau, atol=1e-9)


def test_acceleration_is_newton_for_a_body_at_rest():
    m = _neutral_auv()
    tau = np.array([10.0, 0, 0, 0, 0, 0])
    acc = acceleration(m.mass_matrix, m.mass_matrix_inv, m.damping_linear, m.damping_quadratic, m.weight,
                       m.buoyancy, m.r_g, m.r_b, np.zeros(6), np.zeros(6), tau)
    assert acc[0] == pytest.approx(10.0 / (m.mass + m.added_mass[0]))


def test_vehicle_model_validation_names_the_field():
    with pytest.raises(ValueError, match="mass"):
        bluerov2_heavy().replace(mass=-1.0)
    with pytest.raises(ValueError, match="damping_quadratic"):
        bluerov2_heavy().replace(damping_quadratic=np.array([1.0, 2.0]))


@pytest.mark.parametrize("command", [[0, 0, 0, 0, 1, 0], [0, 0, 0, -1, 0, 0], [0.5, 0.3, 0, 1, 1, 1], [0, 0, 0, 1, -1, -1]])
def test_velocity_autopilot_keeps_roll_and_pitch_inside_its_envelope(command):
    # A sustained full roll/pitch rate command would otherwise reach the Euler singularity (|pitch| = 90 deg).
    etas, _ = _run(bluerov2_heavy(), command, 40.0, mode=MODE_VELOCITY)
    angles = np.abs(etas[:, 3:5])
    assert angles.max() < ATTITUDE_LIMIT + np.radians(2.0)
    assert angles.max() > ATTITUDE_LIMIT - np.radians(5.0)  # it does go to the limit


def test_attitude_envelope_leaves_ordinary_setpoints_unchanged_and_bounds_the_euler_rates():
    rng = np.random.default_rng(0)
    for _ in range(2000):
        phi, theta = rng.uniform(-0.5, 0.5, 2)  # within +-29 deg
        p_d, q_d, q, r = rng.uniform(-0.5, 0.5, 4)
        args = (phi, theta, np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta), q, r)
        out = attitude_envelope(p_d, q_d, *args)
        assert out == (p_d, q_d)  # the same floats, not just close
    for _ in range(2000):
        phi, theta = rng.uniform(-1.2, 1.2, 2)
        p_d, q_d, q, r = rng.uniform(-1.0, 1.0, 4)
        sphi, cphi, sth, cth = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
        p2, q2 = attitude_envelope(p_d, q_d, phi, theta, sphi, cphi, sth, cth, q, r)
        phi_dot = p2 + (q * sphi + r * cphi) * sth / cth  # Fossen 2021, eq. 2.29, at the setpoints
        theta_dot = q2 * cphi - r * sphi
        for angle, rate in ((phi, phi_dot), (theta, theta_dot)):
            assert rate <= ENVELOPE_GAIN * (ATTITUDE_LIMIT - angle) + 1e-12
            assert rate >= -ENVELOPE_GAIN * (ATTITUDE_LIMIT + angle) - 1e-12


def test_frame_conversions_are_exact_sign_flips_and_their_own_inverse():
    from dogwalk_env.physics import (
        FLU_FROM_FRD,
        fossen_from_tank,
        fossen_from_tank_into,
        fossen_from_tank_xyz,
        tank_from_fossen,
        tank_from_fossen_into,
    )

    rng = np.random.default_rng(0)
    v = rng.normal(0.0, 3.0, 6)
    ned = fossen_from_tank(v)
    assert ned.tolist() == [v[0], -v[1], -v[2], v[3], -v[4], -v[5]]  # a rotation by pi about x
    assert tank_from_fossen(ned).tobytes() == v.tobytes()
    out = np.empty(6)
    fossen_from_tank_into(v, out)
    assert out.tobytes() == ned.tobytes()
    tank_from_fossen_into(ned, out)
    assert out.tobytes() == v.tobytes()
    assert fossen_from_tank_xyz(*v[:3]) == tuple(ned[:3])
    assert (FLU_FROM_FRD * FLU_FROM_FRD == 1.0).all()
