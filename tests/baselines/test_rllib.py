"""The RLlib envs and env runner of dogwalk_baselines.rllib (skipped without ray[rllib]).

RLlib's own env check passes; the runner's episodes hold exactly the batched engine's observations,
rewards and ends for the actions it sent (replayed on a fresh engine); its fast episodes equal RLlib's
constructor's; ends are team-wide (a case where only the AUV collides); MAPPO's global state is the
single env's ``state()`` and its actors never read it.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ray.rllib", reason="needs ray[rllib]: pip install \"ray[rllib]==2.60.0\" (pins gymnasium 1.2.2)")
pytest.importorskip("torch", reason="needs torch (the rl extra)")

import torch  # noqa: E402
from ray.rllib.core.columns import Columns  # noqa: E402
from ray.rllib.utils.pre_checks.env import check_multiagent_environments  # noqa: E402

from dogwalk_baselines.rllib import config as rl_config  # noqa: E402
from dogwalk_baselines.rllib.env import (  # noqa: E402
    BatchedDogWalkVectorEnv,
    DogWalkMultiAgentEnv,
    normalize_state,
    team_ends,
)
from dogwalk_baselines.rllib.env_runner import BatchedEnvRunner  # noqa: E402
from dogwalk_env.batched import BatchedDogWalkEnv, tank_seed  # noqa: E402
from dogwalk_env.env import AGENTS, DogWalkParallelEnv  # noqa: E402
from dogwalk_policies.learned import normalize_observation  # noqa: E402
from dogwalk_policies.team_module import TeamPPOModule  # noqa: E402


def _runner(algo: str = "ippo", scenario: str = "case1", n_envs: int = 3, **env: object) -> BatchedEnvRunner:
    cfg = rl_config.ppo_config(algo, {**rl_config.env_config(algo, scenario), **env}, n_envs=n_envs, fragment=16,
                               seed=7)
    return BatchedEnvRunner(config=cfg)


# ------------------------------------------------------------------------------------------ checks
@pytest.mark.parametrize("global_state", [False, True])
def test_rllib_env_check_passes(global_state: bool) -> None:
    env = DogWalkMultiAgentEnv({"scenario": "case1", "global_state": global_state})
    check_multiagent_environments(env)
    obs, _ = env.reset(seed=0)
    for a in AGENTS:
        assert env.observation_spaces[a].contains(obs[a])
    assert env.observation_spaces["asv"] != env.observation_spaces["auv"]  # each robot its own space
    assert env.action_spaces["asv"].shape != env.action_spaces["auv"].shape


def test_the_stock_runner_s_env_takes_a_team_run_s_named_scenario() -> None:
    """A team run's env_config lists its scenarios (for the batched runner's tanks); the one-tank env
    passed the list to the single env, a TypeError, so ``runner="stock"`` could not run a named tank.
    Several are refused: the stock runner gives every env the same config, so all would run the first."""
    from dogwalk_baselines.rllib.train import TeamTrainConfig

    cfg = TeamTrainConfig(scenarios=("case3",)).env_config()
    assert DogWalkMultiAgentEnv(cfg).env.scenario.name == "case3"
    with pytest.raises(ValueError, match=r"runs one scenario, got 2: \['case1', 'case3'\]; the batched runner"):
        DogWalkMultiAgentEnv(TeamTrainConfig(scenarios=("case1", "case3")).env_config())


def test_team_ends_one_done_dict_for_mixed_flags() -> None:
    # RLlib's PettingZoo wrapper: __all__ = all(...) per dict, so this episode would never end.
    term, trunc = team_ends({"asv": True, "auv": False}, {"asv": False, "auv": True})
    assert term == {"asv": True, "auv": True, "__all__": True} and not any(trunc.values())
    term, trunc = team_ends({"asv": False, "auv": False}, {"asv": False, "auv": True})
    assert not any(term.values()) and trunc == {"asv": True, "auv": True, "__all__": True}
    term, trunc = team_ends({"asv": False, "auv": False}, {"asv": False, "auv": False})
    assert not term["__all__"] and not trunc["__all__"]


# --------------------------------------------------------------------------------- step for step
def _record(runner: BatchedEnvRunner) -> list:
    """Wrap the runner's env step to keep the actions it sent."""
    sent: list = []
    step = runner.env.step

    def recording(actions: dict) -> tuple:
        sent.append({a: np.array(v) for a, v in actions.items()})
        return step(actions)

    runner.env.step = recording  # type: ignore[method-assign]
    return sent


