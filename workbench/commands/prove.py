"""``workbench prove``: check the stability proof's claims (LMIs, SPR, Lyapunov)."""

from __future__ import annotations

import argparse

from workbench.results.record import Result
from workbench.study.model import Study
from workbench.verify.claim import Claim

HELP = "check the stability proof's claims (LMIs, SPR, Lyapunov)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options beyond the study and ``--json``."""


def command(*, study: Study) -> Result:
    """:func:`workbench.verify.claims.check_claims`."""
    from workbench.verify.claims import check_claims

    return check_claims(study=study)


def format_text(result: Result) -> str:
    """A readable table: id, equation, verdict, margin, then the statement."""
    rows = [Claim.from_dict(c) for c in result.data["claims"]]
    lines = [f"{'claim':32s} {'eq.':26s} {'verdict':13s} {'margin':>11s}"]
    lines.append("-" * len(lines[0]))
    for c in rows:
        margin = "-" if c.margin is None else f"{c.margin:.4g}"
        lines.append(f"{c.id:32s} {c.equation:26s} {c.verdict:13s} {margin:>11s}")
    s = result.data["summary"]
    lines.append("-" * len(lines[0]))
    lines.append(
        f"{s['holds']} hold, {s['fails']} fail, {s['inconclusive']} inconclusive "
        f"in {result.data['wall_s']:.2f} s (details: --json)"
    )
    return "\n".join(lines)
