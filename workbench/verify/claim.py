"""The record of one claim of ``workbench prove``: :class:`Claim` and its :data:`Verdict`.

``Claim.to_dict()`` is one entry of the ``claims`` list that ``workbench prove --json`` prints
(``id, equation, statement, verdict, margin, method, evidence`` and ``wall_s`` once timed);
``Claim.from_dict`` reads such an entry back, from a saved result for example.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from typing import Any, Literal, cast, get_args

from workbench.notebook import html_table

__all__ = ["VERDICTS", "Claim", "Verdict"]

#: A claim holds, fails, or cannot be decided (numerical trouble, a check that disagrees).
Verdict = Literal["holds", "fails", "inconclusive"]
VERDICTS: tuple[Verdict, ...] = get_args(Verdict)


def as_verdict(value: object) -> Verdict:
    """*value* as a :data:`Verdict`; a ``ValueError`` naming the allowed values otherwise."""
    if value not in VERDICTS:
        raise ValueError(f"verdict must be one of {', '.join(VERDICTS)}, got {value!r}")
    return cast(Verdict, value)


@dataclass(frozen=True, eq=False)
class Claim:
    """One checked claim about the paper's stability argument.

    Attributes
    ----------
    id : str
        Stable identifier, e.g. ``"spr"`` or ``"kyp-rel-deg-2"``.
    equation : str
        The paper's equations the claim is about, e.g. ``"24-26"``.
    statement : str
        The claim in words.
    verdict : {"holds", "fails", "inconclusive"}
        The outcome, re-checked independently of the solver that produced it.
    margin : float or None
        How far from the boundary the verdict is (positive when it holds with room).
    method : str
        How the verdict was reached and re-checked.
    evidence : dict
        JSON-able numbers behind the verdict.
    wall_s : float or None
        Seconds the check took (None until :func:`workbench.verify.claims.prove` timed it).

    Examples
    --------
    >>> from workbench.verify.claim import Claim
    >>> c = Claim("spr", "24-26", "W_m(s)(s + p0) is SPR.", verdict="fails", margin=-0.5,
    ...           method="Routh and Sturm tests", evidence={"b1": 1.0})
    >>> c.holds, c.to_dict()["verdict"]
    (False, 'fails')
    >>> Claim.from_dict(c.to_dict()).to_dict() == c.to_dict()
    True
    """

    id: str
    equation: str
    statement: str
    verdict: Verdict
    margin: float | None
    method: str
    evidence: dict[str, Any] = field(default_factory=dict)
    wall_s: float | None = None

    def __post_init__(self) -> None:
        as_verdict(self.verdict)
        if self.margin is not None:
            object.__setattr__(self, "margin", float(self.margin))

    @property
    def holds(self) -> bool:
        """True when the verdict is ``"holds"``."""
        return self.verdict == "holds"

    def timed(self, wall_s: float) -> Claim:
        """The same claim with the time its check took."""
        return replace(self, wall_s=float(wall_s))

    def to_dict(self) -> dict[str, Any]:
        """The claim's entry in the ``prove`` JSON document."""
        out: dict[str, Any] = {
            "id": self.id,
            "equation": self.equation,
            "statement": self.statement,
            "verdict": self.verdict,
            "margin": self.margin,
            "method": self.method,
            "evidence": self.evidence,
        }
        if self.wall_s is not None:
            out["wall_s"] = self.wall_s
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Claim:
        """Read an entry of the ``prove`` JSON document back (``ValueError`` when malformed)."""
        if not isinstance(data, dict) or "id" not in data:
            raise ValueError(f"a claim must be a mapping with an 'id', got {data!r:.80}")
        margin, wall = data.get("margin"), data.get("wall_s")
        evidence = data.get("evidence")
        return cls(
            id=str(data["id"]),
            equation=str(data.get("equation") or ""),
            statement=str(data.get("statement") or ""),
            verdict=as_verdict(data.get("verdict")),
            margin=None if margin is None else float(margin),
            method=str(data.get("method") or ""),
            evidence=evidence if isinstance(evidence, dict) else {},
            wall_s=None if wall is None else float(wall),
        )

    def _repr_html_(self) -> str:
        return html_table(
            [
                ("claim", self.id),
                ("equation", self.equation),
                ("statement", self.statement),
                ("verdict", self.verdict),
                ("margin", self.margin),
                ("method", self.method),
                ("evidence", json.dumps(self.evidence, default=str)[:400]),
            ]
        )
