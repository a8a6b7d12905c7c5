"""The closed-loop tick of `loops` evaluated in ball arithmetic (python-flint's arb): the
CasADi SX algorithm walked instruction by instruction, compiled once into straight-line
Python over arb balls, or over truncated Taylor series of balls (arb_series: the same
walk then carries a function's derivatives in one variable). Every comparison, `if_else`,
`fmin`/`fmax` (the saturations and clips) and `floor` (the heading's wrap) is decided on
the balls it meets (a series' constant term: its value over the whole ball of the
variable, so that the branch taken holds on all of it and its derivatives are the
branch's); one that is not raises `Undecided`, naming the instruction and its operands.

Also the few matrix tools the proofs need: balls from floats (exact), Cholesky positivity,
norms' upper bounds.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from functools import cache

import casadi as ca
import flint
import numpy as np
from flint import arb, arb_mat, arb_series

from ..analysed_loops import CONSTANTS, CORE, LINK, LOOP_PARAMETERS, LOOP_STATE, LOOPS, PARAMETERS
from ..loops import loop_functions

__all__ = ["Undecided", "precision", "terms", "value_of", "closed_tick", "Tick", "balls",
           "ball_matrix", "to_float", "positive_definite", "upper", "widest"]

BALL = Callable[[Sequence[arb], Sequence[arb], Sequence[arb]], list[arb]]
_NAMES = {getattr(ca, n): n[3:].lower() for n in dir(ca) if n.startswith("OP_")}
_ZERO, _ONE = arb(0), arb(1)
CORE_NAMES = LOOP_STATE.elements()


class Undecided(ValueError):
    """A branch of the tick (comparison, if_else, fmin/fmax, floor) not decided on a box."""


@contextmanager
def _setting(name: str, value: int) -> Iterator[None]:
    """python-flint's context setting `name` at `value` within the block."""
    before = getattr(flint.ctx, name)
    setattr(flint.ctx, name, value)
    try:
        yield
    finally:
        setattr(flint.ctx, name, before)


def precision(bits: int) -> AbstractContextManager[None]:
    """arb's working precision within the block."""
    return _setting("prec", bits)


def terms(n: int) -> AbstractContextManager[None]:
    """arb_series' truncation (n terms: to order n − 1) within the block."""
    return _setting("cap", n)


def _undecided(k: str, op: str, *operands: arb) -> Undecided:
    shown = ", ".join(a.str(5, radius=True) for a in operands)
    return Undecided(f"branch {op} at instruction {k} undecided on the box (operands {shown})")


Value = arb | arb_series


def value_of(a: Value) -> arb:
    """A ball's value, or a series' constant term."""
    if isinstance(a, arb):
        return a
    terms = a.coeffs()
    return terms[0] if terms else _ZERO


def _less(k: str, a: Value, b: Value, strict: bool) -> arb:
    a, b = value_of(a), value_of(b)
    if (a < b) if strict else (a <= b):
        return _ONE
    if (a >= b) if strict else (a > b):
        return _ZERO
    raise _undecided(k, "<" if strict else "<=", a, b)


def _truth(k: str, c: Value) -> bool:
    c = value_of(c)
    if c.is_zero():
        return False
    if not c.contains(0):
        return True
    raise _undecided(k, "if_else", c)


def _pick(k: str, a: Value, b: Value, low: bool) -> Value:
    x, y = value_of(a), value_of(b)
    if x <= y:
        return a if low else b
    if x >= y:
        return b if low else a
    raise _undecided(k, "fmin" if low else "fmax", x, y)


def _floor(k: str, a: Value) -> arb:
    a = value_of(a)
    whole = a.floor().unique_fmpz()
    if whole is None:
        raise _undecided(k, "floor (a heading's wrap)", a)
    return arb(whole)


def _turn(k: str, a: Value) -> arb:
    """floor where it is decided, else the floor of the midpoint: for a tick whose every
    floor is a heading's wrap used only modulo 2π, any whole number gives the same tick
    modulo 2π in the headings."""
    a = value_of(a)
    whole = a.floor().unique_fmpz()
    return arb(whole if whole is not None else a.mid().floor().unique_fmpz())


