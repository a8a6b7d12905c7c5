"""The design's reference p_d(t) and its derivatives up to the fourth, by kind.

Two forms reach the consumers:

- :class:`ExpressionTrajectory` (ellipse, point, lissajous, expression): SymPy expressions
  in t, differentiated symbolically. Where t enters only through sin, cos and tan of
  ω t + b, the same expressions are also given in the phases θ_i = ω_i t (mod 2π), so that a
  long flight reduces each phase exactly instead of evaluating at a large t.
- :class:`PiecewiseTrajectory` (waypoints): polynomial pieces in the local time of each
  piece, held at the last point afterwards, or repeated when closed.

Both evaluate in double with numpy (`evaluate`), the reference against which the
generated C is measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from math import factorial

import numpy as np
import sympy as sp

from ..design import (
    EllipseReference,
    ExpressionReference,
    LissajousReference,
    PointReference,
    Reference,
)
from ..errors import DesignError
from .derived import derived
from .expression import T, parse_expression
from .model import REFERENCE_ORDER

__all__ = ["ExpressionTrajectory", "PiecewiseTrajectory", "Trajectory", "expression_trajectory",
           "position_expression", "phase_symbols", "T", "check_finite", "common_period"]

COLUMNS = 2 * REFERENCE_ORDER  # p_d, ṗ_d, ..., p_d⁽⁴⁾, (x, y) each
_PERIODIC = (sp.sin, sp.cos, sp.tan)


def phase_symbols(n: int) -> list[sp.Symbol]:
    return [sp.Symbol(f"theta{i}", real=True) for i in range(n)]


def _vectorised(exprs: list[sp.Expr], args: list[sp.Symbol]):
    """numpy function of `args` (each (N,)) → (N, len(exprs)); constants broadcast."""
    return _columns(sp.lambdify(args, exprs, modules="numpy"))


NumericSource = tuple[str, tuple[tuple[str, str], ...]]  # code, (name in it, numpy's name)


def _numeric_source(exprs: list[sp.Expr], args: list[sp.Symbol]) -> NumericSource | None:
    """The code SymPy's lambdify prints for `exprs` and the numpy names it calls, so that it
    can be kept and run again without SymPy's printer; None when a name is not numpy's."""
    import inspect

    function = sp.lambdify(args, exprs, modules="numpy")
    names = []
    for name in function.__code__.co_names:
        value = function.__globals__.get(name)
        numpy_name = getattr(value, "__name__", name)
        if getattr(np, numpy_name, None) is not value:
            return None
        names.append((name, numpy_name))
    return inspect.getsource(function), tuple(names)


def _from_source(source: NumericSource):
    """The function `_numeric_source` printed, run again (see `_vectorised`)."""
    code, names = source
    namespace = {name: getattr(np, numpy_name) for name, numpy_name in names}
    exec(compile(code, "<reference>", "exec"), namespace)  # noqa: S102 - our own printed code
    return _columns(namespace["_lambdifygenerated"])


def _columns(function):
    def evaluate(*values: np.ndarray) -> np.ndarray:
        n = np.shape(values[0])[0] if values else 1
        with np.errstate(all="ignore"):
            columns = function(*values)
        return np.column_stack([np.broadcast_to(np.asarray(c, float), (n,)) for c in columns])

    return evaluate


@dataclass(frozen=True, eq=False)
class ExpressionTrajectory:
    """p_d .. p_d⁽⁴⁾ as SymPy expressions in t; `phased`, when t enters only through
    periodic functions of ω_i t + b, the same in the phase symbols θ_i = ω_i t."""

    kind: str
    derivatives: tuple[sp.Matrix, ...]
    frequencies: tuple[float, ...] = ()
    phased: tuple[sp.Matrix, ...] | None = None
    numeric: NumericSource | None = None  # the printed code of `evaluate`, when kept
    exact_frequencies: tuple[sp.Expr, ...] = ()  # the frequencies as SymPy numbers

    @property
    def components(self) -> list[sp.Expr]:
        """The 10 expressions in t, in the order (p_d, ṗ_d, ..., p_d⁽⁴⁾), x then y."""
        return [e for m in self.derivatives for e in m]

    @cached_property
    def _numeric(self):
        if self.numeric is not None:
            return _from_source(self.numeric)
        return _vectorised(self.components, [T])

    def evaluate(self, t) -> np.ndarray:
        """(N, 10) in double at the times t (N,)."""
        return self._numeric(np.atleast_1d(np.asarray(t, float)))


@dataclass(frozen=True, eq=False)
class PiecewiseTrajectory:
    """Polynomial pieces: on [knots[k], knots[k+1]], p_d = Σ_i coefficients[k, :, i] s^i,
    s = t - knots[k]. Held at the first and the last point outside the knots, or, when
    closed, repeated with the period knots[-1] - knots[0]."""

    knots: np.ndarray          # (M + 1,) s
    coefficients: np.ndarray   # (M, 2, 8)
    closed: bool = False
    kind: str = "waypoints"

    @property
    def period(self) -> float:
        return float(self.knots[-1] - self.knots[0])

    @property
    def degree(self) -> int:
        return self.coefficients.shape[2] - 1

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(piece index, local time s, inside) at t; outside the knots (open) s is clipped
        to the nearest end and `inside` is False."""
        times = np.atleast_1d(np.asarray(t, float))
        if self.closed:
            times = self.knots[0] + np.mod(times - self.knots[0], self.period)
        index = np.clip(np.searchsorted(self.knots, times, side="right") - 1, 0, len(self.knots) - 2)
        start, end = self.knots[index], self.knots[index + 1]
        inside = (times >= self.knots[0]) & (times <= self.knots[-1])
        return index, np.clip(times, start, end) - start, inside | self.closed

    def evaluate(self, t) -> np.ndarray:
        """(N, 10) in double at the times t (N,): Horner's scheme per derivative."""
        index, s, inside = self.locate(t)
        out = np.zeros((s.size, COLUMNS))
        for order in range(REFERENCE_ORDER):
            scaled = derivative_coefficients(self.coefficients, order)[index]  # (N, 2, 8-order)
            value = np.zeros((s.size, 2))
            for i in range(scaled.shape[2] - 1, -1, -1):
                value = value * s[:, None] + scaled[:, :, i]
            out[:, 2 * order:2 * order + 2] = value if order == 0 else value * inside[:, None]
        return out


