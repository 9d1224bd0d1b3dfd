"""``workbench modes``: the JSON contract, the text table, bad input, and the mode-shape figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from workbench.commands.cli import main
from workbench.commands.modes import command, format_text
from workbench.figures.modes import mode_shapes_figure
from workbench.results.record import Result
from workbench.study.model import DEFAULT_STUDY, load_study, with_overrides


def run_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert main(["modes", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_modes_json_has_the_interface_keys(capsys: pytest.CaptureFixture[str]) -> None:
    doc = run_json(capsys)
    assert doc["elements"] == 6 and doc["parameters"] == "as_given"
    for block in ("bare", "with_patches"):
        assert len(doc[block]["hz"]) == 3 and len(doc[block]["rad_s"]) == 3
    assert doc["paper"]["bare_hz"] == [1.5225, 9.5286, 27.083]
    assert doc["paper"]["with_patches_hz"] == [1.6339, 10.093, 28.164]
    # Tables I/II give a bare fundamental 20.5 % below Table III (1.2104 Hz, not 1.5225 Hz)
    assert doc["bare"]["hz"][0] == pytest.approx(1.2104, abs=1e-4)
    assert doc["relative_error"]["bare_vs_hz"][0] == pytest.approx(-0.205, abs=1e-3)
    (row,) = doc["table3_inconsistencies"]
    assert (row["column"], row["mode"]) == ("bare", 2)
    assert row["rad_s_as_hz"] == pytest.approx(9.563, abs=1e-3)
    for which in ("design", "truth"):
        plant = doc["plants"][which]
        assert plant["relative_degree"] == 2 and plant["sign_kp"] == 1
    # the fits are made on the converged mesh: the closed-form least-squares thickness of the
    # analytic cantilever, beta_i^2 / L^2 sqrt(E T^2 / 12 rho) scaled by s = sum q / sum q^2
    beta_l = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613])
    b = load_study().beam
    analytic = beta_l**2 / b.length**2 * np.sqrt(b.youngs_modulus * b.thickness**2 / 12 / b.density)
    q = analytic / np.array(doc["paper"]["bare_rad_s"])
    fits = doc["calibration"]["single_parameter_fits_table3_bare"]
    assert fits["beam.thickness"]["fitted"] == pytest.approx(
        b.thickness * q.sum() / (q**2).sum(), rel=1e-4
    )
    conv = doc["truth_mesh"]
    assert conv["truth_plant"] == "converged" and conv["converged"]
    assert max(conv["levels"][-1]["change"]) < conv["tolerance"] == 1e-3
    assert doc["calibration"]["report_mesh"]["elements"] == conv["elements"]


def test_modes_elements_option_changes_the_mesh(capsys: pytest.CaptureFixture[str]) -> None:
    doc = run_json(capsys, "--elements", "20")
    assert doc["elements"] == 20
    assert doc["bare"]["hz"][0] == pytest.approx(doc["mesh_reference"]["bare"]["hz"][0], rel=1e-6)
    # the calibration report and the truth plant belong to the beam, not to the chosen mesh
    default = json.loads(json.dumps(command(study=load_study()).data))
    assert doc["calibration"] == default["calibration"]
    assert doc["plants"]["truth"] == default["plants"]["truth"]
    assert doc["plants"]["design"] != default["plants"]["design"]


@pytest.mark.parametrize("value", ["0", "-2", "1", "abc", "2.5"])
def test_bad_elements_exit_2_with_one_line(capsys: pytest.CaptureFixture[str], value: str) -> None:
    assert main(["modes", "--elements", value]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("workbench: error: --elements must be")


def test_missing_study_file_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["modes", str(tmp_path / "nope.toml")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_text_output_is_a_table_beside_table_iii(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["modes"]) == 0
    text = capsys.readouterr().out
    assert "Table III" in text and "-20.50%" in text and "k_p" in text


def test_calibrated_study_reports_its_fit() -> None:
    study = with_overrides(load_study(), {"calibration.mode": "calibrated"})
    result = command(study=study)
    assert result.data["parameters"] == "calibrated"
    fit = result.data["calibration"]["fit"]
    assert fit["parameter"] == "beam.thickness" and fit["target"] == "table3_bare"
    assert result.data["bare"]["rad_s"] == pytest.approx(list(fit["fitted_rad_s"]), rel=1e-9)
    assert "Calibrated (table3_bare, 3 modes)" in format_text(result)


def test_saved_result_reloads_and_draws_the_mode_shapes(tmp_path: Path) -> None:
    result = command(study=load_study())
    loaded = Result.load(result.save(tmp_path / "modes"))
    assert loaded.data == result.data
    fig = mode_shapes_figure(loaded)
    assert len(fig.axes) == 3
    fig.savefig(tmp_path / "modes.png")
    assert (tmp_path / "modes.png").stat().st_size > 0


PAPER = DEFAULT_STUDY


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("start = 0.1835 ", "start = 0.9 ", "beam.patches.actuator must lie on the beam"),
        ('face = "bottom"', 'face = "top"', "must not overlap"),
        ("elements = 6 ", "elements = 0 ", "beam.elements must be an integer >= 1"),
        ("thickness = 1.0e-3 ", "thickness = -1.0e-3 ", "beam.thickness must be a number > 0"),
        ("length = 0.826 ", 'length = "long" ', "beam.length must be a number"),
        ("elements = 6 ", "elements = 6\nelemnts = 3 ", "did you mean 'elements'"),
    ],
)
def test_bad_study_files_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, old: str, new: str, message: str
) -> None:
    text = PAPER.read_text()
    assert old in text
    study = tmp_path / "bad.toml"
    study.write_text(text.replace(old, new, 1))
    assert main(["modes", str(study), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert message in line
