"""The robot's mask from its own model (issue 51): ``vis2plan world-files`` writes the kitchen's
robot and camera files, the mask rendered from the play's proprioception is the simulator's robot
mask, the tracker uses it as a layer while reading no segmentation and no gt/, and bad robot
inputs are one-line errors before any work."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from sim.playdata import PlayData, rgb_only_copy
from track.robot import BEHIND_HAND, RobotModel, RobotRenderer, load_camera, robot_source
from vis2plan.cli import main

OBJECTS = ["bowl", "pan", "stove"]


@pytest.fixture(scope="module")
def kitchen_files(tmp_path_factory):
    out = tmp_path_factory.mktemp("world-files")
    assert main(["world-files", "--world", "kitchen", "--out", str(out)]) == 0
    return out / "robot.xml", out / "camera.json"


def _iou(a, b):
    return (a & b).sum() / max((a | b).sum(), 1)


def test_rendered_robot_is_the_simulators_robot_mask(tiny_play, kitchen_files):
    robot, camera = kitchen_files
    with PlayData(tiny_play) as play:
        src = robot_source(play, str(robot), str(camera))
        assert src.proprio == ("obs/robot0_eef_pos", "obs/robot0_eef_quat", "obs/robot0_gripper_qpos")
        renderer = src.renderer()
        gid = play.segmentation_ids["gripper"]
        for ep in play.episodes:
            masks, hand = renderer.render(src.proprioception(play, ep))
            seg = play.segmentation(ep) == gid
            inter, union = (masks & seg).sum(), (masks | seg).sum()
            assert inter / union >= 0.95, (ep, inter / union)
            # the hand's projected point (between the fingers) lies within the rendered hand's box
            for t in range(0, len(masks), 7):
                ys, xs = np.nonzero(masks[t])
                if len(xs) > 50 and xs.min() > 0 and ys.min() > 0 and xs.max() < 127 and ys.max() < 127:
                    x, y = hand[t]
                    assert xs.min() - 2 <= x <= xs.max() + 2 and ys.min() - 2 <= y <= ys.max() + 2, (ep, t)
        renderer.close()


def test_camera_file_json_and_yaml_and_its_forms_agree(tmp_path, kitchen_files):
    robot, camera = kitchen_files
    d = json.loads(camera.read_text())
    cam = load_camera(camera)
    # K for fx..cy, a quaternion for the rotation, YAML for JSON: the same camera
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.array(d["rotation"])).as_quat()
    alt = {"width": d["width"], "height": d["height"], "K": [[d["fx"], 0, d["cx"]], [0, d["fy"], d["cy"]], [0, 0, 1]],
           "position": d["position"], "quaternion": [float(w), float(x), float(y), float(z)]}
    import yaml

    (tmp_path / "cam.yaml").write_text(yaml.safe_dump(alt))
    other = load_camera(tmp_path / "cam.yaml")
    assert np.allclose(other.R, cam.R, atol=1e-9) and (other.fx, other.cy) == (cam.fx, cam.cy)
    # OpenCV's projection of the hand's origin falls where MuJoCo renders it
    r = RobotRenderer(RobotModel(robot), other)
    q = np.r_[[0.1, 0.05, 0.15], [1, 0, 0, 0], [0.03, -0.03]][None]
    masks, hand = r.render(q)
    ys, xs = np.nonzero(masks[0])
    assert xs.min() <= hand[0, 0] <= xs.max() and ys.min() <= hand[0, 1] <= ys.max()
    # the depth read with the mask is the distance along the camera's axis: the gripper's pixels lie
    # within its size (0.15 m) of its hand's, so none of a floating gripper is behind its hand
    _, seg, depth = r._renderer.render(r.data, rgb=False, depth=True)
    hand_z = (r.data.xpos[r._hand] - np.asarray(other.position)) @ other.R[:, 2]
    assert np.abs(depth[seg > 0] - hand_z).max() < 0.15 < BEHIND_HAND, (depth[seg > 0].min(), hand_z)
    assert (depth[seg == 0] > hand_z + 1).all()  # the empty scene: the far plane
    again, _, behind = r.render(q, behind=True)
    assert (again == masks).all() and not behind.any()
    r.close()


@pytest.mark.slow
def test_track_with_the_robot_model_reads_images_and_proprioception_only(tiny_play, tmp_path, monkeypatch, blind,
                                                                         user_marks, kitchen_files):
    """The robot's pixels in the tracked file are exactly the rendered robot; the objects' masks
    are the objects'; and neither tracking nor symbolizing reads a segmentation or gt/."""
    robot, camera = kitchen_files
    rgb = rgb_only_copy(tiny_play, tmp_path / "rgb.h5")
    marks = user_marks(tiny_play, tmp_path / "marks.json")
    out = tmp_path / "tracked.h5"
    assert main(["track", str(rgb), "--objects", ",".join(OBJECTS), "--marks", str(marks), "--out", str(out),
                 "--robot-model", str(robot), "--camera", str(camera), "--workers", "1"]) == 0
    with h5py.File(out) as f:
        tracks = json.loads(f["data"].attrs["tracks"])
        assert tracks["robot_model"] == str(robot) and tracks["method_info"]["robot"]["proprio"][0] == "obs/robot0_eef_pos"
    run = tmp_path / "run"
    assert main(["symbolize", str(out), "--objects", ",".join(OBJECTS), "--out", str(run), "--workers", "1",
                 "--plot-episodes", "0"]) == 0
    monkeypatch.undo()
    with PlayData(tiny_play) as sim, PlayData(out) as trk:
        src = robot_source(trk, str(robot), str(camera))
        renderer = src.renderer()
        for ep in sim.episodes:
            labels = trk.segmentation(ep)
            rendered, _ = renderer.render(src.proprioception(trk, ep))
            assert np.array_equal(labels == trk.segmentation_ids["robot"], rendered)
            a = sim.segmentation(ep)
            for o in OBJECTS:
                iou = [_iou(a[t] == sim.segmentation_ids[o], labels[t] == trk.segmentation_ids[o]) for t in range(len(a))]
                assert np.median(iou) >= 0.75, (ep, o, np.median(iou))
        renderer.close()


