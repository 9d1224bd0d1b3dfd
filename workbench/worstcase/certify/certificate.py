"""The typed records of the certificate boundary: bounds, box bounds, re-checks and failures.

A :class:`BoundCertificate` brackets a worst case from above: ``bound`` is an upper bound on the
objective (``sup_{t<=T} |y(t)|`` for ``peak``, ``|y(T)|`` for ``final``, a norm of the parameter
drift for ``drift``) over *every* measurable disturbance ``|d(t)| <= dbar``, not only over the
signals a search tries. ``certified`` is true only after the number has been re-checked by an
independent computation in exact or validated (ball) arithmetic; a floating-point solver status
is never enough. When no sound argument applies, ``bound`` is ``None`` and ``reason`` says why.

``candidates`` holds the value each method produced (``None`` where it gave none), so the report
can show how the methods compare; ``bound`` is the tightest certified one. ``arrays`` holds the
certificate's data (Lyapunov matrices, multipliers, fixed-point iterates, Gram matrices) for
``arrays.npz``.

A step of a certificate that cannot go on returns a :class:`Failed` outcome instead of its
result: a named ``status`` (one of the constants below, for control flow) and a one-line
``reason`` (for people and for the JSON), the way cvxpy keeps a solution's status apart from its
message. An independent re-check returns a :class:`Recheck` (``ok`` with status :data:`PASSED`,
or a failure status), and the branch and bound over an uncertainty box a
:class:`BoxCertificate`. Every record serialises with ``to_dict()``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

# statuses of a Failed outcome
NOT_APPLICABLE = "not_applicable"  # the argument is not written for this loop
NOT_AFFINE = "not_affine"  # the loop's expression graph is not affine in state and inputs
NOT_AT_REST = "not_at_rest"  # the loop does not start at rest
UNSTABLE = "unstable"  # a loop the argument needs stable is not
CHECK_FAILED = "check_failed"  # an exact or validated check decided against the claim
NOT_VALIDATED = "not_validated"  # a validated enclosure could not be computed
SOLVER_FAILED = "solver_failed"  # a floating-point solver found no point
DIVERGES = "diverges"  # a fixed-point iteration left every bounded region
HOPELESS = "hopeless"  # diverges at the first step: no weighting can close it
NOT_CONVERGED = "not_converged"  # a fixed-point iteration hit its cap
DOMINATED = "dominated"  # not searched: it cannot end below a bound already certified
FAILED_STATUSES = (
    NOT_APPLICABLE,
    NOT_AFFINE,
    NOT_AT_REST,
    UNSTABLE,
    CHECK_FAILED,
    NOT_VALIDATED,
    SOLVER_FAILED,
    DIVERGES,
    HOPELESS,
    NOT_CONVERGED,
    DOMINATED,
)

PASSED = "passed"  # the status of a Recheck that passed


@dataclass(frozen=True)
class Failed:
    """Why a step of a certificate gives no result: a named *status* and the *reason* in words.

    Returned in place of the step's result (``Model | Failed``); test it with
    ``isinstance(got, Failed)`` and branch on ``got.status``, never on the text of ``reason``.
    """

    status: str
    reason: str

    def __post_init__(self) -> None:
        if self.status not in FAILED_STATUSES:
            raise ValueError(f"unknown status {self.status!r}")


@dataclass(frozen=True)
class Recheck:
    """The verdict of an independent validated re-check of a certificate.

    ``ok`` is true only when every claim was decided in exact or ball arithmetic; ``status`` is
    :data:`PASSED` then, and otherwise one of the :class:`Failed` statuses, with the ``reason``
    in words. A passed re-check of an adaptive certificate carries the proven ``peak`` (bound on
    ``sup |y|``), ``delta`` (bounds on ``|theta_i - theta_i(0)|``), ``bound`` (the problem's
    objective) and its ``wall_s``.
    """

    ok: bool
    status: str
    reason: str | None = None
    bound: float | None = None
    peak: float | None = None
    delta: list[float] | None = None
    wall_s: float | None = None

    def __post_init__(self) -> None:
        if self.ok != (self.status == PASSED):
            raise ValueError("a re-check passes exactly when its status is PASSED")
        if not self.ok and (self.status not in FAILED_STATUSES or not self.reason):
            raise ValueError("a failed re-check needs a failure status and a reason")

    @classmethod
    def failed(cls, status: str, reason: str) -> Recheck:
        """A re-check that decided against the certificate (*status* a Failed status)."""
        return cls(ok=False, status=status, reason=reason)

    def to_dict(self) -> dict[str, Any]:
        """The ``recheck`` document of the certificate's details (``ok`` left out)."""
        return {
            "reason": self.reason,
            "peak": self.peak,
            "delta": self.delta,
            "bound": self.bound,
            "wall_s": self.wall_s,
        }


