"""Python wrapper of the generated C: `load_generated()` builds if needed and loads it.

Every function takes single values or batches (a leading dimension N); a batch is one
call into C.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import BuildError
from ..layout import (
    COMMAND,
    FLAGS,
    LAW_INPUTS,
    MEASUREMENT,
    OBSERVER,
    REFERENCE,
    REFERENCE_EXTRA,
    VARIANTS,
    Struct,
)
from ..paths import default_generated
from .build import build_extension, load_extension

__all__ = ["GeneratedController", "Reference", "load_generated", "DEFAULT_GENERATED"]

DEFAULT_GENERATED = default_generated()
STATE_SIZE = OBSERVER.size


class Reference(NamedTuple):
    """p_d and its time derivatives up to the fourth, each (2,) or (N, 2)."""

    pd: np.ndarray
    pd1: np.ndarray
    pd2: np.ndarray
    pd3: np.ndarray
    pd4: np.ndarray


def _shape_text(shape: tuple) -> str:
    return "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"


def _real(name: str, value: object, dtype: np.dtype) -> np.ndarray:
    """`value` as an array of `dtype`; TypeError naming the argument for anything that is
    not real numbers (complex, text, None)."""
    if np.iscomplexobj(value):
        raise TypeError(f"{name}: expected real numbers, found complex values")
    try:
        return np.asarray(value, dtype=dtype)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected real numbers, found {type(value).__name__} "
                        f"{str(value)[:40]!r}") from None


def argument(name: str, value: object, width: int, n: int | None, dtype: np.dtype) -> np.ndarray:
    """One argument, of shape (width,) for a single vehicle (() when width is 1) or
    (n, width) for n of them; anything else, a (2, N) array where (N, 2) is expected among
    them, is a ValueError naming the argument and both shapes."""
    array = _real(name, value, dtype)
    one = () if width == 1 else (width,)
    allowed = [one] if n is None else [one, (n, *one)]
    if array.shape not in allowed:
        expected = " or ".join(_shape_text(s) for s in allowed)
        raise ValueError(f"{name}: expected shape {expected}, found {_shape_text(array.shape)}")
    return array


def _pack(n: int | None, dtype: np.dtype, struct: Struct, values: tuple) -> np.ndarray:
    """The rows of `struct` for N vehicles (one for a single vehicle, n None), from one
    value per field: a single row broadcast to all, or N of them."""
    out = np.empty((n or 1, struct.size), dtype)
    for name, width, value in zip(struct.names, struct.widths, values):
        block = argument(name, value, width, n, dtype)
        out[:, struct.slice(name)] = block.reshape(-1, width)
    return out


def _batch_size(name: str, value: object) -> int | None:
    """None for a single value, else N of a batch given as (N,)."""
    if _is_scalar(value):
        return None
    shape = np.shape(value)
    if len(shape) != 1:
        raise ValueError(f"{name}: expected a number or shape (N,), found {_shape_text(shape)}")
    return shape[0]


def _is_scalar(value: object) -> bool:
    return isinstance(value, (int, float)) or np.ndim(value) == 0


class GeneratedController:
    """The generated controller of one precision ("double" or "single")."""

    def __init__(self, module, precision: str):
        self._c = module
        self.precision = precision
        self.dtype = np.dtype(np.float64 if precision == "double" else np.float32)
        self.rate_hz = float(module.rate_hz)
        self.period = 1.0 / self.rate_hz
        self.design_digest = module.design_digest
        for flag in FLAGS:  # INVALID_INPUT, THRUST_SATURATED, ..., COASTING, GATED, SAFE
            setattr(self, flag.name, getattr(module, flag.name))
        self._bind_entries(module)

    def _bind_entries(self, module) -> None:
        """control_law, init, step and reference become the binding's entries: they read
        floats, tuples and arrays of `dtype` in place and decide single vs batch in C;
        whatever else they are given goes to the method of this class below, which validates,
        converts and raises the errors."""
        for name, bound in (("control_law", ()), ("init", ()), ("step", ()),
                            ("reference", (Reference,))):
            setattr(self, name, module.entry(name, getattr(self, name), *bound))

    def control_law(self, p, psi, omega, v_hat, fv_hat, fomega_hat, pd, pd1, pd2, pd3):
        """The continuous-time law (11), (14), unsaturated: (T, τ)."""
        values = (p, psi, omega, v_hat, fv_hat, fomega_hat, pd, pd1, pd2, pd3)
        n = _batch_size("psi", psi)
        if n is None:  # the binding took what it reads directly; the rest is checked first
            return self._c.control_law(*self._law_arguments(values, None))
        columns = self._law_arguments(values, n)
        out = np.empty((n, COMMAND.size), self.dtype)
        self._c.control_law_columns(out, *(np.ascontiguousarray(c) for c in columns))
        return out[:, 0], out[:, 1]

    def _law_arguments(self, values: tuple, n: int | None) -> list[np.ndarray]:
        return [argument(f.name, value, f.width, n, self.dtype)
                for (_, f), value in zip(LAW_INPUTS, values)]

    def reference(self, t) -> Reference:
        """The design's reference at t (s), given in double and passed to C as (ticks,
        offset), so that the float32 variant keeps its precision on long flights."""
        times = np.atleast_1d(_real("t", t, np.float64))
        if times.ndim != 1:
            raise ValueError(f"t: expected a number or shape (N,), found {_shape_text(np.shape(t))}")
        if not np.all(np.isfinite(times)):
            raise ValueError("reference: t must be finite")
        width = REFERENCE.size + REFERENCE_EXTRA
        out = np.empty((times.size, width), self.dtype)
        self._c.reference_seconds_batch(np.ascontiguousarray(times), out)
        parts = [out[:, k:k + REFERENCE_EXTRA] for k in range(0, width, REFERENCE_EXTRA)]
        return Reference(*(part[0] for part in parts) if _is_scalar(t) else parts)

    def init(self, p, psi, omega) -> np.ndarray:
        """Observer state (10,) or (N, 10) from a first measurement (the estimates, then the
        count of missed ticks); NaN input → ValueError."""
        n = _batch_size("psi", psi)
        state = np.empty((n or 1, STATE_SIZE), self.dtype)
        status = np.empty(n or 1, self.dtype)
        self._c.init_batch(state, _pack(n, self.dtype, MEASUREMENT, (p, psi, omega)), status)
        if np.any(status.astype(int) & self.INVALID_INPUT):
            raise ValueError("init: the first measurement is not finite")
        return state[0] if n is None else state

    def step(self, state: np.ndarray, p, psi, omega, pd, pd1, pd2, pd3):
        """One tick: (T, τ, status) applied; `state` (10,) or (N, 10) is updated in place.
        A measurement with a NaN (or infinite) element is missing: the step coasts
        (COASTING), then gives the safe command (SAFE) after the design's max_coast ticks."""
        if (not isinstance(state, np.ndarray) or state.dtype != self.dtype
                or not state.flags.c_contiguous):
            raise TypeError(f"state must be a C-contiguous {self.dtype} array from init()")
        if state.ndim not in (1, 2) or state.shape[-1] != STATE_SIZE:
            raise ValueError(f"state must have shape ({STATE_SIZE},) or (N, {STATE_SIZE}), "
                             f"found {state.shape}")
        n = None if state.ndim == 1 else state.shape[0]
        y = _pack(n, self.dtype, MEASUREMENT, (p, psi, omega))
        r = _pack(n, self.dtype, REFERENCE, (pd, pd1, pd2, pd3))
        if n is None:
            return self._c.step(state, y, r)
        out = np.empty((n, COMMAND.size), self.dtype)
        status = np.empty(n, self.dtype)
        self.step_rows(state, y, r, out, status)
        return out[:, 0], out[:, 1], status.astype(np.int32)

    def step_rows(self, state: np.ndarray, y: np.ndarray, r: np.ndarray, out: np.ndarray,
                  status: np.ndarray) -> None:
        """Low-level batch step on packed rows (no checks beyond the C binding's): state
        (N, 10) in place, y (N, 4) = (p, ψ, ω), r (N, 8) = (p_d, ṗ_d, p̈_d, p⃛_d), out (N, 2),
        status (N,) as reals."""
        self._c.step_batch(state, y, r, out, status)


