"""Vehicle parameter sets: BlueROV2 Heavy (AUV, 6 DoF) and MallARD (ASV, planar 3 DoF).

Constants carry their source (see ``docs/model.md``). Parameters are stored as
given by the sources, in Fossen's FRD body frame with positive damping and added-mass magnitudes;
derived quantities (M, M^-1, the allocation pseudo-inverse, the wrench limits) are computed by
:class:`VehicleModel`, never stored as defaults.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from dogwalk_env.checks import check_choice, check_flag
from dogwalk_env.hulls import ASV_HULL, AUV_HULL
from dogwalk_env.physics.fossen import GRAVITY, mass_matrix_rigid_body
from dogwalk_env.physics.frames import FLU_FROM_FRD

#: Degrees of freedom in Fossen's order.
DOF_NAMES: Final[tuple[str, ...]] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: Most thrusters of any vehicle; the packed arrays are padded to this.
MAX_THRUSTERS: Final[int] = 8
#: Fresh-water density of a test tank (kg/m^3).
RHO_FRESH: Final[float] = 1000.0


def _vec(values: object, n: int, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


@dataclass(frozen=True, kw_only=True, eq=False)
class VehicleModel:
    """Parameters of one Fossen vehicle, in the FRD body frame at the body origin (CO).

    Attributes:
        name: Human-readable name.
        mass: Rigid-body mass m (kg).
        inertia: Principal moments of inertia [I_x, I_y, I_z] about the CG (kg m^2).
        r_g: Centre of gravity in the body frame (m).
        r_b: Centre of buoyancy in the body frame (m); negative z is above the CO (FRD).
        added_mass: Diagonal added-mass magnitudes [X_udot .. N_rdot] (kg, kg m^2), positive.
        damping_linear: Linear damping magnitudes [X_u .. N_r] (N s/m, N m s/rad).
        damping_quadratic: Quadratic damping magnitudes [X_u|u| .. N_r|r|] (N s^2/m^2, N m s^2/rad^2).
        weight: W = m g (N).
        buoyancy: B = rho g displaced volume (N).
        thruster_matrix: Allocation matrix T (6 x n) with tau = T f, f thrust per thruster (N).
        thrust_min: Most negative thrust per thruster (N), <= 0.
        thrust_max: Most positive thrust per thruster (N), >= 0.
        thruster_time_constant: First-order thrust lag (s).
        controlled_dofs: Indices (Fossen order) of the DoFs the action commands.
        max_velocity: Velocity-mode scale per controlled DoF (m/s or rad/s): action 1.0 commands this.
        autopilot_bandwidth: Velocity-loop gain per DoF (1/s): the tracking time constant is its inverse.
        autopilot_integral: Integral gain per DoF (1/s^2), rejects current and model mismatch.
        hull: Bounding box (length, beam, height) (m) for collisions.
        thrust_curve: None (the default): each thruster makes the thrust its allocation asks for, as
            when the onboard software inverts the thruster's thrust-command curve (docs/model.md M1.6).
            Else (deadband, exponents for f > 0, exponents for f < 0): the command is linear in the
            demand, u = f / limit, and the thrust is limit * ((|u| - deadband) / (1 - deadband))^k
            (0 inside the deadband), k per thruster and direction (:func:`t200_thrust`).
        heave_from_pressure: False (the default): the onboard velocity loops (actuation's
            MODE_VELOCITY_NO_DVL and MODE_VELOCITY_DVL) read the body heave rate w. True: they read w
            solved from the pressure depth's rate over the previous substep and the u, v they believe,
            (zdot + u sin theta - v cos theta sin phi) / (cos theta cos phi), as a pressure sensor and
            the IMU give it (docs/model.md M9). Other modes and planar craft ignore it.
    """

    name: str
    mass: float
    inertia: np.ndarray
    r_g: np.ndarray
    r_b: np.ndarray
    added_mass: np.ndarray
    damping_linear: np.ndarray
    damping_quadratic: np.ndarray
    weight: float
    buoyancy: float
    thruster_matrix: np.ndarray
    thrust_min: np.ndarray
    thrust_max: np.ndarray
    thruster_time_constant: float
    controlled_dofs: tuple[int, ...]
    max_velocity: np.ndarray
    autopilot_bandwidth: np.ndarray
    autopilot_integral: np.ndarray
    hull: tuple[float, float, float]
    thrust_curve: tuple[float, np.ndarray, np.ndarray] | None = None
    heave_from_pressure: bool = False
    # Derived in __post_init__.
    mass_matrix: np.ndarray = field(init=False, repr=False)
    mass_matrix_inv: np.ndarray = field(init=False, repr=False)
    allocation: np.ndarray = field(init=False, repr=False)
    wrench_max: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.mass <= 0:
            raise ValueError(f"mass must be > 0 kg, got {self.mass}")
        for name in ("inertia", "r_g", "r_b"):
            object.__setattr__(self, name, _vec(getattr(self, name), 3, name))
        for name in ("added_mass", "damping_linear", "damping_quadratic", "autopilot_bandwidth", "autopilot_integral"):
            arr = _vec(getattr(self, name), 6, name)
            if np.any(arr < 0):
                raise ValueError(f"{name} must be >= 0 (magnitudes), got {arr}")
            object.__setattr__(self, name, arr)
        if np.any(self.inertia <= 0):
            raise ValueError(f"inertia must be > 0, got {self.inertia}")
        t = np.asarray(self.thruster_matrix, dtype=np.float64)
        if t.ndim != 2 or t.shape[0] != 6 or not 1 <= t.shape[1] <= MAX_THRUSTERS:
            raise ValueError(f"thruster_matrix must be 6 x n with 1 <= n <= {MAX_THRUSTERS}, got {t.shape}")
        n = t.shape[1]
        object.__setattr__(self, "thruster_matrix", t)
        f_min = _vec(self.thrust_min, n, "thrust_min")
        f_max = _vec(self.thrust_max, n, "thrust_max")
        if np.any(f_min > 0) or np.any(f_max < 0):
            raise ValueError("thrust_min must be <= 0 and thrust_max >= 0 for every thruster")
        object.__setattr__(self, "thrust_min", f_min)
        object.__setattr__(self, "thrust_max", f_max)
        if self.thrust_curve is not None:
            if not isinstance(self.thrust_curve, tuple) or len(self.thrust_curve) != 3:
                raise ValueError(f"thrust_curve must be None or (deadband, exponents f > 0, exponents f < 0), "
                                 f"got {self.thrust_curve!r}")
            dead, k_pos, k_neg = self.thrust_curve
            if not 0.0 <= float(dead) < 1.0:
                raise ValueError(f"thrust_curve deadband must be in [0, 1), got {dead}")
            k_pos, k_neg = _vec(k_pos, n, "thrust_curve exponents (f > 0)"), _vec(k_neg, n, "thrust_curve exponents (f < 0)")
            if np.any(k_pos <= 0) or np.any(k_neg <= 0):
                raise ValueError("thrust_curve exponents must be > 0")
            object.__setattr__(self, "thrust_curve", (float(dead), k_pos, k_neg))
        check_flag("heave_from_pressure", self.heave_from_pressure)
        if self.thruster_time_constant <= 0:
            raise ValueError(f"thruster_time_constant must be > 0 s, got {self.thruster_time_constant}")
        dofs = tuple(int(i) for i in self.controlled_dofs)
        if not dofs or any(i not in range(6) for i in dofs) or len(set(dofs)) != len(dofs):
            raise ValueError(f"controlled_dofs must be distinct indices in 0..5, got {self.controlled_dofs}")
        object.__setattr__(self, "controlled_dofs", dofs)
        vmax = _vec(self.max_velocity, len(dofs), "max_velocity")
        if np.any(vmax <= 0):
            raise ValueError(f"max_velocity must be > 0, got {vmax}")
        object.__setattr__(self, "max_velocity", vmax)

        m = mass_matrix_rigid_body(self.mass, self.inertia, self.r_g) + np.diag(self.added_mass)
        object.__setattr__(self, "mass_matrix", m)
        object.__setattr__(self, "mass_matrix_inv", np.linalg.inv(m))
        alloc = np.linalg.pinv(t)  # least-norm allocation f = T^+ tau, as MallARD's cmd2thruster.py
        object.__setattr__(self, "allocation", alloc)
        # Largest wrench each controlled DoF can produce alone with every thruster within its limits:
        # this is what a normalised wrench action of 1.0 asks for.
        wmax = np.zeros(6)
        for i in dofs:
            f = alloc[:, i]
            ratios = np.where(f > 0, f / f_max, np.where(f < 0, f / f_min, 0.0))
            # Symmetric bound: the weaker of +e_i and -e_i, so +-1 are equally achievable.
            neg = np.where(-f > 0, -f / f_max, np.where(-f < 0, -f / f_min, 0.0))
            wmax[i] = 1.0 / max(ratios.max(), neg.max())
        object.__setattr__(self, "wrench_max", wmax)

    @property
    def n_thrusters(self) -> int:
        """Number of thrusters."""
        return int(self.thruster_matrix.shape[1])

    @property
    def planar(self) -> bool:
        """True for a surface craft restricted to surge, sway and yaw."""
        return set(self.controlled_dofs) == {0, 1, 5}

    def replace(self, **changes: object) -> VehicleModel:
        """A copy with some parameters changed (derived quantities recomputed)."""
        return dataclasses.replace(self, **changes)


#: T200 thrust at 14 V, full throttle (N): Blue Robotics' published T200 performance data, 4.52 kgf
#: forward and 3.52 kgf reverse (docs/model.md M1.6); the BlueROV2's battery is 14.8 V nominal.
T200_FORWARD: Final[float] = 44.3
T200_REVERSE: Final[float] = 34.5
#: Which sign of each BlueROV2 Heavy thruster's f (Wu's columns) is the T200's forward (stronger)
#: direction: +1 or -1. Horizontal 1-4: Blue Robotics mounts the front pair facing back and the rear
#: pair facing forward, so every one thrusts forward when its f < 0 in Wu's columns (docs/model.md
#: M1.6); vertical 5-8: not given by the sources, assumed +1 (forward = positive f).
T200_FORWARD_SIGN: Final[tuple[int, ...]] = (-1, -1, -1, -1, 1, 1, 1, 1)


#: The T200's thrust against its ESC command at 14 V [T200] (docs/model.md M1.6): no thrust within
#: +-T200_DEADBAND_US of the 1500 us neutral, then thrust = limit * ((|pwm - 1500| - 30) / 370)^k up to
#: the full command at +-400 us, k fitted to the published curve (forward 0.5 / 1 / 2 / 3 / 4.52 kgf at
#: 1600 / 1650 / 1735 / 1801 / 1896 us; reverse 0.5 / 1 / 2 / 3 / 3.52 kgf at 1387 / 1326 / 1229 /
#: 1148 / 1102 us): largest error 0.68 N forward (1.5 % of full thrust), 0.67 N reverse (1.9 %).
T200_DEADBAND_US: Final[float] = 30.0
T200_SPAN_US: Final[float] = 400.0
T200_EXPONENT_FORWARD: Final[float] = 1.34
T200_EXPONENT_REVERSE: Final[float] = 1.31
#: ``thrust_curve`` values of :func:`bluerov2_heavy` (EnvConfig.thrust_curve).
THRUST_CURVES: Final[tuple[str, ...]] = ("inverted", "linear")


def _t200_branch(signed: np.ndarray, forward_sign: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(full thrust, exponent) for each value's direction (``signed``'s sign against ``forward_sign``),
    and the deadband as a fraction of the full command; a one-line error for a bad ``forward_sign``."""
    if forward_sign not in (1, -1) or isinstance(forward_sign, bool):
        raise ValueError(f"forward_sign must be 1 or -1, got {forward_sign!r}")
    fwd = np.sign(signed) == forward_sign
    limit = np.where(fwd, T200_FORWARD, T200_REVERSE)
    return limit, np.where(fwd, T200_EXPONENT_FORWARD, T200_EXPONENT_REVERSE), T200_DEADBAND_US / T200_SPAN_US


