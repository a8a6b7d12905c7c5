"""SymPy → CasADi: the derived expressions as CasADi Functions, for code generation.

The heading symbols c, s become cos ψ, sin ψ here, and the design's numbers are
substituted, so the generated code is specific to one design.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping

import casadi as ca
import sympy as sp

__all__ = ["to_casadi"]

_FUNCTIONS: dict[type, Callable] = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
    sp.atan2: ca.atan2, sp.Abs: ca.fabs, sp.atan: ca.atan, sp.tanh: ca.tanh, sp.sinh: ca.sinh,
    sp.cosh: ca.cosh,
}


def to_casadi(expr: sp.Expr, env: Mapping[sp.Symbol, ca.SX]) -> ca.SX:
    """Translate a SymPy expression tree; every free symbol must be in `env`."""
    memo: dict[sp.Basic, ca.SX] = {}

    def walk(node: sp.Basic) -> ca.SX:
        if node in memo:
            return memo[node]
        if node.is_Symbol:
            if node not in env:
                raise KeyError(f"no CasADi value for symbol {node}")
            out = env[node]
        elif node.is_Integer:
            out = ca.SX(int(node))
        elif node.is_Rational or node.is_Float:
            out = ca.SX(float(node))
        elif node is sp.pi:
            out = ca.SX(ca.pi)
        elif node.is_Add:
            out = _balanced(operator.add, [walk(a) for a in node.args])
        elif node.is_Mul:
            out = _balanced(operator.mul, [walk(a) for a in node.args])
        elif node.is_Pow:
            out = _power(walk(node.base), node.exp, walk)
        elif type(node) in _FUNCTIONS:
            out = _FUNCTIONS[type(node)](*map(walk, node.args))
        else:
            raise TypeError(f"cannot translate {type(node).__name__}: {node}")
        memo[node] = out
        return out

    return walk(sp.sympify(expr))


def _balanced(op: Callable, items: list[ca.SX]) -> ca.SX:
    """Combine as a balanced tree: the same value, log₂(n) instead of n dependent steps
    (compilers may not reassociate floating-point sums themselves)."""
    if len(items) == 1:
        return items[0]
    middle = len(items) // 2
    return op(_balanced(op, items[:middle]), _balanced(op, items[middle:]))


def _power(base: ca.SX, exponent: sp.Expr, walk: Callable) -> ca.SX:
    if exponent == sp.Rational(1, 2):
        return ca.sqrt(base)
    if exponent.is_Integer:
        n = int(exponent)
        if n == -1:
            return 1 / base
        if n == 2:
            return base**2
        return ca.constpow(base, n) if n > 0 else 1 / ca.constpow(base, -n)
    return ca.power(base, walk(exponent))
