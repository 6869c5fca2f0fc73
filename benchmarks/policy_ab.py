"""Policy recipe A against recipe B on the same trials: each seed's figure, the paired difference.

Each recipe is a string of ``vis2plan train`` settings (``--a ""`` is the default recipe). Both are
trained with every training seed (``--seeds``, >= 3) on the run of every play seed
(``--play-seeds``, >= 2 for a judgement), and Vis2Plan-A* with each policy runs the same trials
(success.py's: trial seed base 0, ``--trials`` per task). The table shows every (play seed,
training seed) pair's short- and long-horizon success for A and B and B - A, then the mean paired
difference and its standard error (the sd of the pairs' differences over the square root of their
number), per play seed and over all pairs; B is better where the mean difference exceeds its
standard error.

Everything expensive is cached outside the work tree (``$VIS2PLAN_CACHE``, default
``~/.cache/vis2plan``; see :mod:`vis2plan.cache`), named by a digest of what made it, so a stale
entry is never used:

- runs/: each play seed's run (play data, symbols, C and R; the digest covers the episodes, the play
  seed, the simulator's, the symbolizer's and C's and R's code and settings);
- policies/: each training (the digest covers the play file's and the graph's bytes, the recipe's
  settings, the seed, the code that trains the policy and torch's version);
- evals/: each policy's trials (the digest covers the training's, the trials and all the code).

A baseline is thus trained and evaluated once, and a candidate against it costs only its own
trainings and trials. ``--json FILE`` writes the figures with the command line, the settings, the
seeds, the machine and the code's commit.

    python benchmarks/policy_ab.py --a "" --b "--encoder end-to-end" [--play-seeds 9301,24601] [--seeds 0,1,2]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shlex
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from executor import make_executor
from vis2plan.cache import digest, entry, file_digest, source_digest, store
from vis2plan.context import RunContext
from vis2plan.rundir import RunDir

from common import BENCH_EPISODES, add_trial_args, linked_run, parse_seeds, record, train_seed, trained_run, write_json
from success import evaluate_table, row_settings

ROW = "vis2plan-astar"
#: settings the A/B sets itself (each training's seed and threads, what is trained)
OWN = ("run", "what", "seed", "threads", "device", "workers", "ray", "func", "command")
HORIZONS = ("short", "long")


def parse_recipe(text: str, flag: str) -> tuple[list[str], dict]:
    """A recipe's ``vis2plan train`` settings: (the argument list, every setting's value with the
    defaults filled in); SystemExit with one line when ``vis2plan train`` refuses them."""
    from vis2plan.cli import build_parser

    argv = shlex.split(text)
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            args = build_parser().parse_args(["train", "RUN", *argv])
    except SystemExit:
        lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
        raise SystemExit(f"{flag} {text!r}: {lines[-1] if lines else 'not vis2plan train settings'}") from None
    own = [a for a in argv if a.split("=")[0].lstrip("-").replace("-", "_") in OWN]
    if own:
        raise SystemExit(f"{flag} {text!r}: {own[0]} is the A/B's to set")
    values = {k: v for k, v in vars(args).items() if k not in OWN}
    return argv, values


def run_code() -> str:
    """What a play seed's run (play, symbols, C and R) is made by: their code and C's and R's settings."""
    from grounding.config import TrainConfig

    return digest([source_digest("sim", "symbolize", "grounding/data.py", "grounding/nets.py",
                                 "grounding/train.py", "vis2plan/commands/play.py",
                                 "vis2plan/commands/symbolize.py"), asdict(TrainConfig())])


def play_run(seed: int, episodes: int, workers: int = 2) -> Path:
    """The run of play seed ``seed`` (made in the cache where missing, its policy left out; the play
    recorded by ``workers`` processes, which the data do not depend on)."""
    path = entry("runs", f"kitchen-{seed}-{episodes}ep-{run_code()[:12]}")
    if not (path / "models" / "reachability.pt").exists():
        print(f"making the run of play seed {seed} ({episodes} episodes) in {path}", flush=True)
    trained_run(str(path), episodes=episodes, seed=seed, policy=False, workers=workers)
    return path


def policy_code() -> str:
    import torch

    return digest([source_digest("grounding", "sim", "vis2plan/context.py", "vis2plan/rundir.py",
                                 "vis2plan/commands/train.py", "vis2plan/selection.py"), torch.__version__])