def t200_thrust(pwm: float | np.ndarray, *, forward_sign: int = 1) -> np.ndarray:
    """T200 thrust (N, sign of f in the thruster's own frame) for an ESC command ``pwm`` (us), by the
    curve above; ``forward_sign`` (1 or -1) is which sign of f the thruster's forward (stronger)
    direction is."""
    u = (np.asarray(pwm, dtype=np.float64) - 1500.0) / T200_SPAN_US
    limit, k, dead = _t200_branch(u, forward_sign)
    x = np.clip((np.minimum(np.abs(u), 1.0) - dead) / (1.0 - dead), 0.0, None)
    return np.sign(u) * limit * x**k


def t200_pwm(thrust: float | np.ndarray, *, forward_sign: int = 1) -> np.ndarray:
    """The exact inverse of :func:`t200_thrust` for ``thrust`` (N, clipped to the limits), rounded to a
    whole microsecond: what an autopilot that inverts the curve sends (ArduSub writes integer
    microseconds). Its thrust is within half a 1 us step of ``thrust`` (0.081 N where steepest)."""
    f = np.asarray(thrust, dtype=np.float64)
    limit, k, dead = _t200_branch(f, forward_sign)
    x = np.minimum(np.abs(f) / limit, 1.0) ** (1.0 / k)
    u = np.where(f == 0.0, 0.0, np.sign(f) * (dead + (1.0 - dead) * x))
    return np.rint(1500.0 + T200_SPAN_US * u)


