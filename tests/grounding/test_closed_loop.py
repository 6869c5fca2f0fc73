"""Closed loop: goal images, the oracle, determinism, and the eval command's errors and output."""

import json

import numpy as np
import pytest

from grounding import GroundingError
from grounding.closed_loop import make_goal_images
from sim import world_class
from vis2plan.cli import main
from vis2plan.context import RunContext

TASKS = world_class("kitchen").tasks


def test_goal_images_show_the_task_subgoals_in_order():
    task = TASKS["stove_pan_bowl"]
    imgs = make_goal_images(task, 3)
    assert len(imgs) == 3
    for k, g in enumerate(imgs):
        for j in range(k + 1):
            assert all(g.sim_state[o] == s for o, s in task.subgoal(j).items())
        assert g.rgb.shape == (128, 128, 3) and g.segmentation.shape == (128, 128)


def _reachable_short_task(run):
    g = run.graph()
    loop = RunContext(run).closed_loop("vis2plan", "oracle", "astar")
    for name in ("turn_on_stove", "bowl_on_shelf", "bowl_on_stove", "pan_on_stove"):
        try:
            loop.goal_state(make_goal_images(TASKS[name], 1)[-1])
            return loop, TASKS[name]
        except GroundingError:
            continue
    pytest.skip(f"the small graph ({len(g.nodes)} nodes) shows none of the short tasks' goals")


def test_oracle_reaches_a_short_goal(small_trained):
    loop, task = _reachable_short_task(small_trained)
    r = loop.run(task, 1)
    assert r.success and r.subgoal_rate == 1.0 and r.steps <= 400


def test_same_seed_same_rollout(small_trained):
    loop, task = _reachable_short_task(small_trained)
    learned = RunContext(small_trained).closed_loop("vis2plan", "learned", "astar")
    goals = make_goal_images(task, 2)
    a = learned.run(task, 2, goals)
    sa = learned.env.get_state().copy()
    b = learned.run(task, 2, goals)
    assert (a.success, a.steps) == (b.success, b.steps)
    assert np.array_equal(sa, learned.env.get_state())


def test_the_workspace_is_the_box_of_the_plays_hand_positions(small_trained, tmp_path):
    """``--workspace M``: the policy's targets are kept in the box the play's hands covered, grown by M
    (read from the robot's own proprioception, as a real robot's log has it)."""
    ctx = RunContext(small_trained)
    hands = np.concatenate([ctx.play.proprio(ep)["eef_pos"] for ep in ctx.play.episodes])
    lo, hi = ctx.workspace(0.02)
    assert np.allclose(lo, hands.min(0) - 0.02) and np.allclose(hi, hands.max(0) + 0.02)
    assert np.allclose(ctx.policy(workspace_m=0.02).workspace[1], hi)
    assert ctx.policy().workspace is None
    # a policy of delta chunks has no targets to bound: refused in one line, not ignored
    import torch

    from vis2plan.rundir import RunError

    ckpt = small_trained.load_checkpoint("policy")
    ckpt["config"] = {**ckpt["config"], "action_space": "delta"}
    torch.save(ckpt, tmp_path / "delta.pt")
    with pytest.raises(RunError, match="predicts delta chunks"):
        ctx.policy(path=tmp_path / "delta.pt", workspace_m=0.02)


def test_a_goal_image_with_no_observed_state(small_trained):
    loop = RunContext(small_trained).closed_loop("vis2plan", "oracle", "astar")
    g = small_trained.graph()
    bad = None
    for name, task in TASKS.items():
        try:
            loop.goal_state(make_goal_images(task, 4)[-1])
        except GroundingError as e:
            bad = str(e)
            break
    if bad is None:
        pytest.skip(f"every task's goal is a node of this graph ({len(g.nodes)} nodes)")
    assert "maps to no observed state" in bad


