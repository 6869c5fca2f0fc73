"""Shared set-up of the grounding benchmarks: a trained run on a play set no test uses.

``trained_run(path)`` reuses what ``path`` already holds (play data, symbols, models) and makes the
rest with the toolkit's own commands, so a second benchmark run costs nothing extra. The default run
is refused, not silently reused, when its play data has another number of episodes (one made by an
earlier version); a run passed with ``--run`` is used as it is.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from vis2plan.commands import run_command
from vis2plan.rundir import PLAY, RunDir, RunError

DEFAULT_RUN = "runs/bench-grounding"
#: play episodes of the benchmark run: long tasks need the rarely reached scenes more often than
#: 40 episodes show them (the measured figures are in docs/benchmarks.md)
BENCH_EPISODES = 120
#: the benchmark run of each world: (run, play episodes, play seed).  LIBERO's 120 episodes at
#: 20 Hz are 255 k frames (3.5 h of play; the kitchen's are 141 k at 10 Hz)
BENCH_RUNS = {"kitchen": (DEFAULT_RUN, BENCH_EPISODES, 9301),
              "libero": ("runs/bench-libero-grounding", 120, 9411)}


def default_run(world: str = "kitchen") -> str:
    return BENCH_RUNS[world][0]


def trained_run(path: str = DEFAULT_RUN, episodes: int | None = None, seed: int | None = None,
                world: str = "kitchen", policy: bool = True, workers: int = 2) -> RunDir:
    """The run at ``path``, what it lacks made (play data, symbols, C and R, and the policy unless
    ``policy`` is False; the play recorded by ``workers`` processes)."""
    default, n, s = BENCH_RUNS[world]
    episodes = n if episodes is None else episodes
    seed = s if seed is None else seed
    run = Path(path)
    play = run / PLAY
    if not play.exists():
        # a run directory before anything is in it: symbolize refuses a folder of other files
        RunDir(run, create=True).update_config("benchmark", {"play_episodes": episodes, "play_seed": seed,
                                                             "world": world})
        assert run_command("play", world=world, episodes=episodes, seed=seed, workers=workers, out=str(play)) == 0
    elif run == Path(default):
        from sim import PlayData

        with PlayData(play) as p:
            held = len(p)
        if held != episodes:
            raise SystemExit(f"{play} holds {held} play episodes, the benchmarks make it from {episodes}: "
                             f"remove {run} to make it again, or rename it and pass --run to use it as it is")
    rd = RunDir(run)
    if not rd.graph_path.exists():
        from sim import world_class

        objects = list(world_class(world).task_objects)
        assert run_command("symbolize", play=str(play), objects=objects, out=str(run)) == 0
    if not rd.model_path("reachability").exists() or not rd.model_path("predictor").exists():
        assert run_command("train", run=str(run), **({} if policy else {"what": ["predictor", "reachability"]})) == 0
    elif policy and not rd.model_path("policy").exists():
        assert run_command("train", run=str(run), what=["policy"]) == 0
    return rd


SHARED = ("play.h5", "symbols", "cache", "models/predictor.pt", "models/reachability.pt")


def policy_settings(run_path: Path) -> dict | None:
    """The settings the run's policy was trained with (None: no policy, or none recorded)."""
    run = RunDir(run_path)
    return run.config().get("train_policy") if run.model_path("policy").exists() else None


def recipe_of(settings: dict, world: str) -> str:
    """The ``vis2plan train`` options of the recipe a policy was trained with (its recorded
    ``settings``) where they differ from the defaults in ``world``: "" for the default recipe."""
    from dataclasses import fields

    from grounding.config import PolicyConfig
    from sim.world import world_settings

    defaults = PolicyConfig(**world_settings(world, "policy"))
    plain = PolicyConfig()  # what a setting recorded before it existed was
    names = {f.name for f in fields(PolicyConfig)}
    given = {k: settings.get(k, getattr(plain, k)) for k in RECIPE if k in names}
    return " ".join(f"{option_name(k)} {v:g}" if isinstance(v, float) else f"{option_name(k)} {v}"
                    for k, v in given.items() if v != getattr(defaults, k))


