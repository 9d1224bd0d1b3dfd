"""The README's Python block runs as written; the examples are there and are scripts."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _python_blocks(text: str) -> list[str]:
    section = text.split("## Python use", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_python_block_of_the_readme_runs(tmp_path: Path, monkeypatch, capsys) -> None:
    blocks = _python_blocks((ROOT / "README.md").read_text())
    assert len(blocks) == 1
    monkeypatch.chdir(tmp_path)  # nothing may land in the working folder
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out
    assert "worst peak" in out and "spr fails" in out and "matching holds" in out
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "name", ["modes_table3", "scenario_plots", "proof_claims", "worst_case_bracket"]
)
def test_examples_are_documented_scripts(name: str) -> None:
    source = (ROOT / "examples" / f"{name}.py").read_text()
    tree = ast.parse(source)
    assert ast.get_docstring(tree) and "Usage: python examples/" in ast.get_docstring(tree)
    assert 'if __name__ == "__main__":' in source
    assert "plt.show" not in source and "pyplot" not in source  # never shown on a screen