_FORMS = {  # op → Python expression over operands a, b (k: the instruction)
    "add": "{a} + {b}", "sub": "{a} - {b}", "mul": "{a} * {b}", "div": "{a} / {b}",
    "neg": "-{a}", "twice": "2 * {a}", "sq": "{a} * {a}",  # arb's x**2 of a ball about 0 is NaN
    "inv": "1 / {a}", "sqrt": "{a}.sqrt()", "sin": "{a}.sin()", "cos": "{a}.cos()",
    "lt": "_less({k}, {a}, {b}, True)", "le": "_less({k}, {a}, {b}, False)",
    "if_else_zero": "({b} if _truth({k}, {a}) else _ZERO)",
    "not": "(_ZERO if _truth({k}, {a}) else _ONE)",
    "fmin": "_pick({k}, {a}, {b}, True)", "fmax": "_pick({k}, {a}, {b}, False)",
    "floor": "_floor({k}, {a})", "assign": "{a}",
}


def _line(f: ca.Function, k: int, origin: dict[int, str], names: Callable[[int, int], str]) -> str:
    """Instruction k as a line of Python; `origin` follows which work values are inputs
    still (named, so that an undecided branch says what it compares against)."""
    op, inputs, outputs = _NAMES[f.instruction_id(k)], f.instruction_input(k), f.instruction_output(k)
    if op == "output":
        return f"o{outputs[0]}[{outputs[1]}] = w{inputs[0]}"
    named = [origin[i] for i in dict.fromkeys(inputs) if i in origin]
    label = f"{k} (against {', '.join(named)})" if named else str(k)
    origin.pop(outputs[0], None)
    if op == "const":
        return f"w{outputs[0]} = arb({float(f.instruction_constant(k))!r})"
    if op == "input":
        origin[outputs[0]] = names(*inputs)
        return f"w{outputs[0]} = x{inputs[0]}[{inputs[1]}]"
    if op not in _FORMS:
        raise NotImplementedError(f"the ball evaluator has no rule for CasADi's {op}")
    a, b = (f"w{i}" for i in (*inputs, inputs[0])[:2])
    return f"w{outputs[0]} = " + _FORMS[op].format(a=a, b=b, k=repr(label))


def _input_name(which: int, index: int) -> str:
    """The closed tick's inputs by name: the state's fields, the reference, `params`."""
    if which == 0:
        return f"core[{index}] ({CORE_NAMES[index]})"
    if which == 1:
        return "the link's state" if index == LOOPS["sampled"][1] - 1 else f"r[{index}]"
    limits, constants = LOOP_PARAMETERS.offset("limits"), LOOP_PARAMETERS.offset("constants")
    if index >= limits:
        return ("thrust_min", "thrust_max", "torque_max")[index - limits]
    return CONSTANTS[index - constants] if index >= constants else f"params[{index}]"


def compile_balls(f: ca.Function, names: Callable[[int, int], str] = _input_name,
                  turns: bool = False) -> BALL:
    """An SX Function of three inputs as a Python function over lists of arb balls (or of
    arb_series, to the context's `cap` terms); with `turns`, a floor undecided on its ball
    is taken at its midpoint's (`_turn`)."""
    sizes = [f.nnz_out(i) for i in range(f.n_out())]
    body = [f"    o{i} = [None] * {n}" for i, n in enumerate(sizes)]
    origin: dict[int, str] = {}
    body += ["    " + _line(f, k, origin, names) for k in range(f.n_instructions())]
    body += [f"    return [{', '.join(f'o{i}' for i in range(len(sizes)))}]"]
    source = "def tick(x0, x1, x2):\n" + "\n".join(body) + "\n"
    scope = {"arb": arb, "_less": _less, "_truth": _truth, "_pick": _pick,
             "_floor": _turn if turns else _floor,
             "_ZERO": _ZERO, "_ONE": _ONE}
    exec(compile(source, f"<ball {f.name()}>", "exec"), scope)
    return scope["tick"]


