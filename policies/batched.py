"""The dog walking and VET/IBVS controllers over N tanks (paper Section V), for batched envs.

A batched controller holds one state row per tank and steps every row with one call of the
controller kernel in :mod:`dogwalk_policies.kernels`, the same code the single controllers run: the single
:class:`dogwalk_policies.dog_walking.ASVController` / ``AUVController`` are N = 1 views of these classes, so
row i of a batch gives bit for bit the actions and records of a single controller fed tank i's
observations (``tests/policies/test_batched_controllers.py``).

Use with :class:`dogwalk_env.batched.BatchedDogWalkEnv`::

    env = BatchedDogWalkEnv(1000, scenario="random")
    policy = DOG_WALKING.make_batched(env)   # dogwalk_policies.dog_walking
    obs, infos = env.reset(seed=0)
    policy.reset()
    for _ in range(max_steps):
        obs, rewards, term, trunc, infos = env.step(policy.act(obs))
        policy.reset(infos["_final_obs"])  # auto-reset tanks start their new episode fresh

Each controller reads only its own agent's observation rows, and the two share no mutable object
(the paper's fully distributed setting).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import ClassVar

import numpy as np

from dogwalk_env.physics import bluerov2_heavy
from dogwalk_policies import kernels as K
from dogwalk_policies.base import ControllerRecord
from dogwalk_policies.blocks import ZONE_NAMES, PathFollower
from dogwalk_policies.config import DogWalkingConfig


def _index(fields: Mapping[str, slice], names: tuple[str, ...], optional: tuple[str, ...] = ()) -> np.ndarray:
    """Start index of each needed field (checked to exist), then of each optional one (-1 where the
    env has none), as the kernels' ``ix``."""
    missing = [n for n in names if n not in fields]
    if missing:
        raise KeyError(f"observation lacks field(s) {missing}; has {list(fields)}")
    return np.array([int(fields[n].start) for n in names] + [int(fields[n].start) if n in fields else -1
                                                              for n in optional], dtype=np.int64)


def _steps(seconds: float, dt: float, least: int) -> int:
    """A duration in control steps (rounded, at least ``least``), as the blocks count it."""
    return max(least, round(seconds / dt))


def asv_params(cfg: DogWalkingConfig, dt: float, safe: tuple[float, float], weighting: bool,
               level2: bool) -> tuple[np.ndarray, int]:
    """(ASV parameter vector in kernels.ASV_PARAMS order, weighting window length in steps)."""
    n_window = _steps(cfg.t_o, dt, 1)
    # The window holds t_o rounded to control steps, and "in Omega_I for the whole window" compares with
    # that length: with the unrounded t_o a t_o between two steps (e.g. 3.85 s in 38 slots) never engaged.
    t_o = n_window * dt if cfg.weighting_mode == "window" else cfg.t_o
    values = {
        "safe_x": safe[0], "safe_y": safe[1], "kp": cfg.path_kp, "kd": cfg.path_kd, "p_max": cfg.p_max,
        "path_yaw_kp": cfg.path_yaw_kp, "path_yaw_max": cfg.path_yaw_max,
        "segment": float(cfg.path_heading == "segment"), "wp_jump": PathFollower.WP_JUMP,
        "xi_surge": cfg.asv_xi_max[0], "xi_sway": cfg.asv_xi_max[1], "damping": cfg.vis_damping,
        "yaw_gain": cfg.asv_yaw_gain, "yaw_max": cfg.asv_yaw_max, "dt": dt, "rho": cfg.asv_rho,
        "window": float(cfg.weighting_mode == "window"),
        "eval_every": max(1, round(1.0 / (cfg.weighting_rate_hz * dt))), "t_o": t_o, "beta": cfg.beta,
        "d_wall_safe": cfg.d_wall_safe, "turn_rate": cfg.turn_rate, "n_turn": _steps(cfg.t_1, dt, 1),
        "n_cool": _steps(cfg.turn_cooldown, dt, 0), "use_weighting": float(weighting), "use_level2": float(level2),
        "n_release": _steps(cfg.weighting_release, dt, 0),
        "n_stall": _steps(cfg.stall_time, dt, 0), "stall_progress": cfg.stall_progress,
    }
    return np.array([float(values[k]) for k in K.ASV_PARAMS]), n_window


