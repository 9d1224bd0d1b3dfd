"""Study files: TOML -> typed, frozen, validated, hashed study objects.

A study holds every number of an analysis in one place (the paper's Tables I-III and Section V
choices for ``studies/paper.toml``). Loading validates every field, rejects unknown keys with a
did-you-mean, and yields a frozen :class:`Study` whose :attr:`Study.hash` results carry.

Structure (types, ranges, unknown keys) is checked by pydantic; cross-field rules (patches on the
beam, Hurwitz polynomials, step sizes that divide horizons) by
:func:`workbench.study_checks.check_study`. Every failure is a
:class:`~workbench.errors.ParameterError` with a one-line message naming the dotted field.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from math import inf
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    StringConstraints,
    ValidationError,
    field_validator,
)
from pydantic_core import PydanticCustomError

from workbench.errors import ParameterError, describe, describe_path, did_you_mean
from workbench.limits import MAX_BUDGET, MAX_ELEMENTS, MAX_MODES, MAX_STARTS, MAX_SWEEP_VALUES
from workbench.study_checks import check_study

DEFAULT_STUDY = Path(__file__).resolve().parent / "studies" / "paper.toml"

Positive = Field(gt=0)

MAX_NAME = 64
MAX_STUDY_BYTES = 1_000_000  # a study is a few kB; a huge file is a mistake
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"  # no "..", no hidden names


def _list_to_tuple(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


#: An array of numbers: TOML arrays are lists, every entry is strictly a number.
Floats = Annotated[tuple[float, ...], BeforeValidator(_list_to_tuple)]
#: ``[low, high]``: a TOML array of two numbers.
Pair = Annotated[tuple[float, float], BeforeValidator(_list_to_tuple)]
#: A name that is also used as a file or folder name.
Name = Annotated[str, StringConstraints(min_length=1, max_length=MAX_NAME, pattern=NAME_PATTERN)]


class _Model(BaseModel):
    # strict: no "0.826" for a number, no true for 1.0, no "yes" for true (ints are numbers);
    # allow_inf_nan=False: every number finite, named in the message
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


# ---------------------------------------------------------------- study sections


class StudyInfo(_Model):
    name: Name
    title: str = Field(default="", max_length=200)
    description: str = Field(default="", max_length=4000)


class Patch(_Model):
    """A rectangular PZT wafer bonded on one face of the beam (Table II)."""

    start: float = Field(ge=0)  # m, distance of the clamped-side edge from the clamp
    length: float = Field(gt=0)  # m
    width: float = Field(gt=0)  # m
    thickness: float = Field(gt=0)  # m, t_p
    face: Literal["top", "bottom"]
    youngs_modulus: float = Field(gt=0)  # N/m^2, E_p
    density: float = Field(gt=0)  # kg/m^3, rho_p
    d31: float  # m/V, piezoelectric charge coefficient (non-zero, see study_checks)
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
    elements: int = Field(ge=1, le=MAX_ELEMENTS)
    mesh: Literal["uniform", "conforming"] = "uniform"  # nodes at patch edges or not
    patches: Patches


class Table3(_Model):
    """The paper's printed modal results, kept only for comparison."""

    bare_rad_s: Floats
    bare_hz: Floats
    with_patches_rad_s: Floats
    with_patches_hz: Floats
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
    modes: int = Field(default=3, ge=1, le=3)


class StateSpaceData(_Model):
    """A user's own plant: x' = A x + B u + B_d d, y = C x, tip = C_tip x (D = 0)."""

    A: Annotated[tuple[Floats, ...], BeforeValidator(_list_to_tuple)] = Field(
        min_length=1, max_length=2 * MAX_MODES
    )  # n x n, row by row
    B: Floats = Field(min_length=1)  # n entries (a column)
    C: Floats = Field(min_length=1)  # n entries (a row)
    B_d: Floats | None = None  # default B: d enters with u (eq 11)
    C_tip: Floats | None = None  # default C: tip repeats y


