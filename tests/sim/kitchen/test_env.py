import numpy as np
import pytest

from sim import OperatorConfig
from sim.kitchen import ACTION_HIGH, SEGMENTATION_IDS, KitchenEnv, PlayOperator
from sim.kitchen.env import FINGER_MAX


@pytest.fixture(scope="module")
def env():
    e = KitchenEnv()
    yield e
    e.close()


def test_reset_is_seeded_and_starts_as_the_paper(env):
    a = env.reset(5).agentview_image.copy()
    s5 = env.get_state()
    assert env.object_states() == {"bowl": "on_table", "pan": "on_table", "stove": "off"}
    # the bowl is behind (further from the camera than) the pan, which is in the middle
    assert env.body_pos("bowl")[1] > env.body_pos("pan")[1] + 0.1
    assert abs(env.body_pos("pan")[0]) < 0.03
    b = env.reset(5).agentview_image
    assert np.array_equal(a, b) and np.array_equal(s5, env.get_state())
    env.reset(6)
    assert not np.array_equal(s5, env.get_state())


def test_same_seed_gives_identical_actions_and_images():
    cfg = OperatorConfig(min_skills=2, max_skills=2, min_pause_s=0.5, max_pause_s=0.6)
    eps = []
    for _ in range(2):
        e = KitchenEnv()
        eps.append(PlayOperator(e, cfg).episode(1234).arrays())
        e.close()
    for key in ("actions", "agentview_image", "agentview_segmentation", "states"):
        assert eps[0][key].tobytes() == eps[1][key].tobytes(), key
    e = KitchenEnv()
    other = PlayOperator(e, cfg).episode(1235).arrays()
    assert other["actions"].shape != eps[0]["actions"].shape or not np.array_equal(other["actions"], eps[0]["actions"])


