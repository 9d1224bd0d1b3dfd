"""Beyond the paper: the region where W_m(s)(s + p0) is SPR, and the design's place in it."""

from __future__ import annotations

import numpy as np

from workbench.verify.claim import Claim
from workbench.verify.context import ProofContext, claim
from workbench.verify.regions import design_point, spr_region

ID = "spr-design-margin"
EQUATION = "24-26 (sweep)"
STATEMENT = (
    "The design (p0, zeta_m, omega_m) lies strictly inside the region where W_m(s)(s + p0) is "
    "SPR, which is exactly 0 < p0 < 2 zeta_m omega_m."
)

P0 = np.linspace(0.25, 3.0, 4)
ZETA = np.linspace(0.01, 0.3, 6)
OMEGA = np.linspace(2.0, 30.0, 5)
FIG_ZETA = np.linspace(0.005, 0.2, 20)
FIG_OMEGA = np.linspace(2.0, 25.0, 20)


def check(ctx: ProofContext) -> Claim:
    if len(ctx.study.mrac.reference_num) != 1 or len(ctx.study.mrac.reference_den) != 3:
        return claim(
            ID,
            EQUATION,
            STATEMENT,
            verdict="inconclusive",
            margin=None,
            method="the (zeta_m, omega_m) region is defined for W_m = k_m / (s^2 + b1 s + b0)",
            evidence={"reference_den": list(ctx.study.mrac.reference_den)},
        )
    region = spr_region(p0=P0, zeta_m=ZETA, omega_m=OMEGA, k_m=ctx.em.k_m)
    point = design_point(ctx.study.mrac)
    plane = spr_region(
        p0=np.array([point["p0"]]), zeta_m=FIG_ZETA, omega_m=FIG_OMEGA, k_m=ctx.em.k_m
    )
    ctx.arrays.update(
        spr_region_zeta=FIG_ZETA,
        spr_region_omega=FIG_OMEGA,
        spr_region_spr=plane["spr"][0].astype(np.uint8),
        spr_region_design=np.array([point["p0"], point["zeta_m"], point["omega_m"]]),
    )
    inside = point["margin"] > 0
    formula_ok = region["mismatches"] == 0 and plane["mismatches"] == 0
    verdict = "holds" if inside and formula_ok else "fails"
    if not formula_ok:
        verdict = "inconclusive"
    return claim(
        ID,
        EQUATION,
        STATEMENT,
        verdict=verdict,
        margin=point["relative_margin"],
        method=(
            "exact SPR test at every point of a (p0, zeta_m, omega_m) grid, compared with the "
            "analytic boundary p0 = 2 zeta_m omega_m; margin = (2 zeta_m omega_m - p0) / "
            "(2 zeta_m omega_m) at the design (0: on the boundary)"
        ),
        evidence={
            "design": point,
            "grid_points": int(region["spr"].size),
            "grid_spr_fraction": float(np.mean(region["spr"])),
            "mismatches_with_formula": region["mismatches"] + plane["mismatches"],
            "figure_plane_points": int(plane["spr"].size),
            "p0_max_for_design_reference": 2 * point["zeta_m"] * point["omega_m"],
            "figure": "workbench.figures.spr_region",
        },
    )