class PlantOptions(_Model):
    design_modes: int = Field(default=1, ge=1, le=MAX_MODES)
    truth_modes: int = Field(default=3, ge=1, le=MAX_MODES)
    damping_ratio: float = Field(default=0.01, ge=0, lt=1)
    output: Literal["sensor_voltage", "tip_displacement"] = "sensor_voltage"
    # "converged": conforming mesh refined until the first modes settle; "study": beam.elements
    truth_mesh: Literal["converged", "study"] = "converged"
    truth_tolerance: float = Field(default=1e-3, ge=1e-6, lt=0.1)  # relative, between meshes
    design: StateSpaceData | None = None  # the design plant from matrices, not the beam
    truth: StateSpaceData | None = None  # the truth plant from matrices, not the beam


class Mrac(_Model):
    """Section III/V controller: eqs 15-17, 30-31 with eq 36's choices."""

    lambda_den: Floats  # Lambda(s), monic, Hurwitz, degree n - 1
    p0: float = Field(gt=0)  # filter 1/(s + p0)
    theta0: Floats
    gamma: Floats  # diagonal of Gamma, positive
    reference_num: Floats
    reference_den: Floats  # W_m(s) denominator, monic, Hurwitz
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
    mode: int = Field(default=1, ge=1)  # "natural": which natural frequency
    frequency_hz: float = Field(default=1.0, gt=0)  # "sine"
    f0_hz: float = Field(default=0.1, gt=0)  # "chirp" start frequency
    f1_hz: float = Field(default=4.0, gt=0)  # "chirp" end frequency


class Noise(_Model):
    """Simulink band-limited white noise: variance = power / sample_time, held, seeded."""

    power: float = Field(gt=0)
    sample_time: float = Field(gt=0)
    seed: int = Field(default=0, ge=0)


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
    # s, piecewise-constant disturbance step; "auto": from the loop (workbench.worstcase.grid)
    grid: float | Literal["auto"] = "auto"
    plant: Literal["design", "truth"] = "design"
    window_start: float = Field(default=0.0, ge=0)  # s, objectives look at [window_start, T]
    rate_bound: float | None = Field(default=None, gt=0)
    energy_bound: float | None = Field(default=None, gt=0)
    starts: int = Field(default=3, ge=1, le=MAX_STARTS)
    budget: int = Field(default=200, ge=1, le=MAX_BUDGET)
    drift_bound: float = Field(default=1.0, gt=0)

    @field_validator("grid", mode="before")
    @classmethod
    def _grid(cls, value: Any) -> Any:
        ok = value == "auto" or (
            isinstance(value, int | float) and not isinstance(value, bool) and 0 < value < inf
        )
        if not ok:
            raise PydanticCustomError("grid", "must be 'auto' or a number > 0")
        return value


class Sweep(_Model):
    param: str
    values: Floats = Field(min_length=1, max_length=MAX_SWEEP_VALUES)
    scenario: str


# ---------------------------------------------------------------- design and uncertainty

DESIGN_PARAMETERS = ("p0", "zeta_m", "omega_m", "lam", "eta", "a", "gamma_scale", "theta0_scale")
DesignParameter = Literal[
    "p0", "zeta_m", "omega_m", "lam", "eta", "a", "gamma_scale", "theta0_scale"
]


def _check_range(name: str, value: tuple[float, float]) -> None:
    lo, hi = value
    if not 0 < lo <= hi:
        raise ValueError(f"{name} must be [low, high] with 0 < low <= high, got [{lo}, {hi}]")