def test_set_state_reproduces_the_frame(env):
    cfg = OperatorConfig(min_skills=1, max_skills=1, min_pause_s=0.5, max_pause_s=0.6)
    ep = PlayOperator(env, cfg).episode(77).arrays()
    T = len(ep["actions"])
    for t in (0, T // 3, T // 2, T - 1):
        env.set_state(ep["states"][t])
        rgb, seg = env.render()
        assert np.array_equal(rgb, ep["agentview_image"][t]), t
        assert np.array_equal(seg, ep["agentview_segmentation"][t]), t


def test_actions_are_clipped(env):
    env.reset(0)
    before = env.commanded_pos()
    env.step(np.array([5.0, -5.0, 5.0, 0, 0, 0, 1.0]))
    moved = env.commanded_pos() - before
    assert np.allclose(np.abs(moved), ACTION_HIGH[:3])
    env.step(np.array([0, 0, 0, 0, 0, 0, 7.0]))
    assert env.data.ctrl[0] == pytest.approx(FINGER_MAX)
    with pytest.raises(ValueError, match="non-finite"):
        env.step(np.array([np.nan, 0, 0, 0, 0, 0, 1.0]))
    with pytest.raises(ValueError, match="7 values"):
        env.step(np.zeros(6))


def test_segmentation_names_every_object(env):
    env.reset(0)
    _, seg = env.render()
    ids = set(np.unique(seg).tolist())
    assert ids <= set(SEGMENTATION_IDS.values()) | {0}
    for name in ("table", "stove", "shelf", "pan", "bowl", "gripper"):
        assert SEGMENTATION_IDS[name] in ids, name


def _place(env, name, x, y, z):
    adr = env.model.joint(f"{name}_joint").qposadr[0]
    env.data.qpos[adr:adr + 3] = [x, y, z]
    env.data.qpos[adr + 3:adr + 7] = [1, 0, 0, 0]
    env.data.qvel[:] = 0


def _settle(env, steps=5):
    for _ in range(steps):
        env.step(np.array([0, 0, 0, 0, 0, 0, 1.0]))


def test_predicates_in_constructed_scenes(env):
    lay = env.layout
    env.reset(0)
    _place(env, "bowl", *lay.stove_xy, lay.stove_top + 0.002)
    _place(env, "pan", lay.shelf_xy[0], lay.shelf_front_y + 0.09, lay.shelf_floor_top + 0.002)
    _settle(env)
    p = env.predicates()
    assert p["bowl_on_stove"] and not p["bowl_on_table"] and not p["bowl_on_shelf"]
    assert p["pan_in_shelf"] and not p["pan_on_table"] and not p["stove_on"]

    env.reset(0)
    _place(env, "bowl", *lay.shelf_xy, lay.shelf_top + 0.002)
    _place(env, "pan", *lay.stove_xy, lay.stove_top + 0.002)
    env.data.qpos[env.model.joint("knob_hinge").qposadr[0]] = 1.3
    burner_off = env.model.geom_rgba[env.model.geom("stove_burner").id].copy()
    _settle(env)
    p = env.predicates()
    assert p["bowl_on_shelf"] and p["pan_on_stove"] and p["stove_on"]
    assert not np.allclose(env.model.geom_rgba[env.model.geom("stove_burner").id], burner_off)

    # a tipped-over bowl rests nowhere
    env.reset(0)
    adr = env.model.joint("bowl_joint").qposadr[0]
    env.data.qpos[adr + 3:adr + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0]
    env.data.qpos[adr + 2] = 0.05
    _settle(env, 8)
    assert env.object_states()["bowl"] is None


def test_fumbled_tries_are_recorded_as_part_of_the_sub_skill(env):
    plain = PlayOperator(env, OperatorConfig(min_skills=1, max_skills=1, min_pause_s=0.5, max_pause_s=0.6))
    fumbling = PlayOperator(env, OperatorConfig(min_skills=1, max_skills=1, min_pause_s=0.5, max_pause_s=0.6,
                                                fumble_prob=1.0))
    a, b = plain.episode(21), fumbling.episode(21)
    assert a.skills_run == b.skills_run  # the same sub-skill, achieved either way
    sid = a.arrays()["skill"].max()
    for ep, fumbles in ((a, 0), (b, 1)):
        arr = ep.arrays()
        grip = arr["actions"][arr["skill"] == sid, 6]
        if not a.skills_run[0].startswith("turn_stove"):  # a grasp: the fingers shut once more
            closings = int(np.sum((grip[1:] < 0) & (grip[:-1] >= 0)))
            assert closings == 1 + fumbles, (ep.skills_run, closings)
    assert (b.arrays()["skill"] == sid).sum() > (a.arrays()["skill"] == sid).sum() + 20


def test_a_disturbed_operator_strays_and_still_achieves_its_sub_skills(env):
    """--perturb: every sub-skill step's motion command is disturbed (and recorded as given), the
    hand strays from the undisturbed path, the closed-loop skill still gets there; pauses and the
    gripper command are left alone, and 0 changes nothing."""
    cfg = dict(min_skills=2, max_skills=2, min_pause_s=0.5, max_pause_s=0.6)
    a = PlayOperator(env, OperatorConfig(**cfg)).episode(21)
    again = PlayOperator(env, OperatorConfig(**cfg, perturb=0.0)).episode(21)
    b = PlayOperator(env, OperatorConfig(**cfg, perturb=0.004)).episode(21)
    assert np.array_equal(a.arrays()["actions"], again.arrays()["actions"])
    # its own random stream: the same first sub-skill is drawn (later ones may differ: the skill's
    # own draws follow its steps, which the disturbance changes)
    assert len(b.skills_run) == 2 and b.skills_run[0] == a.skills_run[0]
    x, y = a.arrays(), b.arrays()
    pause = x["skill"] < 0
    first = int(np.argmax(~pause))  # the first pause is the same in both; the sub-skill is not
    assert np.array_equal(x["actions"][:first], y["actions"][:first])
    n = min(len(x["actions"]), len(y["actions"])) - first
    moves = y["actions"][first:first + n, :3] - x["actions"][first:first + n, :3]
    assert np.abs(moves).max() > 0.004 and np.array_equal(y["actions"][first:first + 5, 6], x["actions"][first:first + 5, 6])
    assert np.linalg.norm(y["robot0_eef_pos"][first:first + n] - x["robot0_eef_pos"][first:first + n], axis=1).max() > 0.003


def test_a_program_that_rendered_exits_quietly():
    """Renderers left open are closed at exit while EGL is still there: no GLContext traceback."""
    import subprocess
    import sys

    code = "from sim.world import make_world\nw = make_world('kitchen')\nw.reset(0)\nw.render()\nprint('ok')\n"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "ok" and "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr
