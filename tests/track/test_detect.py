"""``--method owlv2:CKPT``: the real loading and inference code on a tiny randomly initialised
OWLv2 that the test builds and saves (no weights exist here), end to end into ``symbolize``."""

from __future__ import annotations

import json

import h5py
import pytest

from sim.playdata import rgb_only_copy
from vis2plan.cli import main

transformers = pytest.importorskip("transformers")
torch = pytest.importorskip("torch")


@pytest.fixture(scope="module")
def tiny_owlv2(tmp_path_factory):
    """A 1-layer OWLv2 at 64 px with a character-level CLIP tokenizer, saved as a checkpoint."""
    path = tmp_path_factory.mktemp("owlv2")
    vocab = {"<|startoftext|>": 0, "<|endoftext|>": 1}
    for c in "abcdefghijklmnopqrstuvwxyz":
        vocab[c] = len(vocab)
        vocab[c + "</w>"] = len(vocab)
    (path / "vocab.json").write_text(json.dumps(vocab))
    (path / "merges.txt").write_text("#version: 0.2\n")
    tok = transformers.CLIPTokenizer(str(path / "vocab.json"), str(path / "merges.txt"))
    cfg = transformers.Owlv2Config(
        text_config=dict(vocab_size=len(vocab), hidden_size=32, intermediate_size=64, num_hidden_layers=1,
                         num_attention_heads=2, max_position_embeddings=16, bos_token_id=0, eos_token_id=1,
                         pad_token_id=1),
        vision_config=dict(hidden_size=32, intermediate_size=64, num_hidden_layers=1, num_attention_heads=2,
                           image_size=64, patch_size=16),
        projection_dim=32)
    torch.manual_seed(0)
    transformers.Owlv2ForObjectDetection(cfg).save_pretrained(path)
    image_processor = transformers.Owlv2ImageProcessorPil(size={"height": 64, "width": 64})
    transformers.Owlv2Processor(image_processor=image_processor, tokenizer=tok).save_pretrained(path)
    return path


def test_owlv2_finds_objects_by_name_into_symbolize(tiny_play, tmp_path, tiny_owlv2, symbolizes):
    rgb = rgb_only_copy(tiny_play, tmp_path / "rgb.h5")
    out = tmp_path / "tracked.h5"
    assert main(["track", str(rgb), "--objects", "bowl,pan,stove", "--method", f"owlv2:{tiny_owlv2}",
                 "--out", str(out), "--workers", "1"]) == 0
    with h5py.File(out) as f:
        assert json.loads(f["data"].attrs["segmentation_ids"]) == {"bowl": 1, "pan": 2, "stove": 3, "robot": 4}
        tracks = json.loads(f["data"].attrs["tracks"])
        assert tracks["method_info"]["name"] == "owlv2" and tracks["method_info"]["robot"] == "robot gripper"
        seg = f["data/demo_0/obs/agentview_segmentation"][:]
        assert seg.shape[0] == f["data/demo_0/actions"].shape[0] and (seg > 0).any()
    # a random detector's boxes are anywhere: symbolize runs on them, whatever it finds
    symbolizes(out, tmp_path / "run")


def test_owlv2_bad_checkpoint_is_one_line(tiny_play, tmp_path, capsys):
    (tmp_path / "ckpt").mkdir()
    (tmp_path / "ckpt" / "config.json").write_text("{}")
    for spec, message in [("owlv2", "needs a local checkpoint"),
                          (f"owlv2:{tmp_path / 'none'}", "not a checkpoint"),
                          (f"owlv2:{tmp_path / 'ckpt'}", "cannot load")]:
        assert main(["track", str(tiny_play), "--objects", "bowl", "--method", spec,
                     "--out", str(tmp_path / "o.h5"), "--workers", "1"]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err, err
    assert main(["track", str(tiny_play), "--objects", "bowl", "--out", str(tmp_path / "o.h5")]) == 2
    assert "needs --marks" in capsys.readouterr().err
