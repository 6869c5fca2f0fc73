"""The ``vis2plan`` command line: a thin layer over each stage's public entry point.

Every user error (bad argument, missing file, malformed goal, ...) ends the command with one line
on stderr, ``vis2plan <command>: error: <what is wrong>``, and exit status 2; nothing half-written
is left behind.  ``VIS2PLAN_DEBUG=1`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from vis2plan.errors import USER_ERRORS


class _Parser(argparse.ArgumentParser):
    """argparse, but errors are one line that points to --help."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def _nonneg_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must not be negative, got {v}")
    return v


def _int_range(text: str) -> tuple[int, int]:
    parts = text.split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) in (1, 2) else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or lo < 1 or hi < lo:
        raise argparse.ArgumentTypeError(f"expected MIN-MAX with 1 <= MIN <= MAX, got {text!r}")
    return lo, hi


# ----------------------------------------------------------------------------------- play
def _add_play(sub) -> None:
    p = sub.add_parser(
        "play", help="generate scripted play data (play.h5) in the MuJoCo kitchen",
        description="Record N episodes of a scripted, curious teleoperator in the kitchen: 5 to 15 "
                    "random feasible sub-skills each (stove on/off; bowl to table/stove/shelf; pan to "
                    "table/stove/shelf), with pauses and idle hovering. Writes the robomimic/LIBERO "
                    "layout of DESIGN.md; failed episodes are discarded and drawn again.")
    p.add_argument("--episodes", type=_positive_int, default=40, help="episodes to record (default 40)")
    p.add_argument("--seed", type=_nonneg_int, default=0, help="random seed (default 0)")
    p.add_argument("--out", default="play.h5", help="output HDF5 file (default play.h5)")
    p.add_argument("--workers", type=_positive_int, default=1,
                   help="processes recording episodes in parallel; results do not depend on it (default 1)")
    p.add_argument("--skills", type=_int_range, default=(5, 15), metavar="MIN-MAX",
                   help="sub-skills per episode, drawn uniformly (default 5-15, as in the paper)")
    p.add_argument("--preview", metavar="PNG", help="also write a contact sheet of one episode")
    p.add_argument("--preview-episode", type=_nonneg_int, default=0, metavar="K",
                   help="episode shown by --preview (default 0)")
    p.set_defaults(func=cmd_play)


def cmd_play(args) -> int:
    from pathlib import Path

    from tqdm import tqdm

    from sim import OperatorConfig, PlayConfig, PlayData, PlayDataError, episode_preview, generate_play
    from sim.playdata import check_writable

    check_writable(args.out)
    if args.preview:
        check_writable(args.preview)
        if args.preview_episode >= args.episodes:
            raise PlayDataError(f"--preview-episode {args.preview_episode} is not among the "
                                f"{args.episodes} episodes (0..{args.episodes - 1})")
    lo, hi = args.skills
    cfg = PlayConfig(episodes=args.episodes, seed=args.seed, workers=args.workers,
                     operator=OperatorConfig(min_skills=lo, max_skills=hi))
    t0 = time.perf_counter()
    with tqdm(total=cfg.episodes, unit="ep", desc="play", file=sys.stderr) as bar:
        frames = 0

        def progress(done: int, n: int) -> None:
            nonlocal frames
            frames += n
            bar.set_postfix(frames=frames)
            bar.update(1)

        summary = generate_play(cfg, args.out, progress)
    dt = time.perf_counter() - t0
    print(f"wrote {summary['path']}: {summary['episodes']} episodes, {summary['frames']} frames "
          f"in {dt:.1f} s ({summary['frames'] / dt:.0f} frames/s); "
          f"{summary['discarded']} failed attempts discarded")
    if args.preview:
        with PlayData(args.out) as play:
            episode_preview(play, play.episodes[args.preview_episode], args.preview)
        print(f"wrote {args.preview}")
    return 0


# ----------------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="vis2plan",
        description="Symbolic visual planning from unlabeled robot play data (Vis2Plan): "
                    "play -> symbolize -> export/solve/compare -> train -> plan -> eval, or all of it with demo.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    _add_play(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except USER_ERRORS as e:
        if os.environ.get("VIS2PLAN_DEBUG"):
            raise
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        print(f"vis2plan {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"vis2plan {args.command}: interrupted; finished artifacts are kept, nothing half-written",
              file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
