"""The frozen-encoder recipe (``PolicyConfig.encoder="frozen"``): one encoder trained by behaviour
cloning, its features of every frame cached in views, only the members' trunks and heads trained
on them; the members share the encoder in the checkpoint and at inference; the encoder and its
features are kept in the run's cache and read back only for the same data, code and settings."""

import shutil
from dataclasses import asdict, replace

import numpy as np
import pytest
import torch

from grounding.config import PolicyConfig
from vis2plan.cli import main
from vis2plan.context import RunContext
from vis2plan.rundir import RunDir

pytestmark = pytest.mark.slow

TINY = dict(steps=20, encoder="frozen", encoder_steps=20, feature_views=2, ensemble=2, threads=1, member_workers=1)


@pytest.fixture(scope="module")
def tiny_data(small_symbols):
    ctx = RunContext(small_symbols)
    store = ctx.frame_store()
    cfg = PolicyConfig(objects=list(ctx.graph.objects), image_size=store.size, **TINY)
    return ctx.policy_data(cfg), cfg


def test_frozen_members_share_the_encoder_and_train_only_their_heads(tiny_data, tmp_path):
    from grounding.policy import Policy, policy_bytes, train_ensemble
    from grounding.policy.training import feature_bank, frozen_encoder, train_policy

    data, cfg = tiny_data
    tp = train_ensemble(data, cfg)
    enc, bank, record = frozen_encoder(data, cfg)  # the same encoder, trained again: deterministic
    assert record["steps"] == 20 and record["seed"] == 0 and not record["cached"]
    nets = [tp.net, *(m.net for m in tp.members)]
    for net in nets:
        state = net.state_dict()
        assert all(torch.equal(state[k], v) for k, v in enc.items() if k.startswith(("encoder.", "crop_encoder.")))
    heads = [n.state_dict()["head.0.weight"] for n in nets]
    assert not torch.equal(heads[0], heads[1])  # the members' own seeds
    assert tp.metrics["encoder"]["feature_views"] == 2 and [m["seed"] for m in tp.metrics["members"]] == [0, 10000]

    # view 0 of the bank is the encoder on the images as they are (float16)
    net = tp.net
    with torch.no_grad():
        f = net.encode(*(torch.from_numpy(np.array(a[:5])).permute(0, 3, 1, 2).float() / 255 - 0.5
                         for a in (data.store.images, data.goal_store.images, data.crops)))
    assert np.allclose(bank.features(np.arange(5), np.arange(5), None).numpy(), f.numpy(), atol=2e-2)
    again = feature_bank(net, data, cfg)
    assert np.array_equal(again.obs, bank.obs) and np.array_equal(again.crop, bank.crop)

    # the encoder seed, not the training seed, picks the encoder: trained once per run
    other = train_ensemble(data, replace(cfg, seed=5))
    assert torch.equal(other.net.state_dict()["encoder.fc.0.weight"], enc["encoder.fc.0.weight"])
    own = train_policy(data, replace(cfg, seed=5, ensemble=1), bank=bank, encoder=enc)
    assert torch.equal(own.net.state_dict()["head.0.weight"], other.net.state_dict()["head.0.weight"])

    # inference: the shared features once for all members = each member on its own
    ckpt = torch.load(__import__("io").BytesIO(policy_bytes(tp)), weights_only=True)
    shared = Policy(ckpt, views=3)
    apart = Policy({**ckpt, "config": {**ckpt["config"], "encoder": "end-to-end"}}, views=1)
    one = Policy(ckpt, views=1)
    x = [data.store.images[3], data.goal_store.images[9], data.proprio[3], data.boxes[3], data.boxes[9],
         data.crops[3]]
    assert np.allclose(one.chunk(*x), apart.chunk(*x), atol=1e-5)
    assert shared.chunk(*x).shape == (cfg.chunk, 7)