def derivative_coefficients(coefficients: np.ndarray, order: int) -> np.ndarray:
    """The power-basis coefficients (..., n - order) of the order-th derivative."""
    n = coefficients.shape[-1]
    scale = np.array([factorial(i) / factorial(i - order) for i in range(order, n)])
    return coefficients[..., order:] * scale


Trajectory = ExpressionTrajectory | PiecewiseTrajectory


def position_expression(ref: Reference, source: str = "<memory>") -> sp.Matrix:
    """p_d(t) of an expression kind."""
    if isinstance(ref, EllipseReference):
        return sp.Matrix([ref.dx * sp.cos(ref.rx * T) + ref.center[0],
                          ref.dy * sp.sin(ref.ry * T) + ref.center[1]])
    if isinstance(ref, PointReference):
        return sp.Matrix([sp.Float(ref.position[0]), sp.Float(ref.position[1])])
    if isinstance(ref, LissajousReference):
        return sp.Matrix([a * sp.sin(w * T + phi) + c for a, w, phi, c in
                          zip(ref.amplitude, ref.frequency, ref.phase, ref.center)])
    if isinstance(ref, ExpressionReference):
        return sp.Matrix([_formula(getattr(ref, key), key, source) for key in ("x", "y")])
    raise TypeError(f"not an expression kind: {ref.kind}")


def _formula(text: str, key: str, source: str) -> sp.Expr:
    try:
        expr = parse_expression(text)
    except DesignError as error:
        raise DesignError(f"{source}: [reference] {key} = {text!r}: {error}") from None
    if expr.free_symbols - {T}:
        raise DesignError(f"{source}: [reference] {key} = {text!r}: depends on more than t")
    return expr


def _linear_argument(node: sp.Basic) -> tuple[sp.Expr, sp.Expr] | None:
    """(ω, b) when node = f(ω t + b) with f periodic and ω, b numbers, ω ≠ 0."""
    if not isinstance(node, _PERIODIC) or not node.args[0].has(T):
        return None
    argument = sp.expand(node.args[0])
    omega, rest = argument.coeff(T, 1), argument.coeff(T, 0)
    if omega.is_number and rest.is_number and sp.expand(omega * T + rest - argument) == 0:
        return omega, rest
    return None


def _phased(derivatives: tuple[sp.Matrix, ...]) -> tuple[tuple[sp.Expr, ...], tuple | None]:
    """The phase frequencies (exact) and the derivatives in the phases, or ((), None) when
    t also enters otherwise."""
    frequencies: list[sp.Expr] = []
    nodes = set().union(*(m.atoms(*_PERIODIC) for m in derivatives))
    for node in nodes:
        found = _linear_argument(node)
        if found is None:
            continue
        omega = abs(found[0])
        if omega not in frequencies:
            frequencies.append(omega)
    frequencies.sort(key=float)
    thetas = phase_symbols(len(frequencies))
    mapping = {}
    for node in nodes:
        found = _linear_argument(node)
        if found is not None:
            omega, rest = found
            theta = thetas[frequencies.index(abs(omega))]
            mapping[node] = node.func(sp.sign(omega) * theta + rest)
    phased = tuple(m.xreplace(mapping) for m in derivatives)
    if any(m.has(T) for m in phased):
        return (), None
    return tuple(frequencies), phased


