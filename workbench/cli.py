"""Command line: parse, call one library function, print (text or exactly one JSON document).

Each command is a row of :data:`COMMANDS`: the module holding ``command(...)`` (returns a
:class:`~workbench.results.Result`) and ``format_text(result)``. User errors print one line and
exit with status 2; nothing else (no traceback) reaches the user.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from workbench.control.loop import CONTROLLERS
from workbench.errors import WorkbenchError
from workbench.study import load_study

OBJECTIVES = ("peak", "energy", "final", "drift")
METHODS = ("ocp", "global", "random")
FORMATS = ("casadi", "c", "mat", "json")

# command name -> module implementing command() and format_text()
COMMANDS: dict[str, str] = {
    "run": "workbench.pipeline",
    "report": "workbench.report.render",
    "modes": "workbench.beam.modes",
    "simulate": "workbench.sim.scenario",
    "prove": "workbench.verify.claims",
    "worstcase": "workbench.worstcase.search",
    "sweep": "workbench.sweep",
    "export": "workbench.export",
    "bench": "workbench.bench",
    "design": "workbench.design.command",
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


def _positive_int(name: str) -> Any:
    def check(value: str) -> int:
        try:
            number = int(value)
        except ValueError:
            raise _OptionError(f"{name} must be an integer >= 1, got {value!r}") from None
        if number < 1:
            raise _OptionError(f"{name} must be an integer >= 1, got {number}")
        return number

    return check


def _values(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip() != ""]
    except ValueError:
        raise _OptionError(f"--values must be comma-separated numbers, got {text!r}") from None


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
    p.add_argument("--out", type=Path, default=None, help="reports folder (default: reports)")
    p.add_argument("--no-pdf", action="store_true", help="skip the PDF")
    p = add("report", "re-render the report from saved results alone")
    p.add_argument("--out", type=Path, default=None, help="reports folder (default: reports)")
    p.add_argument("--no-pdf", action="store_true", help="skip the PDF")
    p = add("modes", "natural frequencies with and without patches, beside Table III")
    p.add_argument("--elements", type=_positive_int("--elements"), default=None)
    p = add("simulate", "simulate one scenario for every controller")
    p.add_argument("--scenario", required=True)
    p.add_argument("--out", type=Path, default=None)
    add("prove", "check the stability proof's claims (LMIs, SPR, Lyapunov)")
    p = add("worstcase", "search the worst bounded disturbance")
    p.add_argument("--controller", type=_choice("--controller", CONTROLLERS), required=True)
    p.add_argument("--objective", type=_choice("--objective", OBJECTIVES), default="peak")
    p.add_argument("--method", type=_choice("--method", METHODS), default="ocp")
    p.add_argument("--budget", type=_positive_int("--budget"), default=None)
    p.add_argument("--plant", type=_choice("--plant", ("design", "truth")), default=None)
    p.add_argument("--dbar", type=float, default=None)
    p.add_argument(
        "--drift-from",
        type=_choice("--drift-from", ("theta_star", "theta0")),
        default="theta_star",
        help="reference of the drift objective",
    )
    p.add_argument("--out", type=Path, default=None)
    p = add("sweep", "run a scenario over a grid of study parameters")
    p.add_argument("--param", action="append", default=[], help="dotted study path (repeatable)")
    p.add_argument("--values", action="append", type=_values, default=[], help="V1,V2,...")
    p.add_argument("--scenario", required=True)
    p.add_argument("--executor", type=_choice("--executor", ("local", "dask")), default="local")
    p.add_argument("--scheduler", default=None, help="dask scheduler address")
    p.add_argument("--seeds", type=_positive_int("--seeds"), default=None)
    p.add_argument("--worstcase", action="store_true")
    p.add_argument("--workers", type=_positive_int("--workers"), default=None)
    p = add("export", "export the symbolic models")
    p.add_argument("--format", type=_choice("--format", FORMATS), required=True, dest="fmt")
    p.add_argument("--out", type=Path, required=True)
    p = add("design", "re-tune the controller to a certified margin and worst case")
    p.add_argument("--out", type=Path, required=True, help="study file to write (.toml)")
    p.add_argument("--executor", type=_choice("--executor", ("local", "dask")), default="local")
    p.add_argument("--scheduler", default=None, help="dask scheduler address")
    p.add_argument("--workers", type=_positive_int("--workers"), default=None)
    p = add("bench", "benchmarks against peers, reported as ratios", study=False)
    p.add_argument("--only", action="append", default=None, help="benchmark name (repeatable)")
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


def main(argv: list[str] | None = None) -> int:
    debug = os.environ.get("WORKBENCH_DEBUG") == "1"
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            build_parser().print_help()
            return 2
        options = {k: v for k, v in vars(args).items() if k not in ("command", "json")}
        if "study" in options:
            options["study"] = load_study(options["study"])
        module = importlib.import_module(COMMANDS[args.command])
        with _stdout_to_stderr(args.json):
            result = module.command(**options)
        if args.json:
            print(json.dumps(result.document(), indent=2, allow_nan=False))
        else:
            print(module.format_text(result))
        if result.data.get("interrupted"):
            print("workbench: interrupted; the output holds what finished", file=sys.stderr)
            return 130
        return 0
    except WorkbenchError as exc:
        if debug:
            raise
        print(f"workbench: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("workbench: interrupted; results saved earlier are intact", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line, not a traceback, unless asked for
        if debug:
            raise
        print(
            f"workbench: internal error: {type(exc).__name__}: {exc} "
            "(set WORKBENCH_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
