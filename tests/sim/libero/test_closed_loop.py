"""The closed loop's world side in LIBERO: hermetic resets, goal photos staged by the scripted
skills, the privileged oracle, the paper's tasks, and the eval command's one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from sim.libero import scene

needs_libero = pytest.mark.skipif(not scene.available(), reason="LIBERO is not installed here (make install-libero)")


def test_libero_has_the_paper_s_tasks_and_its_own_budgets():
    from sim.kitchen.tasks import TASKS as KITCHEN
    from sim.world import world_class, world_settings

    cls = world_class("libero")
    assert list(cls.tasks) == list(KITCHEN)
    assert [t.horizon for t in cls.tasks.values()].count("short") == 4 and len(cls.tasks) == 9
    settings = world_settings("libero", "eval")
    assert settings["budget_short"] == 600 and settings["budget_long"] == 2000  # 20 Hz
    assert world_settings("kitchen", "eval") == {}
    assert world_settings("libero", "policy")["wrist_camera"] == "obs/robot0_eye_in_hand_image"


@pytest.fixture(scope="module")
def world():
    from sim.libero import LiberoWorld

    w = LiberoWorld()
    yield w
    w.close()


@pytest.mark.libero
@needs_libero
def test_a_reset_forgets_the_trial_before_it(world):
    """robosuite's gripper keeps its rate-limited command across soft resets; the world clears it,
    so a seed's initial state does not depend on how the last trial ended."""
    first = world.reset(7)
    state = world.get_state()
    for _ in range(40):  # fingers shut, hand moved
        world.apply_action(np.r_[0.3, 0.0, -0.3, 0, 0, 0, 1.0])
    again = world.reset(7)
    assert np.array_equal(state, world.get_state())
    assert np.array_equal(first.agentview_image, again.agentview_image)


@pytest.mark.libero
@needs_libero
def test_apply_action_steps_as_step_does_without_pictures(world):
    world.reset(2)
    a = np.r_[0.4, -0.2, 0.1, 0, 0, 0.2, 1.0]
    for _ in range(5):
        world.step(a)
    stepped = world.get_state()
    world.reset(2)
    for _ in range(5):
        world.apply_action(a)
    assert np.array_equal(stepped, world.get_state())
    assert np.allclose(world.grip_pos(), world.observe().robot0_eef_pos, atol=1e-6)


@pytest.mark.libero
@needs_libero
def test_goal_images_are_staged_by_the_scripted_skills(world):
    task = world.tasks["bowl_stove_pan_shelf"]
    goals = world.goal_images(task, 5)
    assert len(goals) == 2
    for k, g in enumerate(goals):
        for j in range(k + 1):  # each photo shows its subgoal and the ones before it
            assert all(g.sim_state[o] == s for o, s in task.subgoal(j).items())
        assert g.rgb.shape == (scene.IMAGE_SIZE, scene.IMAGE_SIZE, 3) and g.segmentation.shape == g.rgb.shape[:2]
        # the hand is back at home, not over an object: both objects show in the photo
        for obj in ("bowl", "pan"):
            assert (g.segmentation == scene.SEGMENTATION_IDS[obj]).sum() > 20
    again = world.goal_images(task, 5)  # the same trial seed, the same photos
    assert all(np.array_equal(a.rgb, b.rgb) for a, b in zip(goals, again))


@pytest.mark.libero
@needs_libero
def test_the_oracle_runs_the_sub_skill_toward_a_target(world):
    world.reset(3)
    rng = np.random.default_rng(0)
    for a in world.oracle_actions({"stove": "on", "bowl": None}, rng):
        world.apply_action(a)
    assert world.object_states()["stove"] == "on"
    # nothing to do: the hand goes home, where the camera sees the knob as the goal photos show it
    for a in world.oracle_actions({"stove": "on"}, rng):
        world.apply_action(a)
    from sim.libero.world import HOME_POS

    assert np.linalg.norm(world.grip_pos() - HOME_POS) < 0.02 and world.object_states()["stove"] == "on"


