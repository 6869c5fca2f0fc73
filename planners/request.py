"""A planner request's plain parts: its errors, the timeout's range, lists of planners.

Light (no unified-planning), so the command line checks ``--timeout`` and ``--planners`` at once.
"""

from __future__ import annotations


class PlannerError(ValueError):
    """An unusable planner request (unknown name, broken command template); one line."""


#: the longest a planner may be given (a day): longer values are surely a typo and overflow timers
MAX_TIMEOUT = 86400.0


def check_timeout(timeout) -> float:
    """``timeout`` in seconds if it is a number in (0, MAX_TIMEOUT], else :class:`PlannerError`."""
    try:
        t = float(timeout)
    except (TypeError, ValueError):
        raise PlannerError(f"timeout {timeout!r} is not a number of seconds") from None
    if not (0 < t <= MAX_TIMEOUT):  # also false for nan
        raise PlannerError(f"timeout must be more than 0 and at most {MAX_TIMEOUT:g} seconds, not {t:g}")
    return t


def split_planners(text: str) -> list[str]:
    """``astar,cmd:"fd --search astar(lmcut())",pyperplan`` -> its planners: commas inside quotes
    or brackets (Fast Downward's options) do not split."""
    out, cur, depth, quote = [], [], 0, ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth = max(0, depth - 1)
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    out.append("".join(cur).strip())
    return [p for p in out if p]