def bluerov2_heavy(*, water_density: float = RHO_FRESH, t200: bool = False,
                   thrust_curve: str = "inverted", heave_from_pressure: bool = False) -> VehicleModel:
    """BlueROV2 Heavy, parameters of von Benzon et al., JMSE 10(12):1898 (2022) [vB].

    Allocation matrix of the eight T200 thrusters from Wu (2018, Flinders PhD thesis) as transcribed
    by OsloMet-OceanLab/BlueROV2; thrust limits +-40 N per thruster (Wu p. 39ff, and the saturation of
    the vB-based input map), or with ``t200`` (the "honest" preset) the T200's asymmetric limits
    (T200_FORWARD / T200_REVERSE by T200_FORWARD_SIGN). With ``t200``, ``thrust_curve`` says how the
    autopilot commands them: ``"inverted"`` (it inverts the T200's curve, so each makes the thrust asked
    for, to within the 1 us command step) or ``"linear"`` (stock ArduSub: the command is linear in the
    demand and the thrust follows the curve). ``heave_from_pressure``: VehicleModel's. See docs/model.md
    M1 and M9.
    """
    check_choice("thrust_curve", thrust_curve, THRUST_CURVES)
    if thrust_curve == "linear" and not t200:
        raise ValueError("thrust_curve='linear' needs t200=True (the curve is the T200's)")
    curve = None
    if thrust_curve == "linear":
        fwd = np.array(T200_FORWARD_SIGN) > 0
        curve = (T200_DEADBAND_US / T200_SPAN_US, np.where(fwd, T200_EXPONENT_FORWARD, T200_EXPONENT_REVERSE),
                 np.where(fwd, T200_EXPONENT_REVERSE, T200_EXPONENT_FORWARD))
    if t200:
        sign = np.array(T200_FORWARD_SIGN, dtype=np.float64)
        f_min = np.where(sign < 0, -T200_FORWARD, -T200_REVERSE)
        f_max = np.where(sign > 0, T200_FORWARD, T200_REVERSE)
    else:
        f_min, f_max = np.full(8, -40.0), np.full(8, 40.0)  # N [Wu]
    mass = 13.5  # kg [vB]
    displaced_volume = 0.0134  # m^3 [vB]
    return VehicleModel(
        name="BlueROV2 Heavy",
        mass=mass,
        inertia=np.array([0.26, 0.23, 0.37]),  # kg m^2 [vB]
        r_g=np.zeros(3),  # [vB]
        r_b=np.array([0.0, 0.0, -0.01]),  # CB 1 cm above the CO [vB]
        added_mass=np.array([6.3567, 7.1206, 18.6863, 0.1858, 0.1348, 0.2215]),  # [vB]
        damping_linear=np.array([13.7, 0.0, 33.0, 0.0, 0.8, 0.0]),  # [vB]
        damping_quadratic=np.array([141.0, 217.0, 190.0, 1.192, 0.470, 1.500]),  # [vB]
        weight=mass * GRAVITY,
        buoyancy=water_density * GRAVITY * displaced_volume,
        thruster_matrix=np.array(
            [  # [Wu] rows X, Y, Z, K, M, N; columns thrusters 1..8
                [0.707, 0.707, -0.707, -0.707, 0.0, 0.0, 0.0, 0.0],
                [-0.707, 0.707, -0.707, 0.707, 0.0, 0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.0, -1.0, 1.0, 1.0, -1.0],
                [0.06, -0.06, 0.06, -0.06, -0.218, -0.218, 0.218, 0.218],
                [0.06, 0.06, -0.06, -0.06, 0.12, -0.12, 0.12, -0.12],
                [-0.1888, 0.1888, 0.1888, -0.1888, 0.0, 0.0, 0.0, 0.0],
            ]
        ),
        thrust_min=f_min,
        thrust_max=f_max,
        thruster_time_constant=0.1,  # s; propeller lag as PythonVehicleSimulator's vehicles (estimate)
        controlled_dofs=(0, 1, 2, 3, 4, 5),
        # Thrust-drag balance with 4 x 40 N (docs/model.md M1): surge ~0.85, sway ~0.72, heave ~0.83 m/s.
        # The velocity mode commands at most ~60 % of it so combined motions stay achievable; its rates are
        # lower shares of theirs (yaw ~1/5, roll and pitch ~1/10).
        max_velocity=np.array([0.5, 0.45, 0.5, 0.5, 0.5, 1.0]),
        autopilot_bandwidth=np.array([4.0, 4.0, 4.0, 6.0, 6.0, 4.0]),  # 1/s: ~0.25 s tracking (choice)
        autopilot_integral=np.array([2.0, 2.0, 2.0, 2.0, 2.0, 2.0]),  # 1/s^2 (choice)
        hull=AUV_HULL,
        thrust_curve=curve,
        heave_from_pressure=heave_from_pressure,
    )