#: the operator's settings (``sim.OperatorConfig``) a recipe names when a play was recorded away from
#: their defaults, by their ``vis2plan play`` option
PLAY_OPTIONS = {"fumble_prob": "fumbles", "perturb": "perturb"}


def play_recipe(play_path: Path) -> str:
    """The ``vis2plan play`` options (of :data:`PLAY_OPTIONS`) a recording was made with away from
    their defaults, as ``play --perturb 0.01``; "" for the default play (or a file that does not say)."""
    from dataclasses import asdict

    from sim import OperatorConfig, PlayData

    try:
        with PlayData(play_path) as play:
            operator = play.env_args.get("operator", {})
    except (OSError, ValueError, TypeError):  # no file, not a play file (PlayDataError), bad JSON
        return ""
    plain = asdict(OperatorConfig())
    return " ".join(f"play --{option} {operator[k]:g}" for k, option in PLAY_OPTIONS.items()
                    if k in operator and operator[k] != plain[k])


def about(run: str, world: str) -> dict:
    """What a result says of the policy it measured: its world, the play it was trained on (the
    recording's seed and episodes), its training seed and its recipe (the play's options and the
    ``vis2plan train`` options away from the world's defaults, "" for the default recipe)."""
    rd = RunDir(run)
    settings = policy_settings(Path(run)) or {}
    play = rd.config().get("benchmark", {})  # a benchmark run's play: its recording's seed and size
    try:
        recorded = play_recipe(rd.play_path())
    except RunError:  # not symbolized yet: no play to ask
        recorded = ""
    recipe = " ".join(r for r in (recorded, recipe_of(settings, world)) if r)
    return {"world": world, "play_seed": play.get("play_seed"), "episodes": play.get("play_episodes"),
            "policy_seed": settings.get("seed"), "recipe": recipe}


def check_reused(run_path: Path, dirs: dict[int, Path]) -> None:
    """A seed's policy trained earlier is reused only if it was trained as the run's own policy was,
    but for the seed (the run's policy may have been retrained with other settings since)."""
    own = policy_settings(run_path)
    if own is None:
        return
    how = ("seed", "threads", "member_workers")  # how it was run, not what was trained

    def same(a: dict, b: dict) -> bool:
        return {k: v for k, v in a.items() if k not in how} == {k: v for k, v in b.items() if k not in how}
    graph = RunDir(run_path).graph_path
    for s, d in dirs.items():
        theirs = policy_settings(d)
        if d == run_path or theirs is None:
            continue
        if not same(own, theirs):
            raise SystemExit(f"{d} holds a policy trained with other settings than {run_path}'s: "
                             f"remove {d} to train it again")
        if graph.exists() and RunDir(d).model_path("policy").stat().st_mtime < graph.stat().st_mtime:
            raise SystemExit(f"{d} holds a policy older than {run_path}'s symbols: remove {d} to train it again")


def seed_run(run_path: Path, seed: int) -> Path:
    """RUN/policy-seeds/seed-S: links to everything of RUN but the policy."""
    return linked_run(run_path, run_path / "policy-seeds" / f"seed-{seed}")


def linked_run(run_path: Path, d: Path) -> Path:
    """A run folder ``d`` that links to everything of RUN but the policy (a copy of its settings)."""
    (d / "models").mkdir(parents=True, exist_ok=True)
    for name in SHARED:
        src, dst = run_path / name, d / name
        if src.exists() and not dst.exists() and not dst.is_symlink():
            dst.symlink_to(os.path.relpath(src, dst.parent))
    if not RunDir(d).config_path.exists():  # a copy: training records the seed's own settings in it
        shutil.copy(RunDir(run_path).config_path, RunDir(d).config_path)
    return d


