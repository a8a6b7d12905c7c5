"""The expression grammar of `[reference] kind = "expression"`: formulas in t, parsed here
into SymPy nodes by a small Pratt parser, never evaluated as Python.

    expression := term (("+" | "-") term)*          numbers: 2, 0.5, 1e-3, .5
    term       := unary (("*" | "/") unary)*        names:   t, pi
    unary      := ("+" | "-") unary | power         calls:   sin cos tan exp log sqrt
    power      := atom (("^" | "**") unary)?                 tanh atan sinh cosh
    atom       := number | name | call "(" expression ")" | "(" expression ")"

`^` binds tighter than unary minus (-t^2 = -(t^2)) and associates to the right. Anything
else (strings, attribute access, indexing, other names such as `__import__` or `lambda`,
implicit products such as `2t`) is refused with the offending token and its column.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from ..errors import DesignError

__all__ = ["parse_expression", "FUNCTIONS", "T", "MAX_LENGTH"]

T = sp.Symbol("t", real=True)
FUNCTIONS: dict[str, Callable[[sp.Expr], sp.Expr]] = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "exp": sp.exp, "log": sp.log, "sqrt": sp.sqrt,
    "tanh": sp.tanh, "atan": sp.atan, "sinh": sp.sinh, "cosh": sp.cosh}
CONSTANTS = {"t": T, "pi": sp.pi}
MAX_LENGTH = 400
MAX_DEPTH = 60
MAX_EXPONENT = 64

_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z_0-9]*)
  | (?P<op>\*\*|[-+*/^()])
""", re.VERBOSE)
_REFUSED = {"'": "strings are not allowed", '"': "strings are not allowed",
            ".": "attribute access is not allowed", "[": "indexing is not allowed",
            ",": "a function takes one argument", ":": "lambdas are not allowed",
            "=": "assignments are not allowed"}
_BINARY = {"+": 10, "-": 10, "*": 20, "/": 20, "^": 40, "**": 40}  # left binding powers
_UNARY = 30


@dataclass(frozen=True)
class _Token:
    kind: str   # number, name, op, end
    text: str
    column: int  # 1-based

    def __str__(self) -> str:
        return "the end" if self.kind == "end" else f"{self.text!r} at column {self.column}"


def _tokens(source: str) -> list[_Token]:
    """The tokens, up to the first character outside the grammar (a "bad" token, refused
    when the parser reaches it, so that the first offence in reading order is named)."""
    tokens, position = [], 0
    while position < len(source):
        match = _TOKEN.match(source, position)
        if match is None:
            return tokens + [_Token("bad", source[position], position + 1)]
        if match.lastgroup != "space":
            tokens.append(_Token(match.lastgroup, match.group(), position + 1))
        position = match.end()
    return tokens + [_Token("end", "", len(source) + 1)]


class _Parser:
    def __init__(self, source: str):
        self.tokens, self.index, self.depth = _tokens(source), 0, 0

    def peek(self) -> _Token:
        token = self.tokens[self.index]
        if token.kind == "bad":
            why = _REFUSED.get(token.text, "not part of the grammar")
            raise DesignError(f"{token.text!r} at column {token.column}: {why}")
        return token

    def take(self) -> _Token:
        token = self.peek()
        self.index += 1
        return token

    def expect(self, text: str) -> None:
        token = self.take()
        if token.text != text or token.kind != "op":
            raise DesignError(f"expected {text!r}, found {token}")

    def expression(self, right_power: int = 0) -> sp.Expr:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise DesignError(f"nested more than {MAX_DEPTH} deep at {self.peek()}")
        left = self.prefix()
        while (token := self.peek()).kind == "op" and _BINARY.get(token.text, -1) > right_power:
            self.take()
            power = _BINARY[token.text]
            if token.text in ("^", "**"):  # right-associative, and t^-2 is allowed
                left = _power(left, self.expression(_UNARY - 1), token)
            else:
                left = _apply(token.text, left, self.expression(power))
        self.depth -= 1
        return left

    def prefix(self) -> sp.Expr:
        token = self.take()
        if token.kind == "op" and token.text in ("+", "-"):
            operand = self.expression(_UNARY)
            return -operand if token.text == "-" else operand
        if token.kind == "op" and token.text == "(":
            inner = self.expression()
            self.expect(")")
            return self.after_atom(inner)
        if token.kind == "number":
            return self.after_atom(_number(token))
        if token.kind == "name":
            return self.after_atom(self.name(token))
        raise DesignError(f"expected a number, t, pi, a function or '(', found {token}")

    def name(self, token: _Token) -> sp.Expr:
        if token.text in CONSTANTS:
            return CONSTANTS[token.text]
        if token.text in FUNCTIONS:
            self.expect("(")
            argument = self.expression()
            self.expect(")")
            return FUNCTIONS[token.text](argument)
        allowed = ", ".join([*CONSTANTS, *FUNCTIONS])
        raise DesignError(f"unknown name {token.text!r} at column {token.column}; allowed: {allowed}")

    def after_atom(self, atom: sp.Expr) -> sp.Expr:
        token = self.peek()
        if token.kind in ("number", "name") or (token.kind == "op" and token.text == "("):
            raise DesignError(f"expected an operator, found {token} (write products with *)")
        return atom


def _number(token: _Token) -> sp.Rational:
    """The exact value of a literal (0.1 is 1/10), which must be a finite double."""
    if len(token.text) > 40 or not abs(float(token.text)) < 1e300:
        raise DesignError(f"number {token} is too long or too large")
    return sp.Rational(token.text)


def _power(base: sp.Expr, exponent: sp.Expr, token: _Token) -> sp.Expr:
    """base^exponent; a constant exponent is at most MAX_EXPONENT in size, so that no
    formula asks SymPy for an astronomically large number (9^9^9)."""
    if exponent.is_number and not abs(float(exponent)) <= MAX_EXPONENT:
        raise DesignError(f"exponent {exponent} of {token}: at most {MAX_EXPONENT} in size")
    return sp.Pow(base, exponent)


def _apply(op: str, left: sp.Expr, right: sp.Expr) -> sp.Expr:
    if op == "+":
        return left + right
    if op == "-":
        return left - right
    if op == "*":
        return left * right
    return left / right


def parse_expression(source: str) -> sp.Expr:
    """The SymPy expression of a formula in t; DesignError naming the offending token."""
    if len(source) > MAX_LENGTH:
        raise DesignError(f"longer than {MAX_LENGTH} characters")
    parser = _Parser(source)
    if parser.peek().kind == "end":
        raise DesignError("empty formula")
    result = parser.expression()
    if (token := parser.peek()).kind != "end":
        raise DesignError(f"unexpected {token}")
    if result.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise DesignError("the formula is not finite (a division by zero?)")
    if result.has(sp.I):
        raise DesignError(f"the formula is not real ({result})")
    return result
