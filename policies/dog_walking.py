"""The dog walking controller (paper Section V): the ASV (walker) and AUV (dog) controllers.

Each controller reads only its own agent's observation, by field name, and keeps only its own
timers. Levels (paper Sec. V-C):
  Level 0: the visual connection V u on both robots (eq. (3)).
  Level 1: the AUV's obstacle repulsion O u^U (eq. (4), docs/paper.md R1-R2) with an avoidance memory
           for the sonar's blind sides (documented addition, blocks.AvoidanceMemory); the ASV's weighting
           K_P = beta K_V after the AUV tag stays in Omega_I for t_o (eqs. (5)-(6), docs/paper.md R6).
  Level 2: the ASV's Algorithm I turn away from a near wall (docs/paper.md R4); the AUV reads the turn from
           the tag's relative yaw and sets lambda (eq. (7), docs/paper.md R3).
Formation (docs/paper.md R5): both controllers work to keep the other's tag in the image; a lost tag holds
the last visual command.

The logic is written once, over N tanks, in :mod:`dogwalk_policies.kernels`; the controllers here are N = 1
views of :mod:`dogwalk_policies.batched`, so single and batched runs give the same actions bit for bit.
"""

from __future__ import annotations

import math

from collections.abc import Mapping
from typing import Any, Final

import numpy as np

from dogwalk_policies.base import Controller, ControllerRecord, MultiAgentPolicy
from dogwalk_policies.batched import BatchedASVController, BatchedAUVController, BatchedPolicy
from dogwalk_policies.config import DogWalkingConfig
from dogwalk_policies.spec import PolicySpec


class ASVController(Controller):
    """The walker: u^S = K_P P u^S + K_V V u^S (eq. (2a)) plus Algorithm I's yaw.

    An N = 1 view of :class:`dogwalk_policies.batched.BatchedASVController`: the logic is the kernel
    ``dogwalk_policies.kernels.asv_act`` (blocks PathFollower, VisualConnection, WeightingTimer and
    LevelTwoIndicator of :mod:`dogwalk_policies.blocks`), shared with the batched controllers.

    Args:
        fields, dt: From the env (``observation_fields("asv")``, ``config.dt``).
        safe_area: Omega_S half-extents (x_n, y_n) (``EnvConfig.safe_area``).
        config: The parameters.
        weighting: Use the Level 1 weighting (False: fixed K_P = K_V, the baseline).
        level2: Use Algorithm I (False: the baseline).
    """

    def __init__(self, fields: Mapping[str, slice], dt: float, safe_area: tuple[float, float],
                 config: DogWalkingConfig | None = None, weighting: bool = True, level2: bool = True) -> None:
        super().__init__("asv", fields, dt)
        self.cfg = config or DogWalkingConfig()
        self.safe = (float(safe_area[0]), float(safe_area[1]))
        self.use_weighting, self.use_level2 = bool(weighting), bool(level2)
        self._core = BatchedASVController(fields, dt, self.safe, self.cfg, 1, weighting, level2)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self._core.reset()
        self.record = ControllerRecord(level=0, k_ratio=1.0, zone="safe")

    def act(self, observation: np.ndarray) -> np.ndarray:
        action = self._core.act(observation[None, :])[0]
        self.record = self._core.record(0)
        return action


