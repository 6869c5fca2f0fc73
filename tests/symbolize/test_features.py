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
