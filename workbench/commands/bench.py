"""``workbench bench``: benchmarks against peers, reported as ratios."""

from __future__ import annotations

import argparse

from workbench.results.record import Result

HELP = "benchmarks against peers, reported as ratios"
#: ``workbench bench`` takes no study.
STUDY = False


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--only", action="append", default=None, help="benchmark name (repeatable)")


def command(*, only: list[str] | None = None) -> Result:
    """:func:`workbench.bench.registry.run_benchmarks`."""
    from workbench.bench.registry import run_benchmarks

    return run_benchmarks(only=only)


def format_text(result: Result) -> str:
    lines = [f"{'benchmark':24s} {'workbench_s':>12s} {'peer_s':>10s} {'ratio':>9s}  peer"]
    for name, b in result.data["benchmarks"].items():
        ws, ps, ratio = b.get("workbench_s"), b.get("peer_s"), b.get("ratio")
        fmt = lambda v: f"{v:.4g}" if isinstance(v, int | float) else str(v)  # noqa: E731
        lines.append(f"{name:24s} {fmt(ws):>12s} {fmt(ps):>10s} {fmt(ratio):>9s}  {b.get('peer')}")
    return "\n".join(lines)
