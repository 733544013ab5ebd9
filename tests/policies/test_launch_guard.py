"""D15, the launch guard (docs/controllers.md, Round 8), alone and through the controller.

The AUV's sonar looks only ahead, so the water behind and beside its launch point is unseen: no hull
corner behind the launch point's beam line moves further than launch_clearance from it faster than
launch_rate x its margin, by the AUV's own dead-reckoned velocity and gyro.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dogwalk_policies import kernels as K
from dogwalk_policies import kernels_core as KC
from dogwalk_policies import kernels_nav as KN
from dogwalk_policies.config import DogWalkingConfig
from tests.helpers import CONTROL_DT, auv_at_rest

DT, RADIUS, GAIN, US, VS = CONTROL_DT, 0.6, 0.5, 0.5, 0.45
L, B = KC.HULL_HALF_LENGTH, KC.HULL_HALF_BEAM


def guard(surge: float, sway: float, old: tuple[float, float, float] = (0.0, 0.0, 0.0), u: float = 0.0,
          v: float = 0.0, rate: float = 0.0) -> tuple[tuple[float, float], np.ndarray]:
    """launch_guard at the test's radius, gain and scales: (surge, sway) and the carried launch state
    (x, y, heading; its fourth slot, the age D23 reads, starts at 0)."""
    new = np.zeros(4)
    out = KN.launch_guard(np.array((*old, 0.0), dtype=float), new, surge, sway, u, v, rate, DT, RADIUS, GAIN, US,
                          VS, np.empty((4, 3)))
    return out, new[:3]


def radial(cmd: tuple[float, float], corner: tuple[float, float], launch: tuple[float, float]) -> float:
    """The commanded velocity (m/s) along the corner's outward direction from the launch point."""
    wx, wy = corner[0] - launch[0], corner[1] - launch[1]
    return (cmd[0] * US * wx + cmd[1] * VS * wy) / math.hypot(wx, wy)


@pytest.mark.parametrize("surge,sway", [(1.0, 0.0), (0.3, 0.0), (0.0, 0.05), (0.2, -0.05), (-0.05, 0.0)])
def test_forward_and_small_commands_pass_at_the_start(surge: float, sway: float) -> None:
    """At the start only the stern corners are behind the launch line: going forward moves them
    inward, and a command well inside the margin gain (radius - d0) is not touched."""
    assert guard(surge, sway)[0] == (surge, sway)


def test_pure_sway_is_cut_to_the_stern_corners_allowed_rate_and_mirrors() -> None:
    """At the start a full left sway closes the stern-left corner's margin: its radial rate is cut to
    exactly gain (radius - d0) (the excess taken along that direction, so the surge goes forward);
    a right sway gives the mirror image."""
    d0 = math.hypot(L, B)
    allowed = GAIN * (RADIUS - d0)
    assert allowed == pytest.approx(0.5 * (0.6 - 0.36725), abs=1e-5)  # 0.1163 m/s
    (s, w), _ = guard(0.0, 1.0)
    assert radial((s, w), (-L, B), (0.0, 0.0)) == pytest.approx(allowed)
    excess = VS * B / d0 - allowed
    assert (s, w) == pytest.approx((excess * L / d0 / US, (VS - excess * B / d0) / VS))
    assert 0.0 < w < 1.0 and s > 0.0
    (s_r, w_r), _ = guard(0.0, -1.0)
    assert s_r == pytest.approx(s) and w_r == pytest.approx(-w)


def test_it_brakes_when_the_model_already_moves_a_stern_corner_out_too_fast() -> None:
    """Drifting left at 0.3 m/s carries the stern-left corner out faster than allowed: even a zero
    command becomes the excess commanded back (radially inward: forward and right)."""
    launch = (0.0, -0.3 * DT)  # carried first: the step's drift takes it 0.03 m right
    d = math.hypot(-L, B - launch[1])
    toward = 0.3 * (B - launch[1]) / d
    assert toward > GAIN * (RADIUS - d)
    (s, w), _ = guard(0.0, 0.0, v=0.3)
    assert radial((s, w), (-L, B), launch) == pytest.approx(-(toward - GAIN * (RADIUS - d)))
    assert s > 0.0 and w < 0.0


def test_a_corner_beyond_the_radius_is_pushed_back_in() -> None:
    """The launch point 0.3 m left and 0.2 m ahead: the stern-right corner is 0.73 m off, beyond the
    radius, so its allowed rate is negative and a zero command is pushed inward (forward and left)."""
    launch = (0.2, 0.3)
    d = math.hypot(-L - launch[0], -B - launch[1])
    assert d > RADIUS
    (s, w), new = guard(0.0, 0.0, old=(*launch, 0.0))
    assert tuple(new) == (*launch, 0.0)
    assert radial((s, w), (-L, -B), launch) == pytest.approx(GAIN * (RADIUS - d))
    assert s > 0.0 and w > 0.0


