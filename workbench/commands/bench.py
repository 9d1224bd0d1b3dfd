"""``workbench bench``: benchmarks against peers, reported as ratios."""

from __future__ import annotations

import argparse

from workbench.results.record import Result

HELP = "benchmarks against peers, reported as ratios"
#: ``workbench bench`` takes no study argument: its benchmarks run on the paper study, those that
#: take one (:func:`workbench.bench.registry.takes_study`) on ``--study FILE``.
STUDY = False


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--only", action="append", default=None, help="benchmark name (repeatable)")
    parser.add_argument(
        "--study",
        dest="study_file",  # loaded here: the CLI loads a ``study`` option as the command's study
        default=None,
        help="study TOML for the benchmarks that take one (certified_region, certified_coverage, "
        "certified_plants, ...; default: each its own)",
    )


def command(*, only: list[str] | None = None, study_file: str | None = None) -> Result:
    """:func:`workbench.bench.registry.run_benchmarks`, on ``--study`` when given."""
    from workbench.bench.registry import run_benchmarks
    from workbench.study.model import load_study

    study = None if study_file is None else load_study(study_file)
    return run_benchmarks(only=only, study=study)


def format_text(result: Result) -> str:
    lines = [f"{'benchmark':24s} {'workbench_s':>12s} {'peer_s':>10s} {'ratio':>9s}  peer"]
    for name, b in result.data["benchmarks"].items():
        ws, ps, ratio = b.get("workbench_s"), b.get("peer_s"), b.get("ratio")
        fmt = lambda v: f"{v:.4g}" if isinstance(v, int | float) else str(v)  # noqa: E731
        lines.append(f"{name:24s} {fmt(ws):>12s} {fmt(ps):>10s} {fmt(ratio):>9s}  {b.get('peer')}")
    study = result.data.get("study")
    if study:
        lines.append(f"study: {study['name']} ({study['hash'][:12]})")
    return "\n".join(lines)
