"""LIBERO play made once for the LIBERO tests (they run in .venv-libero: ``make test``)."""

from __future__ import annotations

import pytest

from sim.libero import scene


@pytest.fixture(scope="session")
def libero_play(tmp_path_factory):
    """`vis2plan play --world libero`: two episodes of three sub-skills (two workers)."""
    if not scene.available():
        pytest.skip("LIBERO is not installed here (make install-libero)")
    from vis2plan.cli import main

    play = tmp_path_factory.mktemp("libero") / "play.h5"
    assert main(["play", "--world", "libero", "--episodes", "2", "--skills", "3-3", "--seed", "3",
                 "--workers", "2", "--out", str(play)]) == 0
    return play