class Design(_Model):
    """``workbench design``: which parameters may change, the objective, the constraints.

    ``ranges`` maps a design parameter to ``[low, high]`` (absent: kept at the study's value).
    ``p0``: the filter pole; ``zeta_m``, ``omega_m``: the reference model
    ``k_m / (s^2 + 2 zeta_m omega_m s + omega_m^2)``; ``lam``, ``eta``, ``a``: the SMC (``eta``
    also replaces every scenario's own ``eta``); ``gamma_scale`` and ``theta0_scale`` multiply
    the study's ``mrac.gamma`` and ``mrac.theta0``.
    """

    objective: Literal["certified_peak", "control_rms"] = "certified_peak"
    ranges: dict[DesignParameter, Pair] = Field(default_factory=dict)
    kyp_margin_min: float = Field(default=1e-3, gt=0)  # strict KYP margin t (normalised LMI)
    control_peak_v: float = Field(default=10.0, gt=0)  # V, largest |u| in Figs 2-6
    budget: int = Field(default=48, ge=8, strict=True)  # candidate evaluations of the search
    seed: int = Field(default=0, ge=0, strict=True)
    redesign: str | None = None  # a committed redesign's study file, relative to studies/
    result: str | None = None  # its design result (JSON), relative to studies/

    @field_validator("ranges")
    @classmethod
    def _ranges(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for name, pair in v.items():
            _check_range(f"design.ranges.{name}", pair)
        return v


class Uncertainty(_Model):
    """Plant uncertainty: factors on the design plant's first mode (frequency, damping, k_p)."""

    omega_scale: Pair = (0.8, 1.2)
    zeta_scale: Pair = (0.8, 1.2)
    kp_scale: Pair = (0.8, 1.2)

    @field_validator("omega_scale", "zeta_scale", "kp_scale")
    @classmethod
    def _scales(cls, v: tuple[float, float], info: Any) -> tuple[float, float]:
        _check_range(f"uncertainty.{info.field_name}", v)
        return v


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
    scenarios: dict[Name, Scenario] = Field(min_length=1)
    worstcase: WorstCase
    sweeps: Annotated[tuple[Sweep, ...], BeforeValidator(_list_to_tuple)] = ()
    design: Design = Design()
    uncertainty: Uncertainty = Uncertainty()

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
                + did_you_mean(name, list(self.scenarios))
            )
        return self.scenarios[name]

    def eta_for(self, scenario: str) -> float:
        """The SMC gain a scenario uses (its own ``eta`` if given, else ``smc.eta``)."""
        own = self.scenario(scenario).eta
        return self.smc.eta if own is None else own


# ---------------------------------------------------------------- loading


def load_study(path: str | Path | None = None) -> Study:
    """Load and validate a study file (default: the paper's, ``workbench/studies/paper.toml``).

    Parameters
    ----------
    path : str or Path, optional
        A study TOML file; None loads :data:`DEFAULT_STUDY`.

    Returns
    -------
    Study
        The validated, frozen study (``study.hash`` identifies its content).

    Raises
    ------
    ParameterError
        A missing file, invalid TOML, or a field out of its allowed range.

    Examples
    --------
    >>> import workbench as wb
    >>> study = wb.load_study()
    >>> study.name, study.smc.eta, sorted(study.scenarios)[:2]
    ('paper', 0.5, ['fig2', 'fig3'])
    """
    file = Path(path) if path is not None else DEFAULT_STUDY
    shown = describe_path(file)
    if not file.exists():
        raise ParameterError(f"study must be an existing TOML file, got {shown} (not found)")
    if file.is_dir():
        raise ParameterError(f"study must be a TOML file, got {shown} (a directory)")
    if not file.is_file():
        raise ParameterError(f"study must be a regular TOML file, got {shown} (a device or pipe)")
    try:
        data = file.read_bytes()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ParameterError(
            f"study must be a readable TOML file, got {shown} ({reason})"
        ) from None
    if len(data) > MAX_STUDY_BYTES:
        raise ParameterError(
            f"study must be a TOML file of at most {MAX_STUDY_BYTES} bytes, got {shown} "
            f"({len(data)} bytes)"
        )
    try:
        raw = tomllib.loads(data.decode("utf-8-sig"))  # a UTF-8 byte-order mark is allowed
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"study must be UTF-8 text, got {shown} (byte {exc.start}: not UTF-8)"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"study {shown} must be valid TOML: {exc}") from None
    except RecursionError:
        raise ParameterError(f"study {shown} must be valid TOML: nested too deeply") from None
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
    check_study(study)
    return study


