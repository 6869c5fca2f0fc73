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


def _disk_full(e: BaseException) -> str:
    """The one line for a write that found the disk (or the quota) full, "" for any other error:
    the writers remove their temporary files, so it is the user's to free space and run again."""
    import errno

    seen = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        # h5py's own OSError has no errno, only HDF5's message with "errno = 28" in it
        if isinstance(e, OSError) and (e.errno in (errno.ENOSPC, errno.EDQUOT) or "No space left" in str(e)
                                       or "errno = 28," in str(e)):
            where = f" writing {e.filename}" if getattr(e, "filename", None) else ""
            return (f"no space left on the device{where}; finished artifacts are kept and nothing is "
                    "half-written: free some space and run the command again")
        e = e.__cause__ or e.__context__
    return ""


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
        from vis2plan.lock import hold_all

        # a command that writes a run or an output file holds it: a second writer is refused
        written = getattr(importlib.import_module(module_name(args.command)), "WRITES", ())
        with hold_all([getattr(args, a, None) for a in written], args.command):
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"vis2plan {args.command}: interrupted; finished artifacts are kept, nothing half-written",
              file=sys.stderr)
        return 130
    except Exception as e:
        full = _disk_full(e)
        if not (full or isinstance(e, user_errors())) or os.environ.get("VIS2PLAN_DEBUG"):
            raise
        print(f"vis2plan {args.command}: error: {full or _one_line(e)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