def _segments(done: np.ndarray, steps: int) -> list[tuple[int, int, int, bool]]:
    """(tank, t0, t1, ended) in the runner's order: finished episodes tank by tank, then ongoing chunks."""
    ended, ongoing = [], []
    for i in range(done.shape[1]):
        t0 = 0
        for e in np.flatnonzero(done[:, i]):
            ended.append((i, t0, int(e) + 1, True))
            t0 = int(e) + 1
        if t0 < steps:
            ongoing.append((i, t0, steps, False))
    return ended + ongoing


@pytest.mark.parametrize("algo", ["ippo", "mappo"])
def test_episodes_equal_the_engine_step_for_step(algo: str) -> None:
    n, steps = 3, 150
    runner = _runner(algo, "case1", n)
    sent = _record(runner)
    episodes = runner.sample(num_timesteps=n * steps, explore=True)
    assert len(sent) == steps
    # Replay the sent actions on a fresh engine seeded as the runner's env.
    engine = BatchedDogWalkEnv(n, scenario="case1", seed=runner._seed)
    raw, _ = engine.reset()
    obs_rows, rew, term, trunc, done, final = [raw], [], [], [], [], []
    for actions in sent:
        raw, r, te, tr, info = engine.step(actions)
        obs_rows.append(raw)
        rew.append(r["asv"])
        term.append(te["asv"])
        trunc.append(tr["auv"])
        done.append(info["_final_obs"])
        final.append(info["final_obs"])
    done_a = np.array(done)
    assert done_a.any(), "the test needs an episode that ends inside the sample"
    segments = _segments(done_a, steps)
    assert len(episodes) == len(segments)
    space = {a: engine.observation_space(a) for a in AGENTS}
    for ep, (i, t0, t1, ended) in zip(episodes, segments):
        assert ep.is_done == ended and len(ep) == t1 - t0
        if ended:
            assert ep.is_terminated == bool(term[t1 - 1][i]) and ep.is_truncated == bool(trunc[t1 - 1][i])
        for a in AGENTS:
            sa = ep.agent_episodes[a]
            lo, span = space[a].low.astype(np.float64), (space[a].high - space[a].low).astype(np.float64)
            want = [obs_rows[k][a][i] for k in range(t0, t1)]
            want.append(final[t1 - 1][a][i] if ended else obs_rows[t1][a][i])
            got = sa.get_observations(slice(None))
            got = got["obs"] if algo == "mappo" else got
            np.testing.assert_array_equal(got, normalize_observation(np.array(want), lo, span))
            np.testing.assert_array_equal(sa.get_rewards(slice(None)), np.array([rew[k][i] for k in range(t0, t1)]))
            np.testing.assert_array_equal(np.clip(sa.get_actions(slice(None)), -1, 1),
                                          np.array([sent[k][a][i] for k in range(t0, t1)]))
            assert sa.is_terminated == ep.is_terminated and sa.is_truncated == ep.is_truncated
    metrics = runner.get_metrics()
    assert int(metrics["num_env_steps_sampled_lifetime"]) == n * steps


def test_fast_episodes_equal_rllibs_constructor() -> None:
    runner = _runner("mappo", "case1", 3)
    pairs = []
    fast = BatchedEnvRunner._episode

    def both(self: BatchedEnvRunner, *args: object) -> object:
        ep = fast(self, *args)
        pairs.append((ep, self._episode_by_constructor(*args)))
        return ep

    runner._episode = both.__get__(runner)  # type: ignore[method-assign]
    runner.sample(num_timesteps=3 * 150, explore=True)
    assert any(ep.is_done for ep, _ in pairs) and any(not ep.is_done for ep, _ in pairs)
    for ep, ref in pairs:
        _assert_same(ep.get_state(), ref.get_state())


