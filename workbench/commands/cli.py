"""Command line: parse, call one library function, print (text or exactly one JSON document).

Each command is a row of :data:`COMMANDS`: the module holding ``command(...)`` (returns a
:class:`~workbench.results.record.Result`) and ``format_text(result)``. User errors print one line
and
exit with status 2; nothing else (no traceback) reaches the user. The same holds for the
machine's environment: an unreadable file, a full disk, a closed or full stdout are one line and
status 2. Ctrl-C exits with status 130 (with what was found so far where a command keeps it).
Warnings are one line each (``workbench: warning: ...``), without a source line. Bare
``workbench`` prints the usage on stderr and exits with status 2 (``workbench -h``: the help on
stdout, status 0).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import math
import os
import signal
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from workbench.control.loop import CONTROLLERS
from workbench.errors import ENVIRONMENT_ERRNO, WorkbenchError, describe
from workbench.export.write import FORMATS
from workbench.runtime.limits import (
    MAX_BOX_CERTIFICATES,
    MAX_BUDGET,
    MAX_ELEMENTS,
    MAX_SEEDS,
    MAX_SWEEP_VALUES,
    MAX_WORKERS,
)
from workbench.study.model import load_study
from workbench.worstcase.problem import METHODS, OBJECTIVES

# command name -> module implementing command() and format_text()
COMMANDS: dict[str, str] = {
    "run": "workbench.pipeline.run",
    "report": "workbench.report.render",
    "modes": "workbench.beam.modes",
    "simulate": "workbench.sim.scenario",
    "prove": "workbench.verify.claims",
    "worstcase": "workbench.worstcase.search.driver",
    "sweep": "workbench.pipeline.sweeps",
    "export": "workbench.export.write",
    "bench": "workbench.bench.registry",
    "design": "workbench.design.retune",
}


class _OptionError(WorkbenchError):
    """A bad command-line value (not a ValueError, so argparse does not rewrite the message)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # one line, exit status 2
        raise _OptionError(f"{self.prog}: {message}")


def _choice(name: str, allowed: tuple[str, ...]) -> Any:
    def check(value: str) -> str:
        if value not in allowed:
            raise _OptionError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
        return value

    return check


def _positive_int(name: str, maximum: int) -> Any:
    allowed = f"an integer from 1 to {maximum}"

    def check(value: str) -> int:
        try:
            number = int(value)
        except ValueError:
            raise _OptionError(f"{name} must be {allowed}, got {describe(value)}") from None
        if not 1 <= number <= maximum:
            raise _OptionError(f"{name} must be {allowed}, got {number}")
        return number

    return check


def _positive_float(name: str) -> Any:
    def check(value: str) -> float:
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not (math.isfinite(number) and number > 0):
            raise _OptionError(f"{name} must be a finite number > 0, got {describe(value)}")
        return number

    return check


def _folder(name: str) -> Any:
    def check(value: str) -> Path:
        if value.strip() == "":
            raise _OptionError(f"{name} must be a folder path, got {value!r}")
        return Path(value)

    return check


