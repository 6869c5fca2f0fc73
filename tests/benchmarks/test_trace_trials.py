"""trace_trials.py's diagnosis of a failed trial from its trace."""

import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
trace_trials = pytest.importorskip("trace_trials")


def _result(success=False, rate=0.0, message=""):
    return SimpleNamespace(success=success, subgoal_rate=rate, message=message)


S0, S1, S2 = {"pan": "s0", "bowl": "s0"}, {"pan": "s1", "bowl": "s0"}, {"pan": "s1", "bowl": "s2"}
GOAL = {"pan": "s1", "bowl": "s2"}


@pytest.mark.parametrize("trace, rate, why", [
    # the plan's first step never happened
    ([("state", 0, S0, "n0"), ("plan", 0, ["n1", "n2"], "n0"), ("end", 400, [False, False])], 0.0, "stuck"),
    # it moved on, then ran out of steps
    ([("state", 0, S0, "n0"), ("plan", 0, ["n1", "n2"], "n0"), ("state", 90, S1, "n1"),
      ("plan", 90, ["n2"], "n1"), ("state", 300, {"pan": "s1", "bowl": "s1"}, "n3"), ("end", 400, [True, False])],
     0.5, "budget"),
    # a stage the predicates counted no longer holds
    ([("state", 0, S0, "n0"), ("plan", 0, ["n1", "n2"], "n0"), ("state", 90, S1, "n1"),
      ("end", 400, [False, False])], 0.5, "undone"),
    # the labeler saw the goal, the predicates did not
    ([("state", 0, S0, "n0"), ("plan", 0, ["n2"], "n0"), ("state", 90, S2, "n2"),
      ("end", 400, [True, False])], 0.5, "goal not seen"),
])
def test_diagnose(trace, rate, why):
    assert trace_trials.diagnose(_result(rate=rate), trace, GOAL) == why


def test_diagnose_success_and_errors():
    assert trace_trials.diagnose(_result(success=True, rate=1.0), [], GOAL) == "success"
    assert trace_trials.diagnose(_result(message="the goal image maps to no observed state"), [], None) == "error"


def test_write_sheet(tmp_path):
    """--sheets: a trial's kept frames as one captioned PNG, the grid's rows filled out."""
    import cv2
    import numpy as np

    frames = [np.full((16, 16, 3), 40 * i, np.uint8) for i in range(5)]
    import common

    path = common.write_sheet(tmp_path / "task-trial0.png", frames, every=25, cols=4)
    img = cv2.imread(str(path))
    assert img.shape[1] == 4 * 16 and img.shape[0] > 2 * 16  # two rows of tiles with their captions
    # policy_skills.py --sheets: the goal image before the rollout, a third row
    goal = np.full((16, 16, 3), 255, np.uint8)
    ahead = cv2.imread(str(common.write_sheet(tmp_path / "ctx.png", frames[:4], 25, cols=4, first=(goal, "goal"))))
    top = ahead[: ahead.shape[0] // 2]
    assert ahead.shape == img.shape and top[:, :16].mean() > top[:, 16:32].mean() + 50  # white, then black