def _assert_same(x: object, y: object, path: str = "") -> None:
    if isinstance(x, dict):
        assert isinstance(y, dict) and set(x) == set(y), (path, set(x) ^ set(y))
        for k in x:
            _assert_same(x[k], y[k], f"{path}/{k}")
    elif isinstance(x, (list, tuple)):
        assert type(x) is type(y) and len(x) == len(y), path
        for k, (u, v) in enumerate(zip(x, y)):
            _assert_same(u, v, f"{path}[{k}]")
    elif isinstance(x, np.ndarray):
        assert isinstance(y, np.ndarray) and x.dtype == y.dtype and np.array_equal(x, y), path
    else:
        assert type(x) is type(y) and x == y, (path, x, y)


# ----------------------------------------------------------------------------------- team ends
def test_episode_ends_for_both_when_only_the_auv_collides() -> None:
    """case1's cylinder is submerged: driving both robots straight ahead, the AUV hits it and the ASV
    passes over; the episode ends at that step for both robots, terminated."""
    runner = _runner("ippo", "case1", 2, terminate_on_formation_break=False)
    ahead = {a: np.zeros((2, runner.env.single_action_spaces[a].shape[0]), np.float32) for a in AGENTS}
    for a in AGENTS:
        ahead[a][:, 0] = 1.0  # surge
    runner._act = lambda obs, explore, random_actions: {a: {Columns.ACTIONS: ahead[a]} for a in AGENTS}  # type: ignore[method-assign]
    seen: list = []
    step = runner.env.batched.step

    def keep(actions: dict) -> tuple:
        out = step(actions)
        seen.append(out[4])
        return out

    runner.env.batched.step = keep  # type: ignore[method-assign]
    episodes = runner.sample(num_timesteps=2 * 400, explore=False)
    ended = [ep for ep in episodes if ep.is_done]
    assert ended, "the AUV should have collided within 40 s"
    for ep in ended:
        assert ep.is_terminated and not ep.is_truncated
        lengths = {a: len(ep.agent_episodes[a]) for a in AGENTS}
        assert lengths["asv"] == lengths["auv"] == len(ep)
        assert all(ep.agent_episodes[a].is_terminated for a in AGENTS)
    step_end = next(k for k, info in enumerate(seen) if info["_final_obs"].any())
    info = seen[step_end]["final_info"]
    i = int(np.flatnonzero(seen[step_end]["_final_obs"])[0])
    assert BatchedDogWalkEnv.outcome_names(info["outcome"])[i] == "collision"
    assert info["collision_with"]["auv"][i] != 0 and info["collision_with"]["asv"][i] == 0  # the AUV alone


def test_the_vector_env_refuses_a_partial_reset() -> None:
    """RLlib's vector envs take a reset_mask; this one resets every tank, so it refuses one (it ignored it)."""
    venv = BatchedDogWalkVectorEnv(2, scenario="case1", seed=3)
    with pytest.raises(ValueError, match="partial reset"):
        venv.reset(options={"reset_mask": np.array([True, False])})
    venv.reset(options={"other": 1})


# ------------------------------------------------------------------------------------------ MAPPO
def test_global_state_is_the_single_envs_state() -> None:
    venv = BatchedDogWalkVectorEnv(2, scenario="random", random_obstacles=(1, 1), seed=3, global_state=True)
    obs = venv.reset()
    for i in range(2):
        single = DogWalkParallelEnv(scenario="random", random_obstacles=(1, 1))
        single.reset(seed=tank_seed(3, i))
        sc = single.scenario
        tank = np.array([[sc.tank.length, sc.tank.width, sc.tank.depth]])
        want = normalize_state(single.state()[None], tank, np.array([sc.time_limit]))[0]
        np.testing.assert_allclose(obs["asv"]["state"][i], want, atol=1e-6)
        np.testing.assert_array_equal(obs["asv"]["state"][i], obs["auv"]["state"][i])


