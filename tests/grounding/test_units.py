import numpy as np
import pytest
import torch

from grounding import FrameStore, node_targets, split_episodes
from grounding.baselines import uvd_subgoals
from grounding.nets import nce_binary_loss, random_shift, shifted, to_tensor
from symbolize.graph import ObjectInfo, build_graph


def test_node_targets_rest_then_transition_to_the_next_node():
    objs = {"bowl": ObjectInfo(["a", "b"])}
    g = build_graph(objs, [("demo_0", 5, {"bowl": "a"}), ("demo_0", 30, {"bowl": "b"}), ("demo_0", 50, {"bowl": "b"})])
    store = FrameStore(["demo_0"], np.array([0, 60]), np.zeros((60, 4, 4, 3), np.uint8), 4)
    y = node_targets(store, g, rest_window=3)
    assert (y[:9] == 0).all()  # before the first keyframe and resting around it: node a
    assert (y[9:31] == 1).all()  # the transition is labeled with where it leads: node b
    assert (y[31:] == 1).all()


def test_split_is_deterministic_and_disjoint():
    a = split_episodes(20, 0.2, 3)
    b = split_episodes(20, 0.2, 3)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert len(a[1]) == 4 and not set(a[0]) & set(a[1]) and len(a[0]) + len(a[1]) == 20


def test_nce_binary_prefers_the_diagonal():
    eye = torch.eye(8) * 6 - 3
    assert nce_binary_loss(eye) < nce_binary_loss(-eye) < 100
    assert nce_binary_loss(eye) < nce_binary_loss(torch.zeros(8, 8))


def test_random_shift_moves_content_and_is_seeded():
    x = torch.zeros(4, 3, 8, 8)
    x[:, :, 4, 4] = 1.0
    a = random_shift(x, 2, torch.Generator().manual_seed(0))
    b = random_shift(x, 2, torch.Generator().manual_seed(0))
    assert torch.equal(a, b) and a.shape == x.shape
    assert (a.sum((1, 2, 3)) == 3).all()  # the dot is kept, somewhere within +-2 px


def test_shifted_is_random_shift_of_the_converted_images():
    # the uint8 crop of training batches must give the float shift's values exactly (the same
    # offsets from the same generator), edges replicated included
    im = np.random.default_rng(0).integers(0, 256, (16, 12, 12, 3)).astype(np.uint8)
    g1, g2 = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    for pad in (0, 1, 3):
        assert torch.equal(shifted(im, pad, g1), random_shift(to_tensor(im), pad, g2))
    assert torch.equal(torch.randint(0, 9, (4,), generator=g1), torch.randint(0, 9, (4,), generator=g2))


def test_uvd_splits_where_progress_towards_the_subgoal_stops():
    # the embedding walks from (0, 0) to (10, 0), then to (0, 10): walking back from the end the
    # distance to it grows until (10, 0), then shrinks again: a subgoal at t = 20
    t = np.arange(40, dtype=float)
    u = np.maximum(t - 20, 0) / 2
    emb = np.stack([np.where(t <= 20, t / 2, 10 - u), np.where(t <= 20, 0, u)], 1)
    sg = uvd_subgoals(emb, sigma=0.5, min_gap=5)
    assert sg[-1] == 39 and any(abs(s - 20) <= 2 for s in sg[:-1])


def _scene_with_robot():
    rgb = np.full((64, 64, 3), 200, np.uint8)
    rgb[40:50, 10:20] = (30, 30, 220)  # an object
    seg = np.zeros((64, 64), np.int32)
    seg[40:50, 10:20] = 4
    rgb[20:34, 40:48] = (90, 90, 90)  # the gripper
    seg[20:34, 40:48] = 6
    return rgb, seg


