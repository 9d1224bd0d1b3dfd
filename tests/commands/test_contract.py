"""The contract table (exit statuses, JSON keys) covers every subcommand and says what it prints."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys

from workbench.commands.cli import build_parser
from workbench.commands.contract import EXIT_STATUSES, JSON_KEYS


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_subcommand_with_json_has_its_keys_listed() -> None:
    for name, sub in _subcommands().items():
        if any("--json" in a.option_strings for a in sub._actions):
            assert JSON_KEYS.get(name, "").strip(), name


def test_the_exit_statuses_are_the_four_the_cli_uses() -> None:
    assert sorted(EXIT_STATUSES) == [0, 1, 2, 130]


def _top_keys(text: str) -> set[str]:
    """The leading names of the ``key`` / ``key.sub`` literals of a table entry."""
    return {m.split(".")[0] for m in re.findall(r"``([a-z_]+)(?:[.`])", text)}


def test_modes_prints_the_keys_its_entry_lists() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "workbench", "modes", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    document = json.loads(out.stdout)
    listed = _top_keys(JSON_KEYS["modes"])
    assert {"elements", "bare", "with_patches", "paper"} <= listed
    assert listed <= set(document)
    assert "provenance" in document
