"""``workbench modes``: natural frequencies with and without patches, beside Table III."""

from __future__ import annotations

import argparse

from workbench.commands.options import positive_int
from workbench.results.record import Result
from workbench.runtime.limits import MAX_ELEMENTS
from workbench.study.model import Study

HELP = "natural frequencies with and without patches, beside Table III"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--elements", type=positive_int("--elements", MAX_ELEMENTS), default=None)


def command(*, study: Study | None = None, elements: int | None = None) -> Result:
    """:func:`workbench.beam.modes.natural_frequencies`."""
    from workbench.beam.modes import natural_frequencies

    return natural_frequencies(study=study, elements=elements)


def format_text(result: Result) -> str:
    """A table of the first modes beside Table III, then the plants and the calibration."""
    d = result.data
    p, rel = d["paper"], d["relative_error"]
    lines = [
        f"Natural frequencies, {d['elements']} elements, parameters {d['parameters']}",
        f"{'mode':>4}  {'bare Hz':>9} {'Table III':>9} {'error':>8}   "
        f"{'patched Hz':>10} {'Table III':>9} {'error':>8}",
    ]
    for i in range(len(d["bare"]["hz"])):
        lines.append(
            f"{i + 1:>4}  {d['bare']['hz'][i]:>9.4f} {p['bare_hz'][i]:>9.4f} "
            f"{rel['bare_vs_hz'][i]:>+8.2%}   {d['with_patches']['hz'][i]:>10.4f} "
            f"{p['with_patches_hz'][i]:>9.4f} {rel['with_patches_vs_hz'][i]:>+8.2%}"
        )
    ref = d["mesh_reference"]
    lines.append(
        f"Converged mesh ({ref['mesh']}, {ref['elements']} elements): bare "
        + ", ".join(f"{v:.4f}" for v in ref["bare"]["hz"])
        + " Hz; with patches "
        + ", ".join(f"{v:.4f}" for v in ref["with_patches"]["hz"])
        + " Hz"
    )
    for row in d["table3_inconsistencies"]:
        lines.append(
            f"Table III itself: {row['column']} mode {row['mode']} {row['printed_rad_s']} rad/s "
            f"is {row['rad_s_as_hz']:.4f} Hz, printed {row['printed_hz']} Hz"
        )
    conv = d["truth_mesh"]
    lines.append(
        f"Truth plant mesh ({conv['truth_plant']}): conforming meshes refined until the first "
        f"{conv['modes']} patched modes change by < {conv['tolerance']:.2g}"
    )
    for level in conv["levels"]:
        change = level["change"]
        lines.append(
            f"  {level['elements']:>5} elements: "
            + ", ".join(f"{v:.5f}" for v in level["hz"])
            + " Hz"
            + ("" if change is None else "; change " + ", ".join(f"{c:.1e}" for c in change))
        )
    mesh = d["calibration"]["report_mesh"]
    lines.append(
        "Single parameter reproducing Table III's bare beam (least squares, 3 modes, "
        f"converged mesh of {mesh['elements']} elements):"
    )
    for name, fit in d["calibration"]["single_parameter_fits_table3_bare"].items():
        lines.append(
            f"  {name:22s} {fit['initial']:.5g} -> {fit['fitted']:.5g} "
            f"(x{fit['ratio']:.4f}), rms residual {fit['residual_rms']:.2%}, "
            + (
                "closed form"
                if fit.get("method") == "closed_form"
                else f"{fit['iterations']} iterations"
            )
        )
    m = d["calibration"]["measured_fundamental"]
    lines.append(
        f"Measured 1.6 Hz with patches: {m['parameter']} {m['initial']:.5g} -> {m['fitted']:.5g}"
    )
    if "fit" in d["calibration"]:
        f = d["calibration"]["fit"]
        lines.append(
            f"Calibrated ({f['target']}, {f['modes']} modes): {f['parameter']} = "
            f"{f['fitted']:.6g}, rms residual {f['residual_rms']:.3%}, {f['iterations']} iterations"
        )
    for name, s in d["plants"].items():
        lines.append(
            f"{name} plant ({len(s['natural_frequencies_rad_s'])} modes, y = {s['output']}): "
            f"k_p = {s['k_p']:.4g}, DC gain = {s['dc_gain']:.4g}, "
            f"relative degree {s['relative_degree']}, sign(k_p) = {s['sign_kp']:+d}"
        )
    return "\n".join(lines)