#: The AUV's own model of itself (D8's dead reckoning): the BlueROV2 Heavy's published parameters.
_AUV = bluerov2_heavy(t200=True)


def auv_params(cfg: DogWalkingConfig, dt: float, safe: tuple[float, float], level2: bool) -> tuple[np.ndarray, int]:
    """(AUV parameter vector in kernels.AUV_PARAMS order, lambda detector ring length n1 = window/dt + 1)."""
    values = {
        "safe_x": safe[0], "safe_y": safe[1], "xi_surge": cfg.auv_xi_max[0], "xi_sway": cfg.auv_xi_max[1],
        "damping": cfg.vis_damping, "yaw_gain": cfg.auv_yaw_gain, "yaw_max": cfg.auv_yaw_max, "dt": dt,
        "rho": cfg.auv_rho, "threshold": cfg.yaw_change_threshold, "n_hold": _steps(cfg.avoid_hold, dt, 0),
        "d_hold": cfg.d_hold, "d_safe": cfg.d_safe, "alpha": cfg.alpha, "o_x": cfg.o_max[0], "o_y": cfg.o_max[1],
        "hold_steps": _steps(cfg.level2_hold, dt, 1), "depth_ref": cfg.depth_ref, "depth_kp": cfg.depth_kp,
        "attitude_kp": cfg.attitude_kp, "use_level2": float(level2), "rate_window": cfg.yaw_rate_window,
        "t_1": cfg.t_1, "min_samples": cfg.yaw_rate_samples, "defer_bearing": cfg.flip_defer_bearing,
        "side_guard": cfg.side_guard_bearing, "reverse_bearing": cfg.reverse_bearing,
        "reverse_range": cfg.reverse_range, "mem_range": cfg.memory_range, "mem_bearing": cfg.memory_bearing,
        "mem_steps": _steps(cfg.memory_hold, dt, 1),
        "mem_front": cfg.memory_box[0], "mem_back": cfg.memory_box[1], "mem_side": cfg.memory_box[2],
        "mem_vu": cfg.memory_visual_gain, "u_scale": cfg.auv_speed[0], "v_scale": cfg.auv_speed[1],
        "fan_half": cfg.memory_fan, "mem_surge": cfg.memory_surge, "sec_range": cfg.sector_range,
        "sec_bearing": cfg.sector_bearing, "sec_back": cfg.sector_back, "sec_memory": float(cfg.sector_memory),
        "sonar_hfov": cfg.sonar_hfov, "dr_model": float(cfg.dead_reckoning == "model"),
        # D8: the AUV's own surge and sway model (the BlueROV2 the env simulates; docs/model.md M1).
        "dr_m_u": _AUV.mass + _AUV.added_mass[0], "dr_m_v": _AUV.mass + _AUV.added_mass[1],
        "dr_dl_u": _AUV.damping_linear[0], "dr_dl_v": _AUV.damping_linear[1],
        "dr_dq_u": _AUV.damping_quadratic[0], "dr_dq_v": _AUV.damping_quadratic[1],
        "dr_lag": _AUV.thruster_time_constant, "pm_points": cfg.memory_points,
        "push_c": cfg.memory_push, "push_gain": cfg.memory_push_gain,
        "map": float(cfg.memory_map), "room": cfg.reverse_room, "room_close": cfg.reverse_close,
        "barrier": cfg.sway_barrier, "margin": cfg.barrier_margin, "mem_spacing": cfg.memory_spacing,
        "mem_blend": cfg.memory_blend, "push_pool": float(cfg.memory_push_pool == "max"),
        "launch": cfg.launch_clearance, "launch_rate": cfg.launch_rate,
        "launch_close": cfg.launch_close, "launch_latch": float(cfg.launch_latch), "cur_prior": cfg.current_prior,
        "cur_floor": cfg.current_floor, "cur_comp": cfg.current_compensation,
        "cur_z": cfg.current_z, "cur_walls": float(cfg.current_walls), "sonar_beams": cfg.sonar_beams,
        "lam_room": cfg.lambda_room, "recarry": float(cfg.current_recarry),
        "cur_slope": float(cfg.current_rate == "slope"),
    }
    return np.array([float(values[k]) for k in K.AUV_PARAMS]), _steps(cfg.yaw_rate_window, dt, 1) + 1


