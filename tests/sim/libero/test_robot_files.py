"""Issue 51 in LIBERO: ``vis2plan world-files --world libero`` writes the Panda (its arm, mount and
gripper, with the table that hides the mount's foot) and the agentview camera's calibration; the
robot rendered from the play's joint positions through that camera is the simulator's robot mask,
and tracking the play with its segmentation removed uses it exactly."""

from __future__ import annotations

import numpy as np
import pytest

from sim.libero import scene
from sim.playdata import PlayData, rgb_only_copy
from track.robot import robot_source
from vis2plan.cli import main

pytestmark = [pytest.mark.libero,
              pytest.mark.skipif(not scene.available(), reason="LIBERO is not installed here (make install-libero)")]


@pytest.fixture(scope="module")
def libero_files(tmp_path_factory):
    out = tmp_path_factory.mktemp("world-files")
    assert main(["world-files", "--world", "libero", "--out", str(out)]) == 0
    return out / "robot.xml", out / "camera.json"


def test_rendered_robot_is_the_simulators_robot_mask(libero_play, libero_files):
    robot, camera = libero_files
    with PlayData(libero_play) as play:
        src = robot_source(play, str(robot), str(camera))
        assert src.proprio == ("obs/robot0_joint_pos", "obs/robot0_gripper_qpos")
        renderer = src.renderer()
        rid = play.segmentation_ids["robot"]
        for ep in play.episodes:
            masks, _, behind = renderer.render(src.proprioception(play, ep), behind=True)
            seg = play.segmentation(ep) == rid
            # the Panda's base and shoulder lie well behind its hand; the fingers never do
            assert not (behind & ~masks).any() and behind.any()
            fingers = renderer.render(src.proprioception(play, ep)[:1])[1][0]
            x, y = np.round(fingers).astype(int)
            if 0 <= x < 128 and 0 <= y < 128 and masks[0, y, x]:
                assert not behind[0, y, x]
            # over the episode, and in most frames (the robot alone is drawn where an object it
            # reaches behind, the shelf's top board, hides it from the camera)
            assert (masks & seg).sum() / (masks | seg).sum() >= 0.95
            iou = (masks & seg).sum((1, 2)) / np.maximum((masks | seg).sum((1, 2)), 1)
            assert np.median(iou) >= 0.98, (ep, np.median(iou))
        renderer.close()


def test_tracking_libero_play_without_its_segmentation_uses_the_rendered_robot(libero_play, libero_files, tmp_path):
    import json

    robot, camera = libero_files
    rgb = rgb_only_copy(libero_play, tmp_path / "rgb.h5")
    with PlayData(libero_play) as play:  # the test plays the user: boxes drawn on the first frame
        seg, ids = play.segmentation("demo_0", slice(0, 1))[0], play.segmentation_ids

    def box(i):
        ys, xs = np.nonzero(seg == i)
        return [int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1]

    objects = ["bowl", "pan", "stove"]
    marks = tmp_path / "marks.json"
    marks.write_text(json.dumps({"episode": "demo_0", "frame": 0, "objects": {o: {"box": box(ids[o])} for o in objects},
                                 "robot": {"box": box(ids["robot"])}}))
    out = tmp_path / "tracked.h5"
    assert main(["track", str(rgb), "--objects", ",".join(objects), "--marks", str(marks), "--out", str(out),
                 "--robot-model", str(robot), "--camera", str(camera), "--workers", "1"]) == 0
    with PlayData(libero_play) as sim, PlayData(out) as trk:
        for ep in sim.episodes:
            a, b = sim.segmentation(ep), trk.segmentation(ep)
            x, y = a == ids["robot"], b == trk.segmentation_ids["robot"]
            assert ((x & y).sum() / (x | y).sum()) >= 0.95
            for o in objects:
                x, y = a == ids[o], b == trk.segmentation_ids[o]
                iou = (x & y).sum((1, 2)) / np.maximum((x | y).sum((1, 2)), 1)
                assert np.median(iou) >= 0.5, (ep, o, np.median(iou))
