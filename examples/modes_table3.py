"""The beam's natural frequencies beside the paper's Table III.

Usage: python examples/modes_table3.py [OUT_DIR]   (prints only; OUT_DIR is accepted and unused)

The study as printed (Tables I and II) gives a bare beam about 20 % below Table III on all three
modes; the table shows both, mode by mode.
"""

from __future__ import annotations

import workbench as wb
from workbench.beam.modes import natural_frequencies as modes


def main() -> None:
    study = wb.load_study()
    data = modes(study=study).data
    print(f"{'mode':>4} {'bare Hz':>9} {'Table III':>9} {'patched Hz':>11} {'Table III':>9}")
    rows = zip(
        data["bare"]["hz"],
        data["paper"]["bare_hz"],
        data["with_patches"]["hz"],
        data["paper"]["with_patches_hz"],
        strict=True,
    )
    for i, (bare, paper_bare, patched, paper_patched) in enumerate(rows, start=1):
        print(f"{i:>4} {bare:9.4f} {paper_bare:9.4f} {patched:11.4f} {paper_patched:9.4f}")
    first = data["bare"]["hz"][0] / data["paper"]["bare_hz"][0] - 1
    print(f"bare fundamental {100 * first:+.1f} % against Table III")


if __name__ == "__main__":
    main()