def test_mappo_actor_reads_its_own_observation_only() -> None:
    spec = rl_config.module_specs("mappo", rl_config.env_config("mappo", "case1"))
    for a in AGENTS:
        module = spec.rl_module_specs[a].build()
        assert isinstance(module, TeamPPOModule) and module.critic_kind == "central"
        space = module.observation_space
        own = torch.as_tensor(np.stack([space["obs"].sample() for _ in range(5)]))
        states = [torch.as_tensor(np.stack([space["state"].sample() for _ in range(5)])) for _ in range(2)]
        outs = [module.forward_inference({Columns.OBS: {"obs": own, "state": s}})[Columns.ACTION_DIST_INPUTS]
                for s in states]
        torch.testing.assert_close(outs[0], outs[1])
        # The critic does read the state; the inference-only module (env runners) has no critic at all.
        values = [module.compute_values({Columns.OBS: {"obs": own, "state": s}}) for s in states]
        assert not torch.allclose(values[0], values[1])
        light = spec.rl_module_specs[a].build()
        light = type(light)(observation_space=space, action_space=light.action_space, inference_only=True,
                            model_config=spec.rl_module_specs[a].model_config)
        assert not hasattr(light, "vf")
    # The env runner hands the actors {"obs": own} only (a module reading the state would fail).
    runner = _runner("mappo", "case1", 2)
    runner.sample(num_timesteps=2 * 4, explore=True)


# ---------------------------------------------------------------------------------------- results
def test_results_intervals_and_marl_eval_format(tmp_path) -> None:
    from pathlib import Path

    from dogwalk_baselines.rllib import results

    assert results.iqm(np.array([0.0, 1, 2, 3, 4, 5, 6, 100])) == pytest.approx(3.5)  # the middle half
    rng = np.random.default_rng(0)
    runs = [results.Run(Path(f"r{s}"), "mappo", s, np.array([10, 20]), np.array([1.0, 2.0]),
                        rng.integers(0, 2, (2, 40)).astype(float), rng.normal(s, 1, (2, 40))) for s in range(3)]
    rows = results.aggregate(runs)
    assert [r["timesteps"] for r in rows] == [10, 20]
    for r in rows:
        lo, hi = r["success_ci95"]
        assert lo <= r["success_rate"] <= hi and 0 <= lo and hi <= 1
        lo, hi = r["return_ci95"]
        assert lo <= r["return_iqm"] <= hi
    data = results.marl_eval({"mappo": runs}, {"mappo": [{"success": [1, 0], "return": [1.0, 2.0]}] * 3}, "t")
    run = data["dogwalk_env"]["t"]["mappo"]["seed_1"]
    assert run["step_1"]["step_count"] == 20 and len(run["step_1"]["episode_return"]) == 40
    assert set(run["absolute_metrics"]) == {"success_rate", "episode_return"}
    assert results.best_checkpoint(runs[0]) in (10, 20)


# ------------------------------------------------------------------------------------ shipped team
def test_shipped_team_loads_and_crosses_case1() -> None:
    from dogwalk import registry
    from dogwalk_env.scenarios import load
    from dogwalk_policies.runner import run_episode

    spec = registry.get("learned_team")
    assert spec.name == "learned_team" and spec.compiled_batch
    result = run_episode(spec, load("case1"), seed=0)
    assert result.success  # docs/learned_team.md: case1 in 13.6 s
    mixed = registry.get("learned_team:auv")
    assert mixed.name == "learned_team:auv+dog_walking"
    for partner in ("learned_auv", "learned_team"):  # a learned partner would bring its own partner along
        with pytest.raises(registry.UnknownPolicyError, match="must be a scripted policy"):
            registry.get(f"learned_team:auv:{partner}")


def test_a_team_is_loaded_once() -> None:
    from dogwalk_policies.learned_team import SHIPPED, load_team

    assert load_team(str(SHIPPED["learned_team"])) is load_team(str(SHIPPED["learned_team"]))


def test_loading_the_team_prints_no_rllib_notice_of_its_own(caplog: pytest.LogCaptureFixture) -> None:
    """RLModule's constructor builds the config it calls deprecated (ray 2.60): its notice would be one
    more line on every evaluate and show. The notice is logged once per process, so it is reset first,
    and shown to come from a plain from_checkpoint, so that this test can fail."""
    import logging

    from ray.rllib.core.rl_module.rl_module import RLModule
    from ray.util import debug

    from dogwalk_policies.learned_team import SHIPPED, load_team, module_dir, read_meta

    key = "RLModule(config=[RLModuleConfig object])"
    run = SHIPPED["learned_team"]
    with caplog.at_level(logging.WARNING, logger="ray"):
        debug._logged.discard(key)
        RLModule.from_checkpoint(str(module_dir(run / read_meta(str(run))["checkpoint"], "auv").resolve()))
        assert any(key in r.getMessage() for r in caplog.records)
        caplog.clear()
        debug._logged.discard(key)
        load_team.__wrapped__(str(run))  # past load_team's cache: a cached team would load nothing
    assert not [r.getMessage() for r in caplog.records if key in r.getMessage()]


