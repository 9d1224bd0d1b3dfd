"""Study files: TOML -> typed, frozen, validated, hashed study objects.

A study holds every number of an analysis in one place (the paper's Tables I-III and Section V
choices for ``studies/paper.toml``). Loading validates every field, rejects unknown keys with a
did-you-mean, and yields a frozen :class:`Study` whose :attr:`Study.hash` results carry.

Structure (types, ranges, unknown keys) is checked by pydantic; cross-field rules (patches on the
beam, Hurwitz polynomials, step sizes that divide horizons) by :func:`_check`. Every failure is a
:class:`~workbench.errors.ParameterError` with a one-line message naming the dotted field.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import tomllib
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from workbench.errors import ParameterError, describe

DEFAULT_STUDY = Path(__file__).resolve().parent.parent / "studies" / "paper.toml"

Positive = Field(gt=0)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


# ---------------------------------------------------------------- study sections


class StudyInfo(_Model):
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    title: str = ""
    description: str = ""


class Patch(_Model):
    """A rectangular PZT wafer bonded on one face of the beam (Table II)."""

    start: float = Field(ge=0)  # m, distance of the clamped-side edge from the clamp
    length: float = Field(ge=0)  # m
    width: float = Field(ge=0)  # m
    thickness: float = Field(ge=0)  # m, t_p
    face: Literal["top", "bottom"]
    youngs_modulus: float = Field(gt=0)  # N/m^2, E_p
    density: float = Field(ge=0)  # kg/m^3, rho_p
    d31: float  # m/V, piezoelectric charge coefficient
    permittivity: float = Field(gt=0)  # F/m (printed as N/V^2), epsilon_3^T


class Patches(_Model):
    actuator: Patch
    sensor: Patch


class Beam(_Model):
    """Aluminium cantilever, clamped at x = 0 (Table I)."""

    length: float = Field(gt=0)  # m, L
    width: float = Field(gt=0)  # m, W
    thickness: float = Field(gt=0)  # m, T
    density: float = Field(gt=0)  # kg/m^3, rho
    youngs_modulus: float = Field(gt=0)  # N/m^2, E
    elements: int = Field(ge=1, strict=True)
    mesh: Literal["uniform", "conforming"] = "uniform"  # nodes at patch edges or not
    patches: Patches


class Table3(_Model):
    """The paper's printed modal results, kept only for comparison."""

    bare_rad_s: tuple[float, ...]
    bare_hz: tuple[float, ...]
    with_patches_rad_s: tuple[float, ...]
    with_patches_hz: tuple[float, ...]
    measured_fundamental_hz: float = Field(gt=0)


class PaperReference(_Model):
    table3: Table3


CALIBRATION_PARAMETERS = (
    "beam.thickness",
    "beam.youngs_modulus",
    "beam.length",
    "beam.density",
    "beam.patches.actuator.thickness",
)


class Calibration(_Model):
    mode: Literal["as_given", "calibrated"] = "as_given"
    parameter: Literal[
        "beam.thickness",
        "beam.youngs_modulus",
        "beam.length",
        "beam.density",
        "beam.patches.actuator.thickness",
    ] = "beam.thickness"
    target: Literal["table3_bare", "table3_with_patches", "measured_fundamental"] = "table3_bare"
    modes: int = Field(default=3, ge=1, le=3, strict=True)


class PlantOptions(_Model):
    design_modes: int = Field(default=1, ge=1, strict=True)
    truth_modes: int = Field(default=3, ge=1, strict=True)
    damping_ratio: float = Field(default=0.01, ge=0, lt=1)
    output: Literal["sensor_voltage", "tip_displacement"] = "sensor_voltage"


class Mrac(_Model):
    """Section III/V controller: eqs 15-17, 30-31 with eq 36's choices."""

    lambda_den: tuple[float, ...]  # Lambda(s), monic, Hurwitz, degree n - 1
    p0: float = Field(gt=0)  # filter 1/(s + p0)
    theta0: tuple[float, ...]
    gamma: tuple[float, ...]  # diagonal of Gamma, positive
    reference_num: tuple[float, ...]
    reference_den: tuple[float, ...]  # W_m(s) denominator, monic, Hurwitz
    filter_input: Literal["u_p", "u"] = "u_p"
    filters_before_on: bool = True


