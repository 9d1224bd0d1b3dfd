"""Malformed studies, several faults at once: always a one-line ParameterError naming a field.

A hypothesis generator applies up to four simultaneous mutations to the default study (wrong
types, out-of-range or non-finite values, missing and unknown keys, tables where values belong
and the reverse). The loader raises :class:`ParameterError` (never another exception) or
returns a valid study; the CLI turns every rejected study into exit status 2 and one line.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from workbench.commands.cli import main
from workbench.errors import ParameterError
from workbench.runtime.limits import MAX_ELEMENTS, MAX_STEPS
from workbench.study.model import DEFAULT_STUDY, load_study, study_from_dict

RAW = tomllib.loads(DEFAULT_STUDY.read_text())


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            out += _paths(value, (*prefix, i))
    return out


PATHS = _paths(RAW)
WRONG = st.one_of(
    st.booleans(),
    st.text(max_size=6),
    st.integers(-(10**12), 10**12),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e300, math.inf, -math.inf, math.nan]),
    st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.sampled_from(["a", "length", "kind"]), st.integers(0, 2), max_size=2),
)
MUTATION = st.tuples(
    st.sampled_from(["replace", "delete", "extra", "wrap"]), st.sampled_from(PATHS), WRONG
)


def _apply(raw: dict, kind: str, path: tuple, value: Any) -> None:
    node: Any = raw
    for key in path[:-1]:
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            return  # an earlier mutation removed or replaced this branch
    key = path[-1]
    try:
        if kind == "replace":
            node[key] = value
        elif kind == "delete":
            del node[key]
        elif kind == "extra" and isinstance(node, dict):
            node[f"{key}_typo"] = value
        elif kind == "wrap":  # a nesting error: the value inside a table, or a table as a list
            node[key] = {"value": node[key]} if not isinstance(node[key], dict) else [node[key]]
    except (KeyError, IndexError, TypeError):
        return


@st.composite
def malformed(draw: Any) -> dict:
    raw = copy.deepcopy(RAW)
    for kind, path, value in draw(st.lists(MUTATION, min_size=1, max_size=4)):
        _apply(raw, kind, path, value)
    return raw


def _toml(value: Any) -> str:
    """*value* as a TOML value (inline tables for tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, int | float | str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml(v)}" for k, v in value.items()) + "}"


def _check_message(text: str) -> None:
    assert "\n" not in text and 0 < len(text) < 600
    assert "Traceback" not in text


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw=malformed())
def test_several_faults_at_once_give_only_a_parameter_error(raw: dict) -> None:
    try:
        study_from_dict(raw)
    except ParameterError as exc:
        _check_message(str(exc))