def test_remove_robot_paints_out_only_the_robot():
    from grounding.data import remove_robot

    rgb, seg = _scene_with_robot()
    out = remove_robot(rgb, seg, [6])
    assert np.abs(out[22:32, 42:46].astype(int) - 200).max() < 10  # the table shows through
    assert np.array_equal(out[40:50, 10:20], rgb[40:50, 10:20])  # the object is untouched
    assert np.array_equal(remove_robot(rgb, np.zeros_like(seg), [6]), rgb)


def test_gripper_crop_follows_the_gripper_and_stays_inside_the_frame():
    from grounding.policy import gripper_crop

    rgb, seg = _scene_with_robot()
    c = gripper_crop(rgb, seg, [6], 16, 8)
    assert c.shape == (8, 8, 3)
    assert (np.abs(c.astype(int) - 90).sum(-1) < 5).mean() > 0.2  # mostly gripper
    seg2 = np.zeros_like(seg)
    seg2[:, 62:] = 6  # at the frame's edge: the window is shifted back inside
    assert gripper_crop(rgb, seg2, [6], 16, 16).shape == (16, 16, 3)
    assert gripper_crop(rgb, np.zeros_like(seg), [6], 16, 8).shape == (8, 8, 3)  # not visible: the centre


def test_spatial_softmax_finds_where_the_evidence_is():
    from grounding.nets import ConvEncoder, SpatialSoftmax

    ss = SpatialSoftmax(1, 1, 9, 9)
    with torch.no_grad():
        ss.proj.weight.fill_(1.0)
        ss.proj.bias.zero_()
        ss.log_temp.fill_(-3.0)  # sharp: the keypoint sits on the brightest cell
    h = torch.zeros(2, 1, 9, 9)
    h[0, 0, 2, 6] = 1.0  # row 2, column 6
    h[1, 0, 8, 0] = 1.0
    xy = ss(h)
    assert xy.shape == (2, 2)
    assert torch.allclose(xy[0], torch.tensor([0.5, -0.5]), atol=0.01)  # x right of centre, y above it
    assert torch.allclose(xy[1], torch.tensor([-1.0, 1.0]), atol=0.01)
    enc = ConvEncoder(32, 8, 16, keypoints=4)
    assert enc(torch.zeros(3, 3, 32, 32)).shape == (3, 16)
    plain = ConvEncoder(32, 8, 16)  # without keypoints: the parameters of earlier checkpoints
    assert not any(k.startswith("keypoints") for k in plain.state_dict())


def test_policy_checkpoints_from_before_keypoints_still_load():
    from dataclasses import asdict

    from grounding.policy import Policy, PolicyConfig, PolicyNet

    cfg = PolicyConfig(image_size=32, width=8, crop_size=16, keypoints=0)
    net = PolicyNet(cfg, 12)
    old = {k: v for k, v in asdict(cfg).items() if k != "keypoints"}  # as written before the option
    p = Policy({"config": old, "state_dict": net.state_dict(), "box_dim": 24})
    assert p.cfg.keypoints == 0
    kp = PolicyNet(PolicyConfig(image_size=32, width=8, crop_size=16, keypoints=4), 12)
    p2 = Policy({"config": asdict(kp.cfg), "state_dict": kp.state_dict(), "box_dim": 24})
    out = p2.chunk(np.zeros((32, 32, 3), np.uint8), np.zeros((32, 32, 3), np.uint8), np.zeros(9),
                   np.zeros(12), np.zeros(12), np.zeros((16, 16, 3), np.uint8))
    assert out.shape == (16, 7) and np.isfinite(out).all()