@pytest.mark.parametrize("surge,sway", [(1.0, 1.0), (-1.0, -1.0), (0.0, 1.0), (-1.0, 0.5), (0.0, 0.0)])
def test_corners_ahead_of_the_launch_line_are_free(surge: float, sway: float) -> None:
    """1 m past the launch point every corner is ahead of its beam line (the sonar looked there)."""
    assert guard(surge, sway, old=(-1.0, 0.0, 0.0))[0] == (surge, sway)


def test_the_launch_heading_decides_which_side_is_behind() -> None:
    """Launch heading reversed (phi = pi): the bow corners are behind the line, so a full forward
    command is cut and a full backward one passes."""
    assert 0.0 < guard(1.0, 0.0, old=(0.0, 0.0, math.pi))[0][0] < 1.0
    assert guard(-1.0, 0.0, old=(0.0, 0.0, math.pi))[0] == (-1.0, 0.0)


@pytest.mark.parametrize("surge,phi,ends", [(-1.0, 0.0, -L), (-0.5, 0.0, -L), (1.0, math.pi, L)])
def test_two_binding_corners_are_both_capped_and_stay_mirrored(surge: float, phi: float, ends: float) -> None:
    """Straight toward the launch line's far side, both corners there bind: each ends within its
    bound, at it (the nearest such command, not a more cautious one), and a command with no sway
    gets none (the footprint is symmetric). One pass corner by corner let the second re-open the first."""
    (s, w), _ = guard(surge, 0.0, old=(0.0, 0.0, phi))
    allowed = GAIN * (RADIUS - math.hypot(L, B))
    for py in (B, -B):
        assert radial((s, w), (ends, py), (0.0, 0.0)) == pytest.approx(allowed, abs=1e-9)
    assert w == pytest.approx(0.0, abs=1e-9)


def test_the_launch_point_is_carried_by_the_dead_reckoning() -> None:
    """Surging at 0.1 m/s for 0.1 s takes the launch point 0.01 m aft; a pure yaw rate r keeps its
    distance from the hull's centre, turns it by -r dt about the centre and takes r dt off phi, wrapped."""
    old = (0.3, -0.2, 0.4)
    assert guard(0.0, 0.0, old=old, u=0.1)[1] == pytest.approx([0.29, -0.2, 0.4], abs=1e-12)
    r = 0.5
    new = guard(0.0, 0.0, old=old, rate=r)[1]
    assert math.hypot(new[0], new[1]) == pytest.approx(math.hypot(old[0], old[1]))
    assert math.atan2(new[1], new[0]) == pytest.approx(math.atan2(old[1], old[0]) - r * DT)
    assert new[2] == pytest.approx(old[2] - r * DT)
    wrapped = guard(0.0, 0.0, old=(0.0, 0.0, -math.pi + 0.01), rate=r)[1][2]
    assert wrapped == pytest.approx(math.pi + 0.01 - r * DT)


@pytest.mark.parametrize("field", ["launch_clearance", "launch_rate"])
def test_config_rejects_negative_launch_values_naming_the_field(field: str) -> None:
    with pytest.raises(ValueError, match=field) as err:
        DogWalkingConfig(**{field: -0.1})
    assert "\n" not in str(err.value)
    assert (DogWalkingConfig().launch_clearance, DogWalkingConfig().launch_rate) == (1.2, 0.5)  # on since Round 9


def test_the_controller_guards_its_sway_and_carries_the_launch_point() -> None:
    """Through the controller, the ASV's tag off to the left (V u sways left), "command" dead
    reckoning: each step's command is launch_guard applied to the unguarded controller's command, with
    the launch point carried by its own last command; the guarded sway is smaller. Off, nothing moves."""
    base = DogWalkingConfig(dead_reckoning="command", memory_push=0.0, launch_clearance=0.0)
    off, f, obs = auv_at_rest(base, sonar_range=4.0)
    on, _, _ = auv_at_rest(base.replace(launch_clearance=RADIUS, launch_rate=GAIN), sonar_range=4.0)
    obs[f["tag_pixel"]] = (0.5, 0.0)
    launch, last = np.zeros(3), (0.0, 0.0)
    for _ in range(20):
        free = off.act(obs)[:2].astype(float)
        expected, launch = guard(free[0], free[1], old=tuple(launch), u=last[0] * US, v=last[1] * VS)
        got = on.act(obs)[:2].astype(float)
        assert got == pytest.approx(expected, rel=1e-5, abs=1e-6)
        assert 0.0 < got[1] < free[1]
        assert on._core.state[0, K.S_LAUNCH:K.S_LAUNCH + 3] == pytest.approx(launch, abs=1e-6)
        last = (float(got[0]), float(got[1]))
    assert launch[0] < 0.0 and launch[1] < 0.0 and launch[2] == 0.0  # it went forward and left
    assert np.all(off._core.state[0, K.S_LAUNCH:K.S_LAUNCH + 3] == 0.0)


