"""Study loading: the default study validates, every malformed input is a ParameterError."""

from __future__ import annotations

import copy
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench.errors import ParameterError
from workbench.study.model import DEFAULT_STUDY, load_study, study_from_dict, with_overrides

RAW = tomllib.loads(DEFAULT_STUDY.read_text())


def test_default_study_holds_the_paper_numbers() -> None:
    s = load_study()
    assert s.beam.length == 0.826 and s.beam.elements == 6
    assert s.beam.patches.actuator.thickness == 2.53e-3
    assert s.mrac.theta0 == (-4.0, 2.0, -5.0, -2.0)
    assert s.mrac.gamma == (18.0, 10.0, 10.0, 10.0)
    assert s.paper.table3.with_patches_rad_s == (10.266, 63.415, 176.96)
    assert s.eta_for("fig2") == 2.0 and s.eta_for("fig6") == 4.0


def test_hash_is_stable_and_content_sensitive() -> None:
    a, b = load_study(), load_study()
    assert a.hash == b.hash and len(a.hash) == 16
    assert with_overrides(a, {"smc.eta": 0.7}).hash != a.hash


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
        ("beam.elements", 0, "beam.elements must be an integer >= 1, got 0"),
        ("beam.elements", 2.5, "beam.elements must be an integer, got 2.5"),
        ("beam.elements", "six", "beam.elements must be an integer, got 'six'"),
        ("beam.length", -1.0, "beam.length must be a number > 0"),
        ("beam.width", 0.0, "beam.width must be a number > 0"),
        ("beam.lenght", 1.0, "did you mean 'length'?"),
        ("beam.patches.actuator.start", 0.9, "beam.patches.actuator must lie on the beam"),
        ("beam.patches.sensor.face", "top", "must not overlap beam.patches.actuator"),
        ("mrac.reference_den", [1.0, -1.0, 101.0], "mrac.reference_den must be Hurwitz"),
        ("mrac.reference_den", [2.0, 1.0, 101.0], "mrac.reference_den must be monic"),
        ("mrac.lambda_den", [1.0, -2.0], "mrac.lambda_den must be Hurwitz"),
        ("mrac.theta0", [1.0, 2.0], "mrac.theta0 must have 2n = 4 entries, got 2"),
        ("mrac.gamma", [1.0, 2.0, 3.0], "mrac.gamma must have 2n = 4 positive entries"),
        ("scenarios.fig2.duration", -1.0, "scenarios.fig2.duration must be a number > 0"),
        ("scenarios.fig3.noise.sample_time", 0.03, "noise.sample_time must divide"),
        ("plant.truth_modes", 13, "plant.truth_modes must be <= 2 * beam.elements = 12"),
        ("worstcase.dbar", 0.0, "worstcase.dbar must be a number > 0"),
        ("worstcase.horizon", 0.0015, "worstcase.horizon must be a multiple of simulation.dt"),
        ("worstcase.grid", 0.0, "worstcase.grid is invalid: must be 'auto' or a number > 0"),
        ("worstcase.grid", "fine", "worstcase.grid is invalid: must be 'auto' or a number > 0"),
        (
            "worstcase.region_certified",
            [1.0, 0.7],
            "worstcase.region_certified is invalid: must be distinct values among 0.25, 0.5, 1, "
            "1.5, 2, 2.5, 3, 4",
        ),
        ("worstcase.region_certified", [2.0, 2.0], "must be distinct values among 0.25"),
        # horizon / grid overflows to inf: refused, not an OverflowError from round(inf)
        ("worstcase.grid", 2.2e-308, "worstcase.grid must divide worstcase.horizon = 20.0"),
        ("simulation.dt", 5e-324, "simulation.output_dt must be a multiple of simulation.dt"),
    ],
)
def test_bad_fields_name_themselves(path: str, value: object, expected: str) -> None:
    with pytest.raises(ParameterError, match=None) as info:
        study_from_dict(_mutate(path, value))
    assert expected in str(info.value)
    assert "\n" not in str(info.value)


def test_missing_file_and_bad_toml(tmp_path) -> None:
    with pytest.raises(ParameterError, match="not found"):
        load_study(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[beam\nlength = 1")
    with pytest.raises(ParameterError, match="valid TOML"):
        load_study(bad)


def test_override_unknown_path_suggests() -> None:
    with pytest.raises(ParameterError, match="did you mean 'eta'"):
        with_overrides(load_study(), {"smc.eat": 1.0})


def _leaf_paths(node: object, prefix: str = "") -> list[str]:
    if isinstance(node, dict):
        out = []
        for k, v in node.items():
            out += _leaf_paths(v, f"{prefix}.{k}" if prefix else k)
        return out
    return [prefix]


LEAVES = _leaf_paths(RAW)
JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=False, width=32), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(LEAVES), value=JUNK)
def test_fuzzed_studies_raise_only_parameter_error(path: str, value: object) -> None:
    try:
        study_from_dict(_mutate(path, value))
    except ParameterError as exc:
        assert "\n" not in str(exc)


@settings(max_examples=50, deadline=None)
@given(raw=st.recursive(JUNK, lambda c: st.dictionaries(st.text(max_size=6), c, max_size=4)))
def test_fuzzed_documents_raise_only_parameter_error(raw: object) -> None:
    with pytest.raises(ParameterError):
        study_from_dict(raw)
