"""replay_ceiling.py: the play's motion replayed under each execution scheme (a lagging hand)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
replay_ceiling = pytest.importorskip("replay_ceiling")


class LaggingHand:
    """A hand that covers half of the commanded error a step (``gain`` action units per metre)."""

    def __init__(self, gain):
        self.gain, self.hand, self.raw = gain, np.zeros(3), []

    def grip_pos(self):
        return self.hand.copy()

    def apply_action(self, a):
        self.raw.append(np.asarray(a).copy())
        self.hand = self.hand + 0.5 * np.asarray(a[:3]) / self.gain


def test_chunks_fall_short_of_the_motion_and_carry_or_fixed_targets_do_not():
    T, gain = 40, 10.0
    hand = np.c_[0.01 * np.arange(T + 1), np.zeros((T + 1, 2))]  # 1 cm a step along x
    actions = np.zeros((T, 7))
    actions[:, 6] = 1.0
    ends = {}
    for scheme in replay_ceiling.SCHEMES[1:]:
        env = LaggingHand(gain)
        replay_ceiling.replay(env, actions, hand, scheme, gain, np.ones(7), execute=8, carry_m=0.05)
        ends[scheme] = env.hand[0]
        assert all(a[6] == 1.0 for a in env.raw)  # the recorded gripper command, as recorded
    goal = hand[-1, 0]
    assert ends["chunks"] < goal - 0.03  # a step's lag lost at each of the 5 chunks
    assert abs(ends["positions"] - goal) < 0.015 and abs(ends["chunks+carry"] - goal) < 0.015
    env = LaggingHand(gain)
    replay_ceiling.replay(env, actions, hand, "actions", gain, np.ones(7), 8, 0.05)
    assert np.array_equal(np.array(env.raw), actions)  # as recorded, nothing steered