@dataclass(frozen=True, eq=False)
class BoundCertificate:
    """An upper bound on a worst case, with the argument behind it.

    Attributes
    ----------
    bound : float or None
        The certified upper bound, or ``None`` when no sound bound could be given.
    certified : bool
        True only when ``bound`` was re-checked in exact or validated arithmetic.
    method : str
        Name of the method whose value is ``bound`` (or that was tried, when ``bound`` is None).
    assumptions : tuple of str
        What the argument relies on, in words (e.g. ``"d measurable, |d(t)| <= dbar"``).
    reason : str or None
        Why there is no bound (only when ``bound`` is None).
    candidates : dict
        Method name -> value it gave (None where it gave none).
    arrays : dict
        Named numpy arrays of the certificate's data, saved beside the result.
    details : dict
        JSON-able extra information (iterations, multipliers as lists, timings).
    """

    bound: float | None
    certified: bool
    method: str
    assumptions: tuple[str, ...] = ()
    reason: str | None = None
    candidates: dict[str, float | None] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    details: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.bound is None and self.certified:
            raise ValueError("a certificate without a bound cannot be certified")
        if self.bound is None and not self.reason:
            raise ValueError("a missing bound needs a reason")

    @classmethod
    def none(
        cls, method: str, reason: str, *, candidates: dict[str, float | None] | None = None
    ) -> BoundCertificate:
        """No sound bound: ``bound = None`` with *reason*."""
        return cls(
            bound=None, certified=False, method=method, reason=reason, candidates=candidates or {}
        )

    def to_dict(self) -> dict[str, Any]:
        """The ``bound_details`` document of ``worstcase --json`` (arrays left out)."""
        return {
            "certified": self.certified,
            "method": self.method,
            "assumptions": list(self.assumptions),
            "reason": self.reason,
            "candidates": dict(self.candidates),
            **self.details,
        }


@dataclass(frozen=True, eq=False)
class BoxCertificate:
    """A certified bound on the worst-case peak over a whole uncertainty box (branch and bound).

    ``bound`` is the largest leaf's bound, and is not None only when every leaf is certified
    and the leaves are checked exactly to tile the box (``certified`` is then true); otherwise
    ``reason`` says what is left. :meth:`to_dict` is the JSON document, key for key.

    Attributes
    ----------
    covered_fraction : float
        Volume of the certified leaves over the box's.
    certificates, tightening_certificates : int
        Sub-box certificates computed in all, and those spent tightening a finished cover.
    cover_bound : float or None
        The bound before the tightening.
    initial_depth : int or None
        The box was first cut into ``2**initial_depth`` cells.
    storage_pieces : bool or None
        Whether the cells used the piecewise storage.
    probes, leaves, failed : list of dict
        The depth probes, the certified leaves and the failed sub-box certificates.
    worst_box : dict or None
        The leaf with the largest bound.
    factor : dict or None
        The loop-transformation factor ``c`` of the cells and how it was chosen
        (:func:`workbench.worstcase.certify.box.factor.box_factor`).
    """

    certified: bool
    bound: float | None
    method: str
    argument: str
    covered_fraction: float
    certificates: int
    reason: str | None
    wall_s: float
    tightening_certificates: int = 0
    cover_bound: float | None = None
    initial_depth: int | None = None
    storage_pieces: bool | None = None
    probes: list[dict[str, Any]] = field(default_factory=list)
    leaves: list[dict[str, Any]] = field(default_factory=list)
    failed: list[dict[str, Any]] = field(default_factory=list)
    worst_box: dict[str, Any] | None = None
    factor: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        if self.certified != (self.bound is not None):
            raise ValueError("a box bound is certified exactly when it is given")

    @classmethod
    def none(cls, reason: str) -> BoxCertificate:
        """No box bound at all (no certifier in this build): *reason* says why."""
        return cls(
            certified=False,
            bound=None,
            method="none",
            argument="",
            covered_fraction=0.0,
            certificates=0,
            reason=reason,
            wall_s=0.0,
        )

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of the box bound."""
        return {
            "certified": self.certified,
            "bound": self.bound,
            "method": self.method,
            "argument": self.argument,
            "covered_fraction": self.covered_fraction,
            "certificates": self.certificates,
            "tightening_certificates": self.tightening_certificates,
            "cover_bound": self.cover_bound,
            "initial_depth": self.initial_depth,
            "storage_pieces": self.storage_pieces,
            "probes": self.probes,
            "leaves": self.leaves,
            "failed": self.failed,
            "worst_box": self.worst_box,
            "factor": self.factor,
            "reason": self.reason,
            "wall_s": self.wall_s,
        }
