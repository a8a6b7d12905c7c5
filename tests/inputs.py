"""Random inputs of the controller, one generator for every test that samples the law."""

from __future__ import annotations

import numpy as np

from hovercraft_codegen.layout import ESTIMATE, LAW_INPUTS, MEASUREMENT, REFERENCE

__all__ = ["LAW_FIELDS", "random_points", "kernel_columns"]

LAW_FIELDS = tuple(f.name for _, f in LAW_INPUTS)  # the wrapper's control_law arguments


def random_points(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    """Positions ±3 m, ψ ∈ [-4, 4] rad, ω ±3, v̂ ±2, f̂_v ±1, f̂_ω ±1, p_d..p⃛_d ±2,
    keyed by the wrapper's argument names (LAW_FIELDS)."""
    return dict(p=rng.uniform(-3, 3, (n, 2)), psi=rng.uniform(-4, 4, n),
                omega=rng.uniform(-3, 3, n), v_hat=rng.uniform(-2, 2, (n, 2)),
                fv_hat=rng.uniform(-1, 1, (n, 2)), fomega_hat=rng.uniform(-1, 1, n),
                **{k: rng.uniform(-2, 2, (n, 2)) for k in ("pd", "pd1", "pd2", "pd3")})


def kernel_columns(points: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The points as the kernels' (y, x̂, r) columns, field by field of the layout; the
    estimates of p, ψ, ω (which the law does not read) are the measurements."""
    n = len(points["psi"])
    return tuple(np.vstack([np.reshape(points[f.measured or f.name], (n, f.width)).T
                            for f in struct.fields]) for struct in (MEASUREMENT, ESTIMATE, REFERENCE))
