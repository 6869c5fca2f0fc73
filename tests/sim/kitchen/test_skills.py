import numpy as np
import pytest

from sim.kitchen import SKILLS, KitchenEnv
from sim.kitchen.skills import feasible, fumble, run_skill, skill_effect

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


def test_fumbles_change_nothing_and_the_skill_still_works():
    """A fumbled try shuts the fingers on nothing and leaves every object where it was; the
    sub-skill tried after it reaches its predicate."""
    env = KitchenEnv(render=False)
    env.reset(3)
    rng = np.random.default_rng(3)
    for name in TOUR:
        before = env.object_states()
        positions = {o: env.body_pos(o).copy() for o in ("bowl", "pan")}
        closed_empty = False
        for a in fumble(name, env, rng):
            env.step(a)
            assert not any(env.predicates()[f"{o}_grasped"] for o in ("bowl", "pan")), name
            closed_empty |= a[6] < 0
        assert closed_empty, name
        assert env.object_states() == before, (name, before, env.object_states())
        for o, p in positions.items():
            assert np.linalg.norm(env.body_pos(o) - p) < 0.01, (name, o)
        for a in run_skill(name, env, rng):
            env.step(a)
        for _ in range(3):
            env.step(np.array([0, 0, 0, 0, 0, 0, 1.0]))
        obj, target = skill_effect(name)
        assert env.object_states()[obj] == target, name
    with pytest.raises(ValueError, match="unknown sub-skill"):
        list(fumble("juggle", env, rng))


def test_infeasible_skills_are_refused():
    assert not feasible("bowl_to_stove", {"bowl": "on_table", "pan": "on_stove", "stove": "off"})
    assert not feasible("turn_stove_on", {"bowl": "on_table", "pan": "on_table", "stove": "on"})
    assert feasible("turn_stove_off", {"bowl": "on_table", "pan": "on_table", "stove": "on"})
    with pytest.raises(ValueError, match="unknown sub-skill"):
        run_skill("juggle", KitchenEnv(render=False), np.random.default_rng(0))


def test_table_put_downs_land_anywhere_near_home_and_the_pan_at_a_slant():
    """Play leaves objects wherever the hand puts them (within reach of home, the pan turned a
    little): a policy then sees objects off their home spots, as after a nudge of its own."""
    from sim.kitchen.env import yaw_of
    from sim.kitchen.skills import BOWL_TABLE_SPREAD, PAN_TABLE_SPREAD, PAN_TABLE_YAW

    spots = {"bowl": [], "pan": []}
    yaws = []
    for seed in range(3):
        env = KitchenEnv(render=False)
        env.reset(seed)
        rng = np.random.default_rng(100 + seed)
        for name in ("bowl_to_shelf", "bowl_to_table", "pan_to_stove", "pan_to_table"):
            for a in run_skill(name, env, rng):
                env.step(a)
            for _ in range(3):
                env.step(np.array([0, 0, 0, 0, 0, 0, 1.0]))
            assert env.object_states()[skill_effect(name)[0]] == skill_effect(name)[1], name
        lay = env.layout
        spots["bowl"].append(env.body_pos("bowl")[:2] - lay.bowl_home)
        spots["pan"].append(env.body_pos("pan")[:2] - lay.pan_home)
        yaws.append(yaw_of(env.body_quat("pan")))
    for obj, spread in (("bowl", BOWL_TABLE_SPREAD), ("pan", PAN_TABLE_SPREAD)):
        d = np.array(spots[obj])
        assert (np.abs(d) <= spread + 0.012).all(), (obj, d)  # within the spread (and a settling slip)
        assert np.ptp(d[:, 0]) > 0.02, (obj, d)  # not all at one spot
    assert all(abs(y) <= PAN_TABLE_YAW + 0.05 for y in yaws) and np.ptp(yaws) > 0.05, yaws