#: the recipe's settings a seed's training takes from the run's own policy (selection by rollouts)
RECIPE = ("steps", "select", "select_trials", "select_tasks", "select_seed", "select_seeds", "ensemble", "member_workers",
          "encoder", "encoder_steps", "encoder_seed", "feature_views", "frozen_convs",
          "keyframe_goals", "cross_episode_goals", "still_chunks", "position_scale", "chunk", "execute", "crop_size", "action_space",
          "gripper_loss", "image_size")
#: the ``vis2plan train`` option of a recipe setting whose name differs from the field's
OPTION = {"crop_size": "close-up", "image_size": "policy-image-size"}


def option_name(setting: str) -> str:
    """The ``vis2plan train`` option that sets the recipe setting ``setting``."""
    return "--" + OPTION.get(setting, setting.replace("_", "-"))


def train_seed(job: tuple) -> tuple[int, int, float]:
    """Train the policy of seed ``s`` into run ``d`` with ``threads`` threads and the recipe's
    ``options`` (an executor's unit: ``vis2plan train`` in a process of its own, its log beside the
    policy); (seed, exit code, seconds)."""
    s, d, threads, options = job
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "vis2plan", "train", d, "--what", "policy", "--seed", str(s), "--threads", threads,
           *options]
    with open(Path(d) / "train.log", "w") as log:
        rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, env={**os.environ, "OMP_NUM_THREADS": threads}).returncode
    return s, rc, time.perf_counter() - t0


