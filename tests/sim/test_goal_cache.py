"""The trials' goal images kept on disk: the same photos as staging them, one staging per trial."""

import numpy as np
import pytest

from sim import make_world
from sim.goal_cache import cached_goal_images, goal_key
from sim.world import GoalStagingError


def test_cached_goals_are_the_staged_ones_and_staged_once(tmp_path, monkeypatch):
    world = make_world("kitchen")
    task = world.tasks["stove_pan_bowl"]
    staged = world.goal_images(task, 3)
    first = cached_goal_images(world, task, 3, tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    monkeypatch.setattr(world, "goal_images", lambda *a: pytest.fail("staged again"))
    again = cached_goal_images(world, task, 3, tmp_path)
    for a, b, c in zip(staged, first, again):
        assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.rgb, c.rgb)
        assert np.array_equal(a.segmentation, c.segmentation) and a.sim_state == c.sim_state
    # another trial, another task: other photos, other keys
    assert goal_key(world, task, 4) != goal_key(world, task, 3)
    assert goal_key(world, world.tasks["turn_on_stove"], 3) != goal_key(world, task, 3)


def test_a_goal_that_could_not_be_staged_fails_every_row_alike(tmp_path, monkeypatch):
    world = make_world("kitchen")
    task = world.tasks["turn_on_stove"]
    calls = []

    def fail(*a):
        calls.append(a)
        raise GoalStagingError("the stove would not turn")

    monkeypatch.setattr(world, "goal_images", fail)
    for _ in range(2):
        with pytest.raises(GoalStagingError, match="would not turn"):
            cached_goal_images(world, task, 0, tmp_path)
    assert len(calls) == 1 and not list(tmp_path.glob(".*"))  # no temporary file left behind