class BatchedController:
    """One agent's controller in N tanks: ``act(obs [N, obs_dim]) -> actions [N, act_dim]`` (float32).

    After ``act``, ``levels`` [N] int and ``zones`` [N] int (codes into ``blocks.ZONE_NAMES``) hold each
    tank's record; ``record(i)`` builds tank i's :class:`ControllerRecord`.

    Args:
        agent: "asv" or "auv".
        fields, dt, safe_area, config: As for the single controllers.
        n_envs: Number of tanks N >= 1.
    """

    agent: ClassVar[str]
    act_dim: ClassVar[int]

    def __init__(self, fields: Mapping[str, slice], dt: float, safe_area: tuple[float, float],
                 config: DogWalkingConfig | None, n_envs: int, params: np.ndarray, ix: np.ndarray,
                 initial: np.ndarray) -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        if dt <= 0:
            raise ValueError(f"dt must be > 0 s, got {dt}")
        self.n_envs = int(n_envs)
        self.fields: dict[str, slice] = dict(fields)
        self.dt = float(dt)
        self.cfg = config or DogWalkingConfig()
        self.safe = (float(safe_area[0]), float(safe_area[1]))
        self._params, self._ix, self._initial = params, ix, initial
        self.state = np.repeat(initial[None, :], self.n_envs, axis=0)
        self.rec = np.zeros((self.n_envs, self._rec_dim()))
        self.reset()

    def _rec_dim(self) -> int:
        raise NotImplementedError

    def _initial_record(self) -> np.ndarray:
        raise NotImplementedError

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Start a new episode in the tanks of ``mask`` ([N] bool or indices; None: every tank)."""
        rows = slice(None) if mask is None else np.asarray(mask)
        self.state[rows] = self._initial
        self.rec[rows] = self._initial_record()

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Actions [N, act_dim] float32 for the observations [N, obs_dim] (one row per tank)."""
        obs = np.asarray(obs)
        if obs.ndim != 2 or obs.shape[0] != self.n_envs:
            raise ValueError(f"{self.agent} observations must have shape ({self.n_envs}, obs_dim), got {obs.shape}")
        actions, self.state, self.rec = self._kernel(obs, self.state, self._params, self._ix)
        return actions

    @staticmethod
    def _kernel(obs: np.ndarray, state: np.ndarray, params: np.ndarray, ix: np.ndarray) -> tuple:
        raise NotImplementedError

    @property
    def levels(self) -> np.ndarray:
        """[N] int: each tank's level at the last ``act``."""
        return self.rec[:, 0].astype(np.int64)

    @property
    def zones(self) -> np.ndarray:
        """[N] int: zone code of the other robot's tag at the last ``act`` (index into ZONE_NAMES)."""
        return self.rec[:, 2].astype(np.int64)

    def record(self, i: int = 0) -> ControllerRecord:
        raise NotImplementedError


class BatchedASVController(BatchedController):
    """The walker in N tanks (see :class:`dogwalk_policies.dog_walking.ASVController` for the equations).

    Args:
        weighting: Use the Level 1 weighting (False: fixed K_P = K_V, the baseline).
        level2: Use Algorithm I (False: the baseline).
    """

    agent = "asv"
    act_dim = 3

    def __init__(self, fields: Mapping[str, slice], dt: float, safe_area: tuple[float, float],
                 config: DogWalkingConfig | None = None, n_envs: int = 1, weighting: bool = True,
                 level2: bool = True) -> None:
        cfg = config or DogWalkingConfig()
        safe = (float(safe_area[0]), float(safe_area[1]))
        self.use_weighting, self.use_level2 = bool(weighting), bool(level2)
        params, n_window = asv_params(cfg, float(dt), safe, self.use_weighting, self.use_level2)
        super().__init__(fields, dt, safe, cfg, n_envs, params, _index(fields, K.ASV_FIELDS),
                         np.zeros(K.ASV_BUF + n_window))

    def _rec_dim(self) -> int:
        return len(K.ASV_RECORD)

    def _initial_record(self) -> np.ndarray:
        return np.array([0.0, 1.0, K.ZONE_SAFE, 0.0, 0.0, 0.0, 0.0, 0.0])

    @staticmethod
    def _kernel(obs: np.ndarray, state: np.ndarray, params: np.ndarray, ix: np.ndarray) -> tuple:
        return K.asv_act(obs, state, params, ix)

    def record(self, i: int = 0) -> ControllerRecord:
        """Tank i's record of the last ``act`` (the single controller's ``record``)."""
        level, k_ratio, zone, avoiding, integral, mu, turns, stalls = self.rec[i].tolist()
        return ControllerRecord(level=int(level), k_ratio=k_ratio, zone=ZONE_NAMES[int(zone)], avoiding=avoiding > 0.5,
                                extra={"k_integral": integral, "mu": mu, "turns": turns, "stalls": stalls})


