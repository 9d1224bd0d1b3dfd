"""Command line: parse, call one library function, print (text or exactly one JSON document).

Each command is a row of :data:`COMMANDS`: a module of :mod:`workbench.commands` holding its
``HELP``, ``add_arguments(parser)`` (its options), ``command(...)`` (calls one library
function, returns a :class:`~workbench.results.record.Result`) and ``format_text(result)``.
User errors print one line and exit with status 2; nothing else (no traceback) reaches the
user. The same holds for the machine's environment: an unreadable file, a full disk, a closed
or full stdout are one line and status 2, and so is a dask scheduler lost mid-sweep (after the
output of the points that finished). Ctrl-C exits with status 130 (with what was found so
far where a command keeps it).
Warnings are one line each (``workbench: warning: ...``), without a source line. Bare
``workbench`` prints the usage on stderr and exits with status 2 (``workbench -h``: the help on
stdout, status 0).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import os
import signal
import sys
import warnings
from collections.abc import Iterator
from typing import Any

from workbench.commands.options import OptionError as _OptionError
from workbench.commands.options import Parser as _Parser
from workbench.errors import ENVIRONMENT_ERRNO, WorkbenchError, describe
from workbench.runtime.progress import plain_lines
from workbench.runtime.threads import solver_threads
from workbench.study.model import load_study

# command name -> module: HELP, STUDY (default True), add_arguments(), command(), format_text()
COMMANDS: dict[str, str] = {
    "run": "workbench.commands.run",
    "report": "workbench.commands.report",
    "modes": "workbench.commands.modes",
    "simulate": "workbench.commands.simulate",
    "prove": "workbench.commands.prove",
    "worstcase": "workbench.commands.worstcase",
    "sweep": "workbench.commands.sweep",
    "export": "workbench.commands.export",
    "design": "workbench.commands.design",
    "new": "workbench.commands.new",
    "bench": "workbench.commands.bench",
}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="workbench", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        if getattr(module, "STUDY", True):
            p.add_argument("study", nargs="?", default=None, help="study TOML (default: paper)")
        p.add_argument("--json", action="store_true", help="print one JSON document")
        module.add_arguments(p)
    return parser


@contextlib.contextmanager
def _stdout_to_stderr(active: bool) -> Iterator[None]:
    """Route fd 1 to stderr while computing, so solver banners never corrupt the JSON."""
    if not active:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: Any = None,
    line: str | None = None,
) -> None:
    """``warnings.showwarning`` for the CLI: one line, no source line of the workbench."""
    text = " ".join(str(message).split())
    with contextlib.suppress(OSError, ValueError):
        print(f"workbench: warning: {category.__name__}: {text}", file=sys.stderr)


@contextlib.contextmanager
def _interrupt_flag() -> Iterator[list[bool]]:
    """Note a Ctrl-C (then raise KeyboardInterrupt as usual) so any error it causes is one."""
    seen = [False]

    def handler(signum: int, frame: Any) -> None:
        seen[0] = True
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield seen
        return
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)


def _environment_message(exc: OSError) -> str:
    where = exc.filename if exc.filename is not None else "a file"
    reason = exc.strerror or type(exc).__name__
    return f"{describe(str(where))} could not be read or written ({reason})"


def _quiet_stdout() -> None:
    """Point fd 1 at /dev/null, so the final flush of a closed stdout raises nothing."""
    with contextlib.suppress(OSError, ValueError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def _emit(text: str) -> None:
    """Print the output; a closed or full stdout is a one-line error (exit 2)."""
    try:
        print(text)
        sys.stdout.flush()
    except BrokenPipeError:
        _quiet_stdout()
        raise _StdoutError(
            "stdout was closed before the output was written (broken pipe)"
        ) from None
    except OSError as exc:
        _quiet_stdout()
        reason = exc.strerror or type(exc).__name__
        raise _StdoutError(f"stdout could not be written ({reason})") from None


class _StdoutError(WorkbenchError):
    """The output could not be written to stdout."""


def _as_option(exc: WorkbenchError, command: str | None) -> str:
    """The error's message, naming the command's option where the library named its argument.

    A :class:`~workbench.errors.ParameterError` with ``parameter="fmt"`` raised under
    ``workbench export`` reads ``--format must be ...``: the option stored in that argument.
    """
    message = str(exc)
    name = getattr(exc, "parameter", None)
    if command is None or not name or not message.startswith(name):
        return message
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for action in commands.choices[command]._actions:
        if action.dest == name and action.option_strings:
            return max(action.option_strings, key=len) + message[len(name) :]
    return message


def main(argv: list[str] | None = None) -> int:
    debug = os.environ.get("WORKBENCH_DEBUG") == "1"
    with _interrupt_flag() as interrupted, warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        command: list[str | None] = [None]
        try:
            return _main(argv, command)
        except WorkbenchError as exc:
            if debug:
                raise
            if interrupted[0] and not isinstance(exc, _OptionError | _StdoutError):
                print("workbench: interrupted; results saved earlier are intact", file=sys.stderr)
                return 130
            message = " ".join(_as_option(exc, command[0]).split())
            print(f"workbench: error: {message}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            print("workbench: interrupted; results saved earlier are intact", file=sys.stderr)
            return 130
        except OSError as exc:
            if debug:
                raise
            if interrupted[0]:
                print("workbench: interrupted; results saved earlier are intact", file=sys.stderr)
                return 130
            if exc.errno not in ENVIRONMENT_ERRNO:
                return _internal(exc)
            print(f"workbench: error: {_environment_message(exc)}", file=sys.stderr)
            return 2
        except Exception as exc:  # a bug: one line, not a traceback, unless asked for
            if debug:
                raise
            if interrupted[0]:  # an error raised by the interruption (e.g. inside a solver)
                print("workbench: interrupted; results saved earlier are intact", file=sys.stderr)
                return 130
            return _internal(exc)


def _internal(exc: BaseException) -> int:
    text = " ".join(str(exc).split())
    text = text if len(text) <= 300 else text[:297] + "..."
    print(
        f"workbench: internal error: {type(exc).__name__}: {text} "
        "(set WORKBENCH_DEBUG=1 for the traceback)",
        file=sys.stderr,
    )
    return 1


def _main(argv: list[str] | None, command: list[str | None]) -> int:
    """Parse, run, print; ``command[0]`` receives the command's name (for error messages)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    command[0] = args.command
    if args.command is None:
        parser.print_usage(sys.stderr)
        print("workbench: error: a COMMAND is required (workbench -h lists them)", file=sys.stderr)
        return 2
    solver_threads()  # a malformed $WORKBENCH_SOLVER_THREADS is refused before any work
    options = {k: v for k, v in vars(args).items() if k not in ("command", "json")}
    if "study" in options:
        options["study"] = load_study(options["study"])
    module = importlib.import_module(COMMANDS[args.command])
    with _stdout_to_stderr(args.json), plain_lines(args.json):  # --json: plain progress lines
        result = module.command(**options)
    if args.json:
        _emit(json.dumps(result.document(), indent=2, allow_nan=False))
    else:
        _emit(module.format_text(result))
    if result.data.get("interrupted"):
        print("workbench: interrupted; the output holds what finished", file=sys.stderr)
        return 130
    if result.data.get("lost"):  # the executor went away: the output holds what finished
        print(f"workbench: error: {' '.join(str(result.data['lost']).split())}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
