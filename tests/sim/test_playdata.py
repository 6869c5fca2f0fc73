import json

import h5py
import numpy as np
import pytest

from sim import EpisodeFailed, OperatorConfig, PlayConfig, PlayData, PlayDataError, PlayWriter, generate_play
from sim.kitchen import PlayOperator
from sim.playdata import copy_play


def test_layout_matches_design(tiny_play):
    with h5py.File(tiny_play, "r") as f:
        data = f["data"]
        assert set(data.attrs) >= {"env_name", "env_args", "total", "segmentation_ids", "gt_object_states"}
        json.loads(data.attrs["env_args"])
        seg_ids = json.loads(data.attrs["segmentation_ids"])
        assert {"bowl", "pan", "stove", "shelf"} <= set(seg_ids)
        gt_names = json.loads(data.attrs["gt_object_states"])
        assert list(gt_names) == ["bowl", "pan", "stove"]
        assert sorted(data.keys()) == ["demo_0", "demo_1"]
        total = 0
        for name in ("demo_0", "demo_1"):
            d = data[name]
            T = int(d.attrs["num_samples"])
            total += T
            assert "seed" in d.attrs
            spec = {
                "actions": ((T, 7), np.float32),
                "obs/agentview_image": ((T, 128, 128, 3), np.uint8),
                "obs/agentview_segmentation": ((T, 128, 128), np.int16),
                "obs/robot0_eef_pos": ((T, 3), np.float32),
                "obs/robot0_gripper_qpos": ((T, 2), np.float32),
                "gt/object_states": ((T, 3), np.int16),
                "gt/skill": ((T,), np.int16),
            }
            for key, (shape, dtype) in spec.items():
                assert d[key].shape == shape and d[key].dtype == dtype, key
            assert d["states"].dtype == np.float64 and d["states"].shape[0] == T
            skill = d["gt/skill"][:]
            assert (skill == -1).any() and (skill >= 0).any()
            assert np.all(np.abs(d["actions"][:, :3]) <= 0.04 + 1e-6)
        assert int(data.attrs["total"]) == total


def test_reader_gives_arrays_and_ground_truth(tiny_play):
    with PlayData(tiny_play) as play:
        assert play.episodes == ["demo_0", "demo_1"]
        ep = play.episodes[0]
        T = play.num_samples(ep)
        assert play.images(ep).shape == (T, 128, 128, 3)
        assert play.image(ep, T - 1).shape == (128, 128, 3)
        gt = play.ground_truth(ep)
        assert gt.state_names(0) == {"bowl": "on_table", "pan": "on_table", "stove": "off"}
        with pytest.raises(PlayDataError, match="frames 0"):
            play.image(ep, T)
        with pytest.raises(PlayDataError, match="no episode"):
            play.images("demo_9")


def test_reader_errors_are_one_line(tmp_path):
    with pytest.raises(PlayDataError, match="no such file"):
        PlayData(tmp_path / "missing.h5")
    bad = tmp_path / "bad.h5"
    bad.write_text("not hdf5")
    with pytest.raises(PlayDataError, match="not a readable HDF5"):
        PlayData(bad)
    nodata = tmp_path / "nodata.h5"
    with h5py.File(nodata, "w") as f:
        f.create_group("stuff")
    with pytest.raises(PlayDataError, match="no 'data' group"):
        PlayData(nodata)
    noimg = tmp_path / "noimg.h5"
    with h5py.File(noimg, "w") as f:
        f.create_dataset("data/demo_0/actions", data=np.zeros((3, 7)))
    with pytest.raises(PlayDataError, match="demo_0 has no 'obs/agentview_image'") as e:
        PlayData(noimg)
    assert "\n" not in str(e.value)


def test_interrupted_write_leaves_nothing(tmp_path):
    out = tmp_path / "play.h5"
    with pytest.raises(KeyboardInterrupt):
        with PlayWriter(out, "x", {}, {}, {}, []):
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_failed_episodes_are_discarded(tmp_path, monkeypatch):
    calls = {"n": 0}
    real = PlayOperator.episode

    def flaky(self, seed):
        calls["n"] += 1
        if calls["n"] == 1:
            raise EpisodeFailed("the bowl fell over or off the table")
        return real(self, seed)

    monkeypatch.setattr(PlayOperator, "episode", flaky)
    cfg = PlayConfig(episodes=1, seed=3, operator=OperatorConfig(min_skills=1, max_skills=1))
    summary = generate_play(cfg, tmp_path / "p.h5")
    assert summary["discarded"] == 1 and summary["discard_reasons"] == ["the bowl fell over or off the table"]
    with PlayData(tmp_path / "p.h5") as play:
        assert len(play) == 1


def test_generation_does_not_depend_on_workers(tmp_path):
    cfg = dict(episodes=2, seed=5, operator=OperatorConfig(min_skills=1, max_skills=1))
    generate_play(PlayConfig(workers=1, **cfg), tmp_path / "a.h5")
    generate_play(PlayConfig(workers=2, **cfg), tmp_path / "b.h5")
    with PlayData(tmp_path / "a.h5") as a, PlayData(tmp_path / "b.h5") as b:
        for ep in a.episodes:
            assert np.array_equal(a.actions(ep), b.actions(ep))
            assert np.array_equal(a.images(ep), b.images(ep))


