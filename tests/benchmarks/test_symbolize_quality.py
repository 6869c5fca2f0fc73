"""symbolize_quality.py: a sweep over sizes records each seed's largest play set alone."""

import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
symbolize_quality = pytest.importorskip("symbolize_quality")


def test_a_smaller_set_is_the_first_episodes_of_the_largest(tmp_path, monkeypatch):
    recorded = []
    real = symbolize_quality.generate_play
    monkeypatch.setattr(symbolize_quality, "generate_play", lambda cfg, path: (recorded.append(cfg.episodes),
                                                                               real(cfg, path))[1])
    small = symbolize_quality.play_set(str(tmp_path), 1, 5, 0.25, 1, whole=2)
    assert recorded == [2]  # only the largest was recorded
    large = tmp_path / "play_e2_s5_f0.25.h5"
    assert Path(small).name == "play_e1_s5_f0.25.h5" and large.exists()
    with h5py.File(small, "r") as a, h5py.File(large, "r") as b:
        assert list(a["data"]) == ["demo_0"]
        assert np.array_equal(a["data/demo_0/actions"][()], b["data/demo_0/actions"][()])
        assert a["data"].attrs["total"] == b["data/demo_0"].attrs["num_samples"]
    assert symbolize_quality.play_set(str(tmp_path), 1, 5, 0.25, 1, whole=2) == small and recorded == [2]