MEMORY = "<memory>"


def expression_trajectory(ref: Reference, source: str = MEMORY) -> ExpressionTrajectory:
    """The trajectory of an expression kind: p_d and its derivatives to the fourth, derived
    once per reference and version of the code (`derived`), its numeric code kept too."""
    try:
        return ExpressionTrajectory(ref.kind, *_expression_parts(ref))
    except DesignError as error:  # name the design file, not the cached derivation's source
        text = str(error)
        raise DesignError(source + text[len(MEMORY):] if text.startswith(MEMORY) else text,
                          parameter=error.parameter) from None


@derived
def _expression_parts(ref: Reference) -> tuple:
    """(derivatives, frequencies, phased, numeric source, exact frequencies) of an
    expression kind."""
    pd = position_expression(ref, MEMORY)
    derivatives = tuple(pd.diff(T, k) if k else pd for k in range(REFERENCE_ORDER))
    exact, phased = _phased(derivatives)
    components = [e for m in derivatives for e in m]
    return (derivatives, tuple(float(w) for w in exact), phased, _numeric_source(components, [T]),
            exact)


# --- finiteness on the flight's time span ---------------------------------------

def _guards(expr: sp.Expr) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """(must stay nonzero, must stay positive): denominators and tan's cosines; the
    arguments of log, of square roots and of other non-integer powers."""
    nonzero, positive = [], []
    for node in sp.preorder_traversal(expr):
        if isinstance(node, sp.Pow) and node.base.has(T):
            exponent = node.exp
            if not exponent.is_integer:
                positive.append(node.base)
            elif exponent.is_negative:
                nonzero.append(node.base)
        elif isinstance(node, sp.log):
            positive.append(node.args[0])
        elif isinstance(node, sp.tan):
            nonzero.append(sp.cos(node.args[0]))
    return nonzero, positive


def _singularity(trajectory: ExpressionTrajectory, grid: np.ndarray) -> tuple[float, str] | None:
    """The first grid interval where a guard of `_guards` fails, and why."""
    nonzero, positive = set(), set()
    for expr in trajectory.components:
        zero_guards, positive_guards = _guards(expr)
        nonzero.update(zero_guards)
        positive.update(positive_guards)
    for guard in sorted(nonzero, key=sp.default_sort_key):
        v = _vectorised([guard], [T])(grid)[:, 0]
        fails = np.signbit(v[1:]) != np.signbit(v[:-1])
        if fails.any():
            return grid[fails.argmax()], f"has a singularity ({guard} crosses 0)"
    for guard in sorted(positive, key=sp.default_sort_key):
        fails = _vectorised([guard], [T])(grid)[:, 0] <= 0
        if fails.any():
            return grid[fails.argmax()], f"has a singularity ({guard} ≤ 0)"
    return None


CHECK_CHUNK = 200_000  # grid points evaluated at once: memory stays bounded on long spans


def check_finite(trajectory: ExpressionTrajectory, span: tuple[float, float], step: float,
                 source: str = "<memory>") -> None:
    """DesignError unless p_d .. p_d⁽⁴⁾ are finite on `span`: every value on a grid of
    `step`, and no denominator that changes sign, no log or root argument ≤ 0, between.
    The grid is walked in chunks that share their end points."""
    count = int(np.ceil((span[1] - span[0]) / step)) + 1
    for first in range(0, max(count - 1, 1), CHECK_CHUNK):
        last = min(first + CHECK_CHUNK, count - 1)
        grid = span[0] + (span[1] - span[0]) * np.arange(first, last + 1) / max(count - 1, 1)
        bad = ~np.all(np.isfinite(trajectory.evaluate(grid)), axis=1)
        problem = (grid[bad.argmax()], "is not finite") if bad.any() else \
            _singularity(trajectory, grid)
        if problem is not None:
            at, what = problem
            raise DesignError(f"{source}: [reference] p_d or a derivative up to the fourth {what} "
                              f"near t = {at:.6g} s, inside the flight's time span [{span[0]:g}, "
                              f"{span[1]:g}] s")


def common_period(trajectory: Trajectory, denominator: int = 16) -> float | None:
    """The common period of a periodic reference (a closed loop's, or of phases whose rates
    are in ratios of small integers), None when there is none."""
    if isinstance(trajectory, PiecewiseTrajectory):
        return trajectory.period if trajectory.closed else None
    rates = [w for w in trajectory.frequencies if w > 0]
    if trajectory.phased is None or not rates:
        return None
    slowest = min(rates)
    ratios = [Fraction(w / slowest).limit_denominator(denominator) for w in rates]
    if any(abs(r - w / slowest) > 1e-9 * r for r, w in zip(ratios, rates)):
        return None
    return 2 * math.pi * math.lcm(*(r.denominator for r in ratios)) / slowest