class Smc(_Model):
    """Section IV smooth sliding-mode compensator u_s = -eta tanh(a s), s = de1/dt + lam e1."""

    lam: float = Field(gt=0)
    eta: float = Field(ge=0)
    a: float = Field(gt=0)
    derivative: Literal["ideal", "filtered"] = "ideal"
    derivative_tau: float = Field(default=0.01, gt=0)  # s, time constant of the filtered one


class Simulation(_Model):
    dt: float = Field(gt=0)  # s, integration step
    output_dt: float = Field(gt=0)  # s, output sample time
    method: Literal["rk4", "cvodes"] = "rk4"
    jit: bool = True
    divergence_threshold: float = Field(default=1e8, gt=0)


class Excitation(_Model):
    kind: Literal["none", "natural", "sine", "chirp"]
    amplitude: float = 0.0  # V at the actuator input (enters with u, eq 11)
    start: float = Field(default=0.0, ge=0)  # s
    stop: float = Field(default=0.0, ge=0)  # s
    mode: int = Field(default=1, ge=1, strict=True)  # "natural": which natural frequency
    frequency_hz: float = Field(default=1.0, gt=0)  # "sine"
    f0_hz: float = Field(default=0.1, gt=0)  # "chirp" start frequency
    f1_hz: float = Field(default=4.0, gt=0)  # "chirp" end frequency


class Noise(_Model):
    """Simulink band-limited white noise: variance = power / sample_time, held, seeded."""

    power: float = Field(gt=0)
    sample_time: float = Field(gt=0)
    seed: int = Field(default=0, ge=0, strict=True)


class Reference(_Model):
    kind: Literal["zero", "step", "sine"] = "zero"
    amplitude: float = 0.0
    frequency_hz: float = Field(default=1.0, gt=0)


class Scenario(_Model):
    description: str = ""
    duration: float = Field(gt=0)  # s
    control_on: float = Field(ge=0)  # s
    plant: Literal["design", "truth"] = "design"
    eta: float | None = Field(default=None, ge=0)  # overrides smc.eta for this scenario
    excitation: Excitation
    noise: Noise | None = None
    reference: Reference = Reference()


class WorstCase(_Model):
    dbar: float = Field(gt=0)
    horizon: float = Field(gt=0)  # s
    grid: float = Field(gt=0)  # s, piecewise-constant disturbance step
    plant: Literal["design", "truth"] = "design"
    window_start: float = Field(default=0.0, ge=0)  # s, objectives look at [window_start, T]
    rate_bound: float | None = Field(default=None, gt=0)
    energy_bound: float | None = Field(default=None, gt=0)
    starts: int = Field(default=3, ge=1, strict=True)
    budget: int = Field(default=200, ge=1, strict=True)
    drift_bound: float = Field(default=1.0, gt=0)


class Sweep(_Model):
    param: str
    values: tuple[float, ...] = Field(min_length=1)
    scenario: str