@pytest.mark.libero
@needs_libero
def test_a_libero_run_is_evaluated_in_libero_only(libero_play, tmp_path, capsys):
    from vis2plan.cli import main

    run = tmp_path / "run"
    assert main(["symbolize", str(libero_play), "--objects", "bowl,pan,stove", "--out", str(run), "--workers", "1",
                 "--plot-episodes", "0"]) == 0
    capsys.readouterr()
    assert main(["eval", str(run), "--world", "kitchen"]) == 2
    err = capsys.readouterr().err.strip()
    assert "recorded in the libero world, not in kitchen" in err and len(err.splitlines()) == 1
    assert main(["eval", str(run), "--tasks", "turn_on_the_lights"]) == 2
    err = capsys.readouterr().err.strip()
    assert "unknown task 'turn_on_the_lights'" in err and "bowl_on_shelf" in err


@pytest.mark.libero
@needs_libero
def test_a_libero_run_trains_an_eye_in_hand_policy_and_reports_beside_the_paper(libero_play, tmp_path, capsys):
    """End to end on two episodes: symbolize, train (the policy sees LIBERO's eye-in-hand camera
    and steers OSC's units), one learned trial, then the report's LIBERO table."""
    import json

    from vis2plan.cli import main
    from vis2plan.context import RunContext

    run = tmp_path / "run"
    assert main(["symbolize", str(libero_play), "--objects", "bowl,pan,stove", "--out", str(run), "--workers", "1",
                 "--plot-episodes", "0"]) == 0
    assert main(["train", str(run), "--steps", "20", "--encoder-steps", "20", "--batch", "16"]) == 0
    ctx = RunContext(run)
    policy = ctx.policy(views=1)
    assert policy.cfg.wrist_camera == "obs/robot0_eye_in_hand_image" and policy.cfg.position_gain == 40.0
    assert policy.cfg.still_chunks == 0.0  # the world's: its pauses left out of training
    from sim.libero import LiberoWorld

    w = LiberoWorld()
    obs = w.reset(0)
    crop = policy.crop(obs.agentview_image, obs.agentview_segmentation, [6], obs)
    assert crop.shape == (policy.cfg.crop_size, policy.cfg.crop_size, 3)
    w.close()
    with pytest.raises(ValueError, match="wrist camera"):
        policy.crop(obs.agentview_image, obs.agentview_segmentation, [6], None)
    capsys.readouterr()
    # a goal the two episodes never showed is a failed trial, said why; either way the row is written
    assert main(["eval", str(run), "--world", "libero", "--tasks", "turn_on_stove", "--trials", "1",
                 "--budget-short", "24", "--views", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["world"] == "libero" and out["tasks"][0]["mean_steps"] <= 24
    assert len(list((run / "cache" / "goals").glob("turn_on_stove-*.npz"))) == 1  # staged once, kept
    rec = ctx.run.config()["eval"]
    assert rec["budget_short"] == 24 and rec["budget_long"] == 2000 and rec["retry_after"] == 320
    # a long task given by its final goal image only: its stages staged one after another, the last
    # photo kept, the row said to be of that protocol
    assert main(["eval", str(run), "--world", "libero", "--tasks", "stove_pan_bowl", "--trials", "1",
                 "--budget-long", "24", "--views", "1", "--goals", "final", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["goals"] == "final" and out["tasks"][0]["name"] == "stove_pan_bowl"
    assert out["tasks"][0]["mean_steps"] <= 24 and ctx.run.config()["eval"]["goals"] == "final"
    assert len(list((run / "cache" / "goals").glob("stove_pan_bowl-*.npz"))) == 1
    assert main(["report", str(run)]) == 0
    page = (run / "report.html").read_text()
    assert "LIBERO KITCHEN_SCENE9 beside the paper" in page and "paper Vis2Plan" in page
