"""CI: execute examples/tutorial.ipynb with nbclient; write the executed copy for the docs.

Usage: python .ci/notebook.py NOTEBOOK EXECUTED_COPY. Runs in the current folder (CI runs it in
an empty one, so that nothing lands in the checkout), prints the wall time and fails on any
cell error.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

source, copy = Path(sys.argv[1]), Path(sys.argv[2])
notebook = nbformat.read(source, as_version=4)
started = time.perf_counter()
NotebookClient(notebook, timeout=600, kernel_name="python3").execute()
print(f"ci: {source.name} executed in {time.perf_counter() - started:.1f} s (target: 90 s)")
copy.parent.mkdir(parents=True, exist_ok=True)
nbformat.write(notebook, copy)
