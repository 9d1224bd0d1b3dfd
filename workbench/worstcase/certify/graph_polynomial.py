r"""The polynomial a CasADi ``SX`` expression graph denotes, with exact rational coefficients.

:func:`graph_polynomials` replays the instructions of an ``SX`` :class:`casadi.Function`
(``n_instructions``, ``instruction_id``, ``instruction_input``, ``instruction_output``,
``instruction_constant``) over the ring :math:`\mathbb{Q}[x_1, \dots, x_m]`: every input
entry is a given polynomial, every constant the rational number its double represents, and
``+``, ``-``, ``*``, squaring, negation and division by a non-zero constant are carried out
exactly. The result is the polynomial the graph computes when its arithmetic is read as real
arithmetic (the ODE the loop *is*; a floating-point evaluation of it is a rounding of that).
Two polynomials are the same function exactly when their coefficients agree, so comparing
the outputs with another polynomial (:func:`same`) is a proof of equality, not a test at
points. An operation outside the ring (``tanh``, ``sqrt``, a division by a variable, ...)
stops the replay with the operation's name: the graph is then not a polynomial, and nothing
is claimed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction
from typing import Any

Monomial = tuple[int, ...]  # sorted variable indices, with repetition
Poly = dict[Monomial, Fraction]


def const(c: Fraction | int) -> Poly:
    c = Fraction(c)
    return {(): c} if c else {}


def var(i: int) -> Poly:
    return {(i,): Fraction(1)}


def _accumulate(out: Poly, m: tuple[int, ...], c: Fraction) -> None:
    """Add the term ``c x^m`` to *out* in place, keeping no zero coefficient."""
    v = out.get(m, Fraction(0)) + c
    if v:
        out[m] = v
    else:
        out.pop(m, None)


def add(p: Poly, q: Poly, sign: int = 1) -> Poly:
    out = dict(p)
    for m, c in q.items():
        _accumulate(out, m, sign * c)
    return out


def scale(p: Poly, c: Fraction) -> Poly:
    return {m: v * c for m, v in p.items()} if c else {}


def mul(p: Poly, q: Poly) -> Poly:
    out: Poly = {}
    for m1, c1 in p.items():
        for m2, c2 in q.items():
            _accumulate(out, tuple(sorted(m1 + m2)), c1 * c2)
    return out


def linear(row: Any, variables: Sequence[Poly]) -> Poly:
    """``sum_j row[j] variables[j]`` (*row*: a sequence or array of exact coefficients)."""
    out: Poly = {}
    for c, p in zip(row, variables, strict=True):
        if c:
            out = add(out, scale(p, Fraction(c)))
    return out


def same(p: Poly, q: Poly) -> bool:
    """Whether *p* and *q* are the same polynomial (every coefficient equal)."""
    return not add(p, q, -1)


class NotPolynomial(ValueError):
    """The graph uses an operation outside the polynomial ring (its name is the message)."""


def _op_names() -> dict[int, str]:
    import casadi as ca

    return {int(getattr(ca, n)): n for n in dir(ca) if n.startswith("OP_")}


def graph_polynomials(f: Any, inputs: Mapping[int, Sequence[Poly]]) -> list[list[Poly]]:
    """Every output entry of the ``SX`` function *f* as an exact polynomial.

    Parameters
    ----------
    f : casadi.Function
        An ``SX`` function (its instructions are replayed).
    inputs : mapping
        Input index -> one polynomial per entry (dense, column-major; every input dense).

    Returns
    -------
    list of list of Poly
        One list per output, one polynomial per entry, dense and column-major (structural zeros
        are the zero polynomial).

    Raises
    ------
    NotPolynomial
        An operation of the graph is not ``+ - *``, a square, a negation, a copy or a division
        by a non-zero constant; or *f* is not an ``SX`` function.
    """
    import casadi as ca

    if not f.is_a("SXFunction"):
        raise NotPolynomial(f"{f.class_name()} (not an SX graph)")
    for i in range(f.n_in()):
        if not f.sparsity_in(i).is_dense():
            raise NotPolynomial(f"input {f.name_in(i)} is sparse")
    names = _op_names()
    work: dict[int, Poly] = {}
    nz_out = [f.sparsity_out(i).find() for i in range(f.n_out())]
    outs: list[list[Poly]] = [[{} for _ in range(f.numel_out(i))] for i in range(f.n_out())]
    for k in range(f.n_instructions()):
        op = int(f.instruction_id(k))
        o = f.instruction_output(k)
        a = f.instruction_input(k)
        if op == ca.OP_INPUT:
            work[o[0]] = inputs[a[0]][a[1]]
        elif op == ca.OP_OUTPUT:
            outs[o[0]][nz_out[o[0]][o[1]]] = work[a[0]]
        elif op == ca.OP_CONST:
            work[o[0]] = const(Fraction(float(f.instruction_constant(k))))
        elif op == ca.OP_ASSIGN:
            work[o[0]] = work[a[0]]
        elif op == ca.OP_ADD:
            work[o[0]] = add(work[a[0]], work[a[1]])
        elif op == ca.OP_SUB:
            work[o[0]] = add(work[a[0]], work[a[1]], -1)
        elif op == ca.OP_MUL:
            work[o[0]] = mul(work[a[0]], work[a[1]])
        elif op == ca.OP_NEG:
            work[o[0]] = scale(work[a[0]], Fraction(-1))
        elif op == ca.OP_TWICE:
            work[o[0]] = scale(work[a[0]], Fraction(2))
        elif op == ca.OP_SQ:
            work[o[0]] = mul(work[a[0]], work[a[0]])
        elif op in (ca.OP_DIV, ca.OP_INV):
            num, den = (work[a[0]], work[a[1]]) if op == ca.OP_DIV else (const(1), work[a[0]])
            if set(den) != {()}:
                raise NotPolynomial(f"{names.get(op, op)} by a non-constant")
            work[o[0]] = scale(num, 1 / den[()])
        else:
            raise NotPolynomial(names.get(op, str(op)))
    return outs
