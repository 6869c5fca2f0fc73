"""The executor seam: local processes keep the jobs' order, build init once per process, raise a
unit's own error; bad backends are one-line errors."""

import sys
import time
from pathlib import Path

import pytest

from executor import ExecutorError, LocalExecutor, make_executor
from vis2plan.cli import main

sys.path.insert(0, str(Path(__file__).parent))  # spawned processes inherit it
import units  # noqa: E402


@pytest.mark.parametrize("workers", [1, 2])
def test_local_order_init_and_errors(workers):
    units._STATE.clear()
    with LocalExecutor(workers) as ex:
        out = list(ex.map(units.unit, range(12), units.init, ("t",)))
        assert [o[0] for o in out] == list(range(12))
        assert {o[1] for o in out} == {"t"}
        assert {o[3] for o in out} == {1}  # init once in every process
        assert (len({o[2] for o in out}) == 1) == (workers == 1)
        assert ex.runs_here(12) == (workers == 1) and ex.runs_here(1)
        with pytest.raises(ValueError, match="a bad job"):
            list(ex.map(units.unit, [1, "bad", 2], units.init, ("t",)))


def test_local_is_the_default(monkeypatch):
    monkeypatch.delenv("VIS2PLAN_RAY", raising=False)
    ex = make_executor(3)
    assert isinstance(ex, LocalExecutor) and ex.workers == 3
    with pytest.raises(ExecutorError, match="at least 1"):
        LocalExecutor(0)


def test_ray_missing_is_one_line(monkeypatch):
    import executor.ray_backend as rb

    monkeypatch.setattr(rb, "ray", None)
    with pytest.raises(ExecutorError, match="Ray is not installed"):
        make_executor(1, "auto")


def test_bad_addresses_are_one_line(tmp_path, capsys, monkeypatch):
    pytest.importorskip("ray")
    from executor.ray_backend import RayExecutor

    with pytest.raises(ExecutorError, match="expected HOST:PORT"):
        RayExecutor("nowhere")
    t0 = time.perf_counter()
    with pytest.raises(ExecutorError, match="cannot reach a Ray cluster at 127.0.0.1:1"):
        RayExecutor("127.0.0.1:1")
    assert time.perf_counter() - t0 < 10
    # the command line: one line, no output written; the environment variable is read too
    out = tmp_path / "p.h5"
    assert main(["play", "--episodes", "1", "--out", str(out), "--ray", "127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot reach a Ray cluster" in err[0] and not out.exists()
    monkeypatch.setenv("VIS2PLAN_RAY", "127.0.0.1:1")
    assert main(["play", "--episodes", "1", "--out", str(out)]) == 2
    assert "cannot reach a Ray cluster" in capsys.readouterr().err and not out.exists()
