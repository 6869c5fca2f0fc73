"""The embedded descriptor separates resting states and reacts to handling; siglip2 loads offline."""

import json

import numpy as np
import pytest

from sim import make_world
from symbolize.features import get_extractor
from symbolize.features.embedded import EmbeddedFeatures
from symbolize.tracks import SymbolizeError


def _frame(env):
    rgb, seg = env.render()
    return rgb[None], seg[None]


def _feat(env, obj_id, others_ids=(), ex=EmbeddedFeatures()):
    rgb, seg = _frame(env)
    return ex.extract(rgb, seg == obj_id, seg == 6, [seg == i for i in others_ids])[0]


def _place(env, name, x, y, z):
    adr = env.model.joint(f"{name}_joint").qposadr[0]
    env.data.qpos[adr:adr + 3] = [x, y, z]
    env.data.qpos[adr + 3:adr + 7] = [1, 0, 0, 0]
    env.set_state(env.get_state())  # recompute kinematics


@pytest.fixture(scope="module")
def env():
    e = make_world("kitchen")
    yield e
    e.close()


def test_resting_states_are_far_apart_and_rest_is_stable(env):
    env.reset(3)
    lay = env.layout
    table = _feat(env, 5, (4, 2))
    table_again = _feat(env, 5, (4, 2))
    _place(env, "bowl", *lay.stove_xy, lay.stove_top)
    stove = _feat(env, 5, (4, 2))
    _place(env, "bowl", *lay.shelf_xy, lay.shelf_top)
    shelf = _feat(env, 5, (4, 2))
    assert np.array_equal(table, table_again)
    d = lambda a, b: float(np.linalg.norm(a - b))  # noqa: E731
    assert min(d(table, stove), d(table, shelf), d(stove, shelf)) > 0.3


def test_a_load_does_not_change_the_stoves_surroundings(env):
    """A pan on the stove is the stove's load: it is kept out of the stove's context and thumbnail."""
    env.reset(3)
    lay = env.layout
    ex = EmbeddedFeatures()
    blocks = {b.name: b for b in ex.blocks()}

    def stove(others):
        rgb, seg = _frame(env)
        return ex.extract(rgb, seg == 2, seg == 6, [seg == i for i in others])[0]

    empty = stove((4, 5))
    _place(env, "pan", *lay.stove_xy, lay.stove_top)
    with_rule, without_rule = stove((4, 5)), stove(())
    for name, factor in (("context", 0.5), ("thumb", 0.9)):  # the handle sticks out of the thumbnail
        b = blocks[name]
        d_rule = np.linalg.norm(with_rule[b.start:b.stop] - empty[b.start:b.stop])
        d_plain = np.linalg.norm(without_rule[b.start:b.stop] - empty[b.start:b.stop])
        assert d_rule < factor * d_plain, name


BESIDE = 0.13


def test_a_neighbour_does_not_change_an_objects_surroundings_but_its_support_does(env):
    """A pan put down beside the bowl is left out of the bowl's context (its place is the pan's own
    symbol); the stove under the bowl is the bowl's support and stays its surroundings."""
    env.reset(3)
    lay = env.layout
    ex, loads_only = get_extractor("embedded:support-only"), get_extractor("embedded")
    ctx = next(b for b in ex.blocks() if b.name == "context")

    def bowl(extractor):
        rgb, seg = _frame(env)
        return extractor.extract(rgb, seg == 5, seg == 6, [seg == 4, seg == 2])[0][ctx.start:ctx.stop]

    pan_home = env.body_pos("pan")
    alone, alone_before = bowl(ex), bowl(loads_only)
    bx, by = env.body_pos("bowl")[:2]
    _place(env, "pan", bx + BESIDE, by, pan_home[2])  # right beside it
    beside, beside_before = bowl(ex), bowl(loads_only)
    assert np.linalg.norm(beside - alone) < 0.5 * np.linalg.norm(beside_before - alone_before)
    _place(env, "pan", *pan_home)
    _place(env, "bowl", *lay.stove_xy, lay.stove_top)
    on_stove = bowl(ex)
    np.testing.assert_allclose(on_stove, bowl(loads_only))  # the stove stays in its surroundings
    assert np.linalg.norm(on_stove - alone) > 0.1


def test_pixels_within_boxes_count_as_brute_force_does():
    from symbolize.features.base import bboxes
    from symbolize.features.embedded import _pixels_within

    rng = np.random.default_rng(1)
    mask = rng.random((40, 20, 24)) < 0.3
    mask[:, :3] = False
    mask[5] = False
    box, _ = bboxes(mask)
    other = np.sort(rng.integers(0, 25, (40, 2, 2)), axis=1).reshape(40, 4)[:, [0, 2, 1, 3]]
    other[:3] = box[:3]  # whole
    got = _pixels_within(mask, mask.sum((1, 2)), box, other)
    want = [mask[t, y0:y1, x0:x1].sum() for t, (x0, y0, x1, y1) in enumerate(other)]
    np.testing.assert_array_equal(got, want)


