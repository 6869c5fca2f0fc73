"""``vis2plan train --what policy --ensemble K``: K members, each the recipe's training with its own
seed, in one checkpoint; the policy acts on the mean of their chunks (tests/grounding/test_units.py).
On the end-to-end encoder, where each member is a whole network of its own (the frozen one:
tests/grounding/test_policy_frozen.py)."""

import shutil

import numpy as np
import pytest
import torch

from grounding.config import PolicyConfig
from vis2plan.cli import main
from vis2plan.rundir import RunDir

pytestmark = pytest.mark.slow


def test_member_and_candidate_seeds_never_meet():
    assert PolicyConfig(seed=2, ensemble=3).member_seeds() == [2, 10002, 20002]
    cfg = PolicyConfig(seed=2, ensemble=2, select_seeds=2)
    assert cfg.candidate_seeds() == [2, 20002]
    seeds = [s for c in cfg.candidate_seeds() for s in PolicyConfig(seed=c, ensemble=2).member_seeds()]
    assert seeds == [2, 10002, 20002, 30002]
    assert PolicyConfig(seed=2, select_seeds=2, ensemble=1).candidate_seeds() == [2, 10002]  # one member


def test_train_ensemble_members_are_their_seeds_trained_alone(small_symbols, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(small_symbols, run, ignore=shutil.ignore_patterns("models"))
    assert main(["train", str(run), "--what", "policy", "--steps", "30", "--encoder", "end-to-end", "--ensemble", "0"]) == 2
    assert "--ensemble" in capsys.readouterr().err
    rd = RunDir(run)
    assert not rd.model_path("policy").exists()

    assert main(["train", str(run), "--what", "policy", "--steps", "30", "--encoder", "end-to-end", "--seed", "3", "--ensemble", "2"]) == 0
    assert "the mean over 2 members" in capsys.readouterr().out
    m = rd.read_metrics()["policy"]
    assert [x["seed"] for x in m["members"]] == [3, 10003]
    assert m["train_s"] >= max(x["train_s"] for x in m["members"])  # the wall clock's, side by side
    assert m["val_mae"] == pytest.approx(np.mean([x["val_mae"] for x in m["members"]]))
    assert rd.config()["train_policy"]["ensemble"] == 2 and rd.config()["train_policy"]["seed"] == 3
    ckpt = torch.load(rd.model_path("policy"), weights_only=True)
    assert len(ckpt["members"]) == 1

    def same(a, b):
        return all(np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)

    # in turn, each with the one thread it had side by side: the same weights
    assert main(["train", str(run), "--what", "policy", "--steps", "30", "--encoder", "end-to-end", "--seed", "3", "--ensemble", "2",
                 "--member-workers", "1", "--threads", "1"]) == 0
    turn = torch.load(rd.model_path("policy"), weights_only=True)
    assert same(turn["state_dict"], ckpt["state_dict"]) and same(turn["members"][0], ckpt["members"][0])
    assert rd.config()["train_policy"]["member_workers"] == 1

    for seed, state in ((3, ckpt["state_dict"]), (10003, ckpt["members"][0])):
        # side by side (the default --member-workers 2), each member had one thread
        assert main(["train", str(run), "--what", "policy", "--steps", "30", "--encoder", "end-to-end", "--seed", str(seed),
                     "--ensemble", "1", "--threads", "1"]) == 0
        alone = torch.load(rd.model_path("policy"), weights_only=True)
        assert alone["members"] == [] and same(state, alone["state_dict"])
    assert not same(ckpt["state_dict"], ckpt["members"][0])
