"""``vis2plan report``."""

from __future__ import annotations


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="(re)write RUN/report.html from what RUN holds")
    p.add_argument("run", metavar="RUN")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.report import build_report
    from vis2plan.rundir import RunDir

    print(f"wrote {build_report(RunDir(args.run))}")
    return 0