class AUVController(Controller):
    """The dog: u^U = O u^U + V u^U + P u^U (eq. (2b)).

    An N = 1 view of :class:`dogwalk_policies.batched.BatchedAUVController` (kernel ``dogwalk_policies.kernels.auv_act``:
    blocks VisualConnection, LambdaDetector, AvoidanceMemory, obstacle_repulsion, held_repulsion and
    depth_attitude_hold).

    Args:
        fields, dt, safe_area, config: As for :class:`ASVController`.
        level2: Read the ASV's Level 2 cue and update lambda, and choose it by D22 (False: fixed lambda, the baseline).
    """

    def __init__(self, fields: Mapping[str, slice], dt: float, safe_area: tuple[float, float],
                 config: DogWalkingConfig | None = None, level2: bool = True) -> None:
        super().__init__("auv", fields, dt)
        self.cfg = config or DogWalkingConfig()
        self.safe = (float(safe_area[0]), float(safe_area[1]))
        self.use_level2 = bool(level2)
        self._core = BatchedAUVController(fields, dt, self.safe, self.cfg, 1, level2)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self._core.reset()
        self.record = ControllerRecord(level=0, lam=float(self.cfg.lam0), zone="safe")

    @property
    def lam(self) -> float:
        return float(self._core.lam[0])

    def act(self, observation: np.ndarray) -> np.ndarray:
        action = self._core.act(observation[None, :])[0]
        self.record = self._core.record(0)
        return action


#: Mechanisms of the hierarchy that can be switched off one at a time (``dogwalk study`` ablations).
#: Each names what it removes; the controllers' options and config fields they set are in
#: :func:`mechanism_options`.
MECHANISMS: Final[tuple[str, ...]] = ("weighting", "algorithm_i", "lambda_inference", "avoidance_memory")


def mechanism_options(off: frozenset[str] | set[str] | tuple[str, ...] = (), config: DogWalkingConfig | None = None,
                      ) -> tuple[dict[str, bool], dict[str, bool], DogWalkingConfig]:
    """(ASV options, AUV options, config) that switch the mechanisms in ``off`` off:

    * ``weighting``: the ASV's Level 1 weighting, eqs. (5)-(6) (K_P = K_V always);
    * ``algorithm_i``: the ASV's Level 2 turns, Algorithm I and D17's stall yank (the walker never yanks);
    * ``lambda_inference``: the AUV's reading of that turn, eq. (7), and with it D22's own choice (lambda stays ``lam0``);
    * ``avoidance_memory``: the AUV's avoidance memory (docs/controllers.md): no hold after the sonar
      loses the obstacle (``avoid_hold = 0``), none while it is still near (``d_hold = d_safe``) and no
      remembered return (``memory_range = 0``: D7, D9, D12 and so D11 and D14 off), so eq. (4) acts alone.
    """
    unknown = sorted(set(off) - set(MECHANISMS))
    if unknown:
        raise ValueError(f"unknown mechanism(s) {unknown}; known: {list(MECHANISMS)}")
    asv = {"weighting": "weighting" not in off, "level2": "algorithm_i" not in off}
    auv = {"level2": "lambda_inference" not in off}
    cfg = config or DogWalkingConfig()
    if "avoidance_memory" in off:
        cfg = cfg.replace(avoid_hold=0.0, d_hold=cfg.d_safe, memory_range=0.0)
    return asv, auv, cfg


#: Config bearings set relative to the sonar fan's +-65 deg edge (a return there is "alongside" or "at the
#: edge"): :func:`vehicle_config` moves them with another aperture's edge (as ``kernels_nav.inner_bearing``).
EDGE_BEARINGS: Final[tuple[str, ...]] = ("flip_defer_bearing", "side_guard_bearing", "memory_bearing", "memory_fan")