def test_policy_views_average_shifted_images_and_are_seeded():
    from dataclasses import asdict

    import pytest

    from grounding.policy import Policy, PolicyConfig, PolicyNet

    torch.manual_seed(0)
    cfg = PolicyConfig(image_size=32, width=8, crop_size=16)
    net = PolicyNet(cfg, 12)
    ckpt = {"config": asdict(cfg), "state_dict": net.state_dict(), "box_dim": 24}
    rng = np.random.default_rng(0)
    obs, goal = rng.integers(0, 255, (2, 32, 32, 3)).astype(np.uint8)
    crop = rng.integers(0, 255, (16, 16, 3)).astype(np.uint8)
    args = (obs, goal, np.zeros(9), np.zeros(12), np.zeros(12), crop)
    one, four = Policy(ckpt, views=1), Policy(ckpt, views=4)
    a = one.chunk(*args)
    b = four.chunk(*args)
    assert b.shape == a.shape == (16, 7) and not np.allclose(a, b)  # the shifted views change the mean
    four.reseed(3)
    c = four.chunk(*args)
    four.reseed(3)
    assert np.array_equal(c, four.chunk(*args))  # the same seed, the same shifts
    # ... which is the mean of the one-view chunks of those shifted images
    gen = torch.Generator().manual_seed(3 + 1)

    def views(im):
        v = random_shift(to_tensor(im[None]).repeat(4, 1, 1, 1), cfg.shift, gen)
        v[0] = to_tensor(im[None])[0]
        return np.round((v.permute(0, 2, 3, 1).numpy() + 0.5) * 255).astype(np.uint8)

    vo, vg, vc = views(obs), views(goal), views(crop)
    mean = np.mean([one.chunk(vo[k], vg[k], *args[2:5], vc[k]) for k in range(4)], 0)
    assert np.allclose(c, mean, atol=1e-5)
    with pytest.raises(ValueError, match="views"):
        Policy(ckpt, views=0)


def test_equally_short_plans_keep_the_step_under_way():
    from types import SimpleNamespace

    from grounding.visual_plan import Grounder
    from planners.astar import GraphIndex

    objs = {"bowl": ObjectInfo(["table", "shelf"]), "pan": ObjectInfo(["table", "stove"])}
    s = lambda b, p: {"bowl": b, "pan": p}  # noqa: E731
    g = build_graph(objs, [("d0", 0, s("table", "table")), ("d0", 9, s("shelf", "table")), ("d0", 19, s("shelf", "stove")),
                           ("d1", 0, s("table", "table")), ("d1", 9, s("table", "stove")), ("d1", 19, s("shelf", "stove"))])
    ids = [n.id for n in g.nodes]  # n0 start, n1 bowl moved, n2 both, n3 pan moved
    gr = Grounder.__new__(Grounder)  # only the symbolic half: no frames or networks needed
    gr.graph, gr.index, gr.top_k = g, GraphIndex(g), 3
    gr.models = SimpleNamespace(node_ids=ids)
    goal = s("shelf", "stove")
    probs_bowl_first = np.array([0.1, 0.5, 0.0, 0.4])
    probs_pan_first = np.array([0.1, 0.4, 0.0, 0.5])
    # the two orders tie; C's probabilities decide ...
    assert gr.symbolic_plan(probs_bowl_first, goal, "n0")[0] == ["n1", "n2"]
    assert gr.symbolic_plan(probs_pan_first, goal, "n0")[0] == ["n3", "n2"]
    # ... unless one of them is under way: then it stays, whichever way C leans this chunk
    assert gr.symbolic_plan(probs_pan_first, goal, "n0", prefer="n1")[0] == ["n1", "n2"]
    assert gr.symbolic_plan(probs_bowl_first, goal, "n0", prefer="n3")[0] == ["n3", "n2"]
    # a shorter plan still beats the preferred one
    assert gr.symbolic_plan(probs_bowl_first, s("table", "stove"), "n0", prefer="n1")[0] == ["n3"]