def training(run: Path, recipe: dict, argv: list[str], seed: int, threads: int, code: str,
             device: str = "cpu") -> Path:
    """The cache entry of the policy of ``recipe`` with ``seed`` on ``run`` (trained where missing,
    on ``device``, which the weights depend on and the key therefore covers)."""
    key = digest({"play": file_digest(RunDir(run).play_path()), "graph": file_digest(run / "symbols" / "graph.json"),
                  "recipe": recipe, "seed": seed, "code": code, **({"device": device} if device != "cpu" else {})})
    out = entry("policies", key)
    if (out / "policy.pt").exists():
        return out
    work = linked_run(run, run / "policy-ab" / key)
    (work / "models" / "policy.pt").unlink(missing_ok=True)
    print(f"  training seed {seed} of {shlex.join(argv) or 'the default recipe'} on {run.name} "
          f"(log: {work / 'train.log'})", flush=True)
    s, rc, dt = train_seed((seed, str(work), str(threads), [*argv, *(["--device", device] if device != "cpu" else [])]))
    if rc != 0:
        raise SystemExit(f"training seed {seed} failed; see {work / 'train.log'}")
    metrics = json.loads((work / "models" / "metrics.json").read_text()).get("policy", {})
    print(f"    trained in {dt:.0f} s (the recipe's own time {metrics.get('train_s', float('nan')):.0f} s)", flush=True)
    return store("policies", key, {"policy.pt": work / "models" / "policy.pt", "train.log": work / "train.log",
                                   "metrics.json": json.dumps({**metrics, "command_s": dt}),
                                   "settings.json": json.dumps({"recipe": recipe, "argv": argv, "seed": seed})})


def evaluation_key(policy: Path, trials: int, tasks: str, code: str, row: str = ROW, goals: str = "stages") -> str:
    return digest({"policy": policy.name, "row": row, "trials": trials, "tasks": tasks, "trial_seed": 0, "code": code,
                   **({"goals": goals} if goals != "stages" else {})})


def eval_code() -> str:
    """What a policy's trials are made by: all the toolkit's code."""
    return source_digest("sim", "symbolize", "grounding", "planners", "pddl_out", "vis2plan")


def evaluate_cached(jobs: dict, trials: int, tasks_spec: str, workers: int | None, ray: str | None,
                    label=str, goals: str = "stages") -> dict:
    """key -> per-task rows of each job (key -> (run, the success table's row, a cached training
    folder)): read from the cache's evals/ where these trials of that policy ran before, else run
    (success.py's trials: trial seed base 0, ``trials`` per task of ``tasks_spec``, the goals given
    as ``goals`` says) and stored, each as it finishes."""
    code = eval_code()
    tasks = RunContext(next(iter(jobs.values()))[0]).tasks(tasks_spec)
    keys = {k: evaluation_key(pol, trials, tasks_spec, code, row, goals) for k, (_, row, pol) in jobs.items()}
    results, todo = {}, {}
    for k, (run, row, pol) in jobs.items():
        cached = entry("evals", keys[k]) / "tasks.json"
        if cached.exists():
            results[k] = json.loads(cached.read_text())
        else:
            todo[k] = (*row_settings(row, run, goals=goals), pol / "policy.pt")
    if todo:
        print(f"evaluating {len(todo)} policies ({len(results)} evaluated before), {trials} trials per task",
              flush=True)
        # One row at a time, each stored as it finishes: a batch cut short keeps what it ran.
        with make_executor(workers, ray, local_workers=2) as ex:
            for k, row in todo.items():
                per_task = evaluate_table({k: row}, tasks, trials, ex, label)[k]
                store("evals", keys[k], {"tasks.json": json.dumps(per_task)})
                results[k] = per_task
    return results


def _avg(per_task: list[dict], horizon: str) -> float:
    v = [r["success_rate"] for r in per_task if r["horizon"] == horizon]
    return float(np.mean(v)) if v else float("nan")


