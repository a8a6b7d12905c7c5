"""Ball matrices by blocks, Kronecker products and vectors, and the two proofs of linear
algebra the claims share: an invariant subspace of a ball matrix (Krawczyk on its Riccati
equation) and a contraction in a metric (ρ²P − BᵀQB ≻ 0 by Cholesky in balls)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from flint import arb, arb_mat

from .balls import ball_matrix, positive_definite, to_float

__all__ = ["block", "identity", "kron", "column", "contains", "invariant_pair", "contraction",
           "spectral_radius"]


def block(m: arb_mat, rows: Sequence[int], cols: Sequence[int]) -> arb_mat:
    entries = m.tolist()
    return arb_mat([[entries[i][j] for j in cols] for i in rows])


def identity(n: int) -> arb_mat:
    return arb_mat([[1 if i == j else 0 for j in range(n)] for i in range(n)])


def kron(a: arb_mat, b: arb_mat) -> arb_mat:
    ea, eb = a.tolist(), b.tolist()
    return arb_mat([[ea[i // b.nrows()][j // b.ncols()] * eb[i % b.nrows()][j % b.ncols()]
                     for j in range(a.ncols() * b.ncols())] for i in range(a.nrows() * b.nrows())])


def column(m: arb_mat) -> arb_mat:
    """vec(m), column-major, as an n·k × 1 matrix."""
    entries = m.tolist()
    return arb_mat([[entries[i][j]] for j in range(m.ncols()) for i in range(m.nrows())])


def _matrix(vec: arb_mat, rows: int) -> arb_mat:
    entries = [vec[i, 0] for i in range(vec.nrows())]
    return arb_mat([[entries[i + rows * j] for j in range(vec.nrows() // rows)] for i in range(rows)])


def contains(outer: arb_mat, inner: arb_mat) -> bool:
    """Whether every entry of inner lies in the interior of outer's."""
    return all(o.contains_interior(i) for ro, ri in zip(outer.tolist(), inner.tolist())
               for o, i in zip(ro, ri))


def _riccati(a: tuple[arb_mat, arb_mat, arb_mat, arb_mat], z: arb_mat) -> tuple[arb_mat, arb_mat]:
    """R(Z) = A21 + A22 Z − Z A11 − Z A12 Z and its derivative in vec(Z)."""
    a11, a12, a21, a22 = a
    rest, lead = z.nrows(), z.ncols()
    value = a21 + a22 * z - z * a11 - z * a12 * z
    slope = kron(identity(lead), a22 - z * a12) - kron((a11 + a12 * z).transpose(), identity(rest))
    return value, slope


GROWTHS = (4.0, 16.0, 128.0)  # box radii tried, in multiples of the first Newton step


def _krawczyk_step(a: tuple[arb_mat, ...], centre: arb_mat, box: arb_mat) -> arb_mat:
    """Krawczyk's image of the box (vec, centred at `centre`) for R(Z) = 0."""
    rows = a[2].nrows()
    value, slope = _riccati(a, _matrix(centre, rows))
    inverse = ball_matrix(np.linalg.inv(to_float(slope)))
    spread = _riccati(a, _matrix(box, rows))[1]
    return centre - inverse * column(value) + (identity(box.nrows()) - inverse * spread) * (box - centre)


def invariant_pair(m: arb_mat, lead: int, refine: int = 3) -> tuple[arb_mat, arb_mat, arb_mat] | None:
    """For a ball matrix m in a basis whose first `lead` vectors nearly span an invariant
    subspace: Z (rest × lead) enclosed, unique in its box, with span [I; Z] invariant under
    every matrix of m; then the restriction A11 + A12 Z and the quotient A22 − Z A12.
    None when Krawczyk's test fails for every box of GROWTHS."""
    n = m.nrows()
    a = (block(m, range(lead), range(lead)), block(m, range(lead), range(lead, n)),
         block(m, range(lead, n), range(lead)), block(m, range(lead, n), range(lead, n)))
    zero = arb_mat((n - lead) * lead, 1)
    first = _krawczyk_step(a, zero, zero)
    size = max(abs(float(first[i, 0].mid())) for i in range(first.nrows())) + 2.0**-100
    for grow in GROWTHS:
        box = arb_mat([[arb(0, grow * size)] for _ in range(zero.nrows())])
        image = _krawczyk_step(a, zero, box)
        if contains(box, image):
            break
    else:
        return None
    for _ in range(refine):  # each step a Newton step: the box shrinks to the precision
        box = arb_mat([[box[i, 0].intersection(image[i, 0])] for i in range(box.nrows())])
        image = _krawczyk_step(a, arb_mat([[box[i, 0].mid()] for i in range(box.nrows())]), box)
    z = _matrix(image, n - lead)
    return z, a[0] + a[1] * z, a[3] - z * a[1]


def spectral_radius(b: arb_mat) -> float:
    """The midpoint matrix's spectral radius (floating point, not an enclosure)."""
    return float(np.abs(np.linalg.eigvals(to_float(b))).max())


def contraction(b: arb_mat, rho: float, before: arb_mat, after: arb_mat) -> int | None:
    """Whether ‖B v‖_after ≤ ρ ‖v‖_before for every matrix B of the ball matrix b (the
    metrics ‖v‖²_P = vᵀPv): None when ρ² P_before − Bᵀ P_after B ≻ 0 holds, else the
    first Cholesky pivot that is not certainly positive."""
    return positive_definite(arb(rho) * arb(rho) * before - b.transpose() * after * b)
