"""The kitchen's World methods: the robot's own withdrawal move."""

import numpy as np

from grounding.closed_loop import RETRY_JITTER
from sim.kitchen.env import HOME_POS
from sim.world import make_world


def test_withdrawal_opens_the_hand_and_goes_back_near_home():
    world = make_world("kitchen", render=False)
    world.reset(5)
    for _ in range(15):  # down to the table with the fingers shut, as after a missed grasp
        world.step(np.array([0.01, 0.0, -0.02, 0, 0, 0.05, -1.0]))
    ends = []
    for seed in (1, 2):
        n = 0
        for a in world.withdraw(np.random.default_rng(seed), RETRY_JITTER):
            world.step(a)
            n += 1
        assert n <= 60 and a[6] == 1.0
        off = np.abs(world.commanded_pos() - HOME_POS)
        assert np.all(off <= RETRY_JITTER + 0.011), off
        ends.append(world.commanded_pos().copy())
    assert not np.allclose(ends[0], ends[1])  # each retry starts from another pose
    world.close()