class BatchedAUVController(BatchedController):
    """The dog in N tanks (see :class:`dogwalk_policies.dog_walking.AUVController` for the equations).

    Args:
        level2: Read the ASV's Level 2 cue and update lambda, and choose it by D22 (False: fixed lambda, the baseline).
    """

    agent = "auv"
    act_dim = 6

    def __init__(self, fields: Mapping[str, slice], dt: float, safe_area: tuple[float, float],
                 config: DogWalkingConfig | None = None, n_envs: int = 1, level2: bool = True) -> None:
        cfg = config or DogWalkingConfig()
        safe = (float(safe_area[0]), float(safe_area[1]))
        self.use_level2 = bool(level2)
        params, n1 = auv_params(cfg, float(dt), safe, self.use_level2)
        initial = np.zeros(K.AUV_BUF + 3 * n1)
        initial[K.S_LAM] = initial[K.S_LAM_O] = float(cfg.lam0)
        super().__init__(fields, dt, safe, cfg, n_envs, params, _index(fields, K.AUV_FIELDS, K.AUV_OPTIONAL),
                         initial)

    def _rec_dim(self) -> int:
        return len(K.AUV_RECORD)

    def _initial_record(self) -> np.ndarray:
        return np.array([0.0, float(self.cfg.lam0), K.ZONE_SAFE, 0.0, 0.0, 0.0, 0.0, float(self.cfg.lam0)])

    @staticmethod
    def _kernel(obs: np.ndarray, state: np.ndarray, params: np.ndarray, ix: np.ndarray) -> tuple:
        return K.auv_act(obs, state, params, ix)

    @property
    def lam(self) -> np.ndarray:
        """[N] each tank's current lambda (+1 left, -1 right)."""
        return self.state[:, K.S_LAM].copy()

    def record(self, i: int = 0) -> ControllerRecord:
        """Tank i's record of the last ``act`` (the single controller's ``record``)."""
        level, lam, zone, avoiding, d_o, change, hold, lam_o = self.rec[i].tolist()
        return ControllerRecord(level=int(level), lam=lam, zone=ZONE_NAMES[int(zone)], avoiding=avoiding > 0.5,
                                extra={"d_o": d_o, "yaw_change": change, "hold": hold, "lam_o": lam_o})


class BatchedPolicy:
    """One batched controller per agent; maps ``{agent: [N, obs_dim]}`` to ``{agent: [N, act_dim]}``."""

    def __init__(self, controllers: Mapping[str, BatchedController], name: str = "policy") -> None:
        self.name = name
        self.controllers = dict(controllers)
        sizes = {c.n_envs for c in self.controllers.values()}
        if len(sizes) != 1:
            raise ValueError(f"controllers must share one n_envs, got {sorted(sizes)}")
        self.n_envs = sizes.pop()
        for agent, c in self.controllers.items():
            if c.agent != agent:
                raise ValueError(f"controller for {agent!r} was built for {c.agent!r}")

    def reset(self, mask: np.ndarray | None = None, seeds: Sequence[int] | None = None) -> None:
        """Reset the tanks in ``mask`` ([N] bool, e.g. ``infos["_final_obs"]``, or indices; None: all).
        ``seeds`` is accepted for the runner's interface; the scripted controllers draw nothing."""
        for c in self.controllers.values():
            c.reset(mask)

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Actions per agent present in ``observations`` (each controller sees its own rows only)."""
        return {agent: self.controllers[agent].act(obs) for agent, obs in observations.items()}

    def levels(self) -> dict[str, np.ndarray]:
        """Each agent's [N] levels at the last ``act``."""
        return {agent: c.levels for agent, c in self.controllers.items()}

    def records(self, i: int) -> dict[str, ControllerRecord]:
        """Tank i's record of each controller (as ``MultiAgentPolicy.records``)."""
        return {agent: c.record(i) for agent, c in self.controllers.items()}