def train_seeds(dirs: dict[int, Path], workers: int, ray: str | None = None, recipe: dict | None = None) -> None:
    """Trains the policies that are missing, ``workers`` at a time (the cores shared among them),
    as units of local processes or of the Ray cluster ``ray`` (each seed's run on a shared path),
    with the ``recipe`` settings (:data:`RECIPE`) given."""
    from executor import make_executor

    threads = str(max(1, (os.cpu_count() or 1) // max(1, workers)))
    options = [f"{option_name(k)}={v}" for k, v in (recipe or {}).items() if k in RECIPE]
    todo = [(s, str(d), threads, options) for s, d in dirs.items() if not RunDir(d).model_path("policy").exists()]
    if not todo:
        return
    for s, d, *_ in todo:
        print(f"training the policy with seed {s} (log: {Path(d) / 'train.log'})", flush=True)
    with make_executor(workers, ray, local_workers=workers) as ex:
        for s, rc, dt in ex.map(train_seed, todo):
            if rc != 0:
                raise SystemExit(f"training the policy with seed {s} failed; see {dirs[s] / 'train.log'}")
            print(f"  seed {s} trained in {dt:.0f} s", flush=True)


def seed_runs(run_path: Path, seeds: list[int], workers: int, ray: str | None = None) -> dict[int, Path]:
    """Seed -> the run holding the policy trained with that seed (the run itself for its own
    policy's seed, else RUN/policy-seeds/seed-S), the missing ones trained first."""
    own = (policy_settings(run_path) or {}).get("seed")  # the run's own policy serves its seed
    dirs = {s: (run_path if s == own else seed_run(run_path, s)) for s in seeds}
    check_reused(run_path, dirs)
    train_seeds({s: d for s, d in dirs.items() if d != run_path}, workers, ray, policy_settings(run_path))
    return dirs


def add_trial_args(ap, results_note: str = "") -> None:
    """``--workers`` and ``--ray``, which every benchmark that runs trials takes alike."""
    ap.add_argument("--workers", type=int, default=None,
                    help="trials run in parallel: local processes (default 2), or with --ray the trials in flight "
                         "(default: the cluster's CPUs)" + results_note)
    ap.add_argument("--ray", nargs="?", const="auto", default=None, metavar="ADDRESS",
                    help="run the trials on a Ray cluster (HOST:PORT, auto or local; default $VIS2PLAN_RAY)")


def parse_seeds(text: str, what: str = "--seeds") -> list[int]:
    """Comma-separated training seeds (integers >= 0, duplicates dropped); SystemExit otherwise."""
    try:
        seeds = list(dict.fromkeys(int(s) for s in text.split(",")))
    except ValueError:
        seeds = []
    if not seeds or min(seeds) < 0:
        raise SystemExit(f"{what}: expected comma-separated integers >= 0, got {text!r}")
    return seeds


def node_ground_truth(graph, play) -> dict[str, tuple]:
    """Each node's ground-truth state combination: the most common one at its keyframes."""
    votes: dict[str, dict[tuple, int]] = {}
    for k in graph.keyframes:
        gt = tuple(play.ground_truth(k.episode).object_states[k.t])
        votes.setdefault(k.node, {}).setdefault(gt, 0)
        votes[k.node][gt] += 1
    return {n: max(v, key=v.get) for n, v in votes.items()}


def queries(graph, index, held_out: set[str], n: int, seed: int):
    """(start keyframe, goal node, horizon) from held-out episodes: 'short' goals differ from the
    start in one object, 'long' goals in two or more; every goal is reachable in the graph."""
    rng = np.random.default_rng(seed)
    starts = [k for k in graph.keyframes if k.episode in held_out]
    rng.shuffle(starts)
    out = {"short": [], "long": []}
    for k in starts:
        a = graph.node(k.node).state
        reach = index.reachable(index.index[k.node])
        for horizon in ("short", "long"):
            if len(out[horizon]) >= n:
                continue
            opts = []
            for j in reach:
                b = graph.nodes[j].state
                d = sum(a[o] != b[o] for o in a)
                if (horizon == "short" and d == 1) or (horizon == "long" and d >= 2):
                    opts.append(graph.nodes[j].id)
            if opts:
                out[horizon].append((k, opts[int(rng.integers(len(opts)))]))
        if all(len(v) >= n for v in out.values()):
            break
    return out


def environment_note() -> str:
    return f"{os.cpu_count()} CPU cores visible"


def _commit() -> str:
    """The code's commit, ``+dirty`` where the work tree had changes."""
    def git(*args):
        return subprocess.run(["git", *args], capture_output=True, text=True, cwd=Path(__file__).parent).stdout.strip()

    commit = git("rev-parse", "HEAD")
    return commit + "+dirty" if commit and git("status", "--porcelain", "--untracked-files=no") else commit


#: taken when a benchmark starts: the code it runs, not what the work tree holds when it ends
COMMIT = _commit()


def record(**figures) -> dict:
    """A benchmark's JSON (``--json FILE``): its figures with what made them: the command line, the
    machine, the date and the code's commit as the benchmark started (:data:`COMMIT`)."""
    import datetime
    import platform

    return {"command": [Path(sys.executable).name, *sys.argv], "commit": COMMIT,
            "date": datetime.date.today().isoformat(),
            "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "processor": _cpu_name()},
            **figures}


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor()


def write_json(path: str | None, data: dict) -> None:
    """``data`` as JSON in ``path`` (when given), whole or not at all."""
    if path:
        import json

        from vis2plan.rundir import atomic_write

        atomic_write(Path(path), json.dumps(data, indent=1))


def held_out_setup(run: RunDir):
    """``(graph, models, held-out episodes, frame store)`` of a trained run: the planning
    benchmarks query only episodes the reachability network never trained on."""
    from vis2plan.context import RunContext

    ctx = RunContext(run)
    models = ctx.models
    return ctx.graph, models, set(models.metrics["reachability"]["val_episodes"]), ctx.frame_store()


def write_sheet(path: Path, frames: list, every: int, cols: int = 8, first: tuple | None = None) -> Path:
    """A trial's kept frames (one every ``every`` steps) as a captioned contact sheet at ``path``;
    ``first``: an (image, caption) put before them (the goal image, say)."""
    from sim import contact_sheet
    from sim.preview import write_png

    caps = [f"t={(i + 1) * every}" for i in range(len(frames))]
    if first is not None:
        frames, caps = [first[0], *frames], [first[1], *caps]
    return write_png(path, contact_sheet(frames, caps, cols=cols, scale=1))
