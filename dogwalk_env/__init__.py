"""dogwalk_env: fully distributed cooperative underwater obstacle avoidance as a PettingZoo environment.

A MallARD surface robot (the walker) guides a BlueROV2 underwater robot (the dog) through a cluttered
tank with no communication and no underwater localisation (Yao, Marjanovic, Watson: "Fully Distributed
Cooperative Multi-agent Underwater Obstacle Avoidance"). Quick start::

    import dogwalk_env
    env = dogwalk_env.parallel_env(scenario="case2")
    obs, infos = env.reset(seed=0)
"""

from __future__ import annotations

import inspect
from typing import Any

from dogwalk_env.threads import apply_wait_policy

apply_wait_policy()  # before any OpenMP runtime starts (see dogwalk_env.threads)

from dogwalk_env._jit_cache import package_cache  # noqa: E402

with package_cache():  # compiled kernels are cached per source version (see _jit_cache)
    from dogwalk_env import batched, geometry, physics, sensors  # noqa: F401  (compile-cached modules)
    from dogwalk_env.config import EnvConfig
    from dogwalk_env.env import AGENTS, OUTCOMES, DogWalkParallelEnv, PhysicsError
from dogwalk_env.scenarios import Scenario, ScenarioError  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "AGENTS",
    "OUTCOMES",
    "DogWalkParallelEnv",
    "EnvConfig",
    "PhysicsError",
    "Scenario",
    "ScenarioError",
    "env",
    "parallel_env",
]


