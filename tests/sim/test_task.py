"""Task progress by the simulator's predicates: in order (the per-stage protocol) or in any order,
done once the final goal holds (a task given by its final goal image only)."""

from sim.task import TaskProgress, make_task


class FakeWorld:
    """Just the predicates a task is judged by."""

    def __init__(self, **states):
        self.states = dict(states)

    def object_states(self):
        return dict(self.states)


TASK = make_task("stove_pan", "long", "the stove on, then the pan on it", {"stove": "on"}, {"pan": "stove"})


def test_in_order_stages_count_only_in_order():
    world = FakeWorld(stove="off", pan="stove")  # the second stage first: not counted in order
    p = TaskProgress(TASK)
    assert not p.update(world) and p.subgoal_rate == 0.0
    world.states["stove"] = "on"
    assert p.update(world) and p.subgoal_rate == 1.0


def test_any_order_counts_stages_reached_and_needs_the_final_state():
    world = FakeWorld(stove="off", pan="stove")
    p = TaskProgress(TASK, ordered=False)
    assert not p.update(world) and p.subgoal_rate == 0.5  # the pan's stage, reached first
    world.states["pan"] = "table"  # undone: still counted as reached, the task not done
    world.states["stove"] = "on"
    assert not p.update(world) and p.subgoal_rate == 1.0
    assert not p.done(world)
    world.states["pan"] = "stove"
    assert p.update(world)