def test_a_two_object_step_costs_its_penalty_also_as_the_first_step():
    from types import SimpleNamespace

    from grounding.visual_plan import Grounder
    from planners.astar import GraphIndex

    objs = {"stove": ObjectInfo(["off", "on"]), "bowl": ObjectInfo(["table", "stove"]),
            "pan": ObjectInfo(["table", "shelf"])}
    s = lambda st, b, p: {"stove": st, "bowl": b, "pan": p}  # noqa: E731
    start, both = s("off", "table", "table"), s("on", "stove", "table")
    # stove, then bowl, then pan one object at a time; and once stove and bowl between two keyframes
    g = build_graph(objs, [("d0", 0, start), ("d0", 9, s("on", "table", "table")), ("d0", 19, both),
                           ("d0", 29, s("on", "stove", "shelf")), ("d1", 0, start), ("d1", 9, both)])
    ids = [n.id for n in g.nodes]
    by = {tuple(n.state.values()): n.id for n in g.nodes}
    gr = Grounder.__new__(Grounder)  # only the symbolic half
    gr.graph, gr.index, gr.top_k = g, GraphIndex(g, multi_change_penalty=0.5), 3
    gr.models = SimpleNamespace(node_ids=ids)
    goal = s("on", "stove", "shelf")
    one_step = [by[("on", "table", "table")], by[("on", "stove", "table")], by[("on", "stove", "shelf")]]
    for lean in ("stove", "both"):  # whichever candidate C puts first, the plan is the one-object steps
        probs = np.array([0.9 if (n == one_step[0]) == (lean == "stove") and n != by[tuple(start.values())]
                          else 0.05 for n in ids])
        assert gr.symbolic_plan(probs, goal, by[tuple(start.values())])[0] == one_step


def test_gripper_hold_changes_the_command_only_past_the_margin():
    from dataclasses import asdict

    from grounding.policy import Policy, PolicyConfig, PolicyNet

    cfg = PolicyConfig(image_size=32, width=8, crop_size=0, gripper_hold=0.5, action_high=[1.0] * 7)
    p = Policy({"config": asdict(cfg), "state_dict": PolicyNet(cfg, 12).state_dict(), "box_dim": 24})
    wavering = [-0.9, 0.2, -0.1, 0.4, 0.6, -0.3, 0.1, -0.7, 0.45]
    assert [p._gripper(g) for g in wavering] == [-1, -1, -1, -1, 1, 1, 1, -1, -1]
    p.reseed(0)  # a new trial starts from the first prediction's sign
    assert p._gripper(0.1) == 1
    plain = Policy({"config": asdict(PolicyConfig(image_size=32, width=8, crop_size=0, action_high=[1.0] * 7)),
                    "state_dict": PolicyNet(cfg, 12).state_dict(), "box_dim": 24})
    assert [plain._gripper(g) for g in wavering] == wavering  # off: the prediction as it is
    # and it reaches the executed actions, open and closed loop
    obs = np.zeros((32, 32, 3), np.uint8)
    args = (obs, obs, np.zeros(9), np.zeros(12), np.zeros(12))
    p.reseed(0)
    assert set(np.abs(p.act(*args)[:, 6])) == {1.0}
    p.reseed(0)
    assert {abs(a[6]) for a in p.actions(*args, eef_now=lambda: np.zeros(3))} == {1.0}


def test_policy_ensemble_acts_on_the_mean_of_its_members():
    """A checkpoint with members (PolicyConfig.ensemble): each chunk is the mean of the members'
    chunks, each member seeing the views it would see alone; one without members is one network."""
    from dataclasses import asdict

    from grounding.policy import Policy, PolicyConfig, PolicyNet

    torch.manual_seed(0)
    # members with encoders of their own (frozen ones share the first's: tests/grounding/test_policy_frozen.py)
    cfg = PolicyConfig(image_size=32, width=8, crop_size=16, ensemble=2, encoder="end-to-end")
    nets = [PolicyNet(cfg, 12), PolicyNet(cfg, 12)]
    alone = [Policy({"config": asdict(cfg), "state_dict": n.state_dict(), "box_dim": 24}, views=1) for n in nets]
    both = Policy({"config": asdict(cfg), "state_dict": nets[0].state_dict(), "members": [nets[1].state_dict()],
                   "box_dim": 24}, views=1)
    assert len(both.nets) == 2 and len(alone[0].nets) == 1
    rng = np.random.default_rng(1)
    obs, goal = rng.integers(0, 255, (2, 32, 32, 3)).astype(np.uint8)
    crop = rng.integers(0, 255, (16, 16, 3)).astype(np.uint8)
    args = (obs, goal, rng.normal(size=9), rng.random(12), rng.random(12), crop)
    a, b = (p.chunk(*args) for p in alone)
    assert not np.allclose(a, b)
    # the members' predictions are averaged before the bounds clip them: compare the positions (never
    # clipped) and the other commands where neither member reaches its bound
    high = np.asarray(both.high)
    inside = (np.abs(a) < 0.999 * high) & (np.abs(b) < 0.999 * high)
    inside[:, :3] = True
    assert inside[:, 3:].any()
    assert np.allclose(both.chunk(*args)[inside], ((a + b) / 2)[inside], atol=1e-5)