def test_frozen_encoder_is_cached_for_the_same_data_and_settings(tiny_data, tmp_path):
    from grounding.policy.training import frozen_encoder

    data, cfg = tiny_data
    enc, bank, rec = frozen_encoder(data, cfg, cache=tmp_path)
    files = list(tmp_path.glob("policy-encoder-*.npz"))
    assert len(files) == 1 and not rec["cached"]
    enc2, bank2, rec2 = frozen_encoder(data, replace(cfg, seed=7, steps=99), cache=tmp_path)  # heads' settings
    assert rec2["cached"] and np.array_equal(bank2.goal, bank.goal)
    assert all(torch.equal(enc[k], enc2[k]) for k in enc)
    # other encoder settings or other data: trained anew, never the stale entry
    frozen_encoder(data, replace(cfg, encoder_steps=21), cache=tmp_path)
    changed = replace(data, actions=data.actions + 0.01)
    assert not frozen_encoder(changed, cfg, cache=tmp_path)[2]["cached"]
    assert len(list(tmp_path.glob("policy-encoder-*.npz"))) == 3
    # the members' share of the encoder changes the features, not the encoder
    rec3 = frozen_encoder(data, replace(cfg, frozen_convs=3), cache=tmp_path)[2]
    assert rec3["cached"] and not rec3["features_cached"]
    assert len(list(tmp_path.glob("policy-features-*.npz"))) == 4 and not list(tmp_path.glob("*.tmp"))


def test_members_train_their_own_top_on_the_shared_convolutions(tiny_data):
    from grounding.policy import Policy, policy_bytes, train_ensemble
    from grounding.policy.training import frozen_encoder

    data, cfg = tiny_data
    cfg = replace(cfg, frozen_convs=3)
    enc, bank, _ = frozen_encoder(data, cfg)
    tp = train_ensemble(data, cfg)
    states = [tp.net.state_dict(), tp.members[0].net.state_dict()]
    for state in states:  # the first three convolutions the encoder's, the fourth and the linear layer not
        for name in ("encoder", "crop_encoder"):
            assert all(torch.equal(state[f"{name}.conv.{i}.weight"], enc[f"{name}.conv.{i}.weight"]) for i in (0, 2, 4))
            assert not torch.equal(state[f"{name}.conv.6.weight"], enc[f"{name}.conv.6.weight"])
    assert not torch.equal(states[0]["encoder.fc.0.weight"], states[1]["encoder.fc.0.weight"])
    # the bank holds the maps after three convolutions (view 0: the images as they are)
    net = tp.net
    from grounding.policy.modeling import map_shape

    assert bank.obs.shape[2] == int(np.prod(map_shape(net.encoder, 3)))
    images = [torch.from_numpy(np.array(a[:5])).permute(0, 3, 1, 2).float() / 255 - 0.5
              for a in (data.store.images, data.goal_store.images, data.crops)]
    with torch.no_grad():
        maps = net.encode(*images, convs=3)
        assert np.allclose(bank.features(np.arange(5), np.arange(5), None).numpy(), maps.numpy(), atol=2e-2)
        assert torch.allclose(net.finish(maps, 3), net.encode(*images), atol=1e-5)
    # inference: the shared maps once for all members = each member on its own
    ckpt = torch.load(__import__("io").BytesIO(policy_bytes(tp)), weights_only=True)
    x = [data.store.images[3], data.goal_store.images[9], data.proprio[3], data.boxes[3], data.boxes[9],
         data.crops[3]]
    apart = Policy({**ckpt, "config": {**ckpt["config"], "encoder": "end-to-end"}}, views=1)
    assert np.allclose(Policy(ckpt, views=1).chunk(*x), apart.chunk(*x), atol=1e-5)
    again = train_ensemble(data, cfg)
    assert torch.equal(again.net.state_dict()["encoder.fc.0.weight"], states[0]["encoder.fc.0.weight"])