def with_overrides(study: Study, overrides: dict[str, Any]) -> Study:
    """A new study with dotted-path fields replaced, e.g. ``{"smc.eta": 3.0}``; re-validated.

    Parameters
    ----------
    study : Study
        The study to start from (unchanged).
    overrides : dict
        Dotted field path -> new value.

    Returns
    -------
    Study
        The new study, with its own hash.

    Raises
    ------
    ParameterError
        An unknown path (with the closest field name) or a value the study rejects.

    Examples
    --------
    >>> import workbench as wb
    >>> paper = wb.load_study()
    >>> changed = wb.with_overrides(paper, {"smc.eta": 3.0, "scenarios.fig2.duration": 10.0})
    >>> changed.smc.eta, changed.scenario("fig2").duration, changed.hash == paper.hash
    (3.0, 10.0, False)
    """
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
                    f"(no {key!r} in {here})" + did_you_mean(key, options)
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


# ---------------------------------------------------------------- error messages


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


def _range_at(loc: tuple[Any, ...]) -> str:
    """The range constraints of the field at *loc*, e.g. ``" > 0"`` (empty if none)."""
    parent = _annotation_at(loc[:-1])
    if not loc or not (isinstance(parent, type) and issubclass(parent, BaseModel)):
        return ""
    field = parent.model_fields.get(str(loc[-1]))
    symbols = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}
    parts = []
    for item in getattr(field, "metadata", ()):
        for attr, symbol in symbols.items():
            bound = getattr(item, attr, None)
            if bound is not None:
                parts.append(f"{symbol} {bound}")
    return (" " + " and ".join(parts)) if parts else ""


def _fields_at(loc: tuple[Any, ...]) -> list[str]:
    """Field names of the table reached by *loc* (for did-you-mean on unknown keys)."""
    node = _annotation_at(loc)
    if isinstance(node, type) and issubclass(node, BaseModel):
        return list(node.model_fields)
    return []


def _dotted(loc: tuple[Any, ...]) -> str:
    """``("mrac", "theta0", 1)`` -> ``"mrac.theta0[1]"``."""
    text = ""
    for part in loc:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def _first_error(exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = tuple(err.get("loc", ()))
    path = _dotted(loc) or "study"
    if loc and loc[-1] == "[key]":  # a table key that must be a name
        loc = loc[:-1]
        path = f"every key of {_dotted(loc[:-1])} (here {str(loc[-1])!r})"
    kind = err.get("type", "")
    ctx = err.get("ctx", {}) or {}
    given = err.get("input")
    if kind == "extra_forbidden":
        parent, key = loc[:-1], str(loc[-1])
        allowed = _fields_at(parent)
        where = ".".join(str(p) for p in parent) or "the study file"
        return (
            f"{path} is not a known key of {where}; allowed keys: {', '.join(allowed)}"
            + did_you_mean(key, allowed)
        )
    if kind == "missing":
        return f"{path} is required but missing"
    if kind == "value_error":  # a validator's own one-line message, which names the field
        return str(err.get("msg", "")).removeprefix("Value error, ")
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
        "string_pattern_mismatch": (
            "must be a name of letters, digits, '_', '.', '-' starting with a letter or digit"
        ),
        "string_too_long": "must have at most {max_length} characters",
        "too_long": "must have at most {max_length} entries",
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
    if kind == "finite_number":
        text += _range_at(loc)
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        kind_of = "an integer" if _annotation_at(loc) is int else "a number"
        text = text.replace("must be", f"must be {kind_of}")
    return f"{path} {text}, got {describe(given)}"
