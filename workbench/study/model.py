"""Study files: TOML -> typed, frozen, validated, hashed study objects.

A study holds every number of an analysis in one place (the paper's Tables I-III and Section V
choices for ``studies/paper.toml``). Loading validates every field, rejects unknown keys with a
did-you-mean, and yields a frozen :class:`Study` whose :attr:`Study.hash` results carry.

This module holds :class:`Study` and its loading; its sections live in
:mod:`workbench.study.sections.beam`, :mod:`workbench.study.sections.control`,
:mod:`workbench.study.sections.runs` and
:mod:`workbench.study.sections.design` (and are importable from here too).

Structure (types, ranges, unknown keys) is checked by pydantic; cross-field rules (patches on the
beam, Hurwitz polynomials, step sizes that divide horizons) by
:func:`workbench.study.rules.check_study`. Every failure is a
:class:`~workbench.errors.ParameterError` with a one-line message naming the dotted field
(:func:`workbench.study.messages.first_error`).
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from pathlib import Path
from typing import Annotated, Any

from pydantic import BeforeValidator, Field, ValidationError

from workbench.errors import ParameterError, describe, describe_path, did_you_mean
from workbench.study.fields import Name, StudyModel, list_to_tuple, unit
from workbench.study.messages import first_error
from workbench.study.rules import check_study
from workbench.study.sections.beam import (
    CALIBRATION_PARAMETERS,
    Beam,
    Calibration,
    PaperReference,
    Patch,
    Patches,
    Table3,
)
from workbench.study.sections.control import Mrac, PlantOptions, Smc, StateSpaceData
from workbench.study.sections.design import DESIGN_PARAMETERS, Design, Uncertainty
from workbench.study.sections.runs import (
    Excitation,
    Noise,
    Reference,
    Scenario,
    Simulation,
    Sweep,
    WorstCase,
)

__all__ = [
    "CALIBRATION_PARAMETERS",
    "DEFAULT_STUDY",
    "DESIGN_PARAMETERS",
    "Beam",
    "Calibration",
    "Design",
    "Excitation",
    "Mrac",
    "Name",
    "Noise",
    "PaperReference",
    "Patch",
    "Patches",
    "PlantOptions",
    "Reference",
    "Scenario",
    "Simulation",
    "Smc",
    "StateSpaceData",
    "Study",
    "StudyInfo",
    "Sweep",
    "Table3",
    "Uncertainty",
    "WorstCase",
    "load_study",
    "study_from_dict",
    "with_overrides",
]

DEFAULT_STUDY = Path(__file__).resolve().parent.parent / "studies" / "paper.toml"

MAX_STUDY_BYTES = 1_000_000  # a study is a few kB; a huge file is a mistake


class StudyInfo(StudyModel):
    """What the study is: its name (also the reports folder's name) and a title."""

    name: Name = Field(
        description="The study's name: letters, digits, '_', '.', '-' (a folder name).",
        json_schema_extra=unit("-"),
    )
    title: str = Field(
        default="", max_length=200, description="A one-line title.", json_schema_extra=unit("-")
    )
    description: str = Field(
        default="",
        max_length=4000,
        description="What the study is about.",
        json_schema_extra=unit("-"),
    )


class Study(StudyModel):
    """A whole study, as loaded from TOML. Frozen; :attr:`hash` identifies its content."""

    study: StudyInfo = Field(description="Name, title and description.")
    beam: Beam = Field(description="The beam and its PZT patches (Tables I and II).")
    paper: PaperReference = Field(description="The paper's printed results, for comparison.")
    calibration: Calibration = Field(
        default=Calibration(), description="Optional fit of one parameter to printed modes."
    )
    plant: PlantOptions = Field(
        default=PlantOptions(), description="The design and truth plants built from the beam."
    )
    mrac: Mrac = Field(description="The model-reference adaptive controller.")
    smc: Smc = Field(description="The smooth sliding-mode compensator.")
    simulation: Simulation = Field(description="Integration settings.")
    scenarios: dict[Name, Scenario] = Field(
        min_length=1, description="Named scenarios: [scenarios.NAME] tables."
    )
    worstcase: WorstCase = Field(description="The worst-case disturbance search.")
    sweeps: Annotated[tuple[Sweep, ...], BeforeValidator(list_to_tuple)] = Field(
        default=(), description="Parameter sweeps shown in the report: [[sweeps]] entries."
    )
    design: Design = Field(default=Design(), description="`workbench design`: the re-tuning.")
    uncertainty: Uncertainty = Field(
        default=Uncertainty(), description="The plant uncertainty box designs must cover."
    )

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
        raise ParameterError(first_error(exc, Study)) from None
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
