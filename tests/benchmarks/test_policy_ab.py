"""benchmarks/policy_ab.py: two recipes on the same trials, every seed shown, the paired difference;
trainings and their trials cached outside the work tree and reused, bad recipes refused in one line."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vis2plan.cli import main

pytestmark = pytest.mark.slow

SCRIPT = Path(__file__).parents[2] / "benchmarks" / "policy_ab.py"


def _ab(*args, cache, script=SCRIPT):
    env = {**os.environ, "VIS2PLAN_CACHE": str(cache), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True, env=env, timeout=1200)


def test_bad_recipes_are_one_line(tmp_path):
    for args, says in (((["--b", "--steps 0"]), "--b '--steps 0'"), ((["--b", "--head nope"]), "--head"),
                       ((["--b", "--seed 3"]), "the A/B's to set"), ((["--b", ""]), "the same recipe"),
                       ((["--b", "--steps 5", "--runs", str(tmp_path)]), "has no trained predictor"),
                       ((["--b", "--steps 5", "--device", "tpu"]), "--device: unknown device 'tpu'"),
                       ((["--b", "--device cpu"]), "the A/B's to set")):
        r = _ab(*args, cache=tmp_path / "cache")
        assert r.returncode != 0 and says in r.stderr, r.stderr
        assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "cache").exists()


def test_ab_pairs_seeds_and_reuses_the_cache(small_symbols, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(small_symbols, run, ignore=shutil.ignore_patterns("models"))
    assert main(["train", str(run), "--what", "predictor,reachability", "--steps", "100", "--threads", "1"]) == 0
    cache = tmp_path / "cache"
    common = ["--runs", str(run), "--seeds", "0,1", "--trials", "1", "--tasks", "turn_on_stove", "--workers", "1",
              "--threads", "1"]
    a = "--steps 10 --ensemble 1 --encoder end-to-end"
    b = "--steps 10 --ensemble 1 --encoder frozen --encoder-steps 10 --feature-views 1"
    r = _ab("--a", a, "--b", b, *common, "--json", str(tmp_path / "ab.json"), cache=cache)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.count("training seed") == 4 and "evaluating 4 policies" in r.stdout
    out = json.loads((tmp_path / "ab.json").read_text())
    assert [(p["seed"]) for p in out["pairs"]] == [0, 1] and out["b"] == b.split()
    s = out["summary"]["all pairs"]["short"]
    assert s["diff"] == pytest.approx(s["B"] - s["A"]) and "B - A" in r.stdout
    assert len(list((cache / "policies").iterdir())) == 4 and len(list((cache / "evals").iterdir())) == 4

    # a candidate against the cached baseline: only the candidate is trained and evaluated
    r2 = _ab("--a", a, "--b", "--steps 11 --ensemble 1 --encoder end-to-end", *common, cache=cache)
    assert r2.returncode == 0, r2.stderr[-2000:]
    assert r2.stdout.count("training seed") == 2 and "evaluating 2 policies (2 evaluated before)" in r2.stdout
    line = next(ln for ln in r.stdout.splitlines() if ln.strip().startswith("0") and "." in ln)
    assert line.split()[2] == next(ln for ln in r2.stdout.splitlines()
                                   if ln.strip().startswith("0") and "." in ln).split()[2]  # A's figure, reused

    # policy_seeds --recipe: the A/B's trainings and Vis2Plan-A*'s trials reused, only the direct row run
    r3 = _ab("--run", str(run), "--recipe", b, "--seeds", "0,1", "--trials", "1", "--tasks", "turn_on_stove",
             "--workers", "1", cache=cache, script=SCRIPT.with_name("policy_seeds.py"))
    assert r3.returncode == 0, r3.stderr[-2000:]
    assert " of --steps" not in r3.stdout and "evaluating 2 policies (2 evaluated before)" in r3.stdout
    b_short = [p["B"]["short"] for p in out["pairs"]]
    avg = next(ln for ln in r3.stdout.splitlines() if ln.startswith("short average")).split()[2:4]
    assert [float(v) for v in avg] == pytest.approx(b_short, abs=0.005)  # B's figures, reused
    assert "direct row on the same seeds" in r3.stdout
    assert len(list((cache / "policies").iterdir())) == 6 and len(list((cache / "evals").iterdir())) == 8