def test_train_frozen_from_the_command_line(small_symbols, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(small_symbols, run, ignore=shutil.ignore_patterns("models"))
    for bad, says in ((["--encoder", "nope"], "--encoder"), (["--steps", "0"], "--steps"),
                      (["--head", "nope"], "--head"), (["--encoder-seed", "-2"], "--encoder-seed"),
                      (["--frozen-convs", "5"], "--frozen-convs"), (["--still-chunks", "1.5"], "--still-chunks"),
                      (["--keyframe-goals", "-0.1"], "--keyframe-goals"),
                      (["--position-scale", "0"], "--position-scale"), (["--chunk", "0"], "--chunk"),
                      (["--batch", "100000000"], "--batch 100000000 is more than"),
                      (["--chunk", "8", "--execute", "12"], "--execute 12"),
                      (["--encoder", "frozen", "--frozen-convs", "2", "--keypoints", "4"], "--keypoints"),
                      (["--device", "tpu"], "unknown device"),
                      *([(["--device", "cuda"], "no CUDA GPU")] if not torch.cuda.is_available() else [])):
        assert main(["train", str(run), "--what", "policy", *bad]) == 2
        err = capsys.readouterr().err
        assert says in err and "Traceback" not in err
    assert not RunDir(run).model_path("policy").exists()
    args = ["train", str(run), "--what", "policy", "--encoder", "frozen", "--encoder-steps", "20", "--steps", "20",
            "--feature-views", "2", "--ensemble", "2", "--threads", "1", "--chunk", "12", "--execute", "6"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "pretrained encoder (seed 0): 20 behaviour-cloning steps" in out and "cache" not in out.split("pretrained")[1]
    rd = RunDir(run)
    first = torch.load(rd.model_path("policy"), weights_only=True)
    rec = rd.config()["train_policy"]
    assert rec["encoder"] == "frozen" and rec["encoder_steps"] == 20 and rec["feature_views"] == 2
    assert rec["chunk"] == 12 and rec["execute"] == 6 and first["config"]["chunk"] == 12
    assert main(args) == 0  # again: the encoder from the run's cache, the same policy
    assert capsys.readouterr().out.count("from the run cache") == 2  # the encoder and its features
    again = torch.load(rd.model_path("policy"), weights_only=True)
    assert all(torch.equal(first["state_dict"][k], again["state_dict"][k]) for k in first["state_dict"])
    assert asdict(PolicyConfig(**{**rec, "objects": list(rec["objects"])})).keys() == asdict(PolicyConfig()).keys()


def test_finetune_members_start_from_the_encoder_and_train_it_on(tiny_data):
    from grounding.policy import train_ensemble
    from grounding.policy.training import frozen_encoder

    data, cfg = tiny_data
    cfg = replace(cfg, encoder="finetune")
    enc = frozen_encoder(data, cfg)[0]
    tp = train_ensemble(data, cfg)
    assert tp.metrics["encoder"]["steps"] == 20 and cfg.training_steps() == 20 + 2 * 20
    states = [tp.net.state_dict(), tp.members[0].net.state_dict()]
    key = "encoder.fc.0.weight"
    # trained on from the same start, each member its own way
    assert not torch.equal(states[0][key], enc[key]) and not torch.equal(states[0][key], states[1][key])
    assert (states[0][key] - enc[key]).abs().mean() < (enc[key]).abs().mean()
    again = train_ensemble(data, cfg)
    assert torch.equal(again.net.state_dict()[key], states[0][key])  # deterministic given the seeds


def test_cross_episode_goals_are_keyframes_of_the_same_node(tiny_data):
    from grounding.policy.training import sample_targets

    data, cfg = tiny_data
    idx = np.nonzero(data.next_node >= 0)[0]
    rng = np.random.default_rng(0)
    own, _ = sample_targets(data, idx, replace(cfg, keyframe_goals=1.0, cross_episode_goals=0.0), rng)
    assert np.array_equal(own, data.next_keyframe[idx])
    cross, _ = sample_targets(data, idx, replace(cfg, keyframe_goals=1.0, cross_episode_goals=1.0), rng)
    for i, g in zip(idx, cross):
        assert g in data.node_frames[data.next_node[i]]  # a keyframe of the node the frame is heading to
    ep = data.store.episode_of()
    assert (ep[cross] != ep[idx]).any()  # and from other episodes too


def test_policy_inputs_are_cached_with_the_run(small_symbols, tmp_path, monkeypatch):
    """The boxes and close-ups (most of the loading time) are read back from the run's cache,
    the same arrays, with no close-up computed again; other crop settings make their own."""
    import grounding.policy.data as pdata
    from grounding.policy import PolicyData

    ctx = RunContext(small_symbols)
    store, objects = ctx.frame_store(), list(ctx.graph.objects)
    first = PolicyData.load(ctx.play, store, objects, ctx.graph, crop=(40, 32), cache_dir=tmp_path)
    assert len(list(tmp_path.glob("policy-inputs_*.npz"))) == 1

    def no_crop(*a, **k):
        raise AssertionError("a close-up computed again")

    monkeypatch.setattr(pdata, "gripper_crop", no_crop)
    again = PolicyData.load(ctx.play, store, objects, ctx.graph, crop=(40, 32), cache_dir=tmp_path)
    for name in ("actions", "proprio", "boxes", "crops", "next_keyframe"):
        assert np.array_equal(getattr(first, name), getattr(again, name)), name
    monkeypatch.undo()
    other = PolicyData.load(ctx.play, store, objects, ctx.graph, crop=(30, 24), cache_dir=tmp_path)
    assert other.crops.shape[1:3] == (24, 24) and len(list(tmp_path.glob("policy-inputs_*.npz"))) == 2
    assert not list(tmp_path.glob("*.tmp"))