def _values(text: str) -> list[float]:
    items = text.split(",")
    try:
        numbers = [float(v) for v in items]
    except ValueError:
        numbers = []
    if not numbers or not all(math.isfinite(v) for v in numbers):
        raise _OptionError(
            f"--values must be comma-separated finite numbers (V1,V2,...), got {describe(text)}"
        )
    if len(numbers) > MAX_SWEEP_VALUES:
        raise _OptionError(
            f"--values must list at most {MAX_SWEEP_VALUES} numbers, got {len(numbers)}"
        )
    return numbers


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="workbench", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def add(name: str, help_text: str, study: bool = True) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        if study:
            p.add_argument("study", nargs="?", default=None, help="study TOML (default: paper)")
        p.add_argument("--json", action="store_true", help="print one JSON document")
        return p

    p = add("run", "run every step and write reports/<study>/index.html and report.pdf")
    p.add_argument("--force", action="store_true", help="recompute even cached steps")
    p.add_argument("--out", type=_folder("--out"), default=None, help="reports folder")
    p.add_argument("--no-pdf", action="store_true", help="skip the PDF")
    p = add("report", "re-render the report from saved results alone")
    p.add_argument("--out", type=_folder("--out"), default=None, help="reports folder")
    p.add_argument("--no-pdf", action="store_true", help="skip the PDF")
    p = add("modes", "natural frequencies with and without patches, beside Table III")
    p.add_argument("--elements", type=_positive_int("--elements", MAX_ELEMENTS), default=None)
    p = add("simulate", "simulate one scenario for every controller")
    p.add_argument("--scenario", required=True)
    p.add_argument("--out", type=_folder("--out"), default=None)
    p.set_defaults(quiet=not _progress_lines())  # the run's steps stay quiet
    add("prove", "check the stability proof's claims (LMIs, SPR, Lyapunov)")
    p = add("worstcase", "search the worst bounded disturbance")
    p.add_argument("--controller", type=_choice("--controller", CONTROLLERS), required=True)
    p.add_argument("--objective", type=_choice("--objective", OBJECTIVES), default="peak")
    p.add_argument("--method", type=_choice("--method", METHODS), default="ocp")
    p.add_argument("--budget", type=_positive_int("--budget", MAX_BUDGET), default=None)
    p.add_argument("--plant", type=_choice("--plant", ("design", "truth")), default=None)
    p.add_argument("--dbar", type=_positive_float("--dbar"), default=None)
    p.add_argument(
        "--drift-from",
        type=_choice("--drift-from", ("theta_star", "theta0")),
        default="theta_star",
        help="reference of the drift objective",
    )
    p.add_argument("--out", type=_folder("--out"), default=None)
    p = add("sweep", "run a scenario over a grid of study parameters")
    p.add_argument("--param", action="append", default=[], help="dotted study path (repeatable)")
    p.add_argument("--values", action="append", type=_values, default=[], help="V1,V2,...")
    p.add_argument("--scenario", required=True)
    p.add_argument("--executor", type=_choice("--executor", ("local", "dask")), default="local")
    p.add_argument("--scheduler", default=None, help="dask scheduler address")
    p.add_argument("--seeds", type=_positive_int("--seeds", MAX_SEEDS), default=None)
    p.add_argument("--worstcase", action="store_true")
    p.add_argument("--workers", type=_positive_int("--workers", MAX_WORKERS), default=None)
    p = add("export", "export the symbolic models")
    p.add_argument("--format", type=_choice("--format", FORMATS), required=True, dest="fmt")
    p.add_argument("--out", type=_folder("--out"), required=True)
    p = add("design", "re-tune the controller to a certified margin and worst case")
    p.add_argument("--out", type=Path, required=True, help="study file to write (.toml)")
    p.add_argument("--executor", type=_choice("--executor", ("local", "dask")), default="local")
    p.add_argument("--scheduler", default=None, help="dask scheduler address")
    p.add_argument("--workers", type=_positive_int("--workers", MAX_WORKERS), default=None)
    p.add_argument(
        "--box-budget",
        type=_positive_int("--box-budget", MAX_BOX_CERTIFICATES),
        default=None,
        help="sub-box certificates for the bound over the uncertainty box (default 64)",
    )
    p = add("bench", "benchmarks against peers, reported as ratios", study=False)
    p.add_argument("--only", action="append", default=None, help="benchmark name (repeatable)")
    return parser


def _progress_lines() -> bool:
    """Whether ``simulate`` prints progress lines: on a terminal, or with WORKBENCH_PROGRESS=1.

    Piped, stderr holds nothing but warnings and the one-line error, as scripts expect.
    """
    return os.environ.get("WORKBENCH_PROGRESS") == "1" or sys.stderr.isatty()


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
    options = {k: v for k, v in vars(args).items() if k not in ("command", "json")}
    if "study" in options:
        options["study"] = load_study(options["study"])
    module = importlib.import_module(COMMANDS[args.command])
    with _stdout_to_stderr(args.json):
        result = module.command(**options)
    if args.json:
        _emit(json.dumps(result.document(), indent=2, allow_nan=False))
    else:
        _emit(module.format_text(result))
    if result.data.get("interrupted"):
        print("workbench: interrupted; the output holds what finished", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
