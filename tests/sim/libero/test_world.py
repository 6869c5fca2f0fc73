"""The LIBERO world (KITCHEN_SCENE9) behind the World interface, on LIBERO's own simulator.

Marked ``libero``: ``make test`` runs them in .venv-libero (make install-libero); elsewhere they
skip, saying so.  The test that LIBERO's absence is one line runs everywhere."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from sim.libero import scene

needs_libero = pytest.mark.skipif(not scene.available(), reason="LIBERO is not installed here (make install-libero)")


def test_without_libero_the_world_says_how_to_install_it_in_one_line(tmp_path):
    """LIBERO hidden from the import system: the command line prints one line, writes nothing."""
    code = ("import sys; sys.modules['libero'] = None; sys.modules['libero.libero'] = None; "
            "from vis2plan.cli import main; sys.exit(main(sys.argv[1:]))")
    out = tmp_path / "play.h5"
    p = subprocess.run([sys.executable, "-c", code, "play", "--world", "libero", "--episodes", "1",
                        "--workers", "1", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert p.returncode != 0 and "Traceback" not in p.stderr, p.stderr
    lines = [ln for ln in p.stderr.replace("\r", "\n").splitlines() if ln.strip() and not ln.startswith("play:")]
    assert len(lines) == 1 and "error:" in lines[0] and "make install-libero" in lines[0], p.stderr
    assert not out.exists()


def test_the_libero_world_is_registered_with_the_kitchens_names():
    from sim.world import world_class

    cls = world_class("libero")
    assert cls.env_name == scene.ENV_NAME and set(cls.task_objects) <= set(cls.segmentation_ids)
    from sim.kitchen import KitchenWorld

    for obj in ("bowl", "pan", "stove"):  # the same states as the kitchen where they mean the same
        assert cls.object_state_names[obj] == KitchenWorld.object_state_names[obj]


@pytest.fixture(scope="module")
def world():
    from sim.libero import LiberoWorld

    w = LiberoWorld()
    yield w
    w.close()


@pytest.mark.libero
@needs_libero
def test_reset_observes_both_cameras_upright_with_named_segmentation(world):
    obs = world.reset(0)
    n = scene.IMAGE_SIZE
    assert obs.agentview_image.shape == (n, n, 3) and obs.robot0_eye_in_hand_image.shape == (n, n, 3)
    assert obs.agentview_segmentation.shape == (n, n)
    seen = set(np.unique(obs.agentview_segmentation).tolist())
    assert {scene.SEGMENTATION_IDS[k] for k in ("table", "stove", "shelf", "pan", "bowl", "robot")} <= seen
    # upright: the Panda stands at the far side of the table, the top of LIBERO's agentview
    rows = np.indices(obs.agentview_segmentation.shape)[0]
    seg = obs.agentview_segmentation
    assert rows[seg == scene.SEGMENTATION_IDS["robot"]].mean() < rows[seg == scene.SEGMENTATION_IDS["table"]].mean()
    assert not np.array_equal(obs.agentview_image, obs.robot0_eye_in_hand_image)
    assert obs.robot0_eef_quat.shape == (4,) and abs(np.linalg.norm(obs.robot0_eef_quat) - 1) < 1e-3
    assert obs.robot0_joint_pos.shape == (7,) and obs.robot0_gripper_qpos.shape == (2,)
    assert world.object_states() == {"bowl": "on_table", "pan": "on_table", "stove": "off"}


@pytest.mark.libero
@needs_libero
def test_resets_are_seeded_and_states_round_trip(world):
    a = world.reset(3).agentview_image
    b = world.reset(3).agentview_image
    c = world.reset(4).agentview_image
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    for _ in range(4):
        world.step(np.r_[0.5, 0.0, -0.5, 0, 0, 0, 1.0])
    state, picture = world.get_state(), world.render()
    assert state.shape == (world.state_size,)
    world.reset(5)
    assert world.states_of(state) == {"bowl": "on_table", "pan": "on_table", "stove": "off"}
    world.set_state(state)
    again = world.render()
    assert np.array_equal(picture[0], again[0]) and np.array_equal(picture[1], again[1])
    with pytest.raises(ValueError, match="KITCHEN_SCENE9 needs"):
        world.set_state(state[:-1])


@pytest.mark.libero
@needs_libero
def test_the_judge_is_libero_s_bddl_predicates(world):
    world.reset(0)
    assert not world.predicate("Turnon", "flat_stove_1")
    assert not world.predicate("on", "white_bowl_1", "flat_stove_1_cook_region")
    off, seg_off = world.render()
    # the stove's knob turned by hand (in the simulator): Turnon, the world says "on", and the
    # burner glows in the picture as LIBERO shows it
    sim = world.env.sim
    joint = world.env.get_object("flat_stove_1").joints[0]
    sim.data.qpos[sim.model.get_joint_qpos_addr(joint)] = 1.0
    sim.forward()
    assert world.object_states()["stove"] == "on" and world.grasped() is None
    obs = world.step(np.r_[np.zeros(6), -1.0])[0]
    on, stove = obs.agentview_image, seg_off == scene.SEGMENTATION_IDS["stove"]
    redder = on[..., 0].astype(int) - on[..., 2] - (off[..., 0].astype(int) - off[..., 2])
    assert (redder[stove] > 40).sum() > 10
    # the glowing burner is the stove's in the segmentation too
    assert (obs.agentview_segmentation[stove] == scene.SEGMENTATION_IDS["stove"]).mean() > 0.95


@pytest.mark.libero
@needs_libero
def test_withdraw_moves_the_hand_up_and_home(world):
    world.reset(1)
    for _ in range(6):
        world.step(np.r_[0.6, 0.4, -0.6, 0, 0, 0, 1.0])
    low = world.eef_pos()
    for a in world.withdraw(np.random.default_rng(0), np.zeros(3)):
        world.step(a)
    end = world.eef_pos()
    from sim.libero.world import HOME_POS

    assert np.linalg.norm(end - HOME_POS) < np.linalg.norm(low - HOME_POS) and np.linalg.norm(end - HOME_POS) < 0.05


@pytest.mark.libero
@needs_libero
def test_a_bowl_held_by_its_rim_is_in_no_state_and_lifts(world):
    """The grasp the issue measured (2.2 cm off the centre, on the rim): the bowl goes up."""
    world.reset(2)
    env = world.env
    bowl = lambda: np.array(env.sim.data.body_xpos[env.obj_body_id["white_bowl_1"]])  # noqa: E731
    start = bowl()

    def go(target, grip, n):
        for _ in range(n):
            d = target - world.eef_pos()
            if np.linalg.norm(d) < 0.005:
                return
            world.step(np.r_[np.clip(d / 0.02, -1, 1), 0, 0, 0, grip])

    rim = start + [0.0, 0.022, 0.0]
    go(rim + [0, 0, 0.12], -1.0, 80)
    go(rim + [0, 0, 0.01], -1.0, 60)
    for _ in range(10):
        world.step(np.r_[np.zeros(6), 1.0])
    assert world.grasped() == "bowl" and world.object_states()["bowl"] is None
    go(rim + [0, 0, 0.15], 1.0, 60)
    assert bowl()[2] - start[2] > 0.08 and world.object_states()["bowl"] is None


@pytest.mark.libero
@needs_libero
def test_play_in_libero_records_the_layout_and_symbolizes(libero_play, tmp_path):
    """`vis2plan play --world libero` (the fixture), then `symbolize` unchanged on what it wrote."""
    from sim import PlayData
    from vis2plan.cli import main

    play, run = libero_play, tmp_path / "run"
    with PlayData(play) as p:
        assert p.env_name == scene.ENV_NAME and p.env_args["world"] == "libero" and p.env_args["control_hz"] == 20
        ep = p.episodes[0]
        frames = p.images(ep, slice(0, 5))
        assert frames.shape[1:] == (scene.IMAGE_SIZE, scene.IMAGE_SIZE, 3)
    import h5py

    with h5py.File(play) as f:
        g = f["data/demo_0"]
        n = len(g["actions"])
        assert g["obs/robot0_eye_in_hand_image"].shape == (n, scene.IMAGE_SIZE, scene.IMAGE_SIZE, 3)
        assert g["obs/robot0_joint_pos"].shape == (n, 7) and g["states"].shape[0] == n
        assert (g["gt/skill"][:] >= 0).sum() > 50  # the sub-skills ran and were recorded
        # every state replays to the predicates recorded beside it (first and last frame)
        from sim.libero import LiberoWorld

        w = LiberoWorld(render=False)
        names = scene.OBJECT_STATES
        for t in (0, n - 1):
            recorded = {o: names[o][c] for o, c in zip(scene.TASK_OBJECTS, g["gt/object_states"][t])}
            replayed = w.states_of(g["states"][t])
            assert all(replayed[o] in (None, recorded[o]) for o in recorded)
        w.close()
    assert main(["symbolize", str(play), "--objects", "bowl,pan,stove", "--out", str(run), "--workers", "1",
                 "--plot-episodes", "0"]) == 0
    assert (run / "symbols").is_dir()


@pytest.mark.libero
@needs_libero
def test_the_skills_steer_a_tilted_hand_back_to_pointing_down(world):
    """OSC_POSE takes deltas only, so a hand tilted by a load stays tilted unless the skills steer
    it back (a tilted hand let the pan pivot out of level and miss the shelf)."""
    from sim.libero.skills import OPEN, Style, goto

    world.reset(0)
    for _ in range(6):  # tilt the hand by about 25 degrees about x and y
        world.step(np.r_[0, 0, 0, 0.3, 0.3, 0, OPEN])
    assert world.eef_rot()[:, 2] @ [0, 0, -1] < np.cos(np.radians(15))
    steady = Style(gain=0.03, approach=0.1, carry=0.1, place=np.zeros(2), noise=0.0)
    target = world.eef_pos() + [0.05, 0.0, -0.03]
    for a in goto(world, np.random.default_rng(0), target, OPEN, steady, yaw=world.home_yaw + 0.5):
        world.step(a)
    assert world.eef_rot()[:, 2] @ [0, 0, -1] > np.cos(np.radians(4))
    turned = (world.eef_yaw() - world.home_yaw - 0.5 + np.pi) % (2 * np.pi) - np.pi
    assert abs(turned) < 0.06 and np.linalg.norm(world.eef_pos() - target) < 0.01


def test_level_turn_brings_a_tilted_up_axis_to_vertical():
    from scipy.spatial.transform import Rotation

    from sim.libero.skills import level_turn

    rng = np.random.default_rng(0)
    for _ in range(20):
        up = Rotation.from_rotvec(rng.normal(0, 0.4, 3)).apply([0, 0, 1])
        assert np.allclose(Rotation.from_rotvec(level_turn(up)).apply(up), [0, 0, 1], atol=1e-9)
    assert np.allclose(level_turn([0, 0, 1]), 0)


@pytest.mark.libero
@needs_libero
def test_a_briskly_carried_pan_is_kept_level_and_slides_into_the_shelf():
    """The pan hangs from its handle and pivots in the fingers; carried briskly without the hand
    levelling it, it tilted by 10 degrees and more and its far rim caught on the shelf's board."""
    from sim.libero import LiberoWorld, skills

    w = LiberoWorld(render=False)
    brisk = skills.Style(gain=0.015, approach=0.1, carry=0.18, place=np.zeros(2), noise=0.0)
    for seed in range(3):
        w.reset(seed)
        tilts = []
        for a in skills.move_pan(w, np.random.default_rng(seed), brisk, "in_shelf"):
            w.step(a)
            if w.grasped() == "pan":
                tilts.append(np.degrees(np.arccos(np.clip(w.body_up("pan")[2], -1, 1))))
        for _ in range(10):
            w.step(np.r_[np.zeros(6), skills.OPEN])
        assert w.object_states()["pan"] == "in_shelf" and len(tilts) > 50 and max(tilts) < 7, (seed, max(tilts))
    w.close()


@pytest.mark.libero
@needs_libero
def test_the_world_steps_exactly_as_robosuite_does():
    """The world's step (mj_step1, controller, mj_step2) against LIBERO's own ``env.step`` on the
    same actions, through a grasp, a carry and a put-down: every state and proprioceptive
    observation identical, bit for bit."""
    from sim.libero import LiberoWorld, skills

    ours, theirs = LiberoWorld(render=False), LiberoWorld(render=False)
    ours.reset(1), theirs.reset(1)
    rng = np.random.default_rng(0)
    n = 0
    for a in skills.run_skill("bowl_to_stove", ours, rng):
        obs = ours.step(a)[0]
        raw = theirs.env.step(np.clip(a, -1, 1))[0]
        n += 1
        assert np.array_equal(ours.env.sim.get_state().flatten(), theirs.env.sim.get_state().flatten()), n
        assert np.array_equal(obs.robot0_eef_pos, np.asarray(raw["robot0_eef_pos"], np.float32)), n
        assert np.array_equal(obs.robot0_joint_pos, np.asarray(raw["robot0_joint_pos"], np.float32)), n
    assert n > 100 and ours.object_states() == theirs.object_states()
    assert ours.object_states()["bowl"] == "on_stove"
    ours.close(), theirs.close()