def test_invisible_object_gives_nan(env):
    env.reset(0)
    rgb, seg = _frame(env)
    f = EmbeddedFeatures().extract(rgb, np.zeros_like(seg, bool), None)
    assert np.isnan(f).all()


def test_unknown_or_incomplete_feature_specs():
    with pytest.raises(SymbolizeError, match="unknown feature extractor"):
        get_extractor("resnet")
    with pytest.raises(SymbolizeError, match="needs a checkpoint directory"):
        get_extractor("siglip2")
    with pytest.raises(SymbolizeError, match="unknown feature extractor"):
        get_extractor("embedded:loads")
    assert get_extractor("embedded:support-only").fingerprint() != get_extractor("embedded").fingerprint()
    assert get_extractor("embedded:loads-only") == get_extractor("embedded")


@pytest.fixture(scope="module")
def tiny_siglip(tmp_path_factory):
    transformers = pytest.importorskip("transformers")
    d = tmp_path_factory.mktemp("siglip")
    cfg = transformers.SiglipVisionConfig(hidden_size=32, intermediate_size=64, num_hidden_layers=2,
                                          num_attention_heads=2, image_size=32, patch_size=8)
    transformers.SiglipVisionModel(cfg).save_pretrained(d)
    return d


def test_siglip2_loads_a_local_checkpoint_and_embeds_crops(tiny_siglip, env):
    ex = get_extractor(f"siglip2:{tiny_siglip}")
    assert ex.dim == 32 and "siglip2" in ex.fingerprint()
    env.reset(0)
    rgb, seg = _frame(env)
    rgb2 = np.concatenate([rgb, rgb])
    mask = np.concatenate([seg == 5, np.zeros_like(seg, bool)])
    f = ex.extract(rgb2, mask, None)
    assert f.shape == (2, 32) and np.isfinite(f[0]).all() and np.isnan(f[1]).all()


def test_siglip2_checkpoint_errors(tmp_path):
    with pytest.raises(SymbolizeError, match="no config.json"):
        get_extractor(f"siglip2:{tmp_path}")
    (tmp_path / "config.json").write_text(json.dumps({"model_type": "siglip_vision_model"}))
    pytest.importorskip("transformers")
    with pytest.raises(SymbolizeError, match="cannot load"):
        get_extractor(f"siglip2:{tmp_path}")


def test_features_computed_on_the_region_around_the_object_equal_full_frame_ones(monkeypatch):
    import symbolize.features.embedded as emb

    rng = np.random.default_rng(0)
    T, H, W = 8, 64, 64
    images = rng.integers(0, 255, (T, H, W, 3)).astype(np.uint8)
    mask = np.zeros((T, H, W), bool)
    mask[:4, 30:44, 20:30] = True
    mask[4:, 50:64, 0:9] = True  # carried to the image's corner: its crop window leaves the image
    load = np.zeros((T, H, W), bool)
    load[:, 34:40, 22:28] = True  # another object lying on it
    robot = np.zeros((T, H, W), bool)
    robot[:, 25:35, 26:40] = True  # the hand over part of it
    robot[6:, 45:60, 5:20] = True
    ex = EmbeddedFeatures()
    f = ex.extract(images, mask, robot, [load])
    ys, xs = ex.region(mask)
    assert (ys.stop - ys.start) * (xs.stop - xs.start) < H * W / 2  # a small part of the frames
    monkeypatch.setattr(emb, "_region", lambda boxes, ring, windows, H, W: (slice(0, H), slice(0, W)))
    np.testing.assert_array_equal(ex.extract(images, mask, robot, [load]), f)  # the whole frames


def test_crop_windows_round_as_python_does():
    from symbolize.features.embedded import _crop_windows

    rng = np.random.default_rng(1)
    boxes = np.sort(rng.integers(0, 128, (500, 2, 2)), axis=1).reshape(500, 4)  # x0, y0, x1, y1
    for (x0, y0, x1, y1), (a0, b0, side) in zip(boxes.tolist(), _crop_windows(boxes, 1.5).tolist()):
        s = max(8, int(round(max(x1 - x0, y1 - y0) * 1.5)))
        assert (a0, b0, side) == (int(round((x0 + x1) / 2 - s / 2)), int(round((y0 + y1) / 2 - s / 2)), s)
