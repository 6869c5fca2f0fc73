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

OBJECTS = ["bowl", "pan", "stove"]  # the marks conftest.user_marks draws


def sha(path):
    return hashlib.sha1(open(path, "rb").read()).hexdigest()


@pytest.mark.slow
def test_track_then_symbolize_reading_images_only(tiny_play, tmp_path, monkeypatch, blind, user_marks):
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
def test_interrupted_run_resumes_and_gives_the_same_file(tiny_play, tmp_path, user_marks):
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


def test_bad_input_is_one_line(tiny_play, tmp_path, capsys, user_marks):
    marks = user_marks(tiny_play, tmp_path / "marks.json")
    cases = [
        (["--out", str(tiny_play)], "is the input dataset"),
        (["--objects", "bowl,cup"], "no mark for object cup"),
        (["--method", "sam9"], "unknown tracking method 'sam9'"),
        (["--set", "search=big"], "bad propagate setting"),
        (["--set", "colour=1"], "unknown propagate setting 'colour'"),
        # extreme values are refused before any work (a 10^8-pixel search asked for petabytes)
        (["--set", "search=100000000"], "search must be at most 4096"),
        (["--set", "stickiness=nan"], "stickiness must be a number from 0"),
        (["--set", "object_bias=-1e308"], "object_bias must be a number from 0"),
        (["--image-key", "obs/none"], "has no 'obs/none' dataset"),
        # the copy's other data are never overwritten by masks
        (["--segmentation-key", "actions"], "names the dataset's float"),
        (["--segmentation-key", "obs/agentview_image"], "is the images' key"),
        (["--segmentation-key", "obs/robot0_eef_pos"], "not a segmentation"),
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


def test_only_the_files_the_marks_name_are_read(tiny_play, tmp_path, user_marks):
    """A FIFO or a directory named *.png beside the marks (named by no mark) neither hangs nor
    fails the job, and does not change where its parts are kept."""
    import os
    import threading

    marks = user_marks(tiny_play, tmp_path / "marks.json")
    cfg = TrackConfig(objects=OBJECTS, marks=str(marks), workers=1)
    before = TrackJob(tiny_play, tmp_path / "o.h5", cfg).parts
    os.mkfifo(tmp_path / "x.png")
    (tmp_path / "y.png").mkdir()
    got = []
    t = threading.Thread(target=lambda: got.append(TrackJob(tiny_play, tmp_path / "o.h5", cfg).parts), daemon=True)
    t.start()
    t.join(120)
    if not got:  # hung on the FIFO: unblock the reader before failing
        with open(tmp_path / "x.png", "wb"):
            pass
    assert got == [before]


@pytest.mark.slow
def test_the_masks_do_not_depend_on_the_worker_count_or_a_resumption(tmp_path, user_marks):
    """Issue 49 item 2: the unmarked episodes of one worker shared a tracker that tracking wrote
    into, so the masks of the second depended on the first (and on how episodes fell to workers)."""
    from sim import OperatorConfig, PlayConfig, generate_play

    play = tmp_path / "three.h5"
    generate_play(PlayConfig(episodes=3, seed=12, operator=OperatorConfig(min_skills=1, max_skills=1)), play)
    rgb = rgb_only_copy(play, tmp_path / "rgb.h5")
    marks = user_marks(play, tmp_path / "marks.json")
    masks = {}
    for workers in (1, 3):
        out = TrackJob(rgb, tmp_path / f"w{workers}.h5", TrackConfig(objects=OBJECTS, marks=str(marks),
                                                                     workers=workers)).run()
        with PlayData(out) as d:
            masks[workers] = [d.segmentation(ep) for ep in d.episodes]

    def stop_after_second(ep, frames, resumed):
        if ep == "demo_1":
            raise KeyboardInterrupt

    cfg = TrackConfig(objects=OBJECTS, marks=str(marks), workers=1)
    with pytest.raises(KeyboardInterrupt):
        TrackJob(rgb, tmp_path / "part.h5", cfg).run(stop_after_second)
    TrackJob(rgb, tmp_path / "part.h5", cfg).run()
    with PlayData(tmp_path / "part.h5") as d:
        masks["resumed"] = [d.segmentation(ep) for ep in d.episodes]
    for k in (3, "resumed"):
        assert len(masks[k]) == 3 and all(np.array_equal(a, b) for a, b in zip(masks[1], masks[k])), k
