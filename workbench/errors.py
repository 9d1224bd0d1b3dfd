"""Exceptions and warnings of the workbench.

A :class:`ParameterError` is broken user input: the CLI prints its message on one line and
exits with status 2. A :class:`SolverError` is a numerical tool that crashed (not an
infeasible or non-SPR outcome, which are results). Messages name the field, the allowed
values and what was given, e.g. ``beam.elements must be an integer >= 1, got 0``.
"""

from __future__ import annotations

import errno

#: errno values of OSErrors that are the machine's environment (a full disk, no permission, a
#: closed pipe, ...), reported as one-line user errors (exit 2), not as bugs.
ENVIRONMENT_ERRNO = frozenset(
    {
        errno.EACCES,
        errno.EDQUOT,
        errno.EEXIST,
        errno.EFBIG,
        errno.EIO,
        errno.EISDIR,
        errno.EMFILE,
        errno.ENAMETOOLONG,
        errno.ENFILE,
        errno.ENOMEM,
        errno.ENOSPC,
        errno.ENOTDIR,
        errno.EPERM,
        errno.EPIPE,
        errno.EROFS,
    }
)


class WorkbenchError(Exception):
    """Base of every error the workbench raises on purpose."""


class ParameterError(WorkbenchError, ValueError):
    """Invalid user input (study file, command-line option, API argument).

    Parameters
    ----------
    message : str
        ``<name> must be <allowed>, got <given>``.
    parameter : str, optional
        The argument *message* starts with (``"out"``, ``"fmt"``), when it is one of a
        function's arguments: the CLI then names its own option instead (``--out``,
        ``--format``), so the library never has to know the command line.

    Examples
    --------
    >>> import workbench as wb
    >>> try:
    ...     wb.with_overrides(wb.load_study(), {"smc.etta": 1.0})
    ... except wb.ParameterError as exc:
    ...     print(exc)
    param must be a field path of the study, got 'smc.etta' (no 'etta' in smc) (did you mean 'eta'?)
    """

    def __init__(self, message: str, *, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter


class SolverError(WorkbenchError, RuntimeError):
    """A numerical solver or integrator crashed or returned garbage."""


class DivergenceError(SolverError):
    """A simulation blew up (NaN, inf or a state beyond the divergence threshold)."""


class WorkbenchWarning(UserWarning):
    """Something the user should know, e.g. a corrupt cached result that was recomputed."""


def describe(value: object) -> str:
    """Short, one-line representation of a user-given value for error messages."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def describe_path(path: object) -> str:
    """A path quoted for a message, shortened in the middle beyond 160 characters."""
    text = str(path)
    return repr(text) if len(text) <= 160 else repr(text[:80] + "..." + text[-77:])


def did_you_mean(word: str, options: list[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of *options* to *word*, or an empty string."""
    import difflib

    close = difflib.get_close_matches(str(word), [str(o) for o in options], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def require(condition: bool, field: str, allowed: str, given: object) -> None:
    """Raise ``ParameterError('<field> must be <allowed>, got <given>')`` unless *condition*."""
    if not condition:
        raise ParameterError(f"{field} must be {allowed}, got {describe(given)}")