def test_eval_command(small_trained, capsys):
    r = str(small_trained.path)
    assert main(["eval", r, "--tasks", "nope"]) == 2
    assert "unknown task 'nope'" in capsys.readouterr().err
    # a kitchen run is evaluated in the kitchen: another world is one line, before anything is built
    assert main(["eval", r, "--world", "libero"]) == 2
    err = capsys.readouterr().err.strip()
    assert "recorded in the kitchen world, not in libero" in err and len(err.splitlines()) == 1
    assert main(["eval", r, "--world", "mars"]) == 2
    assert "unknown world 'mars'" in capsys.readouterr().err
    loop, task = _reachable_short_task(small_trained)
    assert main(["eval", r, "--tasks", task.name, "--trials", "1", "--policy", "oracle", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"planner", "policy", "tasks"} and "oracle" in out["policy"]
    row = out["tasks"][0]
    assert {"name", "horizon", "trials", "success_rate", "subgoal_rate"} <= set(row)
    assert row["success_rate"] == 1.0


def test_eval_without_a_policy(small_symbols, tmp_path, capsys):
    import shutil

    bare = tmp_path / "run"
    shutil.copytree(small_symbols, bare, ignore=shutil.ignore_patterns("policy.pt", "cache"))
    assert main(["eval", str(bare), "--tasks", "turn_on_stove", "--trials", "1"]) == 2
    assert "no trained policy" in capsys.readouterr().err


def test_a_stuck_policy_withdraws_and_retries(small_trained, monkeypatch):
    _, task = _reachable_short_task(small_trained)
    learned = RunContext(small_trained).closed_loop("vis2plan", "learned", "astar", retry_after=40)
    still = [np.array([0, 0, 0, 0, 0, 0, -1.0])] * 8  # a policy that never moves
    monkeypatch.setattr(learned.policy, "actions", lambda *a, **k: still)
    goals = make_goal_images(task, 2)
    r = learned.run(task, 2, goals)
    assert not r.success and r.steps == 400 and r.retries >= 3
    learned.retry_after = 0
    assert learned.run(task, 2, goals).retries == 0


def test_a_hovering_hand_withdraws_sooner_by_the_stall_rule(small_trained, monkeypatch):
    _, task = _reachable_short_task(small_trained)
    ctx = RunContext(small_trained)
    learned = ctx.closed_loop("vis2plan", "learned", "astar", cfg=ctx.eval_config(retry_after=0, stall_after=40))
    assert (learned.stall_after, learned.stall_m) == (40, 0.01)
    still = [np.array([0, 0, 0, 0, 0, 0, -1.0])] * 8
    monkeypatch.setattr(learned.policy, "actions", lambda *a, **k: still)
    assert learned.run(task, 2, make_goal_images(task, 2)).retries >= 3


def test_the_stall_rule_needs_the_whole_window_still_and_since_the_last_progress():
    from grounding.closed_loop import StallWatch

    def at(x):
        return np.array([x, 0.0, 0.5])

    w = StallWatch(40, 0.01)
    assert [w.stalled(at(0.0), 0, s) for s in range(0, 56, 8)] == [False] * 5 + [True] * 2
    w.clear()  # 3 mm a check: 1.5 cm over the window
    assert not any(w.stalled(at(0.003 * k), 0, 8 * k) for k in range(12))
    w.clear()  # still, but a new state was seen at step 24: the window starts there
    assert [w.stalled(at(0.0), 0 if s < 24 else 24, s) for s in range(0, 80, 8)] == [False] * 8 + [True] * 2
    assert not StallWatch(0, 0.01).stalled(at(0.0), 0, 400)


def test_eval_records_its_retry_and_view_settings(small_trained, capsys):
    _, task = _reachable_short_task(small_trained)
    assert main(["eval", str(small_trained.path), "--tasks", task.name, "--trials", "1", "--retry-after", "0",
                 "--views", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["retry_after"] == 0 and out["tasks"][0]["mean_retries"] == 0.0
    assert out["views"] == 2
    # every setting the loop used is in config.toml, the defaults included
    from grounding.config import EvalConfig

    rec = small_trained.config()["eval"]
    assert rec["retry_after"] == 0 and rec["views"] == 2 and rec["tasks"] == task.name and rec["trials"] == 1
    assert rec["budget_short"] == EvalConfig.budget_short and rec["lookahead"] == EvalConfig.lookahead


def test_final_goals_plan_across_the_stages(small_trained):
    """A long task given by its final goal image only: Vis2Plan plans across its stages to it, and
    the privileged oracle following the plans reaches the final state."""
    ctx = RunContext(small_trained)
    loop = ctx.closed_loop("vis2plan", "oracle", "astar", cfg=ctx.eval_config(goals="final"))
    assert loop.goals == "final"
    for name, task in TASKS.items():
        if task.horizon != "long":
            continue
        try:
            loop.goal_state(make_goal_images(task, 1)[-1])
        except GroundingError:
            continue
        r = loop.run(task, 1)
        assert r.success and r.subgoal_rate == 1.0, (name, r)
        return
    pytest.skip("the small graph shows none of the long tasks' final goals")


def test_eval_goals_final_writes_its_own_results(small_trained, capsys):
    r = str(small_trained.path)
    assert main(["eval", r, "--goals", "nope"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--goals" in err and "invalid choice" in err and len(err.splitlines()) == 1
    _, task = _reachable_short_task(small_trained)
    assert main(["eval", r, "--tasks", task.name, "--trials", "1", "--policy", "oracle", "--goals", "final"]) == 0
    out = capsys.readouterr().out
    assert "final goal images only" in out
    path = small_trained.eval_results("vis2plan", "astar", "oracle", "final")[0]
    res = small_trained.read_eval(path)
    assert res.goals == "final" and res.tasks[0]["success_rate"] == 1.0
    assert small_trained.path / "eval" / "results_vis2plan_astar_oracle_final.json" == path


def test_the_planner_moves_on_once_a_new_state_is_seen_twice(small_trained, monkeypatch):
    """A state the labeler sees on one check only (a carried object over its target) does not move
    the plan on; seen on two checks in a row, it does. The trace records what the loop saw."""
    _, task = _reachable_short_task(small_trained)
    learned = RunContext(small_trained).closed_loop("vis2plan", "learned", "astar", retry_after=0)
    a, b = learned.graph.nodes[0], learned.graph.nodes[1]
    seen = iter([a, a, b, a, b, b, b] + [b] * 100)
    monkeypatch.setattr(learned, "label", lambda rgb, seg: dict(next(seen).state))
    monkeypatch.setattr(learned, "goal_state", lambda g: dict(b.state))  # the labeler sees only the scene
    planned = []
    monkeypatch.setattr(learned, "next_subgoal", lambda rgb, node, *a: (planned.append(node), (None, 0.0))[1])
    monkeypatch.setattr(learned.policy, "actions", lambda *a, **k: [np.array([0, 0, 0, 0, 0, 0, -1.0])] * 8)
    learned.trace = []
    learned.run(task, 2, make_goal_images(task, 2))
    assert planned[:7] == [a.id, a.id, a.id, a.id, a.id, b.id, b.id]
    states = [ev for ev in learned.trace if ev[0] == "state"]
    assert [ev[3] for ev in states[:4]] == [a.id, b.id, a.id, b.id]  # every change the labeler saw
    assert learned.trace[-1][0] == "end" and len(learned.trace[-1][2]) == len(task.subgoals)


def test_the_planner_keeps_its_state_while_the_labeler_places_none(small_trained, monkeypatch):
    """A check on which the labeler places no state (an object under the arm) leaves the plan where
    it was: planning from nowhere sent the policy to an image of the state it was already in."""
    _, task = _reachable_short_task(small_trained)
    learned = RunContext(small_trained).closed_loop("vis2plan", "learned", "astar", retry_after=0)
    a, b = learned.graph.nodes[0], learned.graph.nodes[1]
    lost = {o: None for o in a.state}
    seen = iter([dict(a.state), lost, dict(a.state), lost, lost, dict(b.state), dict(b.state)]
                + [dict(b.state)] * 100)
    monkeypatch.setattr(learned, "label", lambda rgb, seg: next(seen))
    monkeypatch.setattr(learned, "goal_state", lambda g: dict(b.state))
    planned = []
    monkeypatch.setattr(learned, "next_subgoal", lambda rgb, node, *a: (planned.append(node), (None, 0.0))[1])
    monkeypatch.setattr(learned.policy, "actions", lambda *a, **k: [np.array([0, 0, 0, 0, 0, 0, -1.0])] * 8)
    learned.trace = []
    learned.run(task, 2, make_goal_images(task, 2))
    assert planned[:7] == [a.id] * 6 + [b.id]
    # the trace says when the labeler lost the state
    assert [ev[3] for ev in learned.trace if ev[0] == "state"][:4] == [a.id, None, a.id, None]


def test_the_policy_sees_images_of_its_own_size(small_trained, tmp_path, capsys):
    """``vis2plan train --policy-image-size``: the policy's scene images need not be C's and R's; the
    closed loop gives each its own, and a config whose size C and R were not trained on is one line."""
    import shutil

    from vis2plan.rundir import RunDir, RunError

    shutil.copytree(small_trained.path, tmp_path / "run", ignore=shutil.ignore_patterns("cache"))
    run = RunDir(tmp_path / "run")
    assert main(["train", str(run.path), "--what", "policy", "--steps", "20", "--encoder-steps", "10",
                 "--ensemble", "1", "--policy-image-size", "32"]) == 0
    size = run.config()["train"]["image_size"]
    assert run.config()["train_policy"]["image_size"] == 32 != size
    _, task = _reachable_short_task(run)
    loop = RunContext(run).closed_loop("vis2plan", "learned", "astar")
    assert (loop.store_policy.size, loop.grounder.store.size, loop.policy.cfg.image_size) == (32, size, 32)
    assert loop.run(task, 3, make_goal_images(task, 1)).steps > 0
    run.update_config("train", {**run.config()["train"], "image_size": 32})  # C and R were not trained on 32
    with pytest.raises(RunError, match=f"trained on {size} px images, but its config's \\[train\\] image_size is 32"):
        RunContext(run).grounder()
