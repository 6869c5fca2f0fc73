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


def test_local_workers_die_with_the_command_that_started_them(tmp_path):
    """Issue 49 item 10: after a SIGKILL of the command its workers ran their units on to the end."""
    import signal
    import subprocess

    here = str(Path(__file__).parent)
    driver = subprocess.Popen([sys.executable, "-c",
                               f"import sys; sys.path.insert(0, {here!r})\nimport units\n"
                               "from executor import LocalExecutor\n"
                               f"with LocalExecutor(2) as ex:\n    list(ex.map(units.sleepy, [{str(tmp_path)!r}] * 2))\n"],
                              stderr=subprocess.DEVNULL)  # the killed driver's resource tracker warns
    try:
        deadline = time.time() + 60
        while len(list(tmp_path.glob("*.pid"))) < 2 and time.time() < deadline:
            time.sleep(0.1)
        pids = [int(p.stem) for p in tmp_path.glob("*.pid")]
        assert len(pids) == 2
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()

    def alive(pid):
        try:
            return not open(f"/proc/{pid}/stat").read().split(") ")[1].startswith("Z")  # a zombie is gone
        except (FileNotFoundError, ProcessLookupError):
            return False

    deadline = time.time() + 10
    while any(alive(p) for p in pids) and time.time() < deadline:
        time.sleep(0.1)
    assert not any(alive(p) for p in pids)


def test_a_worker_whose_init_fails_is_an_error_of_the_map_not_a_hang():
    """A pool replaces a worker that dies starting, forever: the map hung with hundreds of
    tracebacks. Now each unit raises the init's own error, so the command says it in one line."""
    import subprocess

    here = str(Path(__file__).parent)
    code = (f"import sys; sys.path.insert(0, {here!r})\nimport units\nfrom executor import LocalExecutor\n"
            "if __name__ == '__main__':\n    with LocalExecutor(2) as ex:\n        try:\n"
            "            list(ex.map(units.unit, range(4), units.bad_init, ('t',)))\n"
            "        except ValueError as e:\n            print('raised', e)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "raised the worker cannot start (t)" in r.stdout, r.stderr[-500:]
    assert "Traceback" not in r.stderr


def test_workers_exit_cleanly_so_nothing_leaks_at_exit():
    """Issue 49 item 10: "leaked semaphore objects" at the exit of the demo and the benchmarks. A
    pool's workers were terminated, so a lock one of them made (tqdm's, at its first bar) was never
    unlinked; they now exit on their own once the map is done."""
    import subprocess

    here = str(Path(__file__).parent)
    code = (f"import sys; sys.path.insert(0, {here!r})\nimport units\nfrom executor import LocalExecutor\n"
            "if __name__ == '__main__':\n    with LocalExecutor(2) as ex:\n"
            "        print(list(ex.map(units.locking, range(8))))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == str(list(range(8)))
    assert "leaked" not in r.stderr and "Warning" not in r.stderr, r.stderr[-500:]
