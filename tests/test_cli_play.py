import subprocess
import sys

import pytest

from sim import PlayData


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "vis2plan.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("args, needle", [
    (["play", "--episodes", "-2"], "--episodes: must be at least 1"),
    (["play", "--episodes", "x"], "expected a whole number"),
    (["play", "--bogus"], "unrecognized arguments: --bogus"),
    (["play", "--skills", "9-3"], "MIN-MAX"),
    (["play", "--fumbles", "1.5"], "--fumbles: must be between 0 and 1"),
    (["play", "--perturb", "-0.01"], "--perturb"),
    (["play", "--out", "/nonexistent-dir/p.h5"], "directory /nonexistent-dir does not exist"),
    (["play", "--episodes", "2", "--preview", "p.png", "--preview-episode", "5"], "not among the 2 episodes"),
    (["play", "--out", "/etc/hostname/p.h5"], "/etc/hostname is not a directory"),
    (["play", "--out", "."], "it is a directory"),
])
def test_bad_arguments_give_one_line(args, needle, tmp_path):
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], r.stderr
    assert list(tmp_path.iterdir()) == []


def test_unwritable_directory(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        import os
        if os.access(locked, os.W_OK):  # running as root: permissions do not bind
            pytest.skip("the test user can write everywhere")
        r = run("play", "--out", str(locked / "p.h5"))
        assert r.returncode == 2 and "not writable" in r.stderr
    finally:
        locked.chmod(0o700)


def test_play_writes_dataset_and_preview(tmp_path):
    r = run("play", "--episodes", "1", "--seed", "4", "--skills", "1-1", "--out", "p.h5",
            "--preview", "prev.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "1 episodes" in r.stdout
    with PlayData(tmp_path / "p.h5") as play:
        assert len(play) == 1
    assert (tmp_path / "prev.png").stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.h5", "prev.png"]
