"""benchmarks/common.py: a result names the play's recording options beside the training recipe."""

import json
import sys
from dataclasses import asdict
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

from sim import OperatorConfig  # noqa: E402

from common import play_recipe  # noqa: E402


def _play(path: Path, operator: dict | None) -> Path:
    with h5py.File(path, "w") as f:
        g = f.create_group("data")
        ep = g.create_group("demo_0")  # the least PlayData reads: one episode's images and actions
        ep.create_dataset("actions", data=np.zeros((2, 7), np.float32))
        ep.create_dataset("obs/agentview_image", data=np.zeros((2, 8, 8, 3), np.uint8))
        if operator is not None:
            g.attrs["env_args"] = json.dumps({"operator": operator, "world": "libero"})
    return path


def test_a_recording_away_from_the_defaults_is_part_of_the_recipe(tmp_path):
    assert play_recipe(_play(tmp_path / "plain.h5", asdict(OperatorConfig()))) == ""
    disturbed = asdict(OperatorConfig(perturb=0.01, fumble_prob=0.25))
    assert play_recipe(_play(tmp_path / "d.h5", disturbed)) == "play --fumbles 0.25 play --perturb 0.01"
    # a play that does not say how it was recorded (imported), or no file: nothing claimed
    assert play_recipe(_play(tmp_path / "imported.h5", None)) == ""
    assert play_recipe(tmp_path / "missing.h5") == ""
