"""Python wrapper of the generated C: `load_generated()` builds if needed and loads it.

Every function takes single values or batches (a leading dimension N); a batch is one
call into C.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import BuildError
from ..layout import COMMAND, MEASUREMENT, OBSERVER, REFERENCE, REFERENCE_EXTRA, VARIANTS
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


def _pack(n: int, dtype: np.dtype, *parts: tuple[object, int]) -> np.ndarray:
    """Rows of N: each part a scalar/vector (broadcast) or N of them, `width` columns."""
    out = np.empty((n, sum(width for _, width in parts)), dtype)
    column = 0
    for value, width in parts:
        block = np.asarray(value, dtype=dtype)
        out[:, column:column + width] = block if block.ndim == 0 else block.reshape(-1, width)
        column += width
    return out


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
        self.INVALID_INPUT = module.INVALID_INPUT
        self.THRUST_SATURATED = module.THRUST_SATURATED
        self.TORQUE_SATURATED = module.TORQUE_SATURATED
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
        if _is_scalar(psi):
            return self._c.control_law(p, psi, omega, v_hat, fv_hat, fomega_hat, pd, pd1, pd2, pd3)
        n = len(psi)
        out = np.empty((n, COMMAND.size), self.dtype)
        columns = (p, psi, omega, v_hat, fv_hat, fomega_hat, pd, pd1, pd2, pd3)
        self._c.control_law_columns(out, *(np.ascontiguousarray(c, self.dtype) for c in columns))
        return out[:, 0], out[:, 1]

    def reference(self, t) -> Reference:
        """The design's reference at t (s), given in double and passed to C as (ticks,
        offset), so that the float32 variant keeps its precision on long flights."""
        times = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if not np.all(np.isfinite(times)):
            raise ValueError("reference: t must be finite")
        width = REFERENCE.size + REFERENCE_EXTRA
        out = np.empty((times.size, width), self.dtype)
        self._c.reference_seconds_batch(np.ascontiguousarray(times), out)
        parts = [out[:, k:k + REFERENCE_EXTRA] for k in range(0, width, REFERENCE_EXTRA)]
        return Reference(*(part[0] for part in parts) if _is_scalar(t) else parts)

    def init(self, p, psi, omega) -> np.ndarray:
        """Observer state (9,) or (N, 9) from a first measurement; NaN input → ValueError."""
        n = 1 if _is_scalar(psi) else len(psi)
        state = np.empty((n, STATE_SIZE), self.dtype)
        status = np.empty(n, self.dtype)
        self._c.init_batch(state, _pack(n, self.dtype, *zip((p, psi, omega), MEASUREMENT.widths)),
                           status)
        if np.any(status.astype(int) & self.INVALID_INPUT):
            raise ValueError("init: the first measurement is not finite")
        return state[0] if _is_scalar(psi) else state

    def step(self, state: np.ndarray, p, psi, omega, pd, pd1, pd2, pd3):
        """One tick: (T, τ, status) applied; `state` (9,) or (N, 9) is updated in place."""
        if (not isinstance(state, np.ndarray) or state.dtype != self.dtype
                or not state.flags.c_contiguous):
            raise TypeError(f"state must be a C-contiguous {self.dtype} array from init()")
        if state.ndim not in (1, 2) or state.shape[-1] != STATE_SIZE:
            raise ValueError(f"state must have shape ({STATE_SIZE},) or (N, {STATE_SIZE}), "
                             f"found {state.shape}")
        n = 1 if state.ndim == 1 else state.shape[0]
        y = _pack(n, self.dtype, *zip((p, psi, omega), MEASUREMENT.widths))
        r = _pack(n, self.dtype, *zip((pd, pd1, pd2, pd3), REFERENCE.widths))
        if state.ndim == 1:
            return self._c.step(state, y, r)
        out = np.empty((n, COMMAND.size), self.dtype)
        status = np.empty(n, self.dtype)
        self.step_rows(state, y, r, out, status)
        return out[:, 0], out[:, 1], status.astype(np.int32)

    def step_rows(self, state: np.ndarray, y: np.ndarray, r: np.ndarray, out: np.ndarray,
                  status: np.ndarray) -> None:
        """Low-level batch step on packed rows (no checks beyond the C binding's): state
        (N, 9) in place, y (N, 4) = (p, ψ, ω), r (N, 8) = (p_d, ṗ_d, p̈_d, p⃛_d), out (N, 2),
        status (N,) as reals."""
        self._c.step_batch(state, y, r, out, status)


def load_generated(path: str | Path | None = None, *, precision: str = "double",
                   build_root: str | Path | None = None) -> GeneratedController:
    """Build the generated C in `path` (default: the project's generated/) if needed, load it."""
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
