"""Files written whole or not at all (sim.files), as the run directory and the play data use them."""

import os
import subprocess
import sys

import numpy as np
import pytest

from sim.files import clean_stale_temps, replacing, temp_beside, umask_mode


def test_replacing_writes_whole_with_the_usual_mode(tmp_path):
    path = tmp_path / "a.npz"
    with replacing(path) as tmp:
        assert tmp.name.endswith(".tmp.npz") and tmp.parent == tmp_path
        np.savez(tmp, x=np.arange(3))
    assert np.load(path)["x"].tolist() == [0, 1, 2]
    assert (path.stat().st_mode & 0o777) == umask_mode()  # not mkstemp's 0600
    assert [p.name for p in tmp_path.iterdir()] == ["a.npz"]


def test_replacing_keeps_the_old_file_when_the_block_fails(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with replacing(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_temporary_names_are_unique_and_only_a_dead_writers_are_cleaned(tmp_path):
    path = tmp_path / "play.h5"
    a, b = temp_beside(path), temp_beside(path)
    assert a != b and a.exists() and b.exists()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True).stdout.strip()
    stale = tmp_path / f".play.h5.{dead}.x1.tmp"
    stale.write_bytes(b"")
    assert clean_stale_temps(path) == [stale]  # this process's own temporary files are kept
    assert a.exists() and b.exists() and os.getpid() != int(dead)
