"""The policy's selection by validation rollouts (vis2plan train --select): checkpoints kept during
training, rolled out from validation states the benchmarks never use, the best kept, recorded.
On the end-to-end encoder, whose checkpoints hold whole networks of their own."""

import shutil

import numpy as np
import pytest
import torch

from grounding.closed_loop import trial_seed
from grounding.config import PolicyConfig
from vis2plan import selection
from vis2plan.cli import main
from vis2plan.rundir import RunDir
from vis2plan.selection import LAST_POLICY

pytestmark = pytest.mark.slow


def test_selection_steps():
    assert PolicyConfig(steps=40, select=2).selection_steps() == [30, 40]
    assert PolicyConfig(seed=2, select_seeds=3, ensemble=1).candidate_seeds() == [2, 10002, 20002]
    assert not PolicyConfig(select=1).rolls_out() and PolicyConfig(select_seeds=2).rolls_out()
    assert PolicyConfig(steps=24000, select=4).selection_steps() == [15000, 18000, 21000, 24000]
    assert PolicyConfig(steps=40, select=0).selection_steps() == [40]
    # the validation states are not the benchmarks' (base 0)
    assert not {trial_seed(1000, i, k) for i in range(9) for k in range(20)} & \
        {trial_seed(0, i, k) for i in range(9) for k in range(20)}


def test_train_select_rolls_out_and_keeps_the_best(small_symbols, tmp_path, capsys, monkeypatch):
    run = tmp_path / "run"
    shutil.copytree(small_symbols, run, ignore=shutil.ignore_patterns("models"))
    # bad input first: no C and R to roll out with, a task that does not exist; nothing trained
    assert main(["train", str(run), "--what", "policy", "--steps", "40", "--encoder", "end-to-end", "--select", "2"]) == 2
    assert "train predictor and reachability first" in capsys.readouterr().err
    assert main(["train", str(run), "--what", "predictor,reachability,policy", "--steps", "40", "--encoder", "end-to-end", "--select", "2",
                 "--select-tasks", "nope"]) == 2
    assert not RunDir(run).model_path("predictor").exists()

    assert main(["train", str(run), "--what", "predictor,reachability", "--steps", "200", "--batch", "128"]) == 0
    assert main(["train", str(run), "--what", "policy", "--steps", "40", "--encoder", "end-to-end", "--select", "2", "--select-trials", "1",
                 "--select-tasks", "turn_on_stove,bowl_on_shelf", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "selection by 1 validation rollouts" in out and "kept step" in out
    rd = RunDir(run)
    sel = rd.read_metrics()["policy"]["selection"]
    assert sel["steps"] == [30, 40] and sel["chosen"] in (30, 40) and sel["seed_base"] == 1000
    assert sel["tasks"] == ["turn_on_stove", "bowl_on_shelf"] and all(0 <= v <= 1 for v in sel["success"])
    best = max(zip(sel["success"], sel["subgoal"], sel["steps"]))[2]
    assert sel["chosen"] == best
    rec = rd.config()["train_policy"]
    assert rec["select"] == 2 and rec["select_trials"] == 1 and rec["select_seed"] == 1000
    assert not (rd.models / "selection").exists()  # the candidates are gone, the chosen one is the policy
    kept_last = rd.models / LAST_POLICY
    assert kept_last.exists() == (sel["chosen"] != 40)  # the last beside an earlier choice, for comparison

    # the kept weights are the chosen step's: training again without selection gives step 40's,
    # which is also the last checkpoint kept beside an earlier choice (and no stale one is left)
    policy = torch.load(rd.model_path("policy"), weights_only=True)["state_dict"]
    beside = torch.load(kept_last, weights_only=True)["state_dict"] if kept_last.exists() else None
    assert main(["train", str(run), "--what", "policy", "--steps", "40", "--encoder", "end-to-end"]) == 0
    last = torch.load(rd.model_path("policy"), weights_only=True)["state_dict"]
    same = all(np.array_equal(policy[k].numpy(), last[k].numpy()) for k in last)
    assert same == (sel["chosen"] == 40)
    if beside is not None:
        assert all(np.array_equal(beside[k].numpy(), last[k].numpy()) for k in last)
    assert not kept_last.exists()

    # a selection that keeps the earlier checkpoint: the policy is step 30's, and step 40's (what
    # training without selection gives) stays beside it for comparison
    def earlier(run_dir, candidates, executor=None, progress=None):
        return (0, 30), {**sel, "chosen": 30}

    monkeypatch.setattr(selection, "select_policy", earlier)
    assert main(["train", str(run), "--what", "policy", "--steps", "40", "--encoder", "end-to-end", "--select", "2", "--select-trials", "1",
                 "--select-tasks", "turn_on_stove", "--workers", "1"]) == 0
    beside = torch.load(kept_last, weights_only=True)["state_dict"]
    assert all(np.array_equal(beside[k].numpy(), last[k].numpy()) for k in last)
    chosen = torch.load(rd.model_path("policy"), weights_only=True)["state_dict"]
    assert not all(np.array_equal(chosen[k].numpy(), last[k].numpy()) for k in last)
    assert rd.read_metrics()["policy"]["selection"]["chosen"] == 30


def test_train_select_seeds_compares_candidates(small_symbols, tmp_path, capsys):
    """--select-seeds 2: two trainings (seeds S and S + 10000), the best of both kept; it is the
    chosen candidate's own training, and the recipe's time is both trainings'."""
    run = tmp_path / "run"
    shutil.copytree(small_symbols, run, ignore=shutil.ignore_patterns("models"))
    assert main(["train", str(run), "--what", "predictor,reachability", "--steps", "200", "--batch", "128"]) == 0
    assert main(["train", str(run), "--what", "policy", "--steps", "40", "--encoder", "end-to-end", "--seed", "3", "--select-seeds", "2",
                 "--ensemble", "1",
                 "--select-trials", "1", "--select-tasks", "turn_on_stove", "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "seed 3 step 40" in out and "seed 10003 step 40" in out
    rd = RunDir(run)
    m = rd.read_metrics()["policy"]
    sel = m["selection"]
    assert sel["seeds"] == [3, 10003] and sel["steps"] == [40, 40] and sel["chosen_seed"] in (3, 10003)
    assert [c["seed"] for c in m["candidates"]] == [3, 10003]
    assert m["train_s"] == pytest.approx(sum(c["train_s"] for c in m["candidates"]))
    rec = rd.config()["train_policy"]
    assert rec["seed"] == 3 and rec["select_seeds"] == 2
    # the first candidate's last checkpoint stays beside the policy only when another was chosen
    assert (rd.models / LAST_POLICY).exists() == (sel["chosen_seed"] != 3)
    policy = torch.load(rd.model_path("policy"), weights_only=True)["state_dict"]
    # the kept weights are those of the chosen seed's training alone
    assert main(["train", str(run), "--what", "policy", "--steps", "40", "--encoder", "end-to-end", "--seed", str(sel["chosen_seed"]),
                 "--ensemble", "1"]) == 0
    alone = torch.load(rd.model_path("policy"), weights_only=True)["state_dict"]
    assert all(np.array_equal(policy[k].numpy(), alone[k].numpy()) for k in alone)
