"""``--method sam2:CKPT``: the real loading, preprocessing, streaming and post-processing code on a
tiny randomly initialised SAM 2 video model that the test builds and saves (no weights exist
here), end to end into ``symbolize`` on RGB-only play."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from sim.playdata import PlayData, rgb_only_copy
from vis2plan.cli import main

transformers = pytest.importorskip("transformers")
torch = pytest.importorskip("torch")

S = 128  # the tiny model's input size, the images' (the real one's is 1024)


@pytest.fixture(scope="module")
def tiny_sam2(tmp_path_factory):
    """A SAM 2 video model a few hundred thousand weights big, saved as a checkpoint with its
    preprocessor config. SAM 2 ties sizes together: the memory is 64 wide, the hidden size a multiple
    of it, the feature maps 1/4, 1/8 and 1/16 of the input."""
    path = tmp_path_factory.mktemp("sam2")
    cfg = transformers.Sam2VideoConfig(
        vision_config=dict(
            model_type="sam2_vision_model",
            backbone_config=dict(model_type="sam2_hiera_det_model", image_size=[S, S], hidden_size=8,
                                 num_attention_heads=1, blocks_per_stage=[1, 1, 2, 1],
                                 embed_dim_per_stage=[8, 16, 32, 64], num_attention_heads_per_stage=[1, 1, 1, 1],
                                 window_size_per_stage=[4, 4, 4, 4], global_attention_blocks=[3],
                                 window_positional_embedding_background_size=[2, 2]),
            backbone_channel_list=[64, 32, 16, 8], fpn_hidden_size=128,
            backbone_feature_sizes=[[S // 4, S // 4], [S // 8, S // 8], [S // 16, S // 16]]),
        prompt_encoder_config=dict(hidden_size=128, image_size=S, patch_size=16, mask_input_channels=4),
        mask_decoder_config=dict(hidden_size=128, mlp_dim=64, num_attention_heads=2, iou_head_hidden_dim=32),
        image_size=S, num_maskmem=3, memory_attention_hidden_size=128, memory_attention_num_layers=1,
        memory_attention_feed_forward_hidden_size=64, memory_attention_rope_feat_sizes=[S // 16, S // 16],
        memory_encoder_hidden_size=128, memory_encoder_output_channels=64, mask_downsampler_embed_dim=128,
        memory_fuser_embed_dim=128, memory_fuser_intermediate_dim=64, max_object_pointers_in_encoder=4)
    torch.manual_seed(0)
    transformers.Sam2VideoModel(cfg).save_pretrained(path)
    (path / "video_preprocessor_config.json").write_text(json.dumps(
        {"size": {"height": S, "width": S}, "image_mean": [0.485, 0.456, 0.406], "image_std": [0.229, 0.224, 0.225]}))
    return path


@pytest.mark.slow
def test_sam2_propagates_the_marks_into_symbolize(tiny_play, tmp_path, tiny_sam2, blind, monkeypatch, user_marks,
                                                  symbolizes):
    rgb = rgb_only_copy(tiny_play, tmp_path / "rgb.h5")
    # demo_0 marked at its start (and marking the dataset), demo_1 in its middle: followed both ways
    with PlayData(rgb) as p:
        mid = p.num_samples("demo_1") // 2
    marks = user_marks(tiny_play, tmp_path / "marks.json", frames=[("demo_0", 0), ("demo_1", mid)])
    out = tmp_path / "tracked.h5"
    assert main(["track", str(rgb), "--objects", "bowl,pan,stove", "--marks", str(marks),
                 "--method", f"sam2:{tiny_sam2}", "--out", str(out), "--workers", "1"]) == 0
    with h5py.File(out) as f:
        assert json.loads(f["data"].attrs["segmentation_ids"]) == {"bowl": 1, "pan": 2, "stove": 3, "robot": 4}
        info = json.loads(f["data"].attrs["tracks"])["method_info"]
        assert info["name"] == "sam2" and info["input_size"] == [S, S] and info["device"] == "cpu"
        for ep in ("demo_0", "demo_1"):
            seg = f[f"data/{ep}/obs/agentview_segmentation"][:]
            assert seg.shape[0] == f[f"data/{ep}/actions"].shape[0] and seg.dtype == np.int16
        seg1 = f["data/demo_1/obs/agentview_segmentation"][:]
    # a random model's masks are anywhere after the marked frame: symbolize runs on them, whatever it finds
    symbolizes(out, tmp_path / "run")
    monkeypatch.undo()
    # on its own marked frame, SAM 2 gives back the mark (its conditioning mask, through the
    # resize to the model's input and back): the ids, the order of the frames and the sizes are right
    with PlayData(tiny_play) as sim:
        truth, ids = sim.segmentation("demo_1", slice(mid, mid + 1))[0], sim.segmentation_ids
    for k, o in enumerate(["bowl", "pan", "stove"], start=1):
        x, y = truth == ids[o], seg1[mid] == k
        assert (x & y).sum() / (x | y).sum() >= 0.8, o


def test_sam2_bad_checkpoint_and_settings_are_one_line(tiny_play, tmp_path, tiny_sam2, capsys, user_marks):
    marks = user_marks(tiny_play, tmp_path / "marks.json")
    (tmp_path / "ckpt").mkdir()
    (tmp_path / "ckpt" / "config.json").write_text("{}")
    import shutil

    cut, junk = tmp_path / "cut", tmp_path / "junk"  # a download cut short, and a file of something else
    for d in (cut, junk):
        shutil.copytree(tiny_sam2, d)
    w = next(cut.glob("*.safetensors"))
    w.write_bytes(w.read_bytes()[: w.stat().st_size // 2])
    next(junk.glob("*.safetensors")).write_bytes(b"<html>404 Not Found</html>" * 40)
    for spec, extra, message in [("sam2", [], "needs a local checkpoint"),
                                 (f"sam2:{cut}", [], "is not a safetensors file (tensor "),
                                 (f"sam2:{junk}", [], "is not a safetensors file (its header claims"),
                                 (f"sam2:{tmp_path / 'none'}", [], "not a checkpoint"),
                                 (f"sam2:{tmp_path / 'ckpt'}", [], "cannot load"),
                                 (f"sam2:{tiny_sam2}", ["--set", "size=3"], "unknown sam2 setting(s) size"),
                                 (f"sam2:{tiny_sam2}", ["--set", "threshold=x"], "threshold must be a number")]:
        assert main(["track", str(tiny_play), "--objects", "bowl,pan,stove", "--marks", str(marks), "--method", spec,
                     "--out", str(tmp_path / "o.h5"), "--workers", "1", *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err, err
        assert not (tmp_path / "o.h5").exists()
