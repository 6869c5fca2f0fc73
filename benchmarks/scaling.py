"""Throughput of the executor's backends: play frames/s and closed-loop trials/min with 1 and 2
workers on local processes and on Ray, in one run, and whether every backend wrote the same bytes.

Play: ``--episodes`` kitchen episodes (seed ``--seed``). Eval: Vis2Plan-A* with the learned policy
on a small run this script trains once (runs/bench-scaling: 6 episodes, a short training; its
success is not the point, the trials' cost is), ``--trials`` trials of each of two short tasks
(success.py runs 20 of each of nine).
Ray is a cluster of one node on this machine (``ray start --head``, as many CPUs as the most
workers asked for), started before the timings as a user's cluster would be; each measurement
connects to it afresh, as a command does (``--ray ADDRESS``: a running cluster instead). Every
measurement is end to end, as the command would run it: worker processes started, the simulator or
the run's models loaded in each. Two figures per measurement: **throughput**, the rate once the
workers run (from the w-th unit back, w the workers, to the last: what a long run, the reason to
use a cluster, gets), on which the targets are judged (2 cores: 2 workers >= 1.7 x one, Ray within 15 % of local
processes); and **end to end**, the whole command's rate, which adds the fixed cost of starting it
(processes, imports, models: seconds, printed as when the first unit came back; one local worker
runs in this process, which has paid for all of it already).

Every configuration is measured ``--repeats`` times, in alternating order, and judged by its
median (this 2-core VM's own speed drifts: one worker's play ran at 219-376 frames/s on the same
code); each pass's ratios are printed too. Each pass first measures the machine's own ceiling
(two processes against one on pure CPU work), the baseline that says what 2 workers could give
here at best.

    python benchmarks/scaling.py [--episodes 24] [--trials 20] [--workers 1,2] [--repeats 3] [--ray ADDRESS]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import tempfile
import time
from contextlib import nullcontext
from pathlib import Path

import numpy as np

from executor import make_executor
from executor.cluster import LocalCluster
from sim import OperatorConfig, PlayConfig, generate_play
from vis2plan.commands import run_command
from vis2plan.context import RunContext
from vis2plan.rundir import PLAY, RunDir
from vis2plan.trials import evaluate_run

RUN = Path("runs/bench-scaling")
TASKS = "turn_on_stove,bowl_on_shelf"


def small_run() -> Path:
    """A small trained kitchen run (made once)."""
    run = RunDir(RUN, create=True)
    if not (RUN / PLAY).exists():
        assert run_command("play", episodes=6, seed=9501, workers=2, out=str(RUN / PLAY)) == 0
    if not run.graph_path.exists():
        assert run_command("symbolize", play=str(RUN / PLAY), objects=["bowl", "pan", "stove"], out=str(RUN)) == 0
    if not run.model_path("reachability").exists():
        assert run_command("train", run=str(RUN), what=["predictor", "reachability"], steps=400) == 0
    if not run.model_path("policy").exists():
        assert run_command("train", run=str(RUN), what=["policy"], steps=300, encoder_steps=300) == 0
    return RUN


def _spin(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i % 7
    return s


def ceiling(n: int = 40_000_000) -> float:
    """What this machine gives two processes over one on pure CPU work (no memory traffic, no
    I/O, workers started beforehand): the most any backend can reach here, the baseline of the run.
    On a VM whose two vCPUs share a physical core, or a busy host, it is well under 2."""
    import multiprocessing as mp

    t = time.perf_counter()
    _spin(n)
    one = time.perf_counter() - t
    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [1000, 1000])
        t = time.perf_counter()
        pool.map(_spin, [n, n])
        two = time.perf_counter() - t
    return 2 * one / two


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=24, help="play episodes per measurement (default 24)")
    ap.add_argument("--seed", type=int, default=9601, help="play seed (default 9601)")
    ap.add_argument("--trials", type=int, default=20,
                    help="trials per task per measurement (default 20, as success.py; two tasks)")
    ap.add_argument("--workers", default="1,2", help="worker counts to measure (default 1,2)")
    ap.add_argument("--repeats", type=int, default=3,
                    help="passes over every backend and worker count, in alternating order; figures are the "
                         "median over passes (default 3: one pass is at the mercy of a shared machine's moods)")
    ap.add_argument("--ray", default=None, metavar="ADDRESS",
                    help="the Ray backend's cluster, HOST:PORT or auto (default: one started here for the run)")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error(f"--repeats must be at least 1, not {args.repeats}")
    try:
        counts = [int(w) for w in args.workers.split(",")]
    except ValueError:
        ap.error(f"--workers: expected comma-separated worker counts, got {args.workers!r}")
    if min(counts) < 1:
        ap.error(f"--workers: counts must be at least 1, got {args.workers!r}")
    if args.episodes <= max(counts) or 2 * args.trials <= max(counts):  # a rate once every worker runs
        ap.error(f"--episodes and 2 x --trials must exceed the most workers measured ({max(counts)})")
    run = small_run()
    ctx = RunContext(run)
    tasks = ctx.tasks(TASKS)
    cfg = ctx.eval_config(trials=args.trials)
    play_cfg = PlayConfig(episodes=args.episodes, seed=args.seed, operator=OperatorConfig(min_skills=5, max_skills=8))
    n_trials = len(tasks) * args.trials
    configs = [(b, w) for b in ("local", "ray") for w in counts]

    got: dict = {c: [] for c in configs}  # (backend, workers) -> per pass (frames/s, trials/min), end to end
    steady: dict = {c: [] for c in configs}  # the same once the workers run: from the w-th unit back to the last
    digests = {"play": set(), "eval": set()}
    ceilings: list[float] = []
    with tempfile.TemporaryDirectory() as tmp, \
            (nullcontext() if args.ray else LocalCluster(nodes=1, cpus=max(counts))) as cluster:
        address = args.ray or cluster.address
        for rep in range(args.repeats):
            ceilings.append(ceiling())
            print(f"pass {rep + 1}: this machine gives 2 processes {ceilings[-1]:.2f}x one on pure CPU work", flush=True)
            # alternating order: a machine that slows down or speeds up over the run does not
            # favour the configurations measured first
            for backend, w in (configs if rep % 2 == 0 else configs[::-1]):
                where = None if backend == "local" else address
                out = Path(tmp) / "play.h5"
                back, sizes = [], []  # when each unit came back; each episode's frames
                t0 = time.perf_counter()  # each a command of its own: a fresh pool, or a fresh Ray job
                with make_executor(w, where) as ex:
                    summary = generate_play(play_cfg, out, lambda _, n: (back.append(time.perf_counter() - t0),
                                                                         sizes.append(n)), executor=ex)
                play_s = time.perf_counter() - t0
                digests["play"].add(hashlib.sha1(out.read_bytes()).hexdigest())
                out.unlink()
                trials_back = []
                t0 = time.perf_counter()
                with make_executor(w, where) as ex:
                    res = evaluate_run(run, cfg, tasks, ex, lambda *_: trials_back.append(time.perf_counter() - t0),
                                       keep_rollout=False, goal_cache=ctx.run.goal_cache)
                eval_s = time.perf_counter() - t0
                for r in res["tasks"]:
                    r.pop("median_plan_ms")  # a timing
                digests["eval"].add(hashlib.sha1(json.dumps(res["tasks"], sort_keys=True).encode()).hexdigest())
                fps, tpm = summary["frames"] / play_s, 60 * n_trials / eval_s
                got[backend, w].append((fps, tpm))
                # from the w-th unit back (every worker has started: the first w ran side by side)
                steady[backend, w].append((sum(sizes[w:]) / (back[-1] - back[w - 1]),
                                           60 * (len(trials_back) - w) / (trials_back[-1] - trials_back[w - 1])))
                sp, se = steady[backend, w][-1]
                print(f"pass {rep + 1} {backend:5s} {w} workers: play {sp:6.0f} frames/s, end to end {fps:4.0f} "
                      f"({summary['frames']} frames, {play_s:.1f} s, the first episode back at {back[0]:.1f} s)   "
                      f"eval {se:5.1f} trials/min, end to end {tpm:5.1f} ({eval_s:.1f} s, the first trial back "
                      f"at {trials_back[0]:.1f} s)", flush=True)
    top = float(np.median(ceilings))
    print(f"\nthis machine's ceiling, 2 processes / 1 on pure CPU work: {top:.2f}x (each pass: "
          f"{'  '.join(f'{c:.2f}' for c in ceilings)})")
    for title, figures in (("throughput, once the workers run (the targets)", steady),
                           ("end to end, the fixed cost of starting a command included", got)):
        report(title, figures, configs, counts, top, args.repeats)
    print(f"artifacts identical on every backend, worker count and pass: play {len(digests['play']) == 1}, "
          f"eval {len(digests['eval']) == 1}")


def report(title: str, got: dict, configs: list, counts: list[int], top: float, repeats: int) -> None:
    """The medians over passes of one kind of figure, the ratios and Ray's overhead."""
    med = {c: tuple(float(np.median([v[k] for v in got[c]])) for k in (0, 1)) for c in configs}
    print(f"\n{title}: median over {repeats} passes\n{'backend':8s}{'workers':>8s}{'play frames/s':>15s}"
          f"{'eval trials/min':>17s}")
    for (b, w), (p, e) in med.items():
        print(f"{b:8s}{w:>8d}{p:>15.0f}{e:>17.1f}")
    lo, hi = min(counts), max(counts)
    if lo != hi:
        for b in ("local", "ray"):
            each = "  ".join(f"{x[0] / y[0]:.2f}/{x[1] / y[1]:.2f}" for x, y in zip(got[b, hi], got[b, lo]))
            play, ev = med[b, hi][0] / med[b, lo][0], med[b, hi][1] / med[b, lo][1]
            print(f"{b}: {hi} workers / {lo}: play {play:.2f}x, eval {ev:.2f}x (target >= 1.7x; "
                  f"of the machine's ceiling: play {play / top:.0%}, eval {ev / top:.0%}; "
                  f"each pass, play/eval: {each})")
    for w in counts:
        print(f"{w} workers, Ray's overhead versus local processes: play "
              f"{100 * (1 - med['ray', w][0] / med['local', w][0]):+.1f} %, eval "
              f"{100 * (1 - med['ray', w][1] / med['local', w][1]):+.1f} % (target <= 15 %)")


if __name__ == "__main__":
    main()
