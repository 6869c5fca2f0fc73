"""`vis2plan import` of a file in LIBERO's own dataset layout (written here from LIBERO play: no
dataset can be downloaded): replayed, re-rendered, and symbolized to the graph of the play."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from sim.libero import scene

pytestmark = pytest.mark.libero

#: a KITCHEN_SCENE9 task's BDDL file as LIBERO's datasets name it
BDDL = "libero/libero/bddl_files/libero_90/KITCHEN_SCENE9_put_the_frying_pan_on_the_stove.bddl"


def write_libero_dataset(play_path, out, bddl=BDDL, eef_offset=0.0, state_cut=0):
    """``play_path``'s episodes as LIBERO writes its datasets: images upside down under LIBERO's
    names, no segmentation, no gt/, the low-dimensional streams LIBERO records, its attributes."""
    from scipy.spatial.transform import Rotation

    with h5py.File(play_path) as src, h5py.File(out, "w") as f:
        data = f.create_group("data")
        data.attrs["env_name"] = "Libero_Kitchen_Tabletop_Manipulation"
        data.attrs["problem_info"] = json.dumps({"problem_name": "libero_kitchen_tabletop_manipulation",
                                                 "domain_name": "robosuite",
                                                 "language_instruction": "put the frying pan on the stove"})
        data.attrs["macros_image_convention"] = "opengl"
        data.attrs["bddl_file_name"] = bddl
        data.attrs["env_args"] = json.dumps({"type": 1, "env_name": "Libero_Kitchen_Tabletop_Manipulation",
                                             "problem_name": "libero_kitchen_tabletop_manipulation",
                                             "bddl_file": bddl, "env_kwargs": {"bddl_file_name": bddl,
                                                                                "control_freq": 20}})
        total = 0
        for name in src["data"]:
            s, g = src["data"][name], data.create_group(name)
            n = len(s["actions"])
            quat = s["obs/robot0_eef_quat"][:]  # w x y z
            ori = Rotation.from_quat(quat[:, [1, 2, 3, 0]]).as_rotvec().astype(np.float32)
            pos = s["obs/robot0_eef_pos"][:] + eef_offset
            g.attrs["num_samples"] = n
            g.attrs["model_file"] = "<mujoco/>"
            g.create_dataset("actions", data=s["actions"][:].astype(np.float64))
            g.create_dataset("states", data=s["states"][:, : s["states"].shape[1] - state_cut])
            g.create_dataset("obs/agentview_rgb", data=s["obs/agentview_image"][:][:, ::-1])
            g.create_dataset("obs/eye_in_hand_rgb", data=s["obs/robot0_eye_in_hand_image"][:][:, ::-1])
            g.create_dataset("obs/ee_pos", data=pos)
            g.create_dataset("obs/ee_ori", data=ori)
            g.create_dataset("obs/ee_states", data=np.c_[pos, ori])
            g.create_dataset("obs/gripper_states", data=s["obs/robot0_gripper_qpos"][:])
            g.create_dataset("obs/joint_states", data=s["obs/robot0_joint_pos"][:])
            g.create_dataset("rewards", data=np.zeros(n))
            g.create_dataset("dones", data=np.r_[np.zeros(n - 1), 1].astype(np.uint8))
            total += n
        data.attrs["total"] = total
    return out


def test_an_imported_libero_file_renders_as_the_play_and_symbolizes_to_its_graph(libero_play, tmp_path):
    from vis2plan.cli import main

    source = write_libero_dataset(libero_play, tmp_path / "libero_demo.hdf5")
    imported = tmp_path / "imported.h5"
    assert main(["import", str(source), "--world", "libero", "--out", str(imported)]) == 0
    with h5py.File(libero_play) as a, h5py.File(imported) as b:
        assert sorted(a["data"]) == sorted(b["data"]) and b["data"].attrs["env_name"] == scene.ENV_NAME
        assert json.loads(b["data"].attrs["env_args"])["imported_from"]["bddl_file_name"] == BDDL
        for name in a["data"]:
            x, y = a["data"][name], b["data"][name]
            # the same pictures, segmentation and eye-in-hand view: replayed from the states alone
            for key in ("obs/agentview_image", "obs/agentview_segmentation", "obs/robot0_eye_in_hand_image"):
                assert np.array_equal(x[key][:], y[key][:]), key
            assert np.array_equal(x["actions"][:], y["actions"][:])
            # the state's own kinematics: robosuite's observation during play lags it by a substep
            assert np.allclose(x["obs/robot0_eef_pos"][:], y["obs/robot0_eef_pos"][:], atol=5e-3)
            # the predicates on the replayed states agree where everything rests (the play's
            # pauses); while an object is held its code is the last one seen, and where a contact
            # begins or ends the play's check (robosuite's contacts, a substep old) may differ
            a_gt, b_gt = x["gt/object_states"][:], y["gt/object_states"][:]
            rest = x["gt/skill"][:] == -1
            assert rest.sum() > 50 and (a_gt[rest] != b_gt[rest]).any(axis=1).mean() < 0.02
            assert (y["gt/skill"][:] == -1).all()  # the file does not say which sub-skill ran
    runs = {}
    for label, play in (("play", libero_play), ("imported", imported)):
        runs[label] = tmp_path / label
        assert main(["symbolize", str(play), "--objects", "bowl,pan,stove", "--out", str(runs[label]),
                     "--workers", "1", "--plot-episodes", "0"]) == 0

    a, b = (json.loads((runs[k] / "symbols" / "graph.json").read_text()) for k in ("play", "imported"))
    assert a["nodes"] == b["nodes"] and a["edges"] == b["edges"]
    # the same stable states, each found within a few frames (the proprioception's substep, above)
    assert [(k["episode"], k["node"]) for k in a["keyframes"]] == [(k["episode"], k["node"]) for k in b["keyframes"]]
    assert max(abs(k["t"] - j["t"]) for k, j in zip(a["keyframes"], b["keyframes"])) <= 3


def test_a_file_of_another_scene_or_model_is_refused_in_one_line(libero_play, tmp_path, capsys):
    from vis2plan.cli import main

    cases = {
        "another.hdf5": dict(bddl=BDDL.replace("KITCHEN_SCENE9_put_the_frying_pan_on_the_stove", "KITCHEN_SCENE3_turn_on_the_stove")),
        "narrow.hdf5": dict(state_cut=3),
        "moved.hdf5": dict(eef_offset=0.1),
    }
    expect = {"another.hdf5": "not of KITCHEN_SCENE9", "narrow.hdf5": "another scene or model",
              "moved.hdf5": "from where the file recorded it"}
    for name, kw in cases.items():
        source = write_libero_dataset(libero_play, tmp_path / name, **kw)
        out = tmp_path / (name + ".play.h5")
        assert main(["import", str(source), "--out", str(out), "--episodes", "1"]) == 2
        err = [ln for ln in capsys.readouterr().err.replace("\r", "\n").splitlines()
               if ln.strip() and not ln.startswith("import:")]
        assert len(err) == 1 and expect[name] in err[0], err
        assert not out.exists() and not list(tmp_path.glob(f".{out.name}.*"))
