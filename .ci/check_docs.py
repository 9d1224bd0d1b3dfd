"""CI: the built site names every public function, every study field (with unit), every command.

Usage: python .ci/check_docs.py SITE (the output folder of ``sphinx-build -b html``).
"""

from __future__ import annotations

import argparse
import html
import re
import sys
from pathlib import Path

import workbench as wb
from workbench.commands.cli import build_parser
from workbench.study.reference import field_docs

site = Path(sys.argv[1])
missing: list[str] = []

api = html.unescape((site / "generated" / "api.html").read_text(encoding="utf-8"))
for name in wb.__all__:
    if name != "__version__" and f'id="workbench.{name}"' not in api:
        missing.append(f"API: workbench.{name}")

study = html.unescape((site / "generated" / "study.html").read_text(encoding="utf-8"))
study_text = re.sub(r"<[^>]+>", " ", study)
for doc in field_docs():
    if doc.section:
        continue
    cells = (doc.key, doc.type, doc.unit or "")
    words = [re.escape(word) for cell in cells for word in cell.split()]
    row = re.search(r"\s+".join(words) + r"\s", study_text)
    if row is None:
        missing.append(f"study field: {doc.path} ({doc.unit})")

cli = html.unescape((site / "generated" / "cli.html").read_text(encoding="utf-8"))
parser = build_parser()
commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
for name, sub in commands.choices.items():
    if f"workbench {name}" not in cli:
        missing.append(f"command: workbench {name}")
    for action in sub._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        for option in action.option_strings:
            if option not in cli:
                missing.append(f"option: workbench {name} {option}")

if missing:
    print("ci: the documentation misses " + "; ".join(missing))
    sys.exit(1)
print(f"ci: the site names {len(wb.__all__) - 1} public names, every study field and command")
