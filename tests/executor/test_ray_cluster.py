"""The Ray backend on a real two-node cluster: the same artifacts as local processes (play,
symbolize, eval), and a node killed in the middle of a play run costs nothing but time."""

import hashlib
import json
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")

from executor import make_executor  # noqa: E402
from sim import OperatorConfig, PlayConfig, generate_play  # noqa: E402
from vis2plan.cli import main  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
import units  # noqa: E402

pytestmark = pytest.mark.slow


def digest(path: Path) -> str:
    return hashlib.sha1(Path(path).read_bytes()).hexdigest()


def test_units_on_the_cluster(ray_cluster):
    with make_executor(2, ray_cluster.address) as ex:
        assert ex.workers == 2
        out = list(ex.map(units.unit, range(8), units.init, ("r",)))
        assert [o[0] for o in out] == list(range(8)) and {o[1] for o in out} == {"r"}
        assert {o[3] for o in out} == {1}  # the init once in every worker process
        with pytest.raises(ValueError, match="a bad job"):  # the unit's own error, as itself
            list(ex.map(units.unit, [1, "bad"], units.init, ("r",)))
        # a unit's thread pools as in a local process (Ray alone would give a 1-CPU task one thread)
        on_ray = list(ex.map(units.threads, range(2)))
    with make_executor(2) as ex:
        local = list(ex.map(units.threads, range(2)))
    assert {n for _, pools in on_ray for n in pools} == {n for _, pools in local for n in pools}
    with make_executor(None, ray_cluster.address) as ex:
        assert ex.workers == 2  # by default: the cluster's CPUs


def test_play_symbolize_eval_identical_to_local(ray_cluster, tmp_path, capsys):
    ray = ["--ray", ray_cluster.address]
    play = {}
    for name, how in (("local", ["--workers", "1"]), ("ray", ray)):
        play[name] = tmp_path / f"play-{name}.h5"
        assert main(["play", "--episodes", "4", "--seed", "31", "--skills", "4-4", "--out", str(play[name]),
                     *how]) == 0
    assert digest(play["local"]) == digest(play["ray"])

    runs = {}
    for name, how in (("local", ["--workers", "1"]), ("ray", ray)):
        runs[name] = tmp_path / f"run-{name}"
        assert main(["symbolize", str(play["local"]), "--objects", "bowl,pan,stove", "--out", str(runs[name]),
                     "--plot-episodes", "1", *how]) == 0
    files = sorted(p.relative_to(runs["local"] / "symbols") for p in (runs["local"] / "symbols").rglob("*")
                   if p.is_file())
    assert {"graph.json", "frames.npz", "labeler.npz"} <= {str(f) for f in files}
    for f in files:
        assert digest(runs["local"] / "symbols" / f) == digest(runs["ray"] / "symbols" / f), f

    run = str(runs["local"])
    assert main(["train", run, "--what", "predictor,reachability", "--steps", "200", "--batch", "128"]) == 0
    assert main(["train", run, "--what", "policy", "--steps", "40", "--encoder-steps", "20"]) == 0
    capsys.readouterr()
    results = {}
    for name, how in (("local", ["--workers", "1"]), ("ray", ray)):
        assert main(["eval", run, "--tasks", "turn_on_stove,bowl_on_shelf", "--trials", "2", "--json", *how]) == 0
        res = json.loads(capsys.readouterr().out)
        for row in res["tasks"]:
            row.pop("median_plan_ms")  # a timing: the one figure that is not a function of the seeds
        results[name] = res
    assert results["local"] == results["ray"]
    assert [r["trials"] for r in results["ray"]["tasks"]] == [2, 2]


def test_a_node_killed_mid_play_costs_only_its_units(ray_cluster, tmp_path):
    cfg = PlayConfig(episodes=6, seed=41, operator=OperatorConfig(min_skills=3, max_skills=3))
    generate_play(cfg, tmp_path / "local.h5")
    killed, timers = [], []

    def progress(done, frames):
        if done == 1:  # half a second on, the next unit is sent too: each node has one in flight
            timers.append(threading.Timer(0.5, lambda: killed.append(ray_cluster.kill_node(0))))
            timers[0].start()

    with make_executor(2, ray_cluster.address) as ex:
        generate_play(cfg, tmp_path / "ray.h5", progress, executor=ex)
    timers[0].join()
    assert killed == [1]
    assert digest(tmp_path / "local.h5") == digest(tmp_path / "ray.h5")
    # the node is really gone (the cluster notices by missed health checks, within seconds)
    deadline = time.time() + 90
    while ray_cluster.alive() > 1 and time.time() < deadline:
        time.sleep(1)
    assert ray_cluster.alive() == 1