def _paired(d: np.ndarray) -> tuple[float, float]:
    """The mean of paired differences and its standard error (nan for one pair)."""
    return float(d.mean()), float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", default="", metavar="SETTINGS", help="recipe A: vis2plan train settings (default: none, "
                                                                "the default recipe)")
    ap.add_argument("--b", required=True, metavar="SETTINGS", help="recipe B: vis2plan train settings")
    ap.add_argument("--play-seeds", default="9301,24601",
                    help="play seeds whose runs both recipes train on (default 9301,24601: the development "
                         "run's and the held-out one's)")
    ap.add_argument("--runs", default=None, metavar="RUN,RUN,...",
                    help="trained runs (play data, symbols, C and R) to use instead of --play-seeds' runs")
    ap.add_argument("--episodes", type=int, default=BENCH_EPISODES,
                    help=f"play episodes of each run (default {BENCH_EPISODES})")
    ap.add_argument("--seeds", default="0,1,2", help="training seeds of both recipes (default 0,1,2)")
    ap.add_argument("--trials", type=int, default=20, help="trials per task (default 20, as success.py)")
    ap.add_argument("--tasks", default="short,long", help="short, long or task names (default short,long)")
    add_trial_args(ap)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                    help="torch threads of each training (default: the machine's cores)")
    ap.add_argument("--device", default="cpu",
                    help="where the policies train (default cpu; cuda on a machine with a GPU: with --workers 16 "
                         "a whole A/B in one call there, the trials on the CPU's cores)")
    ap.add_argument("--json", default=None, metavar="FILE", help="write the figures and the settings as JSON")
    args = ap.parse_args()
    if args.trials < 1 or args.episodes < 1 or args.threads < 1:
        ap.error("--trials, --episodes and --threads must be at least 1")
    from grounding.policy.training import check_device

    try:
        check_device(args.device)
    except ValueError as e:
        raise SystemExit(f"--device: {e}") from None
    argv_a, recipe_a = parse_recipe(args.a, "--a")
    argv_b, recipe_b = parse_recipe(args.b, "--b")
    if recipe_a == recipe_b:
        raise SystemExit("--a and --b are the same recipe")
    seeds = parse_seeds(args.seeds)
    t0 = time.perf_counter()
    if args.runs:  # named by their play seed where they record one, else by their place in the list
        runs = {}
        for i, r in enumerate(args.runs.split(",")):
            ctx = RunContext(r)  # a one-line error for a folder that is not a run
            for m in ("predictor", "reachability"):
                if not ctx.run.model_path(m).exists():
                    raise SystemExit(f"{r} has no trained {m}: vis2plan train {r} --what predictor,reachability")
            runs[int(ctx.run.config().get("benchmark", {}).get("play_seed", i))] = Path(r)
        play_seeds = list(runs)
    else:
        play_seeds = parse_seeds(args.play_seeds, "--play-seeds")
        runs = {p: play_run(p, args.episodes, args.workers or 2) for p in play_seeds}
    pcode = policy_code()
    recipes = {"A": (argv_a, recipe_a), "B": (argv_b, recipe_b)}
    policies = {(p, r, s): training(runs[p], rec, argv, s, args.threads, pcode, args.device)
                for p in play_seeds for r, (argv, rec) in recipes.items() for s in seeds}
    results = evaluate_cached({k: (runs[k[0]], ROW, pol) for k, pol in policies.items()}, args.trials, args.tasks,
                              args.workers, args.ray, lambda k: f"play {k[0]} {k[1]} seed {k[2]}")

    avg = {k: {h: _avg(v, h) for h in HORIZONS} for k, v in results.items()}
    train_s = {k: json.loads((pol / "metrics.json").read_text()).get("train_s") for k, pol in policies.items()}
    print(f"\nA: {shlex.join(argv_a) or '(the default recipe)'}\nB: {shlex.join(argv_b) or '(the default recipe)'}")
    print(f"Vis2Plan-A* success, {args.trials} trials per task, the same trials for both:")
    print(f"{'play':>6s} {'seed':>5s}" + "".join(f"{h + ' A':>9s}{h + ' B':>9s}{'B - A':>8s}" for h in HORIZONS)
          + f"{'train s A':>11s}{'B':>7s}")
    pairs = [(p, s) for p in play_seeds for s in seeds]
    for p, s in pairs:
        a, b = avg[p, "A", s], avg[p, "B", s]
        print(f"{p:>6d} {s:>5d}" + "".join(f"{a[h]:>9.2f}{b[h]:>9.2f}{b[h] - a[h]:>+8.2f}" for h in HORIZONS)
              + f"{train_s[p, 'A', s] or float('nan'):>11.0f}{train_s[p, 'B', s] or float('nan'):>7.0f}")
    summary = {}
    for scope, sel in [(f"play {p}", [(p, s) for s in seeds]) for p in play_seeds] + [("all pairs", pairs)]:
        parts = []
        for h in HORIZONS:
            a = np.array([avg[p, "A", s][h] for p, s in sel])
            b = np.array([avg[p, "B", s][h] for p, s in sel])
            mean, se = _paired(b - a)
            summary.setdefault(scope, {})[h] = {"A": float(a.mean()), "B": float(b.mean()), "diff": mean, "se": se}
            verdict = ("B better" if mean > se else "A better" if -mean > se else "no evidence") if se == se else ""
            parts.append(f"{h} A {a.mean():.3f} B {b.mean():.3f}, B - A {mean:+.3f} (se {se:.3f}) {verdict}")
        print(f"  {scope:10s}: " + "; ".join(parts))
    print(f"({time.perf_counter() - t0:.0f} s)")
    write_json(args.json, record(
        benchmark="policy_ab", a=argv_a, b=argv_b, seeds=seeds, play_seeds=play_seeds, episodes=args.episodes,
        trials=args.trials, tasks=args.tasks, device=args.device,
        pairs=[{"play_seed": p, "seed": s, "A": avg[p, "A", s], "B": avg[p, "B", s],
                "train_s": {"A": train_s[p, "A", s], "B": train_s[p, "B", s]}} for p, s in pairs],
        summary=summary))


if __name__ == "__main__":
    from vis2plan.rundir import RunError

    try:
        main()
    except RunError as e:
        raise SystemExit(f"error: {e}") from None
