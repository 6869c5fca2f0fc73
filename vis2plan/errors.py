"""The user-facing errors of every stage, which the command line reports in one line."""

from sim.playdata import PlayDataError
from symbolize.tracks import SymbolizeError
from vis2plan.rundir import RunError

#: Exceptions that mean "the input is wrong", not "the toolkit is broken".
USER_ERRORS: tuple[type[BaseException], ...] = (PlayDataError, SymbolizeError, RunError, FileNotFoundError,
                                                PermissionError)
