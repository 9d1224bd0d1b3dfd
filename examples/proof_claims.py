"""The stability proof's claims: each with its verdict, margin and how it was checked.

Usage: python examples/proof_claims.py [OUT_DIR]   (prints only; OUT_DIR is accepted and unused)

Every verdict is re-checked independently of the solver that produced it (exact arithmetic or a
second method); ``holds``, ``fails`` and ``inconclusive`` are outcomes, not errors.
"""

from __future__ import annotations

from collections import Counter

import workbench as wb


def main() -> None:
    claims = wb.prove(wb.load_study())
    for claim in claims:
        margin = "-" if claim.margin is None else f"{claim.margin:.3g}"
        print(f"{claim.id:28s} eq. {claim.equation:18s} {claim.verdict:13s} margin {margin}")
    print(dict(Counter(claim.verdict for claim in claims)))


if __name__ == "__main__":
    main()