def mallard() -> VehicleModel:
    """MallARD ASV, planar surge/sway/yaw; parameters of EEEManchester/MallARD_Sim_2 (docs/model.md M2).

    The Gazebo model has no added mass and quadratic damping only (freefloating_gazebo ``damping`` tag,
    density 1). Its allocation is given in the ROS (FLU) body frame; it is converted to FRD here.
    """
    mass = 10.5 + 4 * 0.3 + 0.16 + 0.27  # chassis + 4 thrusters + ballast + LiDAR (kg) [MallARD_Sim_2]
    a_flu = np.array(
        [  # [X; Y; N] = A f from cmd2thruster.py (FLU body frame)
            [1.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, -1.0],
            [0.2075, -0.2075, 0.2375, -0.2375],
        ]
    )
    t_flu = np.zeros((6, 4))
    t_flu[0], t_flu[1], t_flu[5] = a_flu
    t_frd = FLU_FROM_FRD[:, None] * t_flu
    return VehicleModel(
        name="MallARD",
        mass=mass,
        inertia=np.array([0.17, 0.25, 0.40]),  # kg m^2 [MallARD_Sim_2]
        r_g=np.zeros(3),
        r_b=np.zeros(3),
        added_mass=np.zeros(6),  # none in the Gazebo model
        damping_linear=np.zeros(6),
        damping_quadratic=np.array([120.0, 120.0, 120.0, 2.0, 2.0, 2.0]),  # [MallARD_Sim_2]
        # Floating at its waterline: heave, roll and pitch are not simulated (planar reduction), so
        # weight and buoyancy balance exactly (the model's 1.2 x weight only sets the draft).
        weight=mass * GRAVITY,
        buoyancy=mass * GRAVITY,
        thruster_matrix=t_frd,
        thrust_min=np.full(4, -7.0),  # N [MallARD_Sim_2 control_thrusters.urdf]
        thrust_max=np.full(4, 10.0),  # N
        thruster_time_constant=0.1,  # s (estimate, as the AUV)
        controlled_dofs=(0, 1, 5),
        # Thrust-drag balance: surge sqrt(2*10/120) = 0.41 m/s forward, sqrt(14/120) = 0.34 back; yaw
        # ~1.9 rad/s (docs/model.md M2). The velocity mode commands at most ~75 % of the weaker direction
        # in surge and sway, and about 45 % of the yaw rate.
        max_velocity=np.array([0.25, 0.25, 0.8]),
        autopilot_bandwidth=np.array([4.0, 4.0, 0.0, 0.0, 0.0, 4.0]),
        autopilot_integral=np.array([2.0, 2.0, 0.0, 0.0, 0.0, 2.0]),
        hull=ASV_HULL,
    )


