"""Shared fixtures: tiny play datasets generated once per test session."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from sim import OperatorConfig, PlayConfig, generate_play  # noqa: E402


@pytest.fixture(scope="session")
def tiny_play(tmp_path_factory):
    """Two short episodes (2 sub-skills each)."""
    path = tmp_path_factory.mktemp("play") / "tiny.h5"
    generate_play(PlayConfig(episodes=2, seed=11, operator=OperatorConfig(min_skills=2, max_skills=2)), path)
    return path


@pytest.fixture(scope="session")
def small_play(tmp_path_factory):
    """Five episodes of five sub-skills: enough for a real symbolic graph."""
    path = tmp_path_factory.mktemp("play") / "small.h5"
    generate_play(PlayConfig(episodes=5, seed=21, workers=2, operator=OperatorConfig(min_skills=5, max_skills=5)),
                  path)
    return path


@pytest.fixture(scope="session")
def small_symbols(small_play, tmp_path_factory):
    """``vis2plan symbolize`` of ``small_play`` into a run directory, through the CLI's code path."""
    from vis2plan.cli import main

    run = tmp_path_factory.mktemp("runs") / "small"
    assert main(["symbolize", str(small_play), "--objects", "bowl,pan,stove", "--out", str(run),
                 "--workers", "1", "--plot-episodes", "1"]) == 0
    return run


@pytest.fixture(scope="session")
def small_trained(small_symbols):
    """``small_symbols`` with C and R (if not trained yet) and a briefly trained policy: enough for
    closed-loop trials to run, not to succeed. The run directory (a :class:`RunDir`)."""
    from vis2plan.cli import main
    from vis2plan.rundir import RunDir

    run = RunDir(small_symbols)
    if not run.model_path("predictor").exists():
        assert main(["train", str(run.path), "--what", "predictor,reachability", "--steps", "300",
                     "--batch", "128"]) == 0
    assert main(["train", str(run.path), "--what", "policy", "--steps", "60", "--encoder-steps", "30"]) == 0
    return run
