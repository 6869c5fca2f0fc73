"""Fixtures of the tracker's tests: the user's marks, and a play file that cannot be peeked at."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from sim.playdata import PlayData

OBJECTS = ["bowl", "pan", "stove"]


def _write_marks(play_path, out, frames=(("demo_0", 0),)):
    """Boxes around the objects and the robot on each of ``frames``, as a user would draw them."""
    marked = []
    with h5py.File(play_path) as f:  # the test plays the user: straight from the file
        ids = json.loads(f["data"].attrs["segmentation_ids"])
        for ep, t in frames:
            seg = f[f"data/{ep}/obs/agentview_segmentation"][t]

            def box(i):
                ys, xs = np.nonzero(seg == i)
                return [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]

            marked.append({"episode": ep, "frame": t, "objects": {o: {"box": box(ids[o])} for o in OBJECTS},
                           "robot": {"box": box(ids["gripper"])}})
    out.write_text(json.dumps(marked[0] if len(marked) == 1 else {"frames": marked}))
    return out


@pytest.fixture
def user_marks():
    """``user_marks(play_path, out, frames=[(episode, frame), ...])`` writes the marks JSON ``out``."""
    return _write_marks


@pytest.fixture
def symbolizes(capsys):
    """``symbolizes(tracked, run)``: ``symbolize`` runs on a random model's masks, wherever they are:
    it finishes with a graph, or stops with a one-line error naming the problem, never a traceback."""
    from vis2plan.cli import main

    def run_it(tracked, run):
        code = main(["symbolize", str(tracked), "--objects", ",".join(OBJECTS), "--out", str(run), "--workers", "1",
                     "--plot-episodes", "0"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 0 and (run / "symbols" / "graph.json").exists() or (
            code == 2 and err[-1].startswith("vis2plan symbolize: error: ")), err[-3:]

    return run_it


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