def parallel_env(
    scenario: str | Scenario = "case1",
    control: str = "velocity",
    sensor_noise: bool = False,
    terminate_on_formation_break: bool = True,
    render_mode: str | None = None,
    **overrides: Any,
) -> DogWalkParallelEnv:
    """The environment as a PettingZoo ``ParallelEnv``: a surface robot (``"asv"``) guides an underwater
    robot (``"auv"``) through a tank; both act at once, every ``dt`` seconds.

    Args:
        scenario: The tank, its obstacles, start poses, path and time limit. One of the built-in names
            ``"case1"`` (default), ``"case2"``, ``"case3"`` (the paper's three cases), ``"empty"``,
            ``"obscured_tank"`` (``dogwalk_env.scenarios.names()`` lists them); a path to a scenario
            ``.yaml``/``.yml`` file (the schema: README, "Scenarios"); a :class:`Scenario`; or
            ``"random"``: a new seeded random tank (5 m x 4 m x 2.5 m, 1-3 obstacles, see
            ``random_obstacles``) at every ``reset``.
        control: What an action means. ``"velocity"`` (default): a commanded body velocity that an
            onboard autopilot tracks. ``"wrench"``: a normalised body force/torque.
        sensor_noise: ``False`` (default): exact readings. ``True``: Gaussian sensor noise and AprilTag
            dropout, levels in the ``EnvConfig`` noise fields, drawn from the generator ``reset(seed=...)``
            seeds.
        terminate_on_formation_break: ``True`` (default): the episode ends (``"formation_broken"``) when
            a tag is out of view longer than ``formation_grace`` s; ``False``: it goes on (and is scored).
        render_mode: ``None`` (default), ``"rgb_array"`` (``render()`` returns an RGB frame: a top view,
            a side view and a status bar) or ``"human"`` (that frame in a matplotlib window, drawn at
            every ``reset`` and ``step``; matplotlib comes with the ``viz`` extra).
        **overrides: Fields of :class:`EnvConfig` as keywords (``help(dogwalk_env.EnvConfig)`` gives
            their meaning, units and defaults; an unknown name is a TypeError that lists them):

            * realism: ``preset`` (``"honest"``, the default, or ``"ideal"``; honest: side-wall d_W, the tag as a
              square of ``tag_size`` m, range-dependent tag noise, a camera of ``camera_rate_hz``
              frames per second with ``camera_latency`` and dropout bursts of ``tag_dropout_burst``
              frames, the ASV's velocity loop on its localisation estimate filtered with
              ``velocity_filter_tau`` s, the AUV without a DVL unless ``dvl`` (then ``dvl_noise``,
              ``dvl_dropout``, ``dvl_rate_hz``), T200 thrust and ``thrust_curve``, the heave loop's
              ``heave_feedback``; README "Presets");
            * timing: ``dt``, ``substeps``;
            * cameras: ``camera_width``, ``camera_height``, ``camera_hfov_deg``, ``tag_detection_range``,
              ``safe_area``;
            * sonar and LiDAR: ``sonar_beams``, ``sonar_hfov_deg``, ``sonar_vfov_deg``,
              ``sonar_min_range``, ``sonar_max_range``, ``lidar_beams``, ``lidar_max_range``;
            * noise (with ``sensor_noise=True``): ``pixel_noise_px``, ``tag_dropout``, ``tag_yaw_noise``,
              ``sonar_range_noise``, ``sonar_bearing_noise``, ``lidar_range_noise``, ``pose_xy_noise``,
              ``pose_yaw_noise``, ``velocity_noise``, ``depth_noise``, ``attitude_noise``, ``rate_noise``;
            * episode: ``formation_grace``, ``success_radius``, ``waypoint_radius``;
            * reward weights: ``reward_progress``, ``reward_formation``, ``reward_tag_lost``,
              ``reward_collision``, ``reward_formation_break``, ``reward_success``, ``reward_effort``;
            * other: ``trail_length`` (rendering), ``random_obstacles`` (``(min, max)`` for ``"random"``).

    Returns:
        A :class:`DogWalkParallelEnv`. ``help(dogwalk_env.DogWalkParallelEnv)`` documents the action space
        (per DoF, what 1.0 means in each control mode), the observation space (every field, its unit and
        its slice; ``env.observation_fields(agent)``), the team reward and its terms, how an episode ends,
        and the infos. The same env under PettingZoo's module name: :mod:`dogwalk_env.dogwalk_v0`; the
        AEC view: :func:`env`; N tanks in one call: :mod:`dogwalk_env.batched`.

    Observation bounds and other tanks:
        ``env.observation_space(agent)`` is a finite ``Box`` (every reading saturates as its sensor does)
        whose bounds depend on the env's own tank and ``EnvConfig``: the ASV's ``pose`` x, y lie in
        ``[0, length]`` and ``[0, width]``, its ``waypoint`` and ``target`` (body frame) in
        ``[-d, d]`` with ``d`` the tank diagonal, the AUV's ``depth`` in ``[0, depth]``;
        ``wall_distance``, ``sonar_range`` and ``sonar_bearing`` follow the LiDAR and sonar fields of
        ``EnvConfig``; the rest (tag pixels and yaw, attitude, velocities, rates) are fixed. A learned
        policy reads normalised observations: ``dogwalk_policies.learned.normalize_observation`` maps
        each env's own Box bounds to [-1, 1] (the single-agent view and the VecEnv do the same), so in
        another tank a position-like entry keeps its fraction of the tank, not its metres: in a 12 m x
        6 m tank a policy trained in 5 m x 4 m tanks reads the ASV at x = 6 m as it read x = 2.5 m there,
        and a waypoint 2 m ahead as if it were about 0.95 m ahead (2 / 13.4 of the diagonal instead of
        2 / 6.4). The AUV's observation depends on the tank only through ``depth`` (every built-in and
        random tank is 2.5 m deep), so its normalised readings mean the same in all of them. To keep metres
        across tanks, normalise with the training env's bounds (``normalize_observation(raw, low, high -
        low)`` with the training ``observation_space``'s ``low``/``high``); readings outside them clip
        to +-1. A batched env whose tanks differ in size declares the Box that spans them all (every row
        lies in it) and gives each tank's own bounds with ``tank_observation_bounds(agent)``; its VecEnv
        and a learned policy in it normalise each tank with its own, as in that tank's single env.

    Raises:
        TypeError: an unknown keyword (the message lists the ``EnvConfig`` fields).
        ValueError: a bad ``control``, ``render_mode`` or ``EnvConfig`` value (the message names it).
        ScenarioError: an unknown scenario name or an invalid scenario file.

    Example::

        import numpy as np
        import dogwalk_env

        env = dogwalk_env.parallel_env(scenario="case2", sensor_noise=True, formation_grace=3.0)
        obs, infos = env.reset(seed=0)        # obs["asv"], obs["auv"]: float32 arrays
        while env.agents:
            actions = {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
            obs, rewards, terminations, truncations, infos = env.step(actions)
        print(infos["asv"]["outcome"])        # "success", "collision", "formation_broken" or "timeout"
    """
    return DogWalkParallelEnv(
        scenario=scenario,
        control=control,
        sensor_noise=sensor_noise,
        terminate_on_formation_break=terminate_on_formation_break,
        render_mode=render_mode,
        **overrides,
    )


def env(**kwargs: Any) -> Any:
    """The environment as a PettingZoo ``AECEnv``: the agents act in turn, ``"asv"`` then ``"auv"``, and
    the simulation steps once both have acted (``dogwalk_env.dogwalk_v0.env``, the ``parallel_to_aec`` of
    :func:`parallel_env` in PettingZoo's ``OrderEnforcingWrapper``). A bad action (not numeric, wrong
    shape, not finite) raises the ParallelEnv's ValueError when it is given and is not kept: it is still
    that agent's turn. The arguments are those of :func:`parallel_env`.

    Example::

        aec = dogwalk_env.env(scenario="case1")
        aec.reset(seed=0)
        for agent in aec.agent_iter():
            obs, reward, terminated, truncated, info = aec.last()
            aec.step(None if terminated or truncated else aec.action_space(agent).sample())
    """
    from dogwalk_env import dogwalk_v0

    return dogwalk_v0.env(**kwargs)


# help(env) and editors show parallel_env's arguments, which env takes by keyword (an AECEnv returned).
env.__signature__ = inspect.signature(parallel_env).replace(  # type: ignore[attr-defined]
    parameters=[p if p.kind is p.VAR_KEYWORD else p.replace(kind=p.KEYWORD_ONLY)
                for p in inspect.signature(parallel_env).parameters.values()],
    return_annotation=Any)
