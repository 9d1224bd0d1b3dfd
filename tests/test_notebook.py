"""Records show as HTML tables in notebooks: Trajectory, Plant and a design result."""

from __future__ import annotations

import json
import re

import control
import numpy as np

import workbench as wb
from workbench.results.record import Result
from workbench.study.model import DEFAULT_STUDY


def _cells(html: str) -> dict[str, str]:
    return dict(re.findall(r"<tr><th>(.*?)</th><td>(.*?)</td></tr>", html))


def test_a_trajectory_shows_its_controller_and_its_peaks() -> None:
    study = wb.with_overrides(
        wb.load_study(), {"scenarios.fig2.duration": 1.0, "scenarios.fig2.control_on": 0.5}
    )
    tr = wb.simulate_scenario(study, "fig2", "mrac_smc", jit=False)
    cells = _cells(tr._repr_html_())
    assert cells["controller"] == "mrac_smc" and cells["plant"] == "design"
    assert float(cells["y peak"]) == float(f"{np.max(np.abs(tr.y)):.6g}")
    assert float(cells["duration (s)"]) == 1.0 and cells["diverged"] == "no"


def test_a_plant_shows_its_frequencies_in_hz() -> None:
    plant = wb.Plant.from_transfer_function(control.tf([0.6], [1, 0.16, 64]))
    cells = _cells(plant._repr_html_())
    assert float(cells["natural frequencies (Hz)"]) == float(f"{8 / (2 * np.pi):.6g}")
    assert cells["relative degree"] == "2" and cells["states"] == "2"


def test_a_design_result_shows_the_chosen_design_beside_the_input() -> None:
    data = json.loads((DEFAULT_STUDY.parent / "paper-redesign.json").read_text())
    data.pop("provenance", None)
    cells = _cells(Result(kind="design", data=data)._repr_html_())
    chosen, paper = data["chosen"], data["paper"]
    bound = cells["certified bound (input design)"]
    assert bound == f"{chosen['bound']:.6g} ({paper['bound']:.6g})"
    assert cells["eta (input design)"] == f"{chosen['parameters']['eta']:.4g} (0.5)"
    assert cells["certified over the uncertainty box"] == str(data["robust"]["bound"]["certified"])


def test_every_cell_is_escaped() -> None:
    html = Result(kind="<b>x</b>", data={"note": "<script>"})._repr_html_()
    assert "<script>" not in html and "&lt;script&gt;" in html
