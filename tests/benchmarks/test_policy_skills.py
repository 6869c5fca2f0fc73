"""policy_skills.py: the play's contexts of each sub-skill, and trials started from them."""

import sys
from pathlib import Path

import numpy as np
import pytest

from sim import PlayData
from vis2plan.context import RunContext

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
policy_skills = pytest.importorskip("policy_skills")

SKILLS = ["a", "b", "c"]


def test_contexts_are_the_sub_skills_with_the_end_of_their_pause_as_goal():
    column = np.array([-1, -1, 0, 0, 0, -1, -1, 2, 2, -1, 1, 1])
    cs = policy_skills.contexts_of(column, SKILLS, "demo_3")
    assert [(c.skill, c.start, c.goal) for c in cs] == [("a", 2, 6), ("c", 7, 9)]
    # one followed by another with no pause between, or ending the episode, shows no rest: left out
    cs = policy_skills.contexts_of(np.array([0, 0, 1, 1, -1, 2, 2]), SKILLS, "demo_0")
    assert [(c.skill, c.start, c.goal) for c in cs] == [("b", 2, 4)]


def test_drawn_contexts_are_deterministic_and_capped(small_play):
    with PlayData(small_play) as play:
        a = policy_skills.draw_contexts(play, 2, seed=5)
        b = policy_skills.draw_contexts(play, 2, seed=5)
        assert a == b and all(len(cs) <= 2 for cs in a.values())
        assert sum(len(cs) for cs in a.values()) >= 4
        for cs in a.values():
            for c in cs:
                gt = play.ground_truth(c.episode)
                assert gt.skills[gt.skill[c.start]] == c.skill and gt.skill[c.goal] == -1


def test_a_trial_starts_from_the_given_state(small_trained):
    """From the goal frame's own stored state the goal holds at once; the scene's initial state
    would need steps (the oracle, so that only the start differs)."""
    from sim.world import GoalImage

    loop = RunContext(small_trained).closed_loop("direct", "oracle", "astar")
    with PlayData(small_trained.play_path()) as play:
        c = policy_skills.draw_contexts(play, 1, seed=0)
        c = next(cs[0] for cs in c.values() if cs)
        target = play.ground_truth(c.episode).state_names(c.goal)
        goal = GoalImage(play.image(c.episode, c.goal), play.segmentation(c.episode, slice(c.goal, c.goal + 1))[0],
                         target)
        at_goal = play.states(c.episode, slice(c.goal, c.goal + 1))[0]
        from sim.task import make_task

        task = make_task("ctx", "short", "", target)
        there = loop.run(task, 1, [goal], start=at_goal)
        assert there.success and there.steps == 0
        with pytest.raises(ValueError, match="needs its goal images"):
            loop.run(task, 1, None, start=at_goal)
    loop.close()


def test_the_table_runs_scripted_and_learned_from_the_same_contexts(small_trained):
    with PlayData(small_trained.play_path()) as play:
        drawn = policy_skills.draw_contexts(play, 1, seed=1)
    jobs = [(cs[0], i, 0, 1) for i, cs in enumerate(drawn.values()) if cs][:2]
    cfg = RunContext(small_trained).eval_config(budget_short=40)
    results = policy_skills.run_contexts(str(small_trained.path), str(small_trained.play_path()), cfg, jobs, 1)
    assert [r["skill"] for r in results] == [j[0].skill for j in jobs]
    assert any(r["scripted"] for r in results)  # the scripted skills succeed from play's contexts
    assert all(r["steps"] <= 40 + 8 for r in results)  # the budget holds (a chunk may end past it)
    t = policy_skills.table(results, list(drawn))
    assert set(t["skills"]) == {r["skill"] for r in results} and 0 <= t["mean"]["learned"] <= 1
