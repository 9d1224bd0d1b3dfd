r"""The float side of the storage LMIs of :mod:`~workbench.worstcase.certify.adaptive.dissipation`:
:class:`RateSolver` proposes the storages ``(P, lam, nu)`` (and ``mu`` under a constraint on psi)
that the exact check :func:`~workbench.worstcase.certify.adaptive.dissipation.check_rate` then
decides. The solver attempts and their order are
:mod:`~workbench.worstcase.certify.adaptive.attempts`, CLARABEL's conic data
:mod:`~workbench.worstcase.certify.adaptive.storage_data`, SCS's cvxpy program
:mod:`~workbench.worstcase.certify.adaptive.storage_program`. Nothing here is part of the proof:
every answer is screened in floats (:meth:`RateSolver.violation`) and checked exactly.
"""

from __future__ import annotations

import math
import warnings
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import numpy as np

from workbench.runtime.lru import kept
from workbench.runtime.threads import on_threads, solver_threads
from workbench.worstcase.certify.adaptive import attempts, balance
from workbench.worstcase.certify.adaptive.dissipation import (
    SEGMENTS,
    VIOLATION,
    quadratic_form,
)
from workbench.worstcase.certify.adaptive.model import AdaptiveModel
from workbench.worstcase.certify.adaptive.storage_data import SOLVED, StorageShape
from workbench.worstcase.certify.adaptive.storage_program import (
    PROGRAMS_KEPT,
    Program,
    Weights,
    program,
)

__all__ = ["Answer", "RateSolver", "Request", "storage_shape"]

#: The conic data layouts of CLARABEL's direct solves by shape (read only, shared by threads).
_SHAPES: OrderedDict[tuple[int, int, int, bool], StorageShape] = OrderedDict()


def storage_shape(n: int, m: int, N: int, constrained: bool = False) -> StorageShape:
    """The layout of CLARABEL's conic data for shape ``(n, m, N)``, with the multipliers of a
    constraint on psi when *constrained* (kept per process)."""
    key = (n, m, N, constrained)
    return kept(_SHAPES, key, lambda: StorageShape(n, m, N, constrained), PROGRAMS_KEPT)


#: One LMI of a batch: (regressor name, sign, quick).
Request = tuple[str, int, bool]
#: Its answer ``(P, lam, nu)`` (``(P, lam, nu, mu)`` with a constraint) or None, and the
#: relative violation of a refused answer.
Answer = tuple[tuple[np.ndarray, ...] | None, float | None]


