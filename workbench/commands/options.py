"""Types of the command-line options, shared by the subcommand modules.

Each checker turns the option's text into its value or raises :class:`OptionError`, whose
message names the option (``--budget must be an integer from 1 to ...``).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError, describe
from workbench.runtime.limits import MAX_SWEEP_VALUES


class OptionError(WorkbenchError):
    """A bad command-line value (not a ValueError, so argparse does not rewrite the message)."""


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # one line, exit status 2
        raise OptionError(f"{self.prog}: {message}")


def choice(name: str, allowed: tuple[str, ...]) -> Any:
    def check(value: str) -> str:
        if value not in allowed:
            raise OptionError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
        return value

    return check


def positive_int(name: str, maximum: int) -> Any:
    allowed = f"an integer from 1 to {maximum}"

    def check(value: str) -> int:
        try:
            number = int(value)
        except ValueError:
            raise OptionError(f"{name} must be {allowed}, got {describe(value)}") from None
        if not 1 <= number <= maximum:
            raise OptionError(f"{name} must be {allowed}, got {number}")
        return number

    return check


def positive_float(name: str) -> Any:
    def check(value: str) -> float:
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not (math.isfinite(number) and number > 0):
            raise OptionError(f"{name} must be a finite number > 0, got {describe(value)}")
        return number

    return check


def folder(name: str) -> Any:
    def check(value: str) -> Path:
        if value.strip() == "":
            raise OptionError(f"{name} must be a folder path, got {value!r}")
        return Path(value)

    return check


def value_list(text: str) -> list[float]:
    """``--values V1,V2,...``: comma-separated finite numbers."""
    items = text.split(",")
    try:
        numbers = [float(v) for v in items]
    except ValueError:
        numbers = []
    if not numbers or not all(math.isfinite(v) for v in numbers):
        raise OptionError(
            f"--values must be comma-separated finite numbers (V1,V2,...), got {describe(text)}"
        )
    if len(numbers) > MAX_SWEEP_VALUES:
        raise OptionError(
            f"--values must list at most {MAX_SWEEP_VALUES} numbers, got {len(numbers)}"
        )
    return numbers


def progress_lines() -> bool:
    """Whether ``simulate`` prints progress lines: on a terminal, or with WORKBENCH_PROGRESS=1.

    Piped, stderr holds nothing but warnings and the one-line error, as scripts expect.
    """
    return os.environ.get("WORKBENCH_PROGRESS") == "1" or sys.stderr.isatty()