# ---------------------------------------------------------------------------------------------------
# Packing for the compiled step: one flat float64 array per vehicle, read by offset in actuation.py and
# integrator.py.
# ---------------------------------------------------------------------------------------------------
_LAYOUT: Final[tuple[tuple[str, int], ...]] = (
    ("M", 36),
    ("M_INV", 36),
    ("D_LIN", 6),
    ("D_QUAD", 6),
    ("WB", 2),
    ("R_G", 3),
    ("R_B", 3),
    ("MASK", 6),
    ("KV", 6),
    ("KI", 6),
    ("VMAX", 6),
    ("WMAX", 6),
    ("T_THR", 1),
    ("T", 6 * MAX_THRUSTERS),
    ("T_PINV", MAX_THRUSTERS * 6),
    ("F_MIN", MAX_THRUSTERS),
    ("F_MAX", MAX_THRUSTERS),
    # Derived for speed (integrator.vehicle_step_into); appended so the offsets above are unchanged.
    ("M_SYM", 36),  # 0.5 (M + M^T), the part of M that C(nu) depends on (Fossen 2021, eq. 3.46)
    ("N_THR", 1),  # number of real (unpadded) thrusters
    ("DIAG", 1),  # 1.0 when M, 0.5 (M + M^T) and M^-1 are exactly diagonal (enables the diagonal path)
    ("PLANAR", 1),  # 1.0 when the planar path applies as well (see pack)
    ("T_PINV_COLS", 6 * MAX_THRUSTERS),  # T_PINV transposed: DoF j's column at j * MAX_THRUSTERS
    ("T_COLS", MAX_THRUSTERS * 6),  # T transposed: thruster i's column at 6 * i
    ("CURVE", 1),  # 1.0 when the thrust follows a command linear in the demand (VehicleModel.thrust_curve)
    ("F_DEAD", 1),  # that curve's deadband (fraction of the full command)
    ("F_EXP_POS", MAX_THRUSTERS),  # its exponent for f > 0, per thruster
    ("F_EXP_NEG", MAX_THRUSTERS),  # and for f < 0
    ("HEAVE_P", 1),  # 1.0 when the onboard loops read heave from the pressure rate (VehicleModel.heave_from_pressure)
)