class RateSolver:
    r"""The LMIs of the module docstring, one per regressor, sign and weights.

    :meth:`solve` minimises the largest node value of the bound for one regressor, one sign and
    the weights *U*, and returns ``(P, lam, nu)`` (``P`` of shape ``(N + 1, n, n)``, ``lam``
    ``(N, 3)``, ``nu`` ``(N + 1,)``), with a small safety margin so that the rounded numbers pass
    the exact check, or None when the solver fails. The CLARABEL settings are tried in the order
    of :func:`~workbench.worstcase.certify.adaptive.attempts.chain`; *quick* tries only the first
    of :data:`~workbench.worstcase.certify.adaptive.attempts.ATTEMPTS`
    (for when a fallback is at hand).
    CLARABEL gets its conic data directly
    (:class:`~workbench.worstcase.certify.adaptive.storage_data.StorageShape`, one layout per
    shape) and a solver object built for each solve, so every answer depends on its own problem
    only, whichever thread solves it. SCS, the last attempt, goes through a cvxpy problem with
    the model's matrices as parameters
    (:func:`~workbench.worstcase.certify.adaptive.storage_program.program`, compiled once per
    shape and thread).
    """

    def __init__(
        self,
        model: AdaptiveModel,
        PL: np.ndarray,
        *,
        horizon: float,
        segments: int = SEGMENTS,
    ) -> None:
        A, B = model.Af, model.Bf
        n, m = A.shape[0], B.shape[1]
        N = segments
        self.model, self.n, self.m, self.N = model, n, m, N
        self.PL = np.asarray(PL, float)
        #: relative float violation of the last answer refused (None when none was)
        self.violated: float | None = None
        self.horizon = horizon
        self._A, self._B = np.asarray(A, float), np.asarray(B, float)
        self.shape = storage_shape(n, m, N)
        #: the balanced coordinates some attempts solve in (None: the model has none)
        self.balancing = balance.balancing(
            self._A, self._B, np.vstack([C for C, _ in model.outputs_f.values()])
        )
        self._soft = attempts.chain(False, self.balancing is not None)[1]
        #: where a certificate's memory begins once FIRST fails: REFINED in balanced coordinates
        self._prefer = attempts.preferred(self.balancing is not None)

    def _forms(self, forms: np.ndarray | None) -> np.ndarray | None:
        """*forms* as floats, checked to have one ``(n + m) x (n + m)`` form per piece."""
        if forms is None:
            return None
        forms = np.asarray(forms, float)
        want = (self.N, self.n + self.m, self.n + self.m)
        if forms.shape != want:
            raise ValueError(f"constraint forms of shape {forms.shape}, not {want}")
        return forms

    def _program(self, slot: int) -> Program:
        """Thread *slot*'s cvxpy program (each slot is only ever taken by one thread at a time),
        with the model's numbers set."""
        prog = program(self.n, self.m, self.N, slot)
        # cvxpy keeps SCS's solver state between solves; start from a new one every time, so
        # that an answer depends on its own problem only
        if isinstance(getattr(prog.problem, "_solver_cache", None), dict):
            prog.problem._solver_cache.clear()
        prog.A.value, prog.B.value, prog.PL.value = self._A, self._B, self.PL
        prog.inv_h.value = self.N / self.horizon
        return prog

    def solve(
        self, phi: str, sign: int, U: np.ndarray, X: float, *, quick: bool = False
    ) -> tuple[np.ndarray, ...] | None:
        """One LMI (see the class); ``violated`` says why a refused answer was refused."""
        ((got, self.violated),) = self.solve_many([(phi, sign, quick)], U, X)
        return got

    def solve_many(
        self,
        requests: Sequence[Request],
        U: np.ndarray,
        X: float,
        forms: np.ndarray | None = None,
    ) -> list[Answer]:
        """The answers of :meth:`solve` to every ``(phi, sign, quick)`` of *requests*, in order;
        with *forms* (``(N, n + m, n + m)``, the forms ``G_j`` of a constraint on psi, the module
        documentation) the inequalities carry ``mu_j G_j``, CLARABEL alone solves them (no SCS
        fallback) and the answers are ``(P, lam, nu, mu)``.

        On :func:`~workbench.runtime.threads.solver_threads` threads (CLARABEL releases the GIL
        while it solves; :func:`~workbench.runtime.threads.on_threads`): a thread takes the next
        request as it becomes free. Every answer depends on its own problem only, so it is the
        one a batch of that request alone gives, bit for bit. Inside a certificate's memory
        (:func:`~workbench.worstcase.certify.adaptive.attempts.remembered`) the first attempts
        are tried in the memory's order, fixed before the batch, and the memory learns from the
        batch after it (:class:`~workbench.worstcase.certify.adaptive.attempts.Memory`).
        """
        forms = self._forms(forms)
        memory = attempts.memory()
        first = None if memory is None else memory.order(self._soft)

        def answer(slot: int, request: Request) -> tuple[Answer, int | None]:
            phi, sign, quick = request
            return self._solve(slot, phi, sign, U, X, quick, forms, first)

        with warnings.catch_warnings():  # an inaccurate answer is screened and checked; the
            warnings.simplefilter("ignore")  # filters are the process's, so every thread's
            got = on_threads(requests, solver_threads(), lambda slot: slot, answer)
        if memory is not None:  # after the batch: its order never depends on its own answers
            memory.learn([proved for _, proved in got], self._soft, self._prefer)
        return [a for a, _ in got]

    def _solve(
        self,
        slot: int,
        phi: str,
        sign: int,
        U: np.ndarray,
        X: float,
        quick: bool,
        forms: np.ndarray | None,
        first: list[int] | None = None,
    ) -> tuple[Answer, int | None]:
        """One request's answer, and the index in :func:`attempts.chain` of the attempt that
        proved it (None: none did); *first*: the order of the chain's first attempts
        (:meth:`attempts.Memory.order`; default: the chain's)."""
        n, m = self.n, self.m
        M = sign * quadratic_form(self.model, phi, exact=False)
        B = self.model.Bf
        used = np.array([np.any(B[:, k] != 0) or np.any(M[n + k] != 0) for k in range(m)])
        scale = max(1e-30, float(np.max(np.abs(M))))
        floor = 1e-12 * max(1.0, float(np.max(U)))
        # an unused input still gets a tiny weight so that its multiplier stays bounded
        weights = np.where(used, np.maximum(U, floor) ** 2, floor**2)
        h = self.horizon / self.N
        given = Weights(h * weights, float(X) ** 2)
        violated: float | None = None
        tried, soft = attempts.chain(quick, self.balancing is not None)
        order = [*(range(soft) if first is None else first), *range(soft, len(tried))]
        for i in order:
            rel, solver, options, balanced = tried[i]
            if forms is not None and solver != "CLARABEL":
                continue  # the constrained LMIs are solved by CLARABEL alone
            got = self._attempt(
                slot, given, M, used, rel * scale, solver, options, forms=forms, balanced=balanced
            )
            if got is None:
                continue
            P, lam, nu, *mu = got  # mu only with a constraint
            violation = self.violation(M, P, lam, nu, mu[0] if mu else None, forms)
            if violation <= VIOLATION:
                return (got, violated), i
            # an inaccurate answer that the exact check would refuse: refuse it here, at the
            # cost of a few eigenvalues instead of the validated re-check's seconds; after a
            # refused answer of the first attempts the next attempt follows, while the
            # equilibrated chain in the model's coordinates ends at its first refused answer
            violated = violation
            if i >= soft:
                return (None, violated), None
        return (None, violated), None

    def _attempt(
        self,
        slot: int,
        given: Weights,
        M: np.ndarray,
        used: np.ndarray,
        margin: float,
        solver: str,
        options: dict[str, Any],
        forms: np.ndarray | None = None,
        balanced: bool = False,
    ) -> tuple[np.ndarray, ...] | None:
        """One solve at the safety *margin*, rounded outward a little; None when it fails.
        *balanced*: CLARABEL solves in the coordinates of :attr:`balancing` (the margin scaled
        with the quadratic form there), and the storages are mapped back."""
        mu = None
        if solver == "CLARABEL":
            shape = self.shape if forms is None else storage_shape(self.n, self.m, self.N, True)
            A, B, PL, Mc, Gc, inner = self._A, self._B, self.PL, M, forms, margin
            T = self.balancing if balanced else None
            if T is not None:
                A, B, PL, Mc, Gc = balance.transform(T, A, B, PL, M, forms)
                inner = margin * float(np.max(np.abs(Mc))) / max(1e-30, float(np.max(np.abs(M))))
            data = shape.data(
                A, B, PL, self.N / self.horizon, Mc, given.hweights, given.X2, inner, Gc
            )
            sol = shape.solve(data, {**attempts.SOLVER_LIMITS[solver], **options})
            if sol.status not in SOLVED:
                return None
            P_raw = sol.P if T is None else balance.restore(T, sol.P)
            lam, nu, mu = sol.lam, sol.nu, sol.mu
        else:
            got = self._program(slot).solve(given, M, margin, solver, options)
            if got is None:
                return None
            P_raw, lam, nu = got
        lam_v = np.where(used, np.maximum(lam, 0.0) * (1 + 1e-7) + margin, 0.0)
        nu_v = np.maximum(nu, 0.0) * (1 + 1e-7) + 1e-12
        P_v = np.array([0.5 * (P + P.T) for P in P_raw])
        if mu is None:
            return P_v, lam_v, nu_v
        # mu multiplies an indefinite form: not rounded outward (the screen and the check decide)
        return P_v, lam_v, nu_v, np.maximum(np.asarray(mu, float), 0.0)

    def violation(
        self,
        M: np.ndarray,
        P: np.ndarray,
        lam: np.ndarray,
        nu: np.ndarray,
        mu: np.ndarray | None = None,
        forms: np.ndarray | None = None,
    ) -> float:
        """Largest violation of the matrix inequalities in floats, relative to the data's size
        (a cheap screen before the exact check: a clearly positive value is refused there);
        with *mu* and *forms*, of the constrained inequalities."""
        A, B = self.model.Af, self.model.Bf
        h = self.horizon / self.N
        scale = max(1e-30, float(np.max(np.abs(M))))
        worst = -math.inf
        for j in range(self.N):
            dP = (P[j + 1] - P[j]) / h
            for Pe in (P[j], P[j + 1]):
                L = np.block([[dP + A.T @ Pe + Pe @ A, Pe @ B], [B.T @ Pe, -np.diag(lam[j])]]) + M
                if mu is not None and forms is not None:
                    L = L + mu[j] * forms[j]
                worst = max(worst, float(np.max(np.linalg.eigvalsh(0.5 * (L + L.T)))) / scale)
        size = max(1e-30, float(np.max(np.abs(P))))
        for j in range(self.N + 1):
            G = P[j] + nu[j] * self.PL
            worst = max(worst, -float(np.min(np.linalg.eigvalsh(0.5 * (G + G.T)))) / size)
        return worst
