"""Marks: a box, points or a label image per object become masks; bad marks are one-line errors."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from track.marks import MarksError, load_marks, object_mask

H = W = 64


def picture():
    """A beige table with a red disc (centre 20, 24, radius 7) and a blue square (40..52, 36..48)."""
    img = np.full((H, W, 3), (198, 188, 168), np.uint8)
    yy, xx = np.mgrid[0:H, 0:W]
    disc = (yy - 24) ** 2 + (xx - 20) ** 2 <= 49
    img[disc] = (200, 40, 40)
    square = np.zeros((H, W), bool)
    square[36:48, 40:52] = True
    img[square] = (40, 60, 200)
    return img, disc, square


def iou(a, b):
    return (a & b).sum() / (a | b).sum()


def test_box_and_points_become_the_object():
    img, disc, square = picture()
    assert iou(object_mask(img, {"box": [12, 16, 28, 32]}, "t"), disc) >= 0.9
    assert iou(object_mask(img, {"points": [[45, 41], [47, 44]]}, "t"), square) >= 0.9


def test_a_box_drawn_tight_round_a_small_object_keeps_its_rim():
    """GrabCut learns the background's colours around the box, not over the whole scene: LIBERO's
    small white bowl kept 74 of its 98 pixels, its grey rim taken for the grey stove elsewhere."""
    img = np.full((H, W, 3), (181, 175, 160), np.uint8)
    img = np.clip(img.astype(int) + np.random.default_rng(0).integers(-3, 4, (H, W, 1)), 0, 255).astype(np.uint8)
    yy, xx = np.mgrid[0:H, 0:W]
    stove = (yy >= 30) & (xx >= 30)
    img[stove] = (150, 150, 152)
    img[stove & ((yy + xx) % 7 == 0)] = (60, 60, 62)
    bowl = ((yy - 12) / 5.0) ** 2 + ((xx - 14) / 6.0) ** 2 <= 1
    img[bowl] = (150, 150, 152)  # the rim: the stove's grey above, darker below
    img[bowl & (yy > 13)] = (60, 60, 62)
    img[((yy - 12) / 3.6) ** 2 + ((xx - 14) / 4.6) ** 2 <= 1] = (232, 232, 236)
    ys, xs = np.nonzero(bowl)
    box = [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]
    assert iou(object_mask(img, {"box": box}, "t"), bowl) >= 0.95  # the whole image's GrabCut: 0.74


def test_label_image_is_taken_as_it_is(tmp_path):
    img, disc, square = picture()
    lab = np.zeros((H, W), np.uint8)
    lab[disc] = 3
    cv2.imwrite(str(tmp_path / "m.png"), lab)
    marks = {"episode": "demo_0", "frame": 2, "label_image": "m.png",
             "objects": {"disc": {"label": 3}, "square": {"box": [38, 34, 54, 50]}}, "robot": {"points": [[5, 5]]}}
    (tmp_path / "m.json").write_text(json.dumps(marks))
    seen = []

    def image_of(ep, t):
        seen.append((ep, t))
        return img

    [m] = load_marks(tmp_path / "m.json", ["disc", "square"], image_of, (H, W), ["demo_0", "demo_1"])
    assert seen == [("demo_0", 2)] and m.robot and m.objects == ["disc", "square"]
    assert np.array_equal(m.labels == 1, disc)
    assert iou(m.labels == 2, square) >= 0.9
    assert (m.labels == 3).any()  # the robot's label comes after the objects'


def _frame(**marks) -> dict:
    """A marked frame: frame 0 of demo_0 unless ``marks`` say otherwise."""
    return {"episode": "demo_0", "frame": 0, **marks}


_BOTH = {"disc": {"box": [1, 1, 5, 5]}, "square": {"box": [8, 8, 12, 12]}}


@pytest.mark.parametrize("marks, message", [
    (_frame(objects={"disc": {"box": [12, 16, 28, 32]}}), "no mark for object square"),
    (_frame(objects={"disc": {"box": [12, 16, 80, 32]}, "square": {"box": [1, 1, 5, 5]}}), "not inside the 64x64 image"),
    (_frame(objects={"disc": {"points": [[70, 3]]}, "square": {"box": [1, 1, 5, 5]}}), "outside the 64x64 image"),
    (_frame(objects={"disc": {"box": [1, 2, 3]}, "square": {"box": [1, 1, 5, 5]}}), "box must be a list of 4 numbers"),
    (_frame(objects={"disc": {"label": 3}, "square": {"box": [1, 1, 5, 5]}}), "needs the frame's label_image"),
    (_frame(objects={"disc": {}, "square": {"box": [1, 1, 5, 5]}}), "exactly one of box, points or label"),
    (_frame(episode="demo_9", objects={}), "episode .demo_9. is not in the dataset"),
    ({"frames": [_frame(objects=_BOTH), _frame(objects={})]}, "marked twice"),
    # unknown keys are named, not taken silently; the frame and its episode are said, not guessed
    ({"episode": "demo_0", "frme": 120, "objects": _BOTH}, "frame 1: unknown key 'frme'"),
    ({"frame": 3, "objects": _BOTH}, 'no "episode"'),
    ({"episode": "demo_1", "objects": _BOTH}, 'no "frame"'),
    ({"frames": [_frame(objects=_BOTH)], "fps": 20}, "unknown key 'fps' beside"),
    (_frame(objects={"disc": {"box": [1, 1, 5, 5], "colour": "red"}, "square": {"box": [1, 1, 5, 5]}}),
     "disc: unknown key 'colour'"),
    (_frame(objects={**_BOTH, "bwol": {"box": [1, 1, 5, 5]}}), "a mark for 'bwol', which --objects does not name"),
    (_frame(objects={"disc": {"box": [1, 1, 5, int("9" * 400)]}, "square": {"box": [1, 1, 5, 5]}}),
     "box holds a number too large"),
    # a label image that is not there is said by the marks, before OpenCV's own warning
    (_frame(objects=_BOTH, label_image="none.png"), "label image .*none.png does not exist"),
    (_frame(objects=_BOTH, label_image="."), "is not a file"),
    # a box as large as the scene leaves the objects after it (or the background) nothing to track
    (_frame(objects={"disc": {"box": [0, 0, 64, 64]}, "square": {"box": [38, 34, 54, 50]}}),
     "square keeps no pixel of its own"),
    (_frame(objects=_BOTH, robot={"box": [0, 0, 64, 64]}), "the marks leave no background"),
])
def test_bad_marks_are_one_line_errors(tmp_path, capfd, marks, message):
    img, _, _ = picture()
    (tmp_path / "m.json").write_text(json.dumps(marks))
    with pytest.raises(MarksError, match=message) as e:
        load_marks(tmp_path / "m.json", ["disc", "square"], lambda ep, t: img, (H, W), ["demo_0", "demo_1"])
    assert "\n" not in str(e.value)
    assert "WARN" not in capfd.readouterr().err  # nothing printed beside the one line


def test_marks_file_that_is_not_json_or_missing(tmp_path):
    (tmp_path / "m.json").write_text("{not json")
    with pytest.raises(MarksError, match="is not JSON"):
        load_marks(tmp_path / "m.json", ["a"], None, (H, W), ["demo_0"])
    with pytest.raises(MarksError, match="does not exist"):
        load_marks(tmp_path / "none.json", ["a"], None, (H, W), ["demo_0"])
