"""Parameters of the dog walking controller and the VET/IBVS baseline (paper Section V).

One frozen, keyword-only dataclass, validated in ``__post_init__``. Values the paper gives are marked
"paper"; the rest are documented choices (see docs/controllers.md for how they were chosen).
All commands are in the env's normalised velocity-mode units: 1.0 is the robot's speed limit in that
DoF (ASV 0.25 m/s, 0.8 rad/s; AUV 0.5 m/s surge, 0.45 m/s sway, 1.0 rad/s yaw; see env docstring).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any, Final

from dogwalk_env.checks import check_flag, named_fields
from dogwalk_env.config import check_number

#: Readings of the weighting mechanism (docs/paper.md R6).
WEIGHTING_MODES: Final[tuple[str, ...]] = ("window", "counter")
#: Most remembered points per side D9 keeps (``memory_points``); the AUV kernel's state has room for them.
MAX_MEMORY_POINTS: Final[int] = 24


@named_fields
@dataclass(frozen=True, kw_only=True)
class DogWalkingConfig:
    """Every parameter of the controllers. Units: s, m, rad; commands normalised to [-1, 1].

    Path following P u^S (eq. (2a); PD after Groves 2019):
        path_kp: Proportional gain, normalised command per metre of waypoint error.
        path_kd: Derivative gain on the measured body velocity (normalised per m/s).
        p_max: P u^S_max per translational axis; P u^S_max = V u^S_max (paper, balanced weights).
        path_yaw_kp: Heading gain toward the planned segment's direction (normalised per rad).
        path_heading: "segment" (hold the planned segment's direction, so the lateral error is the
            cross-track error: laterally stiff, default) or "waypoint" (face the waypoint: compliant).
        path_yaw_max: Largest heading command of P u^S (normalised); kept below the Level 2 cue.
    Visual connection V u (eq. (3); docs/model.md M3: per-axis zones):
        asv_xi_max: Xi^S_max (surge, sway) of the ASV, normalised; equal to p_max (paper).
        auv_xi_max: Xi^U_max (surge, sway) of the AUV, normalised.
        asv_rho, auv_rho: Fraction of Xi_max that V u reaches at the edge of Omega_S (1 = continuous).
        vis_damping: Pixel-velocity damping in Omega_S (normalised command per normalised px/s).
        asv_yaw_gain, auv_yaw_gain: Yaw alignment gain on the tag's relative yaw (normalised per rad).
        asv_yaw_max, auv_yaw_max: Largest yaw alignment command (normalised).
    AUV hold P u^U:
        depth_ref: Depth to hold (m, positive down); paper 1.5 m (z = -1.5 m).
        depth_kp, attitude_kp: Gains (normalised per m / per rad); roll and pitch held at 0 (paper).
    Level 1 (eqs. (4)-(6)):
        alpha: Repulsion coefficient of eq. (4) (normalised command x m).
        d_safe: d^U_S, the AUV's safe distance to an obstacle (m).
        o_max: Xi^U_max|x, Xi^U_max|y of the repulsion; equal to auv_xi_max (paper: the two cancel).
        avoid_hold: t_hold, how long the lateral avoidance is kept after the sonar last saw d_O <= d^U_S
            (s; documented addition for the sonar's blind sides, 0 = eq. (4) alone).
        d_hold: Sonar range (m, >= d_safe) within which a return keeps an engaged avoidance memory on.
        beta: Weighting coefficient 0 < beta < 1 (K_P = beta K_V).
        t_o: Interval time of the weighting (s); paper 4 s.
        weighting_rate_hz: Rate at which eq. (5) is evaluated; paper 1 Hz.
        weighting_mode: "window" (eq. (5) as written, docs/paper.md R6) or "counter" (authors' code).
        weighting_release: Hysteresis of eqs. (5)-(6) (docs/paper.md R6): once engaged, K_P = beta K_V
            is released only after the tag has been back in Omega_S this long (s); 0 = released at the
            first evaluation with less than t_o in Omega_I (1 s pulses, docs/controllers.md).
        lam0: Initial lambda; paper +1 (left).
    Level 2 (Algorithm I, eq. (7)):
        d_wall_safe: d^S_S, the ASV's safe distance to a wall (m).
        turn_rate: C u^S_psi, the Level 2 yaw rate (normalised, > 0).
        t_1: Duration of the turn and the AUV's detection window (s).
        turn_cooldown: Time after a turn before Algorithm I (or D17) may fire again (s); documented choice.
        stall_time, stall_progress: D17 (0 = off): when the ASV's LiDAR-localised distance to its
            waypoint has not fallen by stall_progress (m) for stall_time (s) and it sees the AUV's tag,
            the walker yanks: an Algorithm I turn (t_1 at turn_rate, then turn_cooldown) away from the
            side the AUV is on, so the AUV flips lambda and tries the obstacle's other side
            (docs/controllers.md, Round 9).
        yaw_change_threshold: V psi^S_1, the relative-yaw change over t_1 that flips lambda (rad).
        yaw_rate_window: The detector's window (s): the change over t_1 is t_1 times the least-squares
            slope of the relative yaw over the fresh camera samples of this window (issue 11).
        yaw_rate_samples: Fewest fresh samples in the window for a decision (>= 2).
        flip_defer_bearing: A lambda flip waits while the avoidance memory holds, and while eq. (4) is
            active unless the sonar return is ahead, |bearing| < this (rad).
        side_guard_bearing: No avoidance sway toward a sonar return within d_hold that lies on the sway's
            side at |bearing| >= this (rad; alongside: a wall or the obstacle being passed); pi = off.
        reverse_bearing, reverse_range: While eq. (4) is active, its sway is reversed (away from the
            return) when the sonar's return lies on the sway's side at |bearing| >= reverse_bearing (rad)
            and within reverse_range (m): eq. (4)'s lateral term would push the AUV into it (D6);
            reverse_range = 0 = off.
        memory_range, memory_bearing: Return memory (D7): a sonar return within memory_range (m) at
            |bearing| >= memory_bearing (rad; toward the fan's edge) is remembered, one per side, in the
            body frame, and carried by the AUV's own last command (times auv_speed) and gyro yaw rate once
            out of view; memory_range = 0 = off.
        memory_hold: Longest time a remembered return is kept (s).
        memory_box: (ahead, behind, abeam) extent (m, from the sonar) within which a remembered return
            the sonar cannot see now (out of the fan, |bearing| > memory_fan, or behind a nearer return)
            stops any sway toward its side: eq. (4)'s, the held one, and V u's times memory_visual_gain
            (once, however many remembered points block that side).
        memory_surge: Surge (normalised) added meanwhile to get clear of it lengthwise (forward when it
            is behind the sonar, back when ahead).
        sector_range, sector_bearing: Sector guard (Round 3; the env's ``sonar_sectors``, read by name,
            ignored when absent): no avoidance sway (eq. (4)'s, the held one, D6's reversed one) toward
            a side whose sectors centred at |bearing| >= sector_bearing (rad) show a return within
            sector_range (m), even behind a nearer return; 0 = off.
        sector_back: Surge (normalised) backward while both sides are so blocked and eq. (4) is active.
        sector_memory: Feed D7's per-side return memory from the sectors where the nearest return does
            not feed it: a side's nearest return among its sectors at |bearing| >= memory_bearing (at the
            sector's centre), so an obstacle behind a nearer return is stored too.
        sonar_hfov: The env's sonar aperture (rad, EnvConfig.sonar_hfov_deg): the sectors' bearings.
        auv_speed: The env's AUV velocity-mode scale (m/s per unit command: surge, sway), for the
            dead reckoning of the return memory.
        dead_reckoning: How the return memory (D7) moves a remembered point: ``"command"`` (the
            AUV's last velocity command, as if reached at once) or ``"model"`` (D8: the velocity its own
            surge and sway model, the BlueROV2's mass, added mass and drag, predicts under the
            feed-forward thrust of its commands, thruster lag included; no sensor, no ground truth).
            The model is the honest AUV without a DVL; under "ideal" or with a DVL, whose loops hold
            the commanded velocity, ``dog_walking.vehicle_config`` uses "command" (Round 12).
        memory_points: D9: extra remembered returns per side, kept alongside D7's one point (up to
            MAX_MEMORY_POINTS; 0 = D7's only). Each new return at the side's fan edge refreshes a
            kept point within memory_spacing of it or replaces the one closest to expiring; any kept point
            beside the hull and unseen stops sway toward its side (eq. (4)'s, the held one, V u's
            times memory_visual_gain) but, unlike D7's, adds no surge.
        memory_map: D12: every sonar sector's return within memory_range on a side (not only the
            nearest return at the fan's edge) refreshes or takes one of that side's D9 points, so the
            memory holds the faces of an obstacle the fan swept past (needs ``sonar_sectors`` and
            memory_points > 0).
        memory_spacing: D19 (m): a new return refreshes (moves to itself) the nearest kept D9 point
            within this distance, else takes a slot of its own, so a face the fan swept past is kept as
            points this far apart (0.3 m in Round 5-10: one point slid along the face, the rest was lost).
        memory_blend: D19: a refreshed point moves to memory_blend x its old place + (1 - memory_blend)
            x the new return, averaging a surface's repeated returns against the sonar's range noise
            (in [0, 1); 0 in Round 5-10: the return replaced the point).
        memory_push, memory_push_gain: D11: a remembered point out of the sonar's view closer than
            memory_push (m, 0 = off) to the hull's footprint pushes the AUV away from it, memory_push_gain
            (normalised command) x (1 - clearance / memory_push), over the points (D9's, which hold every
            return D7's does, or D7's when memory_points = 0) and clipped to o_max: without a DVL a
            stopped sway command does not stop the drift.
        memory_push_pool: How D11 combines the points' pushes: ``"max"`` (D19: the strongest on each
            side of the hull, so the push does not grow with the memory's density) or ``"sum"``
            (Round 6-10). With memory_points = 0 (D7's one point per side) the two are the same.
        reverse_room, reverse_close: D13 (opt-in, 0 = off): the AUV keeps the water it has come
            through behind its stern (its dead-reckoned forward travel, at most reverse_room m, less its
            backing and the stern's sideways sweep by yaw) and with none left commands no backward
            surge, unless its nearest return is nearer than reverse_close (m). It stops the command, not
            the coast (the AUV backs on by its momentum). Off by default: it counts travel through the
            water, and a current carries the AUV over ground it has not come through.
        sway_barrier: D14 (1/s, 0 = off): the sway velocity the memory's dead reckoning uses (D8's
            model, or the last command with dead_reckoning="command") toward an unseen D9 point abreast
            of the hull may close at most sway_barrier x its clearance (m/s); sway toward it is capped at
            that, and past it the AUV brakes, commanding the excess away. Needs memory_points > 0.
        barrier_margin: D18 (m, 0 = off): D14 counts a point's clearance less this, as the surface the
            point was sampled from may reach nearer the hull than the point.
        launch_clearance, launch_rate, launch_close: D15 (0 = off; on since Round 9): launch_clearance is the
            water (m) the AUV is trusted to have around its launch point (its sonar looks ahead: behind
            and beside where it was launched is water it never saw). While a corner of its footprint is
            behind the launch point's beam line, the corner's distance from that point may grow at most
            launch_rate (1/s) x its margin to launch_clearance (m/s, by its own model velocity and the
            gyro), and eq. (4) backs off only a return nearer than launch_close (m), so the AUV creeps on
            past the line. On since Round 9, with D17 (alone, in Round 8, it traded wall hits for
            timeouts; docs/controllers.md).
        launch_latch: D15 off for the rest of the episode once D16 shows a current (Rounds 9-13: its
            launch point was then dead-reckoned through the water). False since Round 14: with D16's
            current in the dead reckoning and D20's commands over the ground, the guard holds in a
            current too (its launch point keeps the drift from before D16's first estimate).
        current_prior, current_floor: D16 (0 = off): the AUV estimates the water current from its sonar
            (the part of a static surface's range rate its own motion through the water does not
            explain), a least-squares fit with current_prior readings' weight on no current, and adds
            it to D8's velocity for the memory and D13-D15 when it is at least current_floor (m/s;
            below that its own model's errors in still water could make it) (docs/controllers.md,
            Round 8; the prior 20 readings then, 0.5 since Round 12).
        current_compensation, current_z: D20 (Round 12): the AUV takes current_compensation x D16's
            current off its surge and sway commands, so an AUV pushed through the water by feed-forward
            thrust moves over the ground as commanded; and D16's fit counts as none unless it lies more
            than current_z standard errors (by its readings' own scatter) from none (0 = no test).
            The test is a gate chosen on the training tanks, not a calibrated significance level.
        current_recarry: D23 (Round 16): when D16's estimate changes, every dead-reckoned point (D7's and
            D9's remembered returns, D15's launch point) is moved by the change x its age, as if carried
            with the latest estimate all along (a current is steady in the tank: the fit's own premise).
            Without it a point keeps the drift of the estimates it was carried with, the first seconds'
            included (Rounds 8-15).
        current_rate: D26 (Round 19): how D16 and D21 read a surface's rate over their window of
            CURRENT_WINDOW steps: ``"slope"``, the least-squares slope over every step of it, or
            ``"ends"``, the difference of its two ends (Rounds 8-18), whose error under the sonar's range
            noise is about 1.9 times the slope's.
        current_walls, sonar_beams: D21 (Round 13; Round 14's chord and window): a flat wall beside the
            AUV in the three outer sectors of a side (their edge beams, at bearings the sonar's
            sonar_beams and sonar_hfov fix) adds readings of the current along its normal to D16's fit:
            across the heading, where D16's nearest return sees little.
        match_vehicle: ``dog_walking.vehicle_config`` applies what the env's AUV dictates (True): the
            env's sonar_beams and (Round 14) aperture, and for an AUV whose velocity loop closes over the ground (preset
            "ideal", or a DVL) dead_reckoning="command" with D16 and D20 off; False leaves the config as
            given (e.g. Round 11's ideal rows).
        lambda_room: D22 (Round 15; 0 = off): at the onset of an avoidance (eq. (4) engaging with no
            avoidance under way) the AUV sets lambda to the side of its sonar's fan with more lateral
            room (per side, the sum over its sectors of min(range, lambda_room) x |sin bearing|, m)
            rather than keep lam0 or the side it was last told; not while it reports a Level 2 turn
            (level2_hold), nor in the baseline or without ``lambda_inference`` (lambda fixed at lam0).
            Level 2 still flips lambda during an avoidance (docs/controllers.md, Round 15).
        level2_hold: How long the AUV reports Level 2 after a flip (s; the record's, and D22 does not choose then).
    """

    # --- path following
    path_kp: float = 2.5  # saturates beyond p_max / path_kp = 0.22 m of cross-track error: laterally stiff (docs/controllers.md)
    path_kd: float = 0.5
    p_max: float = 0.55  # 0.1375 m/s = asv_xi_max (the paper's balance); training tanks (round 4, docs/controllers.md)
    path_yaw_kp: float = 0.5
    path_heading: str = "segment"  # track the planned segment (Groves 2019): body lateral error = cross-track
    path_yaw_max: float = 0.12  # 0.096 rad/s
    # --- visual connection
    asv_xi_max: tuple[float, float] = (0.55, 0.55)
    auv_xi_max: tuple[float, float] = (0.5, 0.5)
    asv_rho: float = 0.6  # step to Xi_max at the Omega_S edge (authors' "danger" constant, docs/model.md M3)
    auv_rho: float = 0.6
    vis_damping: float = 0.0
    asv_yaw_gain: float = 0.1
    asv_yaw_max: float = 0.06
    auv_yaw_gain: float = 0.3
    auv_yaw_max: float = 0.05  # 0.05 rad/s: slow, so the AUV's own turn never looks like a Level 2 cue
    # --- AUV hold
    depth_ref: float = 1.5
    depth_kp: float = 2.0
    attitude_kp: float = 1.0
    # --- Level 1
    alpha: float = 0.4  # alpha / d_safe > Xi_max: the repulsion is saturated whenever active
    d_safe: float = 0.55  # Round 18, training tanks (0.6 before; 0.7 needs detours beyond the image)
    o_max: tuple[float, float] = (0.5, 0.5)
    avoid_hold: float = 12.0  # tuned on the training tanks (issue 11); 8 s under ideal (docs/controllers.md)
    d_hold: float = 0.85  # Round 18, training tanks (0.8 since round 1); the sonar reads 0.6-0.85 m sliding past
    beta: float = 0.2
    t_o: float = 4.0
    weighting_rate_hz: float = 1.0
    weighting_mode: str = "window"
    weighting_release: float = 0.5  # hysteresis (D4): 1 s pulses 17-18 % -> 7 % of engagements
    lam0: int = 1
    # --- Level 2
    d_wall_safe: float = 1.5  # tuned on the training tanks with side-wall d_W (1.3 before, fitted to the built-ins)
    turn_rate: float = 0.6  # 0.48 rad/s
    t_1: float = 1.0
    turn_cooldown: float = 15.0  # 3 s: repeated yanks spin both robots (case 3 timeout)
    stall_time: float = 45.0  # D17, Round 9 (training tanks)
    stall_progress: float = 0.5
    yaw_change_threshold: float = 0.25  # with the 2 s window: a 1 s turn at 0.48 rad/s fits to ~0.33 rad
    yaw_rate_window: float = 2.0  # 1.0 doubles the noisy flips on the training tanks (docs/controllers.md)
    yaw_rate_samples: int = 4
    flip_defer_bearing: float = 1.0  # ~57 deg: the sonar's +-65 deg edge is "alongside"
    side_guard_bearing: float = 1.0
    reverse_bearing: float = 0.2  # D6, training tanks: 0.0-0.4 rad the same; a return dead ahead keeps lambda
    reverse_range: float = 0.4  # D6, training tanks: 0.3-0.5 m; 0.5 trades collisions for timeouts
    memory_range: float = 1.7  # Round 19 (1.5 since Round 6 with D12; 1.0 before)
    memory_bearing: float = 0.8  # 0.6-1.0 the same
    memory_hold: float = 120.0  # Round 6 (60 s before; 180 s the same); dropped sooner once x_back behind
    memory_box: tuple[float, float, float] = (0.4, 1.2, 0.5)  # Round 6: abeam 0.5 m (Round 5: 0.6, behind 1.2)
    memory_visual_gain: float = 1.0  # Round 11 with D19 (Round 6-10: 0.5; 0 before)
    memory_fan: float = 1.0
    memory_surge: float = 0.2
    sector_range: float = 0.0
    sector_bearing: float = 0.8
    sector_back: float = 0.0
    sector_memory: bool = False
    sonar_hfov: float = math.radians(130.0)
    auv_speed: tuple[float, float] = (0.5, 0.45)  # the env's velocity-mode scale (m/s per unit command)
    dead_reckoning: str = "model"  # D8, Round 5
    memory_points: int = 16  # D19, Round 11 (D9, Round 5-10: 8)
    memory_map: bool = True  # D12, Round 6
    memory_spacing: float = 0.1  # D19, Round 11 (0.3 before)
    memory_blend: float = 0.5  # D19, Round 11 (0 before)
    memory_push: float = 0.2  # D11, Round 18 (0.15 since Round 6)
    memory_push_gain: float = 1.0
    memory_push_pool: str = "max"  # D19, Round 11 ("sum" before)
    reverse_room: float = 0.0  # D13, Round 7: off (it costs in currents)
    reverse_close: float = 0.0  # D13: backs anyway from a return nearer than this (m)
    sway_barrier: float = 0.5  # D14, Round 7
    barrier_margin: float = 0.0  # D18, Round 10: off (opt-in)
    launch_clearance: float = 1.2  # D15, Round 9 (with D17; latched off in a current until Round 14; off in Round 8)
    launch_rate: float = 0.5
    launch_close: float = 0.45
    launch_latch: bool = False  # Round 14 (True in Rounds 9-13)
    lambda_room: float = 1.0  # D22, Round 15 (training tanks; 0 before)
    current_prior: float = 0.5  # D20, Round 12 (D16, Rounds 8-11: 20 readings)
    current_floor: float = 0.01  # D16: m/s
    current_compensation: float = 1.0  # D20, Round 12 (0 before)
    current_z: float = 2.0  # D20, Round 12 (0 before)
    current_walls: bool = True  # D21, Round 13 (off before)
    current_recarry: bool = True  # D23, Round 16 (training tanks; off before)
    current_rate: str = "slope"  # D26, Round 19 (training tanks; "ends" before)
    sonar_beams: int = 64  # the sonar's beams (env sonar_beams): D21 reads the sectors' edge beams
    match_vehicle: bool = True  # Round 12: vehicle_config sets what the env's AUV dictates
    level2_hold: float = 2.0

    def __post_init__(self) -> None:
        for name in ("path_kp", "path_kd", "path_yaw_kp", "vis_damping", "asv_yaw_gain", "auv_yaw_gain",
                     "depth_kp", "attitude_kp", "alpha", "avoid_hold", "turn_cooldown", "level2_hold",
                     "weighting_release"):
            check_number(name, getattr(self, name), lo=0.0)
        for name in ("asv_rho", "auv_rho", "p_max", "path_yaw_max", "asv_yaw_max", "auv_yaw_max", "turn_rate"):
            check_number(name, getattr(self, name), lo=0.0, hi=1.0, lo_open=True)
        for name in ("asv_xi_max", "auv_xi_max", "o_max"):
            pair = getattr(self, name)
            if not isinstance(pair, tuple) or len(pair) != 2:
                raise ValueError(f"{name} must be a tuple (surge, sway), got {pair!r}")
            for i, v in enumerate(pair):
                check_number(f"{name}[{i}]", v, lo=0.0, hi=1.0, lo_open=True)
        check_number("depth_ref", self.depth_ref, lo=0.0, lo_open=True)
        check_number("d_safe", self.d_safe, lo=0.0, lo_open=True)
        check_number("d_hold", self.d_hold, lo=self.d_safe)
        check_number("beta", self.beta, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
        check_number("t_o", self.t_o, lo=0.0, lo_open=True)
        check_number("weighting_rate_hz", self.weighting_rate_hz, lo=0.0, lo_open=True)
        if self.path_heading not in ("segment", "waypoint"):
            raise ValueError(f"path_heading must be 'segment' or 'waypoint', got {self.path_heading!r}")
        if self.weighting_mode not in WEIGHTING_MODES:
            raise ValueError(f"weighting_mode must be one of {WEIGHTING_MODES}, got {self.weighting_mode!r}")
        if self.lam0 not in (1, -1) or isinstance(self.lam0, bool):
            raise ValueError(f"lam0 must be 1 (left) or -1 (right), got {self.lam0!r}")
        check_number("d_wall_safe", self.d_wall_safe, lo=0.0, lo_open=True)
        check_number("t_1", self.t_1, lo=0.0, lo_open=True)
        check_number("stall_time", self.stall_time, lo=0.0)
        check_number("stall_progress", self.stall_progress, lo=0.0, lo_open=True)
        check_number("yaw_change_threshold", self.yaw_change_threshold, lo=0.0, hi=math.pi, lo_open=True)
        check_number("yaw_rate_window", self.yaw_rate_window, lo=0.0, lo_open=True)
        check_number("flip_defer_bearing", self.flip_defer_bearing, lo=0.0, hi=math.pi)
        check_number("side_guard_bearing", self.side_guard_bearing, lo=0.0, hi=math.pi)
        check_number("reverse_bearing", self.reverse_bearing, lo=0.0, hi=math.pi)
        check_number("reverse_range", self.reverse_range, lo=0.0)
        check_number("memory_range", self.memory_range, lo=0.0)
        check_number("memory_bearing", self.memory_bearing, lo=0.0, hi=math.pi)
        check_number("memory_hold", self.memory_hold, lo=0.0, lo_open=True)
        check_number("memory_visual_gain", self.memory_visual_gain, lo=0.0, hi=1.0)
        check_number("memory_fan", self.memory_fan, lo=0.0, hi=math.pi)
        check_number("memory_surge", self.memory_surge, lo=0.0, hi=1.0)
        check_number("memory_push", self.memory_push, lo=0.0)
        check_number("memory_push_gain", self.memory_push_gain, lo=0.0, hi=1.0)
        check_number("reverse_room", self.reverse_room, lo=0.0)
        check_number("reverse_close", self.reverse_close, lo=0.0)
        check_number("sway_barrier", self.sway_barrier, lo=0.0)
        check_number("barrier_margin", self.barrier_margin, lo=0.0)
        check_number("memory_spacing", self.memory_spacing, lo=0.0, lo_open=True)
        check_number("memory_blend", self.memory_blend, lo=0.0, hi=1.0, hi_open=True)
        check_number("launch_clearance", self.launch_clearance, lo=0.0)
        check_number("launch_rate", self.launch_rate, lo=0.0)
        check_number("launch_close", self.launch_close, lo=0.0)
        check_number("current_prior", self.current_prior, lo=0.0)
        check_number("current_floor", self.current_floor, lo=0.0)
        check_number("current_compensation", self.current_compensation, lo=0.0, hi=1.0)
        check_number("current_z", self.current_z, lo=0.0)
        check_number("lambda_room", self.lambda_room, lo=0.0)
        check_number("sector_range", self.sector_range, lo=0.0)
        check_number("sector_bearing", self.sector_bearing, lo=0.0, hi=math.pi)
        check_number("sector_back", self.sector_back, lo=0.0, hi=1.0)
        check_number("sonar_hfov", self.sonar_hfov, lo=0.0, hi=2.0 * math.pi, lo_open=True)
        if isinstance(self.memory_points, bool) or not isinstance(self.memory_points, int) \
                or not 0 <= self.memory_points <= MAX_MEMORY_POINTS:
            raise ValueError(f"memory_points must be an integer in 0..{MAX_MEMORY_POINTS}, got {self.memory_points!r}")
        if self.dead_reckoning not in ("command", "model"):
            raise ValueError(f"dead_reckoning must be 'command' or 'model', got {self.dead_reckoning!r}")
        if self.current_rate not in ("slope", "ends"):
            raise ValueError(f"current_rate must be 'slope' or 'ends', got {self.current_rate!r}")
        if self.memory_push_pool not in ("max", "sum"):
            raise ValueError(f"memory_push_pool must be 'max' or 'sum', got {self.memory_push_pool!r}")
        for name in ("sector_memory", "memory_map", "launch_latch", "current_walls", "current_recarry",
                     "match_vehicle"):
            check_flag(name, getattr(self, name))
        for name, size in (("memory_box", 3), ("auv_speed", 2)):
            values = getattr(self, name)
            if not isinstance(values, tuple) or len(values) != size:
                raise ValueError(f"{name} must be a tuple of {size} positive numbers, got {values!r}")
            for i, v in enumerate(values):
                check_number(f"{name}[{i}]", v, lo=0.0, lo_open=True)
        if isinstance(self.sonar_beams, bool) or not isinstance(self.sonar_beams, int) or self.sonar_beams < 2:
            raise ValueError(f"sonar_beams must be an integer >= 2, got {self.sonar_beams!r}")
        if isinstance(self.yaw_rate_samples, bool) or not isinstance(self.yaw_rate_samples, int) \
                or self.yaw_rate_samples < 2:
            raise ValueError(f"yaw_rate_samples must be an integer >= 2, got {self.yaw_rate_samples!r}")

    def replace(self, **changes: Any) -> DogWalkingConfig:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))
