"""policy_goal_use.py: the policy's held-out error with its own, another's and no goal."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
policy_goal_use = pytest.importorskip("policy_goal_use")


def test_goal_use_is_measured_on_held_out_frames_and_deterministic(small_trained, tmp_path, capsys):
    out = tmp_path / "goal.json"
    args = ["--run", str(small_trained.path), "--samples", "40", "--seed", "3"]
    assert policy_goal_use.main([*args, "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert all(name in printed for name in policy_goal_use.GOALS)
    r = json.loads(out.read_text())
    held = small_trained.read_metrics()["policy"]["val_episodes"]
    assert r["benchmark"] == "policy_goal_use" and r["samples"] == 40 and r["held_out_episodes"] == len(held)
    rows = r["goals"]
    assert list(rows) == list(policy_goal_use.GOALS)
    for row in rows.values():
        assert list(row["per_dim"]) == list(policy_goal_use.DIMS) and row["mae"] > 0
        assert abs(row["mae"] - sum(row["per_dim"].values()) / 7) < 1e-6
    assert rows["true goal"] != rows["another sample's goal"]  # the goal is an input: it changes the chunk
    assert policy_goal_use.main([*args, "--json", str(tmp_path / "again.json")]) == 0
    assert json.loads((tmp_path / "again.json").read_text())["goals"] == rows


def test_a_run_without_a_policy_is_one_line(small_symbols, tmp_path, capsys):
    import shutil

    bare = tmp_path / "run"
    shutil.copytree(small_symbols, bare, ignore=shutil.ignore_patterns("policy.pt", "cache"))
    assert policy_goal_use.main(["--run", str(bare)]) == 2
    assert "has no trained policy" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        policy_goal_use.main(["--run", str(bare), "--samples", "0"])