def test_bad_robot_inputs_are_one_line(tiny_play, tmp_path, capsys, user_marks, kitchen_files):
    robot, camera = kitchen_files
    marks = user_marks(tiny_play, tmp_path / "marks.json")
    (tmp_path / "broken.xml").write_text("<mujoco><worldbody><body><geom type='box'/></worldbody></mujoco>")
    (tmp_path / "nojoint.xml").write_text("<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody></mujoco>")
    (tmp_path / "bad.json").write_text('{"width": 128, "height": ')
    (tmp_path / "bad.yaml").write_text("width: [128\n")
    d = json.loads(camera.read_text())
    for name, change in {"moved.json": {"position": [d["position"][0] + 0.12, d["position"][1], d["position"][2]]},
                         "small.json": {"width": 64, "height": 64},
                         "nofx.json": {"fx": None},
                         "skew.json": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]},
                         "extra.json": {"distortion": [0, 0]}}.items():
        (tmp_path / name).write_text(json.dumps({k: v for k, v in {**d, **change}.items() if v is not None}))
    # an arm's default proprioception on the floating gripper's play: the width disagrees
    arm = tmp_path / "arm.xml"
    arm.write_text("<mujoco><worldbody><body><joint type='hinge'/><geom type='capsule' size='0.02 0.1'/>"
                   "<body pos='0 0 0.2'><joint type='hinge'/><geom type='sphere' size='0.02'/></body></body>"
                   "</worldbody></mujoco>")
    cases = [
        ([str(tmp_path / "broken.xml"), str(camera)], "does not load in MuJoCo"),
        ([str(tmp_path / "none.xml"), str(camera)], "robot model"),
        ([str(tmp_path / "nojoint.xml"), str(camera)], "has no joints"),
        ([str(robot), str(tmp_path / "bad.json")], "does not parse"),
        ([str(robot), str(tmp_path / "bad.yaml")], "does not parse"),
        ([str(robot), str(tmp_path / "small.json")], "is for 64x64 images, the dataset's are 128x128"),
        ([str(robot), str(tmp_path / "nofx.json")], "no fx"),
        ([str(robot), str(tmp_path / "skew.json")], "is not a rotation matrix"),
        ([str(robot), str(tmp_path / "extra.json")], "unknown key 'distortion'"),
        ([str(robot), str(tmp_path / "moved.json")], "misses the marked robot box"),
        ([str(arm), str(camera)], "has no obs/robot0_joint_pos"),
        ([str(robot), str(camera), "--proprio", "obs/robot0_eef_pos,obs/robot0_gripper_qpos"],
         "is 5 wide, but robot model robot.xml has 9 joint positions"),
        ([str(robot), ""], "go together"),
        ([str(robot), str(camera), "--method", "sam2:/nowhere"], "does not take a rendered robot"),
    ]
    for (model, cam, *extra), message in cases:
        out = tmp_path / "o.h5"
        argv = ["track", str(tiny_play), "--objects", ",".join(OBJECTS), "--marks", str(marks), "--out", str(out),
                "--robot-model", model, "--camera", cam, "--workers", "1", *extra]
        assert main(argv) == 2, message
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err and "Traceback" not in err, (message, err)
        assert not out.exists() and not list(tmp_path.glob(".o.h5*"))


def test_world_files_refuses_a_file_as_its_folder(tmp_path, capsys):
    (tmp_path / "f").write_text("")
    assert main(["world-files", "--world", "kitchen", "--out", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err.strip()
    assert "is a file, not a folder" in err and "\n" not in err
