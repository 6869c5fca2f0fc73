"""The user-facing errors of every stage, which the command line reports in one line."""

from grounding.visual_plan import GroundingError
from pddl_out.encode import EncodeError
from pddl_out.goal import GoalError
from planners.solver import PlanFileError, PlannerError
from sim.names import BadNameError
from sim.playdata import PlayDataError
from symbolize.tracks import SymbolizeError
from vis2plan.rundir import RunError

#: Exceptions that mean "the input is wrong", not "the toolkit is broken".
USER_ERRORS: tuple[type[BaseException], ...] = (PlayDataError, SymbolizeError, RunError, GoalError,
                                                EncodeError, PlannerError, GroundingError,
                                                PlanFileError, BadNameError, FileNotFoundError, PermissionError,
                                                IsADirectoryError, NotADirectoryError, FileExistsError)