def test_an_interrupted_recording_resumes_to_the_same_file(tmp_path, monkeypatch):
    cfg = PlayConfig(episodes=2, seed=11, operator=OperatorConfig(min_skills=1, max_skills=1))
    whole = generate_play(cfg, tmp_path / "whole.h5")
    real, calls = PlayOperator.episode, {"n": 0}

    def dies_in_the_second(self, seed):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(self, seed)

    monkeypatch.setattr(PlayOperator, "episode", dies_in_the_second)
    out = tmp_path / "play.h5"
    with pytest.raises(KeyboardInterrupt):
        generate_play(cfg, out)
    assert not out.exists()
    kept = sorted(p.name for p in (tmp_path / ".play.h5.parts").rglob("demo_*.h5"))
    assert kept == ["demo_0.h5"]
    # other settings (another seed) never take the kept episode
    other = generate_play(PlayConfig(episodes=1, seed=12, operator=cfg.operator), out)
    assert other["resumed"] == 0
    with PlayData(out) as b:
        assert b.env_args["seed"] == 12
    calls["n"] = 0
    with pytest.raises(KeyboardInterrupt):  # seed 11's part went with seed 12's finished file
        generate_play(cfg, out)
    monkeypatch.setattr(PlayOperator, "episode", real)
    again = generate_play(cfg, out)
    assert again["resumed"] == 1 and again["frames"] == whole["frames"]
    assert not (tmp_path / ".play.h5.parts").exists()  # the parts go once the file is whole
    with PlayData(tmp_path / "whole.h5") as a, PlayData(out) as b:
        assert a.attrs == b.attrs and a.episodes == b.episodes
        for ep in a.episodes:
            assert a.seed(ep) == b.seed(ep)
            assert np.array_equal(a.actions(ep), b.actions(ep))
            assert np.array_equal(a.images(ep), b.images(ep))
            assert np.array_equal(a.segmentation(ep), b.segmentation(ep))


def test_merged_play_holds_every_episode_in_order(tiny_play, tmp_path):
    import json

    import h5py

    from sim.playdata import PlayData, PlayDataError, merge_play

    out = merge_play([tiny_play, tiny_play], tmp_path / "merged.h5")
    with PlayData(tiny_play) as a, PlayData(out) as m:
        assert len(m) == 2 * len(a) and m.total == 2 * a.total
        assert m.segmentation_ids == a.segmentation_ids and m.env_name == a.env_name
        for k, ep in enumerate(m.episodes):
            src = a.episodes[k % len(a)]
            assert np.array_equal(m.actions(ep), a.actions(src)) and m.seed(ep) == a.seed(src)
            assert np.array_equal(m.images(ep, slice(0, 3)), a.images(src, slice(0, 3)))
        assert [s["file"] for s in m.env_args["merged_from"]] == [tiny_play.name] * 2
    # a file of another world is refused in one line, and nothing is written
    other = tmp_path / "other.h5"
    import shutil

    shutil.copy(tiny_play, other)
    with h5py.File(other, "a") as f:
        f["data"].attrs["segmentation_ids"] = json.dumps({"bowl": 1})
    with pytest.raises(PlayDataError, match="segmentation_ids differ"):
        merge_play([tiny_play, other], tmp_path / "bad.h5")
    assert not (tmp_path / "bad.h5").exists() and not list(tmp_path.glob(".bad.h5*"))


def test_proprio_reads_only_what_is_asked(tiny_play):
    """``proprio(ep, only=...)``: just the named streams (the workspace reads hand positions alone)."""
    with PlayData(tiny_play) as play:
        full = play.proprio("demo_0")
        hands = play.proprio("demo_0", only=("eef_pos",))
        assert list(hands) == ["eef_pos"] and np.array_equal(hands["eef_pos"], full["eef_pos"])
        with pytest.raises(ValueError, match="no proprioception named"):
            play.proprio("demo_0", only=("elbow",))


def test_the_first_episodes_of_a_recording_are_a_shorter_recording(tiny_play, tmp_path):
    """``copy_play(..., episodes=n)``: the first n episodes of a recording hold exactly what a
    recording of n episodes with its seed holds (so a benchmark sweeping sizes records the largest
    once); more episodes than the file has are refused in one line."""
    short = tmp_path / "one.h5"
    generate_play(PlayConfig(episodes=1, seed=11, operator=OperatorConfig(min_skills=2, max_skills=2)), short)
    head = copy_play(tiny_play, tmp_path / "head.h5", episodes=1)
    with h5py.File(short, "r") as a, h5py.File(head, "r") as b:
        assert list(b["data"]) == ["demo_0"]
        assert dict(a["data"].attrs) == dict(b["data"].attrs)  # the total too
        names = []
        a["data/demo_0"].visit(names.append)
        for name in names:
            x, y = a["data/demo_0"][name], b["data/demo_0"][name]
            if isinstance(x, h5py.Dataset):
                assert np.array_equal(x[()], y[()]), name
    with pytest.raises(PlayDataError, match="holds 2 episodes"):
        copy_play(tiny_play, tmp_path / "more.h5", episodes=3)
    assert not (tmp_path / "more.h5").exists()
