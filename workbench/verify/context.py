"""Everything the claims share, computed once per study (LMI solves, traces, the error model).

Each claim module in :mod:`workbench.proofs` exposes ``ID``, ``EQUATION``, ``STATEMENT`` and
``check(ctx: ProofContext) -> Claim``; :func:`claim` assembles the
:class:`~workbench.verify.claim.Claim` from its ``verdict``, ``margin``, ``method`` and
``evidence``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from workbench.control.matching import ErrorModel, error_model
from workbench.plant.model import Plant
from workbench.study.model import Study
from workbench.verify.claim import Claim, as_verdict
from workbench.verify.lmi import KypResult, kyp_lmi
from workbench.verify.lyapunov import LyapunovTrace, lyapunov_functions, trace
from workbench.verify.realisation import Triple, minimal, triple
from workbench.verify.spr import SprResult, spr_test

# test points in the s-plane for transfer-function identities (off every pole)
S_POINTS = (0.1j, 1j, 3j, 10j, 30j, 300j, 0.5 + 2j, -0.3 + 7j, 2.0 + 0.0j)
TF_TOL = 1e-8  # relative, transfer-function identities evaluated pointwise
SIM_TOL = 1e-8  # relative, identities evaluated along simulated trajectories
TRACE_S, TRACE_DT = 20.0, 1e-3  # length and RK4 step of the Lyapunov trajectories


def claim(
    ident: str,
    equation: str,
    statement: str,
    *,
    verdict: str,
    margin: float | None,
    method: str,
    evidence: dict[str, Any],
) -> Claim:
    """The record of one claim (``ValueError`` for a verdict that is not a ``Verdict``)."""
    return Claim(
        ident,
        equation,
        statement,
        verdict=as_verdict(verdict),
        margin=margin,
        method=method,
        evidence=evidence,
    )


def decades(error: float, tol: float) -> float:
    """Margin of an identity check: log10(tol / error), positive when ``error < tol``."""
    return float(np.log10(tol / max(error, 1e-300)))


def tf_error(sys: Triple, num: Any, den: Any, points: tuple[complex, ...] = S_POINTS) -> float:
    """Largest relative difference between the state-space and polynomial transfer functions."""
    worst = 0.0
    for s in points:
        ref = complex(np.polyval(num, s) / np.polyval(den, s))
        worst = max(worst, abs(sys.tf_at(s) - ref) / max(abs(ref), 1e-300))
    return worst


@dataclass(frozen=True, eq=False)
class ProofContext:
    """Lazily computed, shared ingredients of the claims for one study."""

    study: Study
    arrays: dict[str, np.ndarray] = field(default_factory=dict)  # saved with the Result

    @cached_property
    def plant(self) -> Plant:
        from workbench.plant.from_study import design_plant

        return design_plant(self.study)

    @cached_property
    def em(self) -> ErrorModel:
        return error_model(self.plant, self.study.mrac)

    @cached_property
    def wm(self) -> tuple[np.ndarray, np.ndarray]:
        """W_m(s) = reference_num / reference_den, exactly as given."""
        m = self.study.mrac
        return np.asarray(m.reference_num, float), np.asarray(m.reference_den, float)

    @cached_property
    def wm_p0(self) -> tuple[np.ndarray, np.ndarray]:
        """W_m(s)(s + p0), the transfer function the rel-deg-2 KYP condition is about."""
        num, den = self.wm
        return np.polymul(num, [1.0, self.study.mrac.p0]), den

    @cached_property
    def sys_b1(self) -> Triple:
        return triple(self.em.A_c, self.em.B_1, self.em.C_c, name="(A_c, B_1, C_c)")

    @cached_property
    def sys_bbar(self) -> Triple:
        return triple(self.em.A_c, self.em.Bbar_c, self.em.C_c, name="(A_c, Bbar_c, C_c)")

    @cached_property
    def spr(self) -> SprResult:
        return spr_test(*self.wm_p0)

    @cached_property
    def spr_wm(self) -> SprResult:
        return spr_test(*self.wm)

    def _fd(self, strict: bool) -> str | None:
        s = self.spr
        if strict and not s.spr:
            return f"W_m(s)(s + p0) is not SPR ({s.reason}); the strict LMI would imply SPR"
        if not strict and not s.pr:
            return "W_m(s)(s + p0) is not PR; the non-strict LMI would imply PR"
        return None

    @cached_property
    def kyp_strict(self) -> KypResult:
        return kyp_lmi(self.sys_b1, strict=True, not_certified_by_fd=self._fd(True))

    @cached_property
    def kyp_nonstrict(self) -> KypResult:
        return kyp_lmi(self.sys_b1, strict=False, not_certified_by_fd=self._fd(False))

    @cached_property
    def kyp_strict_minimal(self) -> KypResult:
        return kyp_lmi(minimal(self.sys_b1)[0], strict=True, not_certified_by_fd=self._fd(True))

    @cached_property
    def kyp_printed(self) -> KypResult:
        return kyp_lmi(self.sys_bbar, strict=True)

    @cached_property
    def kyp_printed_nonstrict(self) -> KypResult:
        return kyp_lmi(self.sys_bbar, strict=False)

    @cached_property
    def lyapunov_P(self) -> tuple[np.ndarray | None, str]:
        """The P for eq 25: the strict KYP one if it holds, else the non-strict one."""
        if self.kyp_strict.verdict == "holds":
            return self.kyp_strict.P, "strict (Q > 0)"
        if self.kyp_nonstrict.verdict == "holds":
            return self.kyp_nonstrict.P, "non-strict (Q >= 0)"
        return None, "none"

    @cached_property
    def lyapunov_funcs(self) -> tuple[Any, Any, int]:
        P, _ = self.lyapunov_P
        if P is None:
            P = np.eye(self.em.A_c.shape[0])  # only the error-model residuals are used then
        return lyapunov_functions(self.plant, self.em, np.asarray(self.study.mrac.gamma), P)

    @cached_property
    def traces(self) -> tuple[LyapunovTrace, ...]:
        """Disturbance-free closed-loop trajectories (r = 0, a sine, a step), 20 s at 1 ms."""
        P, _ = self.lyapunov_P
        if P is None:
            P = np.eye(self.em.A_c.shape[0])  # only the error-model residuals are used then
        m = self.study.mrac
        funcs = self.lyapunov_funcs
        acc = funcs[0].mapaccum("sim", int(round(TRACE_S / TRACE_DT)))  # shared by the runs
        out = []
        for name, ref in (("r=0", (0.0, 0.0)), ("r=sin 1 Hz", (1.0, 1.0)), ("r=step", (1.0, 0.0))):
            out.append(
                trace(
                    self.plant,
                    self.em,
                    gamma=np.asarray(m.gamma, float),
                    P=P,
                    theta0=np.asarray(m.theta0, float),
                    y0=1.0,
                    reference=ref,
                    duration=TRACE_S,
                    dt=TRACE_DT,
                    name=name,
                    functions=funcs,
                    accumulated=acc,
                )
            )
        return tuple(out)