@pytest.mark.parametrize(("text", "needle"), [
    ('{"algo": "mappo",\n', "not valid JSON"),
    ('[1, 2]', "must hold a JSON object"),
    ('{"algo": "mappo"}', "missing 'checkpoint', 'observation_bounds'"),
    ('{"algo": "mappo", "checkpoint": "c", "observation_bounds": {"asv": [[0], [1]]}}', "observation_bounds must map"),
])
def test_a_broken_team_json_is_named_with_what_is_wrong(tmp_path, capsys, text: str, needle: str) -> None:
    from dogwalk.cli import main

    (tmp_path / "team.json").write_text(text)
    (tmp_path / "config.json").write_text('{"preset": "honest"}')  # a team run has one: its preset is read first
    assert main(["evaluate", "--policy", str(tmp_path), "--scenario", "case1", "--episodes", "1"]) == 1
    err = capsys.readouterr().err
    assert f"{tmp_path / 'team.json'}: " in err and needle in err and err.count("\n") == 1, err


def test_marl_eval_refuses_two_runs_of_one_seed(tmp_path) -> None:
    from dogwalk_baselines.rllib.results import Run, marl_eval

    one = np.zeros((1, 2))
    runs = [Run(path=tmp_path / name, algo="mappo", seed=0, steps=np.array([10]), wall=np.array([1.0]), success=one,
                returns=one) for name in ("a", "b")]
    with pytest.raises(ValueError, match=r"runs of the same seed \[0\]"):
        marl_eval({"mappo": runs}, {}, "task")


def test_team_curves_figure_explains_what_it_draws(tmp_path, monkeypatch) -> None:
    """results.plot: a PNG and a vector PDF, each written whole; the legend names each line and band and the
    scripted lines' tank counts; step counts as 200k / 1M, not a bare 1e6 offset."""
    pytest.importorskip("matplotlib")
    import matplotlib.figure

    from dogwalk_baselines.rllib import results

    rows = [{"timesteps": t, "wall_s_mean": t / 1e4, "success_rate": 0.1, "success_ci95": [0.0, 0.2],
             "return_iqm": -5.0, "return_ci95": [-6.0, -4.0]} for t in (100_000, 600_000, 1_000_000)]
    refs = {"dog_walking": {"success_rate": 0.5, "return_iqm": -2.0, "episodes": 200}}
    figures = []
    real_savefig = matplotlib.figure.Figure.savefig

    def savefig(fig, *args, **kwargs):  # noqa: ANN001, ANN202
        figures.append(fig)
        return real_savefig(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    assert results.plot({"ippo": rows, "mappo": rows}, refs, tmp_path / "curves.png", "budget")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curves.pdf", "curves.png"]
    assert (tmp_path / "curves.pdf").read_bytes()[:4] == b"%PDF"
    fig = figures[0]
    labels = {t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()}
    for needle in ("IPPO (mean over seeds)", "IPPO: 95% bootstrap interval", "MAPPO (IQM of all episodes)",
                   "dog_walking (scripted, 200 tanks)"):
        assert needle in labels, labels
    fig.draw_without_rendering()
    steps_axis = fig.axes[2].xaxis
    assert steps_axis.get_offset_text().get_text() == ""
    assert "1M" in [t.get_text() for t in steps_axis.get_ticklabels()]


def test_the_rllib_env_renders_its_tank() -> None:
    from dogwalk_baselines.rllib.env import DogWalkMultiAgentEnv

    env = DogWalkMultiAgentEnv({"scenario": "case1", "render_mode": "rgb_array"})
    env.reset(seed=0)
    frame = env.render()
    assert env.render_mode == "rgb_array" and "rgb_array" in env.metadata["render_modes"]
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert np.array_equal(frame, env.env.render())  # the single env's own frame
