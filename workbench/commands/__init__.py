"""The command line: the only package that knows about flags.

:mod:`~workbench.commands.cli` builds the ``workbench`` parser with one subcommand per entry of
:data:`~workbench.commands.cli.COMMANDS`; each subcommand parses its flags, calls one library
function and prints its text or its one ``--json`` document.
"""

from typing import TYPE_CHECKING

from workbench._lazy import lazy_exports

__all__ = [
    "COMMANDS",
    "build_parser",
    "main",
]

if TYPE_CHECKING:  # for type checkers and editors; at run time names load on first use
    from workbench.commands.cli import COMMANDS, build_parser, main

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "COMMANDS": "workbench.commands.cli",
        "build_parser": "workbench.commands.cli",
        "main": "workbench.commands.cli",
    },
)