def load_generated(path: str | Path | None = None, *, precision: str = "double",
                   build_root: str | Path | None = None) -> GeneratedController:
    """Build the generated C if needed (cached by content) and load it.

    Parameters
    ----------
    path : str or Path, optional
        The folder ``generate`` wrote; by default the checkout's ``generated/``.
    precision : {"double", "single"}
        The double variant or the float32 one.
    build_root : str or Path, optional
        Where builds are cached; by default the user cache.

    Returns
    -------
    GeneratedController
        ``control_law``, ``step``, ``init`` and ``reference`` of the compiled controller.

    Raises
    ------
    ValueError
        For another `precision`.
    BuildError
        When there is no folder to load or the compiler fails.
    """
    if precision not in ("double", "single"):
        raise ValueError(f"precision must be 'double' or 'single', found {precision!r}")
    variant = VARIANTS[0] if precision == "double" else VARIANTS[1]
    generated = Path(path) if path is not None else DEFAULT_GENERATED
    if generated is None:
        raise BuildError("no generated/ folder: outside a checkout, pass the folder that "
                         "`hovercraft-codegen generate` wrote")
    library = build_extension(generated.resolve(), variant,
                              Path(build_root) if build_root is not None else None)
    return GeneratedController(load_extension(library, variant.module), precision)
