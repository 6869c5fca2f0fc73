"""The ``vis2plan`` command line: builds the parser from :mod:`vis2plan.commands` and dispatches.

Every user error (bad argument, missing file, malformed goal, ...) ends the command with one line
on stderr, ``vis2plan <command>: error: <what is wrong>``, and exit status 2; nothing half-written
is left behind.  ``VIS2PLAN_DEBUG=1`` shows the traceback instead.  Parsing imports no heavy
library (torch, scikit-learn, MuJoCo, matplotlib): a command imports what it uses when it runs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from vis2plan.commands import COMMANDS, module_name
from vis2plan.errors import user_errors


class _Parser(argparse.ArgumentParser):
    """argparse, but errors are one line that points to --help."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="vis2plan",
        description="Symbolic visual planning from unlabeled robot play data (Vis2Plan): "
                    "play (or import, track) -> symbolize -> export/solve/compare -> train -> plan -> eval, or all of it with demo.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(module_name(name)).add_parser(sub)
    return parser


def _one_line(e: BaseException) -> str:
    msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    if msg.startswith("error: "):  # never "error: error:"
        msg = msg[len("error: "):]
    if len(msg) > 400:  # a message that echoes huge input stays readable
        msg = msg[:380] + f"... ({len(msg)} characters)"
    return msg


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, or a bad argument (already reported in one line)
        return int(e.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"vis2plan {args.command}: interrupted; finished artifacts are kept, nothing half-written",
              file=sys.stderr)
        return 130
    except Exception as e:
        if not isinstance(e, user_errors()) or os.environ.get("VIS2PLAN_DEBUG"):
            raise
        print(f"vis2plan {args.command}: error: {_one_line(e)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
