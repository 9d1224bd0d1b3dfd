"""Model export: CasADi files load in a fresh process, generated C agrees, matrices round-trip."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import scipy.io
import scipy.linalg

from workbench.commands.cli import main
from workbench.errors import ParameterError
from workbench.export import write as export
from workbench.export.symbolic import closed_loop
from workbench.study.model import load_study, with_overrides

FUNCTIONS = ("plant_design", "plant_truth", "closed_loop", "rk4_step", "simulator")
C_TOL = 1e-12


@pytest.fixture(scope="module")
def study():
    """The paper's study with every scenario cut to 0.2 s (a 200-step simulator)."""
    base = load_study()
    overrides: dict[str, float] = {}
    for name in base.scenarios:
        overrides[f"scenarios.{name}.duration"] = 0.2
        overrides[f"scenarios.{name}.control_on"] = 0.1
    return with_overrides(base, overrides)


@pytest.fixture(scope="module")
def functions(study):
    return export.export_functions(study)


def _inputs(f: ca.Function, x0: np.ndarray, seed: int) -> dict[str, np.ndarray]:
    """Inputs for *f* by name: a state near the loop's x0, a sine disturbance, control on."""
    rng = np.random.default_rng(seed)
    out: dict[str, np.ndarray] = {}
    for i in range(f.n_in()):
        name, (rows, cols) = f.name_in(i), f.size_in(i)
        if name == "x0":  # the whole horizon from the loop's own initial state
            value = x0.reshape(-1, 1)
        elif name == "x" and rows == x0.size:
            value = x0.reshape(-1, 1) + 0.1 * rng.standard_normal((rows, 1))
        elif name == "on":
            value = (np.arange(cols) >= cols // 2).astype(float).reshape(1, cols)
        elif name == "d" and cols > 1:
            value = 0.5 * np.sin(2 * np.pi * 1.6 * 1e-3 * np.arange(cols)).reshape(1, cols)
        else:
            value = 0.1 * rng.standard_normal((rows, cols))
        out[name] = value
    return out


def _evaluate(f: ca.Function, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: np.array(v) for k, v in f.call({k: ca.DM(v) for k, v in inputs.items()}).items()}


@pytest.fixture(scope="module")
def cases(study, functions):
    x0 = np.asarray(export.export_matrices(study)["loop_x0"], float).ravel()
    out = {}
    for seed, (name, f) in enumerate(functions.items()):
        inputs = _inputs(f, x0, seed)
        out[name] = (inputs, _evaluate(f, inputs))
    return out


def test_casadi_files_load_in_a_fresh_process_with_identical_outputs(study, cases, tmp_path):
    out = tmp_path / "casadi"
    result = export.write_export(study=study, fmt="casadi", out=out)
    assert sorted(Path(p).name for p in result.data["files"]) == sorted(
        [f"{n}.casadi" for n in FUNCTIONS] + ["README.md", "manifest.json"]
    )
    given = {f"{n}|{k}": v for n, (i, _) in cases.items() for k, v in i.items()}
    np.savez(tmp_path / "inputs.npz", **given)
    script = textwrap.dedent(
        """
        import sys, casadi, numpy as np
        folder, names = sys.argv[1], sys.argv[2].split(",")
        given = np.load(folder + "/../inputs.npz")
        out = {}
        for name in names:
            f = casadi.Function.load(f"{folder}/{name}.casadi")
            assert f.name() == name
            args = {k.split("|")[1]: given[k] for k in given.files if k.split("|")[0] == name}
            for k, v in f.call({k: casadi.DM(v) for k, v in args.items()}).items():
                out[f"{name}|{k}"] = np.array(v)
        np.savez(folder + "/../outputs.npz", **out)
        """
    )
    proc = subprocess.run(
        [sys.executable, "-I", "-c", script, str(out), ",".join(FUNCTIONS)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    loaded = np.load(tmp_path / "outputs.npz")
    for name, (_, expected) in cases.items():
        for key, value in expected.items():
            assert np.all(np.isfinite(value)), (name, key)
            assert np.array_equal(loaded[f"{name}|{key}"], value), (name, key)
    assert list(tmp_path.glob("jit_tmp*")) == []


def test_casadi_export_is_small_and_chained_blocks_equal_one_long_call(tmp_path):
    """The paper's 40 s study: the folder stays under 4 MB; a fresh process chaining the block
    simulator over 2.5 blocks reproduces one 2500-step in-process RK4 call bit for bit."""
    from workbench.sim.integrators import rk4_simulator

    study = load_study()
    out = tmp_path / "casadi"
    export.write_export(study=study, fmt="casadi", out=out)
    total = sum(f.stat().st_size for f in out.iterdir())
    assert total <= 4e6, total
    assert export.block_steps(study) == export.BLOCK_STEPS < export.horizon_steps(study)
    n = 2 * export.BLOCK_STEPS + export.BLOCK_STEPS // 2
    loop = closed_loop(study, "mrac_smc", "design")
    x0 = np.asarray(loop.x0, float).reshape(-1, 1)
    d = 0.5 * np.sin(2 * np.pi * 1.6 * 1e-3 * np.arange(n)).reshape(1, n)
    r = np.zeros((1, n))
    on = (np.arange(n) >= 300).astype(float).reshape(1, n)
    np.savez(tmp_path / "inputs.npz", x0=x0, d=d, r=r, on=on)
    script = textwrap.dedent(
        """
        import sys, casadi, numpy as np
        folder = sys.argv[1]
        f = casadi.Function.load(folder + "/simulator.casadi")
        given = np.load(folder + "/../inputs.npz")
        block, n = f.size2_in(1), given["d"].shape[1]
        state, parts = given["x0"], {k: [] for k in f.name_out()}
        for start in range(0, n, block):
            stop = min(n, start + block)
            args = {"x0": state}
            for k in ("d", "r", "on"):
                chunk = np.zeros((1, block))
                chunk[:, : stop - start] = given[k][:, start:stop]
                args[k] = chunk
            res = f.call({k: casadi.DM(v) for k, v in args.items()})
            for k in parts:
                parts[k].append(np.array(res[k])[:, : stop - start])
            state = parts["x"][-1][:, -1:]
        np.savez(folder + "/../outputs.npz", **{k: np.hstack(v) for k, v in parts.items()})
        """
    )
    proc = subprocess.run(
        [sys.executable, "-I", "-c", script, str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    loaded = np.load(tmp_path / "outputs.npz")
    long_call = rk4_simulator(loop, dt=study.simulation.dt, n_steps=n)(x0, d, r, on)
    chained = export.simulate_chained(export.export_functions(study)["simulator"], x0, d, r, on)
    for key, value in zip(("x", "y", "u", "tip"), long_call, strict=True):
        expected = np.array(value)
        assert expected.shape[1] == n and np.all(np.isfinite(expected))
        assert np.array_equal(loaded[key], expected), key
        assert np.array_equal(chained[key], expected), key


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
def test_generated_c_compiles_and_matches_in_process_functions(study, functions, cases, tmp_path):
    out = tmp_path / "c"
    export.write_export(study=study, fmt="c", out=out)
    build = tmp_path / "build"
    build.mkdir()
    worst = 0.0
    for name in FUNCTIONS:
        source, header = out / f"{name}.c", out / f"{name}.h"
        assert header.is_file() and f"int {name}(" in header.read_text()
        lib = build / f"lib{name}.so"
        proc = subprocess.run(
            ["gcc", "-O2", "-shared", "-fPIC", str(source), "-o", str(lib), "-lm"],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=build,
        )
        assert proc.returncode == 0, proc.stderr
        compiled = ca.external(name, str(lib))
        assert compiled.name_in() == functions[name].name_in()
        assert compiled.name_out() == functions[name].name_out()
        inputs, expected = cases[name]
        got = _evaluate(compiled, inputs)
        for key, value in expected.items():
            diff = float(np.max(np.abs(got[key] - value)))
            worst = max(worst, diff)
            assert diff <= C_TOL, (name, key, diff)
    assert worst <= C_TOL


def test_mat_round_trip_and_independent_relations(study, tmp_path):
    export.write_export(study=study, fmt="mat", out=tmp_path / "mat")
    mats = export.export_matrices(study)
    loaded = scipy.io.loadmat(str(tmp_path / "mat" / "matrices.mat"))
    for name, value in mats.items():
        assert np.array_equal(loaded[name], value), name
    assert str(loaded["study_hash"][0]) == study.hash
    # independent checks of what was exported
    M, K = mats["M"], mats["K"]
    assert np.allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max())
    # M, K are the study's mesh, the design plant's (the truth plant's mesh is the converged one)
    omega = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[:3])
    np.testing.assert_allclose(mats["design_omega"].ravel(), omega[:1], rtol=1e-9)
    for which in ("design", "truth"):
        poles = np.linalg.eigvals(mats[f"{which}_A"])
        np.testing.assert_allclose(
            np.sort(np.abs(poles))[::2], mats[f"{which}_omega"].ravel(), rtol=1e-9
        )
    theta4 = mats["theta_star"][-1, 0]
    np.testing.assert_allclose(mats["Bbar_c"], mats["B_c"] * theta4, rtol=1e-13)
    p0 = study.mrac.p0
    np.testing.assert_allclose(
        mats["B_1"], mats["A_c"] @ mats["Bbar_c"] + p0 * mats["Bbar_c"], rtol=1e-10, atol=1e-12
    )
    k_m = study.mrac.reference_num[0]
    k_p = (mats["design_C"] @ mats["design_A"] @ mats["design_B"]).item()
    np.testing.assert_allclose(theta4, k_m / k_p, rtol=1e-9)


def test_json_round_trip_and_metadata(study, tmp_path):
    result = export.write_export(study=study, fmt="json", out=tmp_path / "j")
    doc = json.loads((tmp_path / "j" / "matrices.json").read_text())
    mats = export.export_matrices(study)
    assert set(doc["matrices"]) == set(mats)
    for name, value in mats.items():
        assert np.array_equal(np.array(doc["matrices"][name]["data"]), value), name
        assert doc["matrices"][name]["shape"] == list(value.shape)
    assert doc["study_hash"] == study.hash and doc["study"] == study.name
    assert doc["versions"]["casadi"] == ca.__version__
    readme = (tmp_path / "j" / "README.md").read_text()
    for word in ("matrices.json", "MATLAB", "Python", "theta_star", study.hash):
        assert word in readme
    assert [Path(f).name for f in result.data["files"]] == [
        "matrices.json",
        "README.md",
        "manifest.json",
    ]


def test_cli_json_prints_the_files(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["export", "--format", "json", "--out", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["files"] and all(Path(f).is_file() for f in doc["files"])
    assert {Path(f).parent for f in doc["files"]} == {out}


def test_a_failing_export_leaves_nothing_and_keeps_the_earlier_one(study, tmp_path, monkeypatch):
    out = tmp_path / "exp"
    export.write_export(study=study, fmt="json", out=out)
    before = sorted(p.name for p in out.iterdir())

    def broken(folder, mats, study):
        (folder / "matrices.mat").write_bytes(b"partial")
        raise RuntimeError("disk full")

    monkeypatch.setattr(export, "_write_mat", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        export.write_export(study=study, fmt="mat", out=out)
    assert sorted(p.name for p in out.iterdir()) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["exp"]  # no temporary folder left
    with pytest.raises(RuntimeError):
        export.write_export(study=study, fmt="mat", out=tmp_path / "fresh")
    assert not (tmp_path / "fresh").exists()


def test_bad_format_and_foreign_folder_are_parameter_errors(study, tmp_path, capsys):
    with pytest.raises(ParameterError, match="--format must be one of casadi, c, mat, json"):
        export.write_export(study=study, fmt="xls", out=tmp_path / "x")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    with pytest.raises(ParameterError, match="new or empty folder"):
        export.write_export(study=study, fmt="json", out=mine)
    assert (mine / "thesis.tex").read_text() == "precious"
    assert main(["export", "--format", "xls", "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--format must be one of" in err
