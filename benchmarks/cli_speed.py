"""Command-line start-up: ``vis2plan --help``, ``vis2plan CMD --help`` and the one-line error for a
missing run directory or input file, median of N runs each (target < 0.5 s on an idle machine),
beside the same commands of a baseline commit of this repository, in the same run.

    python benchmarks/cli_speed.py [--runs 10] [--baseline 44b43d2]

The baseline is checked out into a temporary folder with ``git worktree`` and run with the same
Python, so both sides use the same installed libraries.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "vis2plan --help": ["--help"],
    "vis2plan solve --help": ["solve", "--help"],
    "vis2plan train --help": ["train", "--help"],
    "missing run directory": ["export", "/no/such/run", "--goal", "bowl=s1"],
    "missing input file": ["symbolize", "/no/such/play.h5", "--objects", "bowl", "--out", "/tmp/never"],
}


def timed(src: Path, argv: list[str], runs: int) -> tuple[float, int]:
    env = dict(os.environ, PYTHONPATH=str(src))
    times, rc = [], 0
    for _ in range(runs):
        t = time.perf_counter()
        rc = subprocess.run([sys.executable, "-c", "import sys; from vis2plan.cli import main; sys.exit(main())",
                             *argv], env=env, cwd=src, capture_output=True).returncode
        times.append(time.perf_counter() - t)
    return statistics.median(times), rc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--baseline", default="44b43d2", help="commit to compare with (default: before issue 18)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base), args.baseline],
                       check=True, capture_output=True)
        try:
            print(f"median of {args.runs} runs, seconds (target < 0.5 on an idle machine); load average "
                  f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
            print(f"{'':26s} {'this tree':>10s} {args.baseline:>10s}")
            for name, argv in CASES.items():
                now, rc = timed(ROOT, argv, args.runs)
                then, rc0 = timed(base, argv, args.runs)
                print(f"{name:26s} {now:10.3f} {then:10.3f}   (exit {rc} / {rc0})")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], capture_output=True)


if __name__ == "__main__":
    main()