@settings(
    max_examples=15,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(raw=malformed())
def test_a_rejected_study_is_exit_2_with_one_line(raw: dict, tmp_path_factory, capsys) -> None:
    try:
        study_from_dict(raw)
        assume(False)  # a mutation that left a valid study: not this test's subject
    except ParameterError:
        pass
    path = tmp_path_factory.mktemp("s") / "bad.toml"
    path.write_text("\n".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in raw.items()))
    capsys.readouterr()  # the captured output of earlier examples
    assert main(["modes", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("workbench: error: ") and captured.err.count("\n") == 1


def _mutate(path: str, value: object) -> dict:
    raw = copy.deepcopy(RAW)
    node = raw
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[k]
    node[keys[-1]] = value
    return raw


@pytest.mark.parametrize(
    ("path", "value", "expected"),
    [
        # strict types: no bool for a number, no string for a number or a boolean
        ("beam.density", True, "beam.density must be a number, got True"),
        ("beam.length", "0.826", "beam.length must be a number, got '0.826'"),
        ("simulation.jit", "yes", "simulation.jit must be true or false, got 'yes'"),
        ("simulation.jit", 1, "simulation.jit must be true or false, got 1"),
        ("mrac.theta0", [-4.0, True, -5.0, -2.0], "mrac.theta0[1] must be a number, got True"),
        ("study.name", 7, "study.name must be a string, got 7"),
        ("beam.elements", 6.0, "beam.elements must be an integer, got 6.0"),
        # non-finite numbers name the field and its range
        ("beam.length", math.inf, "beam.length must be a finite number > 0, got inf"),
        ("smc.eta", math.nan, "smc.eta must be a finite number >= 0, got nan"),
        ("mrac.gamma", [18.0, math.inf, 10.0, 10.0], "mrac.gamma[1] must be a finite number"),
        # physically meaningless values
        ("beam.patches.actuator.width", 0.0, "beam.patches.actuator.width must be a number > 0"),
        ("beam.patches.actuator.length", 0, "beam.patches.actuator.length must be a number > 0"),
        ("beam.patches.sensor.thickness", 0.0, "beam.patches.sensor.thickness must be a number"),
        ("beam.patches.actuator.d31", 0.0, "beam.patches.actuator.d31 must be a non-zero number"),
        ("beam.patches.sensor.d31", 0, "beam.patches.sensor.d31 must be a non-zero number"),
        ("beam.patches.actuator.density", 0.0, "beam.patches.actuator.density must be a number"),
        ("beam.patches.sensor.start", 0.82, "beam.patches.sensor must lie on the beam"),
        ("simulation.output_dt", 1e-4, "simulation.output_dt must be >= simulation.dt"),
        # sizes that would hang or exhaust memory
        ("beam.elements", 10**7, f"beam.elements must be an integer <= {MAX_ELEMENTS}"),
        ("scenarios.fig2.duration", 1e5, f"must be at most {MAX_STEPS} steps"),
        ("worstcase.horizon", 1e5, "worstcase.horizon / simulation.dt must be at most"),
        ("worstcase.budget", 10**9, "worstcase.budget must be an integer <= 100000"),
        ("plant.truth_modes", 1000, "plant.truth_modes must be an integer <= 100"),
        # names are bounded and cannot leave the reports folder
        ("study.name", "x" * 1000, "study.name must have at most 64 characters"),
        ("study.name", "..", "study.name must be a name of letters"),
        ("study.name", "a/b", "study.name must be a name of letters"),
    ],
)
def test_each_fault_names_its_field(path: str, value: object, expected: str) -> None:
    with pytest.raises(ParameterError) as info:
        study_from_dict(_mutate(path, value))
    _check_message(str(info.value))
    assert expected in str(info.value)


def test_scenario_names_are_folder_safe() -> None:
    raw = copy.deepcopy(RAW)
    raw["scenarios"]["../../etc"] = raw["scenarios"].pop("fig2")
    with pytest.raises(ParameterError, match=r"every key of scenarios \(here '../../etc'\)"):
        study_from_dict(raw)


def test_singular_matrices_are_a_parameter_error_naming_the_fields() -> None:
    from workbench.plant.from_study import plant_for

    study = study_from_dict(_mutate("beam.thickness", 1e-9))
    with pytest.raises(ParameterError, match="beam.thickness"):
        plant_for(study, "truth")


def test_a_byte_order_mark_and_odd_files(tmp_path: Path) -> None:
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + DEFAULT_STUDY.read_bytes())
    assert load_study(bom).hash == load_study().hash
    with pytest.raises(ParameterError, match=r"study must be a TOML file, got .* \(a directory\)"):
        load_study(tmp_path)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(DEFAULT_STUDY.read_bytes().replace(b"Fei", b"F\xe9i"))
    with pytest.raises(ParameterError, match="study must be UTF-8 text"):
        load_study(latin)
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000)
    with pytest.raises(ParameterError, match="valid TOML"):
        load_study(deep)


def test_a_simulation_larger_than_memory_is_refused_before_it_starts(monkeypatch) -> None:
    import workbench.runtime.limits as limits
    from workbench.sim.simulate import simulate_scenario

    study = load_study()
    steps = 40_000  # fig2: 40 s at 1 ms
    monkeypatch.setattr(limits, "available_memory", lambda: steps * 8)  # far too little
    with pytest.raises(ParameterError) as info:
        simulate_scenario(study, "fig2", "open_loop")
    text = str(info.value)
    assert text.startswith("scenarios.fig2.duration / simulation.dt = 40000 steps of")
    assert "must fit in memory: it needs about" in text and "GiB available" in text


def test_memory_estimate_and_refusal() -> None:
    from workbench.runtime.limits import available_memory, require_memory, simulation_bytes

    assert simulation_bytes(1000, 10, runs=2) == 1000 * 14 * 2 * 32
    have = available_memory()
    assert have is None or have > 0
    require_memory(10, "tiny", available=100)  # fits: no error
    with pytest.raises(ParameterError, match=r"^--seeds 5 must fit in memory: it needs about"):
        require_memory(2**31, "--seeds 5", available=2**30)


def test_a_plant_without_input_gain_names_the_patches() -> None:
    from workbench.control.matching import theta_star
    from workbench.plant.model import modal_plant

    plant = modal_plant(
        name="design",
        omegas=np.array([10.0]),
        zetas=np.array([0.01]),
        b_modal=np.array([0.0]),  # an actuator that does not move the mode
        c_modal=np.array([1.0]),
        c_tip_modal=np.array([1.0]),
        output_label="y",
    )
    with pytest.raises(ParameterError, match="k_p must be a finite non-zero number"):
        theta_star(plant, load_study().mrac)