class Study(_Model):
    """A whole study, as loaded from TOML. Frozen; :attr:`hash` identifies its content."""

    study: StudyInfo
    beam: Beam
    paper: PaperReference
    calibration: Calibration = Calibration()
    plant: PlantOptions = PlantOptions()
    mrac: Mrac
    smc: Smc
    simulation: Simulation
    scenarios: dict[str, Scenario] = Field(min_length=1)
    worstcase: WorstCase
    sweeps: tuple[Sweep, ...] = ()

    @property
    def name(self) -> str:
        return self.study.name

    @property
    def hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the canonical JSON of every field."""
        text = json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def scenario(self, name: str) -> Scenario:
        """The scenario called *name*, or a ParameterError listing the known ones."""
        if name not in self.scenarios:
            raise ParameterError(
                f"scenario must be one of {sorted(self.scenarios)}, got {describe(name)}"
                + _did_you_mean(name, list(self.scenarios))
            )
        return self.scenarios[name]

    def eta_for(self, scenario: str) -> float:
        """The SMC gain a scenario uses (its own ``eta`` if given, else ``smc.eta``)."""
        own = self.scenario(scenario).eta
        return self.smc.eta if own is None else own


# ---------------------------------------------------------------- loading


def load_study(path: str | Path | None = None) -> Study:
    """Load and validate a study file (default ``studies/paper.toml``)."""
    file = Path(path) if path is not None else DEFAULT_STUDY
    if not file.is_file():
        raise ParameterError(f"study must be an existing TOML file, got {str(file)!r} (not found)")
    try:
        raw = tomllib.loads(file.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"study {str(file)!r} must be valid TOML: {exc}") from None
    return study_from_dict(raw)


def study_from_dict(raw: Any) -> Study:
    """Validate a plain dict (as parsed from TOML) into a :class:`Study`."""
    if not isinstance(raw, dict):
        raise ParameterError(f"study must be a table of sections, got {describe(raw)}")
    try:
        study = Study.model_validate(raw)
    except ValidationError as exc:
        raise ParameterError(_first_error(exc)) from None
    except (TypeError, ValueError, RecursionError) as exc:  # pragma: no cover - defensive
        raise ParameterError(f"study is malformed: {exc}") from None
    _check(study)
    return study


def with_overrides(study: Study, overrides: dict[str, Any]) -> Study:
    """A new study with dotted-path fields replaced, e.g. ``{"smc.eta": 3.0}``; re-validated."""
    raw = study.model_dump(mode="python")
    for path, value in overrides.items():
        node: Any = raw
        parts = path.split(".")
        for depth, key in enumerate(parts):
            here = ".".join(parts[:depth]) or "study file"
            if not isinstance(node, dict) or key not in node:
                options = list(node) if isinstance(node, dict) else []
                raise ParameterError(
                    f"param must be a field path of the study, got {path!r} "
                    f"(no {key!r} in {here})" + _did_you_mean(key, options)
                )
            if depth == len(parts) - 1:
                if isinstance(node[key], dict):
                    raise ParameterError(
                        f"param must name a numeric field, got {path!r} (a whole section)"
                    )
                node[key] = value
            else:
                node = node[key]
    return study_from_dict(raw)


def numeric_paths(study: Study) -> list[str]:
    """Every dotted path of a numeric (int or float) field, for did-you-mean and docs."""
    out: list[str] = []

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                walk(value, f"{prefix}.{key}" if prefix else key)
        elif isinstance(node, int | float) and not isinstance(node, bool):
            out.append(prefix)

    walk(study.model_dump(mode="python"), "")
    return out


# ---------------------------------------------------------------- error messages


def _did_you_mean(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(str(word), [str(o) for o in options], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _annotation_at(loc: tuple[Any, ...]) -> Any:
    """The type annotation reached by following *loc* from :class:`Study` (None if unknown)."""
    node: Any = Study
    for key in loc:
        if isinstance(node, type) and issubclass(node, BaseModel):
            field = node.model_fields.get(str(key))
            if field is None:
                return None
            node = field.annotation
        elif getattr(node, "__origin__", None) is dict:
            node = node.__args__[1]
        elif getattr(node, "__origin__", None) is tuple:
            node = node.__args__[0]
        else:
            return None
        args = getattr(node, "__args__", ())
        models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
        if models and getattr(node, "__origin__", None) not in (dict, tuple):
            node = models[0]  # Optional[Model] -> Model
    return node


def _fields_at(loc: tuple[Any, ...]) -> list[str]:
    """Field names of the table reached by *loc* (for did-you-mean on unknown keys)."""
    node = _annotation_at(loc)
    if isinstance(node, type) and issubclass(node, BaseModel):
        return list(node.model_fields)
    return []


def _first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = tuple(err.get("loc", ()))
    path = ".".join(str(p) for p in loc) or "study"
    kind = err.get("type", "")
    ctx = err.get("ctx", {}) or {}
    given = err.get("input")
    if kind == "extra_forbidden":
        parent, key = loc[:-1], str(loc[-1])
        allowed = _fields_at(parent)
        where = ".".join(str(p) for p in parent) or "the study file"
        return (
            f"{path} is not a known key of {where}; allowed keys: {', '.join(allowed)}"
            + _did_you_mean(key, allowed)
        )
    if kind == "missing":
        return f"{path} is required but missing"
    templates = {
        "greater_than": "must be > {gt}",
        "greater_than_equal": "must be >= {ge}",
        "less_than": "must be < {lt}",
        "less_than_equal": "must be <= {le}",
        "int_type": "must be an integer",
        "int_parsing": "must be an integer",
        "int_from_float": "must be an integer",
        "float_type": "must be a number",
        "float_parsing": "must be a number",
        "finite_number": "must be a finite number",
        "bool_type": "must be true or false",
        "bool_parsing": "must be true or false",
        "string_type": "must be a string",
        "string_too_short": "must be a non-empty string",
        "string_pattern_mismatch": "must be a name of letters, digits, '_', '.', '-'",
        "literal_error": "must be one of {expected}",
        "tuple_type": "must be an array",
        "dict_type": "must be a table",
        "model_type": "must be a table",
        "too_short": "must have at least {min_length} entries",
    }
    template = templates.get(kind)
    if template is None:
        return f"{path} is invalid: {err.get('msg', kind)}, got {describe(given)}"
    try:
        text = template.format(**ctx)
    except (KeyError, IndexError):
        text = template
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        kind_of = "an integer" if _annotation_at(loc) is int else "a number"
        text = text.replace("must be", f"must be {kind_of}")
    return f"{path} {text}, got {describe(given)}"


# ---------------------------------------------------------------- cross-field checks


def _is_monic_hurwitz(coeffs: tuple[float, ...]) -> tuple[bool, str]:
    if len(coeffs) == 0 or not all(math.isfinite(c) for c in coeffs):
        return False, "finite coefficients"
    if coeffs[0] != 1.0:
        return False, "monic (leading coefficient 1)"
    if len(coeffs) == 1:
        return True, ""
    roots = np.roots(coeffs)
    if np.any(roots.real >= 0):
        return False, "Hurwitz (all roots in the open left half-plane)"
    return True, ""


def _divides(whole: float, step: float) -> bool:
    ratio = whole / step
    return abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio)


def _check(s: Study) -> None:
    floats = json.dumps(s.model_dump(mode="json"))
    if "NaN" in floats or "Infinity" in floats:
        raise ParameterError("study values must be finite numbers, got NaN or inf")
    b = s.beam
    for name in ("actuator", "sensor"):
        p: Patch = getattr(b.patches, name)
        field = f"beam.patches.{name}"
        if p.start + p.length > b.length * (1 + 1e-12):
            raise ParameterError(
                f"{field} must lie on the beam (start + length <= beam.length = {b.length}), "
                f"got start + length = {p.start + p.length:.6g}"
            )
        if p.width > b.width * (1 + 1e-12):
            raise ParameterError(f"{field}.width must be <= beam.width = {b.width}, got {p.width}")
    a, q = b.patches.actuator, b.patches.sensor
    if a.face == q.face and a.length > 0 and q.length > 0:
        overlap = min(a.start + a.length, q.start + q.length) - max(a.start, q.start)
        if overlap > 0:
            raise ParameterError(
                "beam.patches.sensor must not overlap beam.patches.actuator on the same face "
                f"({a.face}), got an overlap of {overlap:.6g} m"
            )
    t3 = s.paper.table3
    for key in ("bare_rad_s", "bare_hz", "with_patches_rad_s", "with_patches_hz"):
        if len(getattr(t3, key)) != 3:
            raise ParameterError(
                f"paper.table3.{key} must have 3 entries, got {len(getattr(t3, key))}"
            )
    pl = s.plant
    if pl.design_modes > pl.truth_modes:
        raise ParameterError(
            f"plant.design_modes must be <= plant.truth_modes = {pl.truth_modes}, "
            f"got {pl.design_modes}"
        )
    if pl.truth_modes > 2 * b.elements:
        raise ParameterError(
            f"plant.truth_modes must be <= 2 * beam.elements = {2 * b.elements} "
            f"(the mesh has that many modes), got {pl.truth_modes}"
        )
    m = s.mrac
    n = 2 * pl.design_modes
    ok, need = _is_monic_hurwitz(m.lambda_den)
    if not ok:
        raise ParameterError(f"mrac.lambda_den must be {need}, got {list(m.lambda_den)}")
    if len(m.lambda_den) != n:
        raise ParameterError(
            f"mrac.lambda_den must have degree n - 1 = {n - 1} (n = {n}, the design plant's "
            f"order), got degree {len(m.lambda_den) - 1}"
        )
    ok, need = _is_monic_hurwitz(m.reference_den)
    if not ok:
        raise ParameterError(f"mrac.reference_den must be {need}, got {list(m.reference_den)}")
    rel_deg = len(m.reference_den) - len(m.reference_num)
    if len(m.reference_num) == 0 or m.reference_num[0] == 0:
        raise ParameterError(
            "mrac.reference_num must have a non-zero leading coefficient, "
            f"got {list(m.reference_num)}"
        )
    if rel_deg != 2:
        raise ParameterError(
            "mrac.reference_num/reference_den must have relative degree 2 (the plant's, n* = 2), "
            f"got {rel_deg}"
        )
    if len(m.theta0) != 2 * n:
        raise ParameterError(f"mrac.theta0 must have 2n = {2 * n} entries, got {len(m.theta0)}")
    if len(m.gamma) != 2 * n or any(g <= 0 for g in m.gamma):
        raise ParameterError(
            f"mrac.gamma must have 2n = {2 * n} positive entries, got {list(m.gamma)}"
        )
    sim = s.simulation
    if not _divides(sim.output_dt, sim.dt):
        raise ParameterError(
            f"simulation.output_dt must be a multiple of simulation.dt = {sim.dt}, "
            f"got {sim.output_dt}"
        )
    for name, sc in s.scenarios.items():
        field = f"scenarios.{name}"
        if not _divides(sc.duration, sim.output_dt):
            raise ParameterError(
                f"{field}.duration must be a multiple of simulation.output_dt = {sim.output_dt}, "
                f"got {sc.duration}"
            )
        if sc.control_on > sc.duration:
            raise ParameterError(
                f"{field}.control_on must be <= {field}.duration = {sc.duration}, "
                f"got {sc.control_on}"
            )
        ex = sc.excitation
        if ex.kind != "none" and ex.stop < ex.start:
            raise ParameterError(
                f"{field}.excitation.stop must be >= excitation.start = {ex.start}, got {ex.stop}"
            )
        if ex.kind == "natural" and ex.mode > pl.truth_modes:
            raise ParameterError(
                f"{field}.excitation.mode must be <= plant.truth_modes = {pl.truth_modes}, "
                f"got {ex.mode}"
            )
        if sc.noise is not None:
            if not _divides(sc.duration, sc.noise.sample_time):
                raise ParameterError(
                    f"{field}.noise.sample_time must divide {field}.duration = {sc.duration}, "
                    f"got {sc.noise.sample_time}"
                )
            if not _divides(sc.noise.sample_time, sim.dt):
                raise ParameterError(
                    f"{field}.noise.sample_time must be a multiple of simulation.dt = {sim.dt}, "
                    f"got {sc.noise.sample_time}"
                )
    w = s.worstcase
    if w.horizon < w.grid:
        raise ParameterError(
            f"worstcase.horizon must be >= worstcase.grid = {w.grid} (one grid step), "
            f"got {w.horizon}"
        )
    if not _divides(w.horizon, w.grid):
        raise ParameterError(
            f"worstcase.grid must divide worstcase.horizon = {w.horizon}, got {w.grid}"
        )
    if w.window_start >= w.horizon:
        raise ParameterError(
            f"worstcase.window_start must be < worstcase.horizon = {w.horizon}, "
            f"got {w.window_start}"
        )
    for i, sw in enumerate(s.sweeps):
        if sw.scenario not in s.scenarios:
            raise ParameterError(
                f"sweeps[{i}].scenario must be one of {sorted(s.scenarios)}, got {sw.scenario!r}"
                + _did_you_mean(sw.scenario, list(s.scenarios))
            )
        if sw.param not in numeric_paths(s):
            raise ParameterError(
                f"sweeps[{i}].param must be a numeric field path of the study, got {sw.param!r}"
                + _did_you_mean(sw.param, numeric_paths(s))
            )
