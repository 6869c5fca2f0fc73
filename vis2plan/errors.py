"""The user-facing errors of every stage, which the command line reports in one line.

They are looked up lazily: a stage's error can only have been raised once its module was
imported, so :func:`user_errors` takes the classes from the modules already loaded and the
command line never imports torch or unified-planning just to be able to catch their errors.
"""

from __future__ import annotations

import importlib
import sys

#: (module, class) of every exception that means "the input is wrong", not "the toolkit is broken"
_USER_ERRORS = (
    ("sim.names", "BadNameError"), ("sim.playdata", "PlayDataError"), ("symbolize.tracks", "SymbolizeError"),
    ("vis2plan.rundir", "RunError"), ("pddl_out.goal", "GoalError"), ("pddl_out.encoding", "EncodeError"),
    ("planners.request", "PlannerError"), ("planners.solver", "PlanFileError"),
    ("grounding.visual_plan", "GroundingError"), ("sim.libero.scene", "LiberoUnavailable"),
    ("track.marks", "MarksError"), ("track.run", "TrackError"), ("track.robot", "RobotModelError"), ("sim.world", "UnknownWorld"),
    ("executor", "ExecutorError"),
)
_BUILTIN = (FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError, FileExistsError)


def user_errors() -> tuple[type[BaseException], ...]:
    """The user-error classes of the modules loaded so far, and the file-system errors."""
    found = [getattr(sys.modules[m], c) for m, c in _USER_ERRORS if m in sys.modules]
    return tuple(found) + _BUILTIN


def all_user_errors() -> tuple[type[BaseException], ...]:
    """Every user-error class (imports every stage: for tests and library callers)."""
    return tuple(getattr(importlib.import_module(m), c) for m, c in _USER_ERRORS) + _BUILTIN