@cache
def _closed(substeps: int) -> tuple[ca.Function, ca.Function]:
    """The sampled loop closed by its measurement, no delay, every tick measured:
    (core, r, params) → core⁺ and → (core⁺, ∂core⁺/∂core), from `loops`' tick and
    tick_jacobian (the certificate's and the C's), as SX. The link's state is the exact
    integer LINK["measured"] (r's last entry is not read): its comparisons fold exactly."""
    measure, tick, jacobian = loop_functions(substeps)[:3]
    core, r = ca.SX.sym("core", CORE), ca.SX.sym("r", LOOPS["sampled"][1])
    params = ca.SX.sym("params", PARAMETERS)
    y, dy = measure(core)
    measured = ca.vertcat(r[:-1], LINK["measured"])
    value = tick.expand()(core, y, measured, params)[0]
    nxt, _, d_core, d_y = jacobian.expand()(core, y, measured, params)
    full = ca.densify(d_core + ca.mtimes(d_y, dy))
    return (ca.Function("closed_tick", [core, r, params], [value]),
            ca.Function("closed_jacobian", [core, r, params], [nxt, ca.reshape(full, -1, 1)]))


@dataclass(frozen=True)
class Tick:
    """The closed tick (core, r, params): in balls, value and (value, Jacobian column-major);
    in floats, the same SX Functions through CasADi."""

    value: BALL
    jacobian: BALL
    float_value: ca.Function
    float_jacobian: ca.Function

    def floats(self, x: np.ndarray, r: np.ndarray, params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(core⁺, ∂core⁺/∂core) in floating point."""
        nxt, jac = self.float_jacobian(x, r, params)
        return np.array(nxt).ravel(), np.array(jac).reshape(CORE, CORE, order="F")

    def balls(self, x: Sequence[arb], r: Sequence[arb], params: Sequence[arb]) -> tuple[list[arb], arb_mat]:
        """(core⁺, ∂core⁺/∂core) enclosed over the balls x."""
        nxt, jac = self.jacobian(x, r, params)
        return nxt, arb_mat([[jac[i + CORE * j] for j in range(CORE)] for i in range(CORE)])


@cache
def closed_tick(substeps: int) -> Tick:
    """The closed tick of the loop that flies, compiled to balls once per process."""
    value, jacobian = _closed(substeps)
    return Tick(compile_balls(value), compile_balls(jacobian), value, jacobian)


def balls(values: Sequence[float] | np.ndarray, radius: float | Sequence[float] = 0.0) -> list[arb]:
    """Balls centred on floats (exact), of the given radius or radii."""
    radii = np.broadcast_to(np.asarray(radius, dtype=float), np.shape(values))
    return [arb(float(v), float(r)) for v, r in zip(np.ravel(values), np.ravel(radii))]


def ball_matrix(a: np.ndarray) -> arb_mat:
    """An exact ball matrix of a float matrix."""
    return arb_mat([[float(v) for v in row] for row in np.atleast_2d(a)])


def to_float(a: arb_mat | Sequence[arb]) -> np.ndarray:
    """The midpoints as floats."""
    if isinstance(a, arb_mat):
        return np.array([[float(v.mid()) for v in row] for row in a.tolist()])
    return np.array([float(v.mid()) for v in a])


def upper(a: arb) -> float:
    """The least float found not below any point of the ball (nudged up until certain)."""
    f = float(a.mid()) + float(a.rad())
    while not arb(f) >= a:
        f += max(abs(f), 1e-300) * 2.0**-50
    return f


def widest(values: Sequence[arb]) -> float:
    """The largest radius."""
    return max(float(v.rad()) for v in values)


def positive_definite(s: arb_mat) -> int | None:
    """Whether every symmetric matrix in the ball matrix s is positive definite, by Cholesky
    in ball arithmetic: None when every pivot is certainly positive, else the first pivot
    (0-based) that is not."""
    n = s.nrows()
    rows = [[s[i, j] for j in range(n)] for i in range(n)]
    low = [[_ZERO] * n for _ in range(n)]
    for j in range(n):
        pivot = rows[j][j] - sum((low[j][k] * low[j][k] for k in range(j)), _ZERO)
        if not pivot > 0:
            return j
        low[j][j] = pivot.sqrt()
        for i in range(j + 1, n):
            low[i][j] = (rows[i][j] - sum((low[i][k] * low[j][k] for k in range(j)), _ZERO)) / low[j][j]
    return None
