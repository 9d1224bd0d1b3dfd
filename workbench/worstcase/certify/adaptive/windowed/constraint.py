r"""The constraint on :math:`\psi` that a windowed claim implies, for the storage LMIs.

The windowed map (:mod:`~workbench.worstcase.certify.adaptive.windowed.argument`) charges
:math:`\psi = \tilde\theta^T\varphi` to the dissipation inequalities as a free input of size
:math:`\Psi_k`, and :math:`\Psi_k` grows with the claimed excursion: at large dbar the
excursion, the charge and the excursion again feed each other until the fixed point diverges.
But :math:`\psi` is not free: while the claims hold on window ``k``,
:math:`|\tilde\theta_i| \le \delta^A_{k,i}`, and for any split :math:`p_{k,i} > 0`,
:math:`\sum_i p_{k,i} \le 1` (Cauchy-Schwarz),

.. math::

    \psi^2 = \Bigl(\sum_i \tilde\theta_i\varphi_i\Bigr)^2
    \le \Bigl(\sum_i p_{k,i}\Bigr)\sum_i \frac{\tilde\theta_i^2\varphi_i^2}{p_{k,i}}
    \le \sum_i \kappa_{k,i}\varphi_i^2, \qquad \kappa_{k,i} = \frac{(\delta^A_{k,i})^2}{p_{k,i}},

a quadratic constraint :math:`[\zeta; u]^T G_k [\zeta; u] \ge 0` with
:math:`G_k = \sum_i \kappa_{k,i} r_i r_i^T - e_\psi e_\psi^T` (:math:`\varphi_i = r_i^T[\zeta; u]`),
which the storage LMIs take with an S-procedure multiplier
(:mod:`~workbench.worstcase.certify.adaptive.dissipation`). The rates they give hold only
while the claims stay inside :math:`\delta^A` (the *assumed* excursion), so the map gives no
bound (an infinite image) for a claim outside it, and the first-exit bootstrap is unchanged:
up to the first exit every claim holds, hence the constraint, hence the rates.

The float search proposes :math:`\delta^A` (its last fixed point, a little inflated) and the
split (:math:`p_{k,i} \propto \delta_{k,i}\Phi_{k,i}`, which makes the inequality tight where
every :math:`|\varphi_i|` is at its bound); the re-check checks the split exactly
(:func:`split_holds`) and builds the forms exactly (:func:`forms`) from the exact model.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
from flint import fmpq, fmpq_mat

from workbench.worstcase.certify.adaptive.excursion import rho_of
from workbench.worstcase.certify.adaptive.model import AdaptiveModel
from workbench.worstcase.certify.adaptive.windowed.argument import Windowed, envelope_sum

__all__ = ["ASSUME", "PsiConstraint", "forms", "propose", "split_holds"]

#: The assumed excursion is the seed claim's, inflated by this much (relative): room for the
#: fixed point of the constrained map, which lies a little above or below the seed's.
ASSUME = 2e-3
#: psi's column among the model's inputs ``(d, psi, r)``.
PSI = 1


@dataclass(frozen=True)
class PsiConstraint:
    """The assumed excursion ``assumed[k, i]`` (a bound on :math:`|\\theta_i - \\theta_{c,i}|`
    on window ``k``, active entries) and the split ``split[k, i]`` (positive, each row summing
    to at most 1) of the module documentation; floats, each the rational it represents."""

    assumed: np.ndarray
    split: np.ndarray


def propose(w: Windowed, claim: list[list[float]], dbar: float) -> PsiConstraint:
    """A constraint for the claims near *claim* (rows ``(delta..., S, Psi)`` per window) of the
    windowed data *w*: the claim's excursion inflated by :data:`ASSUME`, the split in
    proportion to :math:`\\delta_{k,i}\\Phi_{k,i}` (floats; nothing here is proven)."""
    m = w.model
    na = len(m.active)
    rows = np.maximum.accumulate(np.asarray(claim, float), axis=0)
    if w.offset is not None:  # with a centre every excursion claim is at least |theta(0) - centre|
        rows[:, :na] = np.maximum(rows[:, :na], np.abs(np.asarray(w.offset, float)))
    U = [[dbar, float(r[na + 1]), float(rho_of(m, float(r[na]), ball=False))] for r in rows]
    assumed = rows[:, :na] * (1.0 + ASSUME) + 1e-300
    split = np.zeros((w.windows, na))
    for k in range(w.windows):
        Phi = [envelope_sum(w.chunks[nm], U, k, 0.0) for nm in m.phi_names()]
        weight = np.maximum(assumed[k] * np.asarray(Phi, float), 1e-300)
        split[k] = weight / weight.sum() * (1.0 - 1e-12)
    return PsiConstraint(assumed, split)


def split_holds(c: PsiConstraint, windows: int, active: int) -> str | None:
    """Why *c* is not a valid constraint for *windows* windows and *active* regressors (wrong
    shape, a split entry not positive, a row summing above 1 in exact arithmetic, an assumed
    bound negative or not finite), or None."""
    a, p = np.asarray(c.assumed, float), np.asarray(c.split, float)
    if a.shape != (windows, active) or p.shape != (windows, active):
        return "the psi constraint has the wrong shape"
    if not (np.all(np.isfinite(a)) and np.all(a >= 0) and np.all(np.isfinite(p))):
        return "the psi constraint's assumed excursion is not finite and non-negative"
    if np.any(p <= 0):
        return "the psi constraint's split has an entry that is not positive"
    for row in p:
        if sum((Fraction(float(v)) for v in row), Fraction(0)) > 1:
            return "the psi constraint's split sums above 1"
    return None


def _rows(model: AdaptiveModel, exact: bool) -> list[np.ndarray]:
    outs = model.outputs if exact else model.outputs_f
    return [np.concatenate([outs[nm][0], outs[nm][1]]) for nm in model.phi_names()]


def forms(model: AdaptiveModel, c: PsiConstraint, *, exact: bool) -> Any:
    """The forms :math:`G_k` of the module documentation, one per window: a float array
    ``(W, n + m, n + m)``, or with *exact* a list of exact :class:`flint.fmpq_mat` built from
    the exact model and the rationals of *c*."""
    n, m = model.n, model.m
    q = n + m
    rows = _rows(model, exact)
    W = np.asarray(c.assumed).shape[0]
    if not exact:
        G = np.zeros((W, q, q))
        for k in range(W):
            for i, r in enumerate(rows):
                G[k] += (c.assumed[k, i] ** 2 / c.split[k, i]) * np.outer(r, r)
            G[k, n + PSI, n + PSI] -= 1.0
        return G
    out = []
    for k in range(W):
        kappa = [Fraction(float(c.assumed[k, i])) ** 2 / Fraction(float(c.split[k, i]))
                 for i in range(len(rows))]  # fmt: skip
        entries = []
        for a in range(q):
            for b in range(q):
                v = sum((kappa[i] * r[a] * r[b] for i, r in enumerate(rows)), Fraction(0))
                if a == b == n + PSI:
                    v -= 1
                entries.append(fmpq(v.numerator, v.denominator))
        out.append(fmpq_mat(q, q, entries))
    return out