def test_behind_launch_names_a_corner_behind_the_launch_line() -> None:
    """At the start the stern corners are behind the beam line; 1 m past it none is; with the launch
    heading reversed the bow corners are."""
    assert KN.behind_launch(np.zeros(3))
    assert not KN.behind_launch(np.array([-1.0, 0.0, 0.0]))
    assert not KN.behind_launch(np.array([-L - 1e-6, 0.3, 0.0]))  # the stern just past the line
    assert KN.behind_launch(np.array([-1.0, 0.0, math.pi]))


@pytest.mark.parametrize("d_o,backs", [(0.50, False), (0.40, True)])
def test_behind_the_launch_line_eq4_backs_off_a_close_return_only(d_o: float, backs: bool) -> None:
    """A return dead ahead within d_safe (0.55 m) at the start: off, eq. (4) backs the AUV off; with D15
    it does not while the return is farther than launch_close (0.45 m) (the guard's cut of the sway
    then leaves a small forward surge), and does nearer than that."""
    base = DogWalkingConfig(lam0=1, launch_clearance=0.0)
    off, _, obs = auv_at_rest(base, sonar_range=d_o)
    on, _, _ = auv_at_rest(base.replace(launch_clearance=RADIUS), sonar_range=d_o)
    assert base.replace(launch_clearance=RADIUS).launch_close == 0.45 and d_o < base.d_safe
    assert off.act(obs)[0] < -0.1
    surge = float(on.act(obs)[0])
    assert (surge < -0.1) if backs else (surge >= 0.0)


def _bounds(old: np.ndarray, u: float, v: float, rate: float) -> list[tuple[float, float, float]]:
    """D15's bounds worked out here from the geometry alone (an independent statement of it): the launch
    point carried one step, then per corner behind its beam line the outward direction and the largest
    commanded velocity (m/s) along it, by the corner's own velocity u - r y, v + r x through the water."""
    x, y = old[0] - u * DT, old[1] - v * DT
    c, s = math.cos(rate * DT), math.sin(rate * DT)
    x, y, phi = c * x + s * y, -s * x + c * y, old[2] - rate * DT
    out = []
    for px, py in ((L, B), (L, -B), (-L, B), (-L, -B)):
        wx, wy = px - x, py - y
        if wx * math.cos(phi) + wy * math.sin(phi) >= 0.0:
            continue
        d = math.hypot(wx, wy)
        ex, ey = wx / d, wy / d
        toward, allowed = (u - rate * py) * ex + (v + rate * px) * ey, GAIN * (RADIUS - d)
        out.append((ex, ey, -(toward - allowed) if toward > allowed else allowed))  # as D14: brake the excess
    return out


def test_the_guard_is_the_nearest_command_within_every_corners_bound() -> None:
    """Seeded random states (launch point, any heading, yaw rate, drift, command): the guard's command
    keeps every bound worked out independently above and no command on a 2 mm/s grid that keeps them
    is nearer the input (in m/s). Catches a sign slip in the yaw sweep or the heading, a wrong line."""
    rng = np.random.default_rng(11)
    g = np.arange(-0.7, 0.7, 0.002)
    gu, gv = np.meshgrid(g, g, indexing="ij")
    bound_seen = 0
    for _ in range(60):
        old = np.array([*rng.uniform(-0.5, 0.5, 2), rng.uniform(-math.pi, math.pi)])
        u, v, rate = *rng.uniform(-0.15, 0.15, 2), float(rng.uniform(-0.4, 0.4))
        cmd = tuple(rng.uniform(-1.0, 1.0, 2))
        (s, w), _ = guard(*cmd, old=tuple(old), u=u, v=v, rate=rate)
        cu, cv = s * US, w * VS
        bounds = _bounds(old, u, v, rate)
        assert all(ex * cu + ey * cv <= b + 1e-9 for ex, ey, b in bounds)
        ok = np.ones_like(gu, dtype=bool)
        for ex, ey, b in bounds:
            ok &= ex * gu + ey * gv <= b
        if not ok.all():
            bound_seen += 1
        dist = (gu - cmd[0] * US) ** 2 + (gv - cmd[1] * VS) ** 2
        assert (cu - cmd[0] * US) ** 2 + (cv - cmd[1] * VS) ** 2 <= dist[ok].min() + 1e-5
    assert bound_seen > 30  # most cases had a bound to keep
