"""Taylor forms in one variable s ∈ [−h, h] in ball arithmetic, and the test that a matrix
form is positive definite on the whole interval.

A form is a list of coefficients [A_0, …, A_n] (balls or ball matrices) such that the function
is A(s) = Σ A_k s^k, for every |s| ≤ h, with some choice of each coefficient within its ball:
a Taylor form f(c + s) = Σ_(k<n) f⁽ᵏ⁾(c)/k! s^k + f⁽ⁿ⁾(ξ)/n! s^n has its last coefficient
enclosed over the interval (ξ depends on s). Sums and products of forms are forms of the
sum and the product (each coefficient's ball holds every choice).

`positive_on`: write Q(s) = L(s) + (s² − h²) R(s), L the affine function equal to Q at ±h
(the constant and linear terms are their own interpolation; s^k − ℓ_k(s) vanishes at ±h),
where |(s^k − ℓ_k(s)) / (s² − h²)| ≤ ⌊k/2⌋ h^(k−2) on [−h, h]. With
ϱ ≥ Σ_(k≥2) ⌊k/2⌋ h^(k−2) ‖Q_k‖_F, if Q(±h) − h²ϱ I ≻ 0 then L(s) − h²ϱ I ≻ 0 on the
interval (affine, positive definite at both ends) and Q(s) ⪰ L(s) − h²ϱ I ≻ 0 there.
The test is made on TᵀQT, T = L⁻ᵀ for the floating Cholesky factor L of Q_0's midpoint (a
congruence: TᵀQT ≻ 0 proves T invertible and Q ≻ 0), where Q_0 ≈ I and the other
coefficients' norms are relative to Q_0's.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from flint import arb, arb_mat

from .balls import ball_matrix, positive_definite, to_float

__all__ = ["Form", "product", "combine", "at", "over", "positive_on", "frobenius"]

Form = list  # of arb_mat (or of arb): the coefficients of s⁰, s¹, …


def product(a: Form, b: Form) -> Form:
    """The form of the product (matrices: a(s) b(s))."""
    out: list = [None] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] = x * y if out[i + j] is None else out[i + j] + x * y
    return out


def combine(x: arb, a: Form, y: arb, b: Form) -> Form:
    """The form of x a(s) + y b(s)."""
    longer = max(len(a), len(b))
    return [_term(x, a, k, y, b) for k in range(longer)]


def _term(x: arb, a: Form, k: int, y: arb, b: Form):
    if k >= len(a):
        return y * b[k]
    return x * a[k] if k >= len(b) else x * a[k] + y * b[k]


def at(a: Form, s: arb):
    """a(s) by Horner's rule (s a ball: the form's values over it)."""
    value = a[-1]
    for coefficient in reversed(a[:-1]):
        value = value * s + coefficient
    return value


def over(a: Sequence[arb], half: float) -> arb:
    """A scalar form's values over the whole interval, each power of s enclosed alone
    (s^k ∈ [0, h^k] for k even: tighter than Horner's rule on a ball about 0)."""
    h, total = arb(half), a[0]
    for k, coefficient in enumerate(a[1:], start=1):
        power = arb(0, 1) * h ** k if k % 2 else arb(0.5, 0.5) * h ** k
        total += coefficient * power
    return total


def frobenius(m: arb_mat) -> arb:
    """An upper bound of the Frobenius norm of every matrix in the ball matrix (a ball)."""
    squares = sum((arb(v.abs_upper()) ** 2 for row in m.tolist() for v in row), arb(0))
    return arb(squares.sqrt().upper())


def positive_on(q: Form, half: float) -> int | None:
    """Whether every matrix of the symmetric form q is positive definite for every |s| ≤ h
    (see the module's docstring): None if so, else the first Cholesky pivot that is not
    certainly positive at an end."""
    try:
        factor = np.linalg.cholesky(to_float(q[0]))
    except np.linalg.LinAlgError:
        return 0
    t = ball_matrix(np.linalg.inv(factor).T)
    q = [t.transpose() * m * t for m in q]
    h = arb(half)
    slack = sum((frobenius(m) * (k // 2) * h ** (k - 2) for k, m in enumerate(q) if k >= 2), arb(0))
    n = q[0].nrows()
    shift = arb_mat([[h * h * slack if i == j else arb(0) for j in range(n)] for i in range(n)])
    for end in (-h, h):
        pivot = positive_definite(at(q, end) - shift)
        if pivot is not None:
            return pivot
    return None
