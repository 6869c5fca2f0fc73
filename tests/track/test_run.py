"""``vis2plan track`` end to end on kitchen play with its segmentation and ground truth removed:
the masks it writes are the objects', ``symbolize`` runs on them unchanged, an interrupted run
resumes, and neither the tracker nor the symbolizer reads a segmentation or gt/ while doing it."""

from __future__ import annotations

import hashlib
import json

import h5py
import numpy as np
import pytest

from sim.playdata import PlayData, rgb_only_copy
from track.run import TrackConfig, TrackJob
from vis2plan.cli import main

OBJECTS = ["bowl", "pan", "stove"]


def user_marks(play_path, out):
    """Boxes around the objects and the robot on demo_0's first frame, as a user would draw them."""
    with h5py.File(play_path) as f:  # the test plays the user: straight from the file
        seg = f["data/demo_0/obs/agentview_segmentation"][0]
        ids = json.loads(f["data"].attrs["segmentation_ids"])

    def box(i):
        ys, xs = np.nonzero(seg == i)
        return [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]

    out.write_text(json.dumps({"episode": "demo_0", "frame": 0, "objects": {o: {"box": box(ids[o])} for o in OBJECTS},
                               "robot": {"box": box(ids["gripper"])}}))
    return out


def sha(path):
    return hashlib.sha1(open(path, "rb").read()).hexdigest()


@pytest.fixture
def blind(monkeypatch):
    """Reading a segmentation or ground truth from a file that is not a tracker's output fails."""
    real_seg = PlayData.segmentation

    def segmentation(self, ep, sl=slice(None)):
        if "tracks" not in self.attrs:
            raise AssertionError("read a segmentation that no tracker wrote")
        return real_seg(self, ep, sl)

    def ground_truth(self, ep):
        raise AssertionError("read gt/")

    monkeypatch.setattr(PlayData, "segmentation", segmentation)
    monkeypatch.setattr(PlayData, "ground_truth", ground_truth)


@pytest.mark.slow
def test_track_then_symbolize_reading_images_only(tiny_play, tmp_path, monkeypatch, blind):
    rgb = rgb_only_copy(tiny_play, tmp_path / "rgb.h5")
    marks = user_marks(tiny_play, tmp_path / "marks.json")
    before = sha(rgb)
    out = tmp_path / "tracked.h5"
    assert main(["track", str(rgb), "--objects", ",".join(OBJECTS), "--marks", str(marks), "--out", str(out),
                 "--workers", "1"]) == 0
    assert sha(rgb) == before  # the input is never written to
    assert not list(tmp_path.glob(".tracked.h5*"))  # no parts, no temporary file left
    with h5py.File(out) as f:
        ids = json.loads(f["data"].attrs["segmentation_ids"])
        assert ids == {"bowl": 1, "pan": 2, "stove": 3, "robot": 4}
        tracks = json.loads(f["data"].attrs["tracks"])
        assert tracks["method"] == "propagate" and tracks["objects"] == OBJECTS
        assert "gt" not in f["data/demo_0"]
    run = tmp_path / "run"
    assert main(["symbolize", str(out), "--objects", ",".join(OBJECTS), "--out", str(run), "--workers", "1",
                 "--plot-episodes", "0"]) == 0
    assert (run / "symbols" / "graph.json").exists()
    monkeypatch.undo()
    # the masks are the objects' (checked against the simulator's, now that tracking is done)
    with PlayData(tiny_play) as sim, PlayData(out) as trk:
        sim_ids = sim.segmentation_ids
        for ep in sim.episodes:
            a, b = sim.segmentation(ep), trk.segmentation(ep)
            for o in OBJECTS:
                x, y = a == sim_ids[o], b == ids[o]
                iou = (x & y).sum((1, 2)) / np.maximum((x | y).sum((1, 2)), 1)
                assert np.median(iou) >= 0.7, (ep, o, np.median(iou))


@pytest.mark.slow
def test_interrupted_run_resumes_and_gives_the_same_file(tiny_play, tmp_path):
    rgb = rgb_only_copy(tiny_play, tmp_path / "rgb.h5")
    marks = user_marks(tiny_play, tmp_path / "marks.json")
    cfg = TrackConfig(objects=OBJECTS, marks=str(marks), workers=1)
    whole = TrackJob(rgb, tmp_path / "whole.h5", cfg).run()

    def stop_after_first(ep, frames, resumed):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        TrackJob(rgb, tmp_path / "part.h5", cfg).run(stop_after_first)
    assert not (tmp_path / "part.h5").exists()
    calls = []
    TrackJob(rgb, tmp_path / "part.h5", cfg).run(lambda ep, n, resumed: calls.append((ep, resumed)))
    assert calls == [("demo_0", True), ("demo_1", False)]
    with PlayData(whole) as a, PlayData(tmp_path / "part.h5") as b:
        for ep in a.episodes:
            assert np.array_equal(a.segmentation(ep), b.segmentation(ep))


def test_bad_input_is_one_line(tiny_play, tmp_path, capsys):
    marks = user_marks(tiny_play, tmp_path / "marks.json")
    cases = [
        (["--out", str(tiny_play)], "is the input dataset"),
        (["--objects", "bowl,cup"], "no mark for object cup"),
        (["--method", "sam9"], "unknown tracking method 'sam9'"),
        (["--set", "search=big"], "bad propagate setting"),
        (["--set", "colour=1"], "unknown propagate setting 'colour'"),
        (["--image-key", "obs/none"], "has no 'obs/none' dataset"),
    ]
    for extra, message in cases:
        args = {"--objects": ",".join(OBJECTS), "--marks": str(marks), "--out": str(tmp_path / "o.h5")}
        for k, v in zip(extra[::2], extra[1::2]):
            args[k] = v
        argv = ["track", str(tiny_play)] + [x for kv in args.items() for x in kv] + ["--workers", "1"]
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err and "Traceback" not in err, err
        assert not (tmp_path / "o.h5").exists()
