"""Packaging that fits a user's machine (issue 14 item 12): ranges, not pins; install hints that work
from a checkout; the benchmark's MPE peer under both of mpe2's names."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import benchmark_module

ROOT = Path(__file__).resolve().parents[1]


def test_extras_name_ranges_that_hold_the_ci_torch() -> None:
    tomllib = pytest.importorskip("tomllib")
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for name, reqs in extras.items():
        for req in reqs:
            assert "==" not in req, f"extra {name!r} pins {req!r}: a user's newer package would be downgraded"
    from packaging.requirements import Requirement

    torch = [Requirement(r) for r in extras["rl"] if r.startswith("torch")][0]
    assert torch.specifier.contains("2.13.0")  # the CPU build .ci/run installs first
    ci = (ROOT / ".ci" / "run").read_text()
    assert ci.index("torch==2.13.0") < ci.index('-e ".[')


def test_install_hints_name_a_command_that_works_from_a_checkout() -> None:
    from dogwalk import plotting
    from dogwalk_policies import learned

    for hint in (plotting.VIZ_HINT, learned.RL_HINT):
        assert 'pip install -e ".[' in hint and "dogwalk-env[" not in hint


def test_bench_finds_mpe_simple_spread_under_either_name() -> None:
    pytest.importorskip("mpe2")
    bench = benchmark_module("bench_env")
    module, name = bench._simple_spread()
    assert name in ("simple_spread_v4", "simple_spread_v3") and hasattr(module, "parallel_env")


def test_kernel_profile_runs_and_names_every_part(capsys: pytest.CaptureFixture[str]) -> None:
    """benchmarks/profile_kernel.py on a handful of tanks: every part it times gets a line (no time checked)."""
    profile = benchmark_module("profile_kernel")
    assert profile.main(["--n", "4", "--repeats", "1", "--rounds", "1"]) == 0
    out = capsys.readouterr().out
    for part in ("physics, both vehicles", "AUV (no DVL)", "sonar scan", "noise row", "camera memory and scoring",
                 "whole batch kernel, 1 thread", "BatchedDogWalkEnv.step"):
        assert part in out