def test_write_whole_writes_all_or_nothing(tmp_path):
    """A cache entry is renamed into place only once written: a write that fails leaves neither it
    nor a temporary file, and an earlier entry stays as it was."""
    import pytest

    from grounding.data import write_whole

    path = tmp_path / "sub" / "a.npz"
    write_whole(path, lambda f: np.savez(f, x=np.arange(3)))
    with np.load(path) as z:
        assert z["x"].tolist() == [0, 1, 2]

    def broken(f):
        f.write(b"half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        write_whole(path, broken)
    with np.load(path) as z:
        assert z["x"].tolist() == [0, 1, 2]
    with pytest.raises(OSError):
        write_whole(tmp_path / "b.npz", broken)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a.npz", "sub"]


def test_code_bytes_follow_code_not_comments_or_docstrings(tmp_path):
    """The caches' code keys: an edited comment, docstring or layout keeps a file's key, an edited
    statement changes it, and a file that is not Python is keyed by its bytes."""
    from grounding.data import code_bytes

    def key(text, name="m.py"):
        (tmp_path / name).write_text(text)
        return code_bytes(tmp_path / name)

    base = key('"""A module."""\n\ndef f(x):\n    """Twice x."""\n    return 2 * x  # doubled\n')
    assert key('"""The module, reworded."""\n\n\ndef f(x):\n    """x, twice."""\n\n    return 2*x\n') == base
    assert key('def f(x):\n    return 2 * x\n') == base
    assert key('def f(x):\n    return 3 * x\n') != base
    assert key('def f(x):\n    """Only a docstring."""\n') == key('def f(x):\n    pass\n')
    assert key("a: 1 # b\n", "g.lark") == b"a: 1 # b\n"


def test_frames_read_in_workers_are_the_frames_read_here(tiny_play, tmp_path):
    from executor import LocalExecutor
    from sim import PlayData
    from sim.layout import robot_ids

    with PlayData(tiny_play) as play:
        ids = robot_ids(play.segmentation_ids)
        here = FrameStore.load(play, 32, tmp_path / "one", robot_ids=ids)
        spread = FrameStore.load(play, 32, tmp_path / "two", robot_ids=ids, executor=LocalExecutor(2))
        plain = FrameStore.load(play, 32, None, executor=LocalExecutor(2))
    assert np.array_equal(here.images, spread.images) and np.array_equal(here.offsets, spread.offsets)
    assert not np.array_equal(here.images, plain.images)  # the robot really was painted out
    assert [p.name for p in (tmp_path / "two").iterdir()] == [p.name for p in (tmp_path / "one").iterdir()]


def _policy_data(pos: np.ndarray, actions: np.ndarray):
    from grounding.policy import PolicyData

    n = len(pos)
    store = FrameStore(["demo_0"], np.array([0, n]), np.zeros((n, 4, 4, 3), np.uint8), 4)
    proprio = np.zeros((n, 9), np.float32)
    proprio[:, :3] = pos
    return PolicyData(store, actions.astype(np.float32), proprio, np.zeros((n, 0), np.float32))


def test_still_chunks_are_the_pauses_not_a_turning_wrist_or_a_closing_hand():
    from grounding.config import PolicyConfig
    from grounding.policy.training import still_frames, training_frames

    n = 100
    pos = np.zeros((n, 3))
    pos[40:, 0] = np.arange(n - 40) * 0.01  # still for 40 frames, then moving 1 cm a step
    acts = np.zeros((n, 7))
    acts[:, 6] = -1
    still = still_frames(_policy_data(pos, acts), 16)
    # a chunk that reaches the motion is not still (the last frame, with nothing after it, is)
    assert still[:25].all() and not still[25:-1].any() and still[-1]
    turning = acts.copy()
    turning[10:20, 5] = 0.5  # the wrist twists (a knob) where the hand does not move
    assert not still_frames(_policy_data(pos, turning), 16)[:20].any()
    closing = acts.copy()
    closing[30:, 6] = 1  # the fingers shut before the hand moves off
    assert not still_frames(_policy_data(pos, closing), 16)[15:30].any()
    data = _policy_data(pos, acts)
    everything = training_frames(data, [0], PolicyConfig())
    assert np.array_equal(everything, np.arange(n))
    moving = training_frames(data, [0], PolicyConfig(still_chunks=0.0))
    assert np.array_equal(moving, np.arange(25, n - 1))
    half = training_frames(data, [0], PolicyConfig(still_chunks=0.5, seed=3))
    assert np.array_equal(half, training_frames(data, [0], PolicyConfig(still_chunks=0.5, seed=3)))
    assert 74 < len(half) < n and set(range(25, n - 1)) <= set(half)


def test_carry_keeps_a_lagging_hands_chunks_from_falling_short():
    """A hand that lags its targets (it covers half the error a step) falls short by the lag at every
    chunk whose targets start from where it is; with ``carry_m`` the targets go on from the last
    chunk's, so the motion predicted is the motion made, and a withdrawal starts afresh."""
    from dataclasses import asdict

    from grounding.policy import Policy, PolicyConfig, PolicyNet

    cfg = PolicyConfig(image_size=32, width=8, crop_size=0, action_high=[1.0] * 7, position_gain=1.0)
    ckpt = {"config": asdict(cfg), "state_dict": PolicyNet(cfg, 12).state_dict(), "box_dim": 24}
    obs = np.zeros((32, 32, 3), np.uint8)
    step = 0.01  # the chunk: 1 cm a step along x, whatever is seen

    def travel(p, chunks):
        hand = np.zeros(3)
        p.chunk = lambda *a: np.c_[step * np.arange(1, cfg.chunk + 1), np.zeros((cfg.chunk, 6))]
        for _ in range(chunks):
            for a in p.actions(obs, obs, np.r_[hand, np.zeros(6)], np.zeros(12), np.zeros(12), lambda: hand):
                hand = hand + 0.5 * a[:3]
        return hand[0]

    expected = 5 * cfg.execute * step
    plain, carried = Policy(ckpt), Policy(ckpt, carry_m=0.05)
    short = travel(plain, 5)
    assert short < expected - 4 * step  # a step's lag lost at every chunk
    assert abs(travel(carried, 5) - expected) < 1.5 * step  # only the last chunk's own lag
    carried.forget_motion()  # afresh: the first chunk starts where the hand is, as without carry
    assert abs(travel(carried, 1) - travel(Policy(ckpt), 1)) < 1e-9
    with pytest.raises(ValueError, match="carry_m"):
        Policy(ckpt, carry_m=-1.0)


def test_a_workspace_keeps_position_targets_inside_the_plays_box():
    """``workspace``: a chunk heading out of the box the play's hands covered is steered to its wall
    and no further; inside it nothing changes."""
    from dataclasses import asdict, replace

    from grounding.policy import Policy, PolicyConfig, PolicyNet

    cfg = PolicyConfig(image_size=32, width=8, crop_size=0, action_high=[1.0] * 7, position_gain=1.0)
    ckpt = {"config": asdict(cfg), "state_dict": PolicyNet(cfg, 12).state_dict(), "box_dim": 24}
    obs = np.zeros((32, 32, 3), np.uint8)

    def travel(p, step):
        hand = np.zeros(3)
        p.chunk = lambda *a: np.c_[np.zeros((cfg.chunk, 2)), step * np.arange(1, cfg.chunk + 1), np.zeros((cfg.chunk, 4))]
        for _ in range(4):
            for a in p.actions(obs, obs, np.r_[hand, np.zeros(6)], np.zeros(12), np.zeros(12), lambda: hand):
                hand = hand + a[:3]  # a hand that reaches its target each step
        return hand[2]

    box = (np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 0.1]))
    assert travel(Policy(ckpt), 0.01) > 0.3  # up and away, 1 cm a step
    assert abs(travel(Policy(ckpt, workspace=box), 0.01) - 0.1) < 1e-9  # stopped at the box's top
    assert abs(travel(Policy(ckpt, workspace=box), -0.01) - travel(Policy(ckpt), -0.01)) < 1e-9
    delta = {**ckpt, "config": asdict(replace(cfg, action_space="delta"))}
    with pytest.raises(ValueError, match="position chunks"):  # a delta chunk has no target to bound
        Policy(delta, workspace=box)


