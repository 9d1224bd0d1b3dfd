"""Generate the reference pages at build time: study file, command line, API, tutorial.

Nothing under ``docs/generated/`` is written by hand: the study-file reference comes from the
pydantic schema (:func:`workbench.study.reference.field_docs`), the CLI reference from the argparse
parser (:func:`workbench.commands.cli.build_parser`) and the contract table
(:mod:`workbench.commands.contract`), the API reference from ``workbench.__all__`` and the
public names each module defines, and the tutorial is copied from ``examples/``.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import pkgutil
import shutil
from pathlib import Path
from typing import Any

from sphinx.application import Sphinx

DOCS = Path(__file__).resolve().parent.parent
OUT = DOCS / "generated"
ROOT = DOCS.parent


def _heading(text: str, mark: str) -> list[str]:
    return [text, mark * len(text), ""]


def _literal(value: Any) -> str:
    if isinstance(value, str):
        return f'``"{value}"``' if value else '``""``'
    if isinstance(value, bool):
        return "``true``" if value else "``false``"
    return f"``{json.dumps(value)}``"


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


# ------------------------------------------------------------------ study-file reference


def study_reference() -> str:
    from workbench.study.reference import NAME, REQUIRED, field_docs, sections

    captions = sections()
    lines = _heading("Study-file reference", "=")
    lines += [
        "Generated from the study schema (:mod:`workbench.study.model` and its sections) each "
        "time the documentation is built. Every field lists its TOML type, its unit, the range "
        "it must lie in, its default and its meaning. ``-`` as the unit marks a dimensionless "
        "number or a field that is not a quantity (a name, a choice, a flag). *required* fields "
        "have no default. ``<name>`` stands for a table's own name (``[scenarios.fig2]``), "
        "``[]`` for an entry of an array of tables (``[[sweeps]]``).",
        "",
        "``workbench new FILE.toml`` writes a complete study from the same schema, with the "
        "paper's values as placeholders.",
        "",
    ]
    docs = field_docs()
    by_path = {d.path: d for d in docs}
    for table, caption in captions.items():  # every table, in the schema's order
        own = [d for d in docs if not d.section and d.table == table]
        lines += _heading(f"[{table}]", "-")
        lines += [caption, ""]
        holder = by_path.get(table.removesuffix("." + NAME).removesuffix("[]"))
        if holder is not None:
            need = "required" if holder.default is REQUIRED else "optional"
            lines += [f"{_cell(holder.description)} (*{need}*; {holder.type})", ""]
        if not own:
            continue
        lines += [
            ".. list-table::",
            "   :header-rows: 1",
            "   :widths: 18 16 8 16 14 28",
            "",
            "   * - field",
            "     - type",
            "     - unit",
            "     - range",
            "     - default",
            "     - meaning",
        ]
        for d in own:
            if d.default is REQUIRED:
                default = "*required*"
            elif d.default is None:
                default = "absent"
            else:
                default = _literal(d.default)
            lines += [
                f"   * - ``{d.key}``",
                f"     - {_cell(d.type)}",
                f"     - ``{d.unit}``",
                f"     - ``{d.range}``" if d.range else "     - (any)",
                f"     - {default}",
                f"     - {_cell(d.description)}",
            ]
        lines.append("")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ CLI reference


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _flag(action: argparse.Action) -> str:
    if not action.option_strings:
        name = action.metavar or action.dest
        return f"``{str(name).upper()}``" + (" (optional)" if action.nargs == "?" else "")
    names = ", ".join(f"``{o}``" for o in action.option_strings)
    if action.nargs == 0:
        return names
    metavar = action.metavar or action.dest.upper()
    return f"{names} ``{metavar}``"


def cli_reference() -> str:
    from workbench.commands.cli import build_parser
    from workbench.commands.contract import EXIT_STATUSES, JSON_KEYS

    parser = build_parser()
    lines = _heading("Command-line reference", "=")
    lines += [
        "Generated from the argparse parser (:func:`workbench.commands.cli.build_parser`) and "
        "the contract table (:mod:`workbench.commands.contract`) each time the documentation is "
        "built. ``workbench COMMAND -h`` prints the same options.",
        "",
    ]
    lines += _heading("Exit statuses", "-")
    lines += [".. list-table::", "   :header-rows: 1", "   :widths: 10 90", ""]
    lines += ["   * - status", "     - meaning"]
    for status, meaning in EXIT_STATUSES.items():
        lines += [f"   * - ``{status}``", f"     - {_cell(meaning)}"]
    lines += [
        "",
        "With ``--json`` a command prints exactly one JSON document on stdout (solver output "
        "goes to stderr); every document has a ``provenance`` entry (study hash, package "
        "versions, git commit) besides the keys listed for each command.",
        "",
    ]
    for name, sub in _subparsers(parser).items():
        lines += _heading(f"workbench {name}", "-")
        lines += [_cell(sub.description or ""), "", ".. code-block:: text", ""]
        usage = sub.format_usage().strip().removeprefix("usage: ")
        lines += ["   " + line for line in usage.splitlines()] + [""]
        lines += [".. list-table::", "   :header-rows: 1", "   :widths: 30 15 55", ""]
        lines += ["   * - argument", "     - default", "     - meaning"]
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            if action.required:
                default = "*required*"
            elif action.default in (None, False, [], argparse.SUPPRESS):
                default = "\u2014"
            else:
                default = f"``{action.default}``"
            text = action.help or ""
            check = getattr(action.type, "__qualname__", "")
            if action.choices is None and "_choice" in check:
                allowed = action.type.__closure__[0].cell_contents  # type: ignore[union-attr]
                text = (
                    (text + "; " if text else "")
                    + "one of "
                    + ", ".join(f"``{a}``" for a in allowed)
                )
            lines += [f"   * - {_flag(action)}", f"     - {default}", f"     - {_cell(text)}"]
        lines.append("")
        if name in JSON_KEYS:
            lines += [f"``--json`` prints: {_cell(JSON_KEYS[name])}.", ""]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ API reference


def _public(module: Any) -> list[tuple[str, str]]:
    """(kind, name) of the public functions and classes *module* defines (or lists in __all__)."""
    names = getattr(module, "__all__", None)
    out: list[tuple[str, str]] = []
    for name, obj in vars(module).items():
        if name.startswith("_") or (names is not None and name not in names):
            continue
        if getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isclass(obj):
            out.append(("autoclass", name))
        elif inspect.isfunction(obj):
            out.append(("autofunction", name))
    return out


def api_reference() -> dict[str, str]:
    import workbench

    pages: dict[str, str] = {}
    top = _heading("API reference", "=")
    top += [
        "``import workbench as wb`` gives the curated public API (``wb.__all__``, loaded "
        "lazily). The pages below list the public functions and classes of every package, "
        "module by module.",
        "",
        ".. toctree::",
        "   :maxdepth: 1",
        "",
    ]
    packages = sorted(
        info.name
        for info in pkgutil.iter_modules(workbench.__path__)
        if info.ispkg and info.name not in ("studies",)
    )
    top += ["   api_core"] + [f"   api_{name}" for name in packages] + [""]
    top += _heading("The public API: workbench.__all__", "-")
    exports = workbench._EXPORTS
    for name in workbench.__all__:
        if name == "__version__":
            continue
        module = exports[name]
        obj = getattr(importlib.import_module(module), name)
        kind = "autoclass" if inspect.isclass(obj) else "autofunction"
        top += [f".. {kind}:: workbench.{name}", ""]
    pages["api"] = "\n".join(top) + "\n"
    exported = {(exports[n], n) for n in workbench.__all__ if n in exports}

    core = sorted(
        f"workbench.{info.name}"
        for info in pkgutil.iter_modules(workbench.__path__)
        if not info.ispkg and not info.name.startswith("_")
    )
    for package in ["core", *packages]:
        if package == "core":
            lines = _heading("workbench: errors and notebook display", "=")
            modules = core
        else:
            lines = _heading(f"workbench.{package}", "=")
            base = importlib.import_module(f"workbench.{package}")
            modules = [f"workbench.{package}"] + sorted(
                info.name
                for info in pkgutil.walk_packages(base.__path__, prefix=f"workbench.{package}.")
            )
        for modname in modules:
            module = importlib.import_module(modname)
            members = _public(module)
            if not members:
                continue
            lines += _heading(modname, "-")
            lines += [f".. py:module:: {modname}", ""]
            doc = inspect.getdoc(module) or ""
            first = doc.strip().split("\n\n")[0]
            if first:
                lines += [" ".join(first.split()), ""]
            for kind, name in members:
                options = ["   :members:"] if kind == "autoclass" else []
                if (modname, name) in exported:
                    options.append("   :no-index:")
                lines += [f".. {kind}:: {modname}.{name}", *options, ""]
        pages[f"api_{package}"] = "\n".join(lines) + "\n"
    return pages


# ------------------------------------------------------------------ certificate assumptions

#: method -> the module holding its ``METHOD`` and the name of its assumptions tuple
CERTIFICATES = (
    ("workbench.worstcase.certify.linear", "ASSUMPTIONS"),
    ("workbench.worstcase.certify.fixed_smc.small_gain", "SMC_ASSUMPTIONS"),
    ("workbench.worstcase.certify.adaptive.search", "ASSUMPTIONS"),
    ("workbench.worstcase.certify.adaptive.windowed.argument", "ASSUMPTIONS"),
)


def assumptions() -> str:
    lines: list[str] = []
    for modname, name in CERTIFICATES:
        module = importlib.import_module(modname)
        lines += [f"``{module.METHOD}`` (:mod:`{modname}`)", ""]
        lines += [f"   * {_cell(text)}" for text in getattr(module, name)]
        lines.append("")
    lines += [
        "``star-norm-lmi`` (:mod:`workbench.worstcase.certify.fixed_smc.star_norm`)",
        "",
        "   * those of ``small-gain``, and the sector 0 <= eta tanh(a s) / s <= eta a",
        "",
    ]
    return "\n".join(lines)


# ------------------------------------------------------------------ the build hook


def _write(name: str, text: str) -> None:
    path = OUT / name
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")  # unchanged pages keep their time stamp


def generate(app: Sphinx | None = None) -> None:
    OUT.mkdir(exist_ok=True)
    _write("study.rst", study_reference())
    _write("cli.rst", cli_reference())
    _write("assumptions.rst", assumptions())
    for name, text in api_reference().items():
        _write(f"{name}.rst", text)
    notebook = ROOT / "examples" / "tutorial.ipynb"
    target = OUT / "tutorial.ipynb"
    if not _same_cells(notebook, target):  # an executed copy (.ci/run writes one) is kept
        shutil.copyfile(notebook, target)


def _same_cells(source: Path, copy: Path) -> bool:
    """Whether *copy* is *source* (perhaps executed): the same cells, outputs aside."""
    if not copy.is_file():
        return False

    def cells(path: Path) -> list[tuple[str, str]]:
        found = json.loads(path.read_text(encoding="utf-8"))["cells"]
        return [(c["cell_type"], "".join(c["source"])) for c in found]

    return cells(source) == cells(copy)


def setup(app: Sphinx) -> dict[str, Any]:
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "version": "1"}