def _offsets() -> dict[str, int]:
    out, pos = {}, 0
    for name, size in _LAYOUT:
        out[name] = pos
        pos += size
    out["SIZE"] = pos
    return out


OFFSETS: Final[dict[str, int]] = _offsets()


def pack(model: VehicleModel) -> np.ndarray:
    """The model as one flat float64 array for the compiled step (layout: :data:`OFFSETS`)."""
    n = model.n_thrusters
    t = np.zeros((6, MAX_THRUSTERS))
    t[:, :n] = model.thruster_matrix
    t_pinv = np.zeros((MAX_THRUSTERS, 6))
    t_pinv[:n] = model.allocation
    f_min = np.zeros(MAX_THRUSTERS)
    f_max = np.zeros(MAX_THRUSTERS)
    f_min[:n], f_max[:n] = model.thrust_min, model.thrust_max
    exp_pos, exp_neg = np.ones(MAX_THRUSTERS), np.ones(MAX_THRUSTERS)
    if model.thrust_curve is not None:
        exp_pos[:n], exp_neg[:n] = model.thrust_curve[1], model.thrust_curve[2]
    mask = np.zeros(6)
    vmax = np.zeros(6)
    for j, i in enumerate(model.controlled_dofs):
        mask[i] = 1.0
        vmax[i] = model.max_velocity[j]
    if model.planar:
        mask[:] = 0.0
        mask[[0, 1, 5]] = 1.0
    else:
        mask[:] = 1.0  # a 6-DoF body moves in every DoF, commanded or not
    m = model.mass_matrix
    # Elementwise IEEE operations: the same bits as forming it inside the compiled step.
    m_sym = 0.5 * (m + m.T)
    off = ~np.eye(6, dtype=bool)
    diagonal = bool(np.all(m[off] == 0.0) and np.all(m_sym[off] == 0.0) and np.all(model.mass_matrix_inv[off] == 0.0))
    # The planar path (integrator._substeps_planar) skips heave, roll and pitch. It needs them to stay
    # exactly at rest: frozen by the mask, no thruster force in them, no command or autopilot in them,
    # and no restoring force at zero roll and pitch (g(eta) rows 3-5, Fossen 2021, eq. 4.6). The
    # products are formed in float64 as the compiled step forms them.
    w, b = model.weight, model.buoyancy
    (xg, yg, _), (xb, yb, _) = model.r_g, model.r_b
    planar = bool(
        diagonal and model.planar and np.array_equal(mask, [1.0, 1.0, 0.0, 0.0, 0.0, 1.0])
        and np.all(t[2:5] == 0.0) and np.all(vmax[2:5] == 0.0) and np.all(model.wrench_max[2:5] == 0.0)
        and w - b == 0.0 and yg * w - yb * b == 0.0 and xg * w - xb * b == 0.0
    )
    parts = {
        "M": model.mass_matrix.ravel(),
        "M_INV": model.mass_matrix_inv.ravel(),
        "D_LIN": model.damping_linear,
        "D_QUAD": model.damping_quadratic,
        "WB": np.array([model.weight, model.buoyancy]),
        "R_G": model.r_g,
        "R_B": model.r_b,
        "MASK": mask,
        "KV": model.autopilot_bandwidth,
        "KI": model.autopilot_integral,
        "VMAX": vmax,
        "WMAX": model.wrench_max,
        "T_THR": np.array([model.thruster_time_constant]),
        "T": t.ravel(),
        "T_PINV": t_pinv.ravel(),
        "F_MIN": f_min,
        "F_MAX": f_max,
        "M_SYM": m_sym.ravel(),
        "N_THR": np.array([float(n)]),
        "DIAG": np.array([1.0 if diagonal else 0.0]),
        "PLANAR": np.array([1.0 if planar else 0.0]),
        # Contiguous along the thrusters (or DoFs), so the compiled loops over them vectorise.
        "T_PINV_COLS": t_pinv.T.ravel(),
        "T_COLS": t.T.ravel(),
        "CURVE": np.array([0.0 if model.thrust_curve is None else 1.0]),
        "F_DEAD": np.array([0.0 if model.thrust_curve is None else model.thrust_curve[0]]),
        "F_EXP_POS": exp_pos,
        "F_EXP_NEG": exp_neg,
        "HEAVE_P": np.array([1.0 if model.heave_from_pressure else 0.0]),
    }
    out = np.concatenate([np.asarray(parts[name], dtype=np.float64) for name, _ in _LAYOUT])
    assert out.shape == (OFFSETS["SIZE"],)
    return out
