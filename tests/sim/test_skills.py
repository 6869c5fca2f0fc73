import numpy as np
import pytest

from sim import SKILLS, KitchenEnv
from sim.skills import feasible, run_skill, skill_effect

# a tour that runs every sub-skill, each from a state where it is feasible
TOUR = ["bowl_to_shelf", "pan_to_stove", "turn_stove_on", "turn_stove_off", "pan_to_shelf",
        "bowl_to_stove", "pan_to_table", "bowl_to_table"]


@pytest.mark.parametrize("seed", [0, 1])
def test_every_sub_skill_reaches_its_predicate(seed):
    assert sorted(TOUR) == sorted(SKILLS)
    env = KitchenEnv(render=False)
    env.reset(seed)
    rng = np.random.default_rng(seed)
    grasped_seen = set()
    for name in TOUR:
        before = env.object_states()
        assert feasible(name, before), (name, before)
        for a in run_skill(name, env, rng):
            env.step(a)
            held = [o for o in ("bowl", "pan") if env.predicates()[f"{o}_grasped"]]
            grasped_seen.update(held)
        for _ in range(3):
            env.step(np.array([0, 0, 0, 0, 0, 0, 1.0]))
        obj, target = skill_effect(name)
        after = env.object_states()
        assert after[obj] == target, (name, after)
        assert all(after[o] == before[o] for o in after if o != obj), (name, before, after)
    assert grasped_seen == {"bowl", "pan"}  # both were really held by the fingers


def test_infeasible_skills_are_refused():
    assert not feasible("bowl_to_stove", {"bowl": "on_table", "pan": "on_stove", "stove": "off"})
    assert not feasible("turn_stove_on", {"bowl": "on_table", "pan": "on_table", "stove": "on"})
    assert feasible("turn_stove_off", {"bowl": "on_table", "pan": "on_table", "stove": "on"})
    with pytest.raises(ValueError, match="unknown sub-skill"):
        run_skill("juggle", KitchenEnv(render=False), np.random.default_rng(0))