def test_the_gripper_as_open_or_shut_is_learned_as_a_class():
    """gripper_loss "bce": every step's gripper value is a logit trained by cross-entropy and given as
    2 sigmoid - 1 (its sign the class); the other values are regressed as before."""
    from grounding.policy import PolicyConfig
    from grounding.policy.heads import make_head

    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(0)
    cfg = PolicyConfig(chunk=2, gripper_loss="bce")
    head = make_head(cfg, 4, 14)
    c = torch.randn(64, 4)
    target = torch.zeros(64, 14)
    target[:, 6] = target[:, 13] = torch.where(c[:, 0] > 0, 1.0, -1.0)  # shut when the first input is positive
    target[:, 0] = 0.5 * c[:, 1]
    opt = torch.optim.Adam(head.parameters(), 1e-2)
    for _ in range(300):
        opt.zero_grad()
        head.loss(c, target, gen).backward()
        opt.step()
    out = head.sample(c, gen)
    assert out[:, [6, 13]].abs().max() <= 1 and torch.equal(out[:, 6] > 0, c[:, 0] > 0)
    assert torch.allclose(out[:, 0], target[:, 0], atol=0.1)
    plain = make_head(PolicyConfig(chunk=2), 4, 14)  # mse: the gripper's value as it is
    assert torch.equal(plain.sample(c, gen), plain(c))
    with pytest.raises(ValueError, match="gripper loss"):
        make_head(PolicyConfig(chunk=2, gripper_loss="hinge"), 4, 14)
    with pytest.raises(ValueError, match="flow head"):
        make_head(PolicyConfig(chunk=2, head="flow", gripper_loss="bce"), 4, 14)


def test_an_unknown_action_space_is_refused_before_any_training():
    from grounding.policy import PolicyConfig
    from grounding.policy.training import train_ensemble

    with pytest.raises(ValueError, match="unknown action space 'joint'; use position or delta"):
        train_ensemble(None, PolicyConfig(action_space="joint"))


def test_steering_measures_from_the_hand_or_carries_a_bounded_lag():
    from grounding.policy.steering import chunk_start, steer

    hand, last = np.zeros(3), np.array([0.03, 0.0, 0.04])  # 5 cm behind its target
    assert np.array_equal(chunk_start(hand, None, 0.05), hand)
    assert np.array_equal(chunk_start(hand, last, 0.0), hand)  # no carry: from the hand
    assert np.allclose(chunk_start(hand, last, 0.1), last)  # within the limit: the whole lag
    assert np.allclose(chunk_start(hand, last, 0.01), [0.006, 0.0, 0.008])  # beyond it: cut to the limit
    assert np.allclose(steer(np.array([0.1, -0.01, 0.0]), hand, 20.0, np.ones(7) * 0.5), [0.5, -0.2, 0.0])
