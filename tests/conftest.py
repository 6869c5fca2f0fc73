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