def vehicle_config(env: Any, cfg: DogWalkingConfig) -> DogWalkingConfig:
    """``cfg`` for the AUV ``env`` simulates, from its static metadata (as a controller's designer knows
    the vehicle's autopilot; no reading). D8's model, D16 and D20 are for an AUV whose thrusters push it
    through the water as commanded, feed-forward (the honest BlueROV2 without a DVL). One whose velocity
    loop closes over the ground (``preset="ideal"``, or ``dvl``) holds its commanded ground velocity: it
    dead-reckons by its commands and needs no current estimate (docs/controllers.md, Round 12). The
    env's sonar beams and aperture are copied, and the EDGE_BEARINGS moved by half the aperture's
    change (Round 15). Off with ``match_vehicle=False``: the config as given."""
    if not cfg.match_vehicle:
        return cfg
    # the sonar's fan: the sectors' bearings, and D21's edge beams (Round 14 copies the aperture too);
    # the bearings set relative to the fan's edge keep their margin to it (Round 15)
    hfov = math.radians(env.config.sonar_hfov_deg)
    shift = 0.5 * (hfov - cfg.sonar_hfov)
    if shift != 0.0:
        cfg = cfg.replace(**{name: min(max(getattr(cfg, name) + shift, 0.0), math.pi) for name in EDGE_BEARINGS})
    cfg = cfg.replace(sonar_beams=int(env.config.sonar_beams), sonar_hfov=hfov)
    if env.config.preset == "ideal" or env.config.dvl:
        return cfg.replace(dead_reckoning="command", current_prior=0.0, current_compensation=0.0)
    return cfg


def make_dog_walking(env: Any, config: DogWalkingConfig | None = None, off: tuple[str, ...] = (),
                     name: str = "dog_walking") -> MultiAgentPolicy:
    """The dog walking policy for ``env`` (reads only its static metadata), with the mechanisms in
    ``off`` switched off (:func:`mechanism_options`)."""
    asv, auv, cfg = mechanism_options(off, config)
    dt, safe, cfg = env.config.dt, tuple(env.config.safe_area), vehicle_config(env, cfg)
    return MultiAgentPolicy(
        {"asv": ASVController(env.observation_fields("asv"), dt, safe, cfg, **asv),
         "auv": AUVController(env.observation_fields("auv"), dt, safe, cfg, **auv)},
        name=name,
    )


def make_batched_dog_walking(env: Any, n_envs: int | None = None, config: DogWalkingConfig | None = None,
                             off: tuple[str, ...] = (), name: str = "dog_walking") -> BatchedPolicy:
    """The dog walking policy over ``n_envs`` tanks (default ``env.n_envs``) of a batched ``env``."""
    asv, auv, cfg = mechanism_options(off, config)
    dt, safe, n = env.config.dt, tuple(env.config.safe_area), int(n_envs if n_envs is not None else env.n_envs)
    cfg = vehicle_config(env, cfg)
    return BatchedPolicy(
        {"asv": BatchedASVController(env.observation_fields("asv"), dt, safe, cfg, n, **asv),
         "auv": BatchedAUVController(env.observation_fields("auv"), dt, safe, cfg, n, **auv)},
        name=name,
    )


def dog_walking_spec(config: DogWalkingConfig | None = None, off: tuple[str, ...] = (),
                     name: str = "dog_walking", description: str | None = None) -> PolicySpec:
    """Dog walking with ``config`` and the mechanisms in ``off`` switched off, in both forms, named
    ``name`` (``description``: its one line in listings, by default said from ``off``)."""
    off = tuple(sorted(set(off)))
    mechanism_options(off)  # unknown names fail here, not at the first episode
    return PolicySpec(
        name,
        lambda env: make_dog_walking(env, config, off, name),
        lambda env, n: make_batched_dog_walking(env, n, config, off, name),
        description=description or ("the paper's dog walking controllers"
                                    + (f" without {', '.join(off)}" if off else "")),
    )


#: The dog walking policy (paper Section V) with the default :class:`DogWalkingConfig`.
DOG_WALKING = dog_walking_spec()
#: Dog walking with the paper's lambda rule (Sec. VI-A: the AUV starts left and only Level 2 changes its
#: side; D22 off, docs/controllers.md Round 15; the other additions stay on): case 3's Level 2 flip as the
#: paper reports it, at the cost the training tanks measured (Round 15's table).
PAPER_CONFIG: Final[DogWalkingConfig] = DogWalkingConfig(lambda_room=0.0)
DOG_WALKING_PAPER = dog_walking_spec(
    PAPER_CONFIG, name="dog_walking_paper",
    description="dog walking with the paper's lambda rule (left until Level 2 flips it; D22 off)")
