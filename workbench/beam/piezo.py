"""Piezoelectric patch relations of Section II (eqs 1-6) and the composite section.

Every function here uses only ``+ - * /`` so that it accepts plain floats and CasADi ``SX``
expressions alike: the same line of physics serves the numeric and the symbolic model.

Model of a bonded wafer (the paper leaves these choices open; they are stated here):

* The wafer is a perfectly bonded layer of modulus :math:`E_p`, width :math:`W_p`, thickness
  :math:`t_p` on the top (``z > 0``) or bottom face of the beam. Where it sits, the section is a
  layered composite whose bending stiffness is taken about its own neutral axis,

  .. math::

      z_n = \\frac{\\sum_i E_i A_i z_i}{\\sum_i E_i A_i}, \\qquad
      EI = \\sum_i E_i \\left(\\frac{W_i t_i^3}{12} + W_i t_i (z_i - z_n)^2\\right),
      \\qquad \\rho A = \\sum_i \\rho_i W_i t_i .

* Coupling (eq 6), generalised from "the patch covers one element" to any span
  :math:`[x_s, x_e]`: the induced moment acts through the slope difference across the patch,

  .. math::

      B^T q = c\\,\\bigl(w'(x_s) - w'(x_e)\\bigr), \\qquad
      c = -\\sigma\\, d_{31} E_p W_p \\left(\\zeta + \\frac{t_p}{2}\\right),

  with :math:`\\zeta = T/2` and :math:`\\sigma = +1` on the top face, :math:`-1` on the bottom face
  (the same strain bends the beam the other way from the other face; both wafers are poled the
  same way relative to the outward normal). For a patch covering exactly one element this is
  eq 6: :math:`b_2 = -b_4 = c`.
* Capacitance term (eq 5), with the undefined :math:`h` taken as the patch length :math:`L_p`:
  :math:`\\gamma = W_p L_p (\\varepsilon_3^T - d_{31}^2 E_p) / t_p`; the sensor voltage obeys
  :math:`\\gamma e_s = B_s^T q`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

FACES = ("top", "bottom")


def face_sign(face: str) -> int:
    """:math:`\\sigma`: +1 for a wafer on the top face, -1 on the bottom face."""
    return 1 if face == "top" else -1


def patch_field(P: Mapping[str, Any], patch: str, field: str) -> Any:
    """The value of ``beam.patches.<patch>.<field>`` in the parameter mapping *P*."""
    return P[f"beam.patches.{patch}.{field}"]


def section(P: Mapping[str, Any], covering: Sequence[tuple[str, str]]) -> tuple[Any, Any]:
    """Bending stiffness and mass per length of the beam with the wafers *covering* it.

    Parameters
    ----------
    P
        Parameter values by dotted study path (floats or CasADi expressions).
    covering
        ``(patch, face)`` pairs of the wafers present at this point of the beam.

    Returns
    -------
    EI, rhoA
        Composite bending stiffness about the neutral axis (N m^2) and mass per length (kg/m).
    """
    T, W = P["beam.thickness"], P["beam.width"]
    layers = [(P["beam.youngs_modulus"], W, T, P["beam.density"], 0.0 * T)]
    for patch, face in covering:
        t = patch_field(P, patch, "thickness")
        z = face_sign(face) * (T / 2 + t / 2)
        layers.append(
            (
                patch_field(P, patch, "youngs_modulus"),
                patch_field(P, patch, "width"),
                t,
                patch_field(P, patch, "density"),
                z,
            )
        )
    ea = sum(E * w * t for E, w, t, _, _ in layers)
    z_n = sum(E * w * t * z for E, w, t, _, z in layers) / ea
    ei = sum(E * (w * t**3 / 12 + w * t * (z - z_n) ** 2) for E, w, t, _, z in layers)
    rho_a = sum(rho * w * t for _, w, t, rho, _ in layers)
    return ei, rho_a


def moment_coefficient(P: Mapping[str, Any], patch: str, face: str) -> Any:
    """Eq 6: :math:`c = -\\sigma d_{31} E_p W_p (\\zeta + t_p/2)`, :math:`\\zeta = T/2` (N m/V)."""
    zeta = P["beam.thickness"] / 2
    return (
        -face_sign(face)
        * patch_field(P, patch, "d31")
        * patch_field(P, patch, "youngs_modulus")
        * patch_field(P, patch, "width")
        * (zeta + patch_field(P, patch, "thickness") / 2)
    )


def capacitance_term(P: Mapping[str, Any], patch: str) -> Any:
    """Eq 5: :math:`\\gamma = W_p h (\\varepsilon_3^T - d_{31}^2 E_p)/t_p`, :math:`h = L_p` (F)."""
    d31 = patch_field(P, patch, "d31")
    eps = patch_field(P, patch, "permittivity") - d31**2 * patch_field(P, patch, "youngs_modulus")
    return (
        patch_field(P, patch, "width")
        * patch_field(P, patch, "length")
        * eps
        / patch_field(P, patch, "thickness")
    )
