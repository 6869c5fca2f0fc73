"""What the commands share: argument types, the goal/initial-state options, tables."""

from __future__ import annotations

import argparse


def _whole(text: str, least: int, rule: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < least:
        raise argparse.ArgumentTypeError(f"{rule}, got {v}")
    return v


def positive_int(text: str) -> int:
    return _whole(text, 1, "must be at least 1")


def probability(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number between 0 and 1, got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, got {v:g}")
    return v


def nonneg_int(text: str) -> int:
    return _whole(text, 0, "must not be negative")


def nonneg_float(text: str) -> float:
    """A finite number >= 0."""
    v = number(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {v:g}")
    return v


def timeout(text: str) -> float:
    from planners.request import PlannerError, check_timeout

    try:
        return check_timeout(text)
    except PlannerError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def number(text: str) -> float:
    """A finite number (range checks are the configs' own, so library callers get them too)."""
    import math

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def planner_list(text: str) -> list[str]:
    from planners.request import split_planners

    names = split_planners(text)
    if not names:
        raise argparse.ArgumentTypeError("expected comma-separated planners, e.g. astar,fast-downward")
    return names


def int_range(text: str) -> tuple[int, int]:
    parts = text.split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) in (1, 2) else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or lo < 1 or hi < lo:
        raise argparse.ArgumentTypeError(f"expected MIN-MAX with 1 <= MIN <= MAX, got {text!r}")
    return lo, hi


def name_list(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("expected comma-separated names, e.g. bowl,pan,stove")
    return names


def add_state_args(p, goal_required: bool = True) -> None:
    g = p.add_mutually_exclusive_group(required=goal_required)
    g.add_argument("--goal", help='goal expression, e.g. "bowl=s2 & stove=s1" or "bowl is on_stove and stove is on"')
    g.add_argument("--goal-image", metavar="PNG",
                   help="goal as an image of the scene; its states are predicted with the run's labeler "
                        "(masks from X.seg.png beside it, else learned from the play data)")
    p.add_argument("--init", help="initial state: a node (n3), a dataset frame (demo_0:118), an image (PNG) "
                                  "or a full assignment; default: where the data starts")


def planner_help() -> str:
    return ('astar (in-process), fast-downward (LAMA-first), fast-downward-opt (A*, LM-cut), pyperplan, '
            'or cmd:"TEMPLATE" with {domain} {problem} {plan} placeholders')


def print_table(rows: list[dict], columns: list[str]) -> None:
    widths = {c: max(len(c), *(len(str(r[c])) for r in rows)) if rows else len(c) for c in columns}
    print("  ".join(c.ljust(widths[c]) for c in columns))
    for r in rows:
        print("  ".join(str(r[c]).ljust(widths[c]) for c in columns))


# ------------------------------------------------------------------ where the units of work run
def add_executor_args(p, workers_default: int, what: str) -> None:
    """``--workers N`` and ``--ray [ADDRESS]``: ``what`` (e.g. "episodes recorded") run in N local
    processes, or as tasks on a Ray cluster."""
    from executor import RAY_ENV

    p.add_argument("--workers", type=positive_int, default=None,
                   help=f"{what} in parallel: local processes (default {workers_default}), or with --ray the "
                        "units in flight (default: the cluster's CPUs); results do not depend on it")
    p.add_argument("--ray", nargs="?", const="auto", default=None, metavar="ADDRESS",
                   help="run the units on a Ray cluster: HOST:PORT of its head, auto (bare --ray: the cluster "
                        "this machine joined with `ray start`) or local (a private Ray on this machine); "
                        f"default ${RAY_ENV}, else local processes. Workers read the data by its path: on "
                        "several machines, a filesystem they all mount at the same path")
    p.set_defaults(workers_default=workers_default)


def executor_from_args(args):
    """The :class:`executor.Executor` that ``add_executor_args``' options ask for."""
    from executor import make_executor

    return make_executor(args.workers, args.ray, local_workers=args.workers_default)


def workers_of(args) -> int:
    """The worker count a command records (the local default when none was given)."""
    return args.workers or args.workers_default
