"""Minimum-snap pieces through waypoints: degree-7 polynomials minimising ∫‖p⁽⁴⁾‖² dt.

Positions are fixed at every waypoint and the pieces are continuous through the fourth
derivative at the interior ones; an open path rests (velocity, acceleration, jerk zero) at
its first and last waypoint, a closed one is continuous across the wrap instead. A waypoint
marked `stop` is a rest too (velocity, acceleration and jerk zero from both sides, as at
the ends of an open path), so a path keeps its corners there. The
quadratic programme has only equality constraints, so its optimum solves one linear KKT
system [2Q Aᵀ; A 0] [c; λ] = [0; b] exactly (a sparse LU factorisation), both axes at once.

Each piece k is written in the normalised time u = (t - t_k)/h_k ∈ [0, 1] for the solve,
which keeps the matrix well conditioned for pieces of any length, and returned in the
local time s = t - t_k.
"""

from __future__ import annotations

from math import factorial

import numpy as np

from ..design import WaypointsReference
from ..errors import DesignError
from ..symbolic.reference import PiecewiseTrajectory

__all__ = ["DEGREE", "CONTINUITY", "REST", "minimum_snap", "waypoint_times", "snap_cost",
           "kkt_system", "waypoints_trajectory"]

DEGREE = 7
COEFFICIENTS = DEGREE + 1
SNAP = 4
CONTINUITY = (1, 2, 3, 4)  # derivatives continuous at interior waypoints
REST = (1, 2, 3)           # derivatives zero at the ends of an open path


def _falling(i: int, d: int) -> float:
    return factorial(i) / factorial(i - d) if i >= d else 0.0


def _row(u: float, order: int) -> np.ndarray:
    """d^order/du^order of (1, u, ..., u^7) at u (u = 0 or 1)."""
    return np.array([_falling(i, order) * u ** (i - order) if i >= order else 0.0
                     for i in range(COEFFICIENTS)])


def _snap_gram() -> np.ndarray:
    """H with ∫₀¹ (a⁽⁴⁾(u))² du = aᵀ H a."""
    H = np.zeros((COEFFICIENTS, COEFFICIENTS))
    for i in range(SNAP, COEFFICIENTS):
        for j in range(SNAP, COEFFICIENTS):
            H[i, j] = _falling(i, SNAP) * _falling(j, SNAP) / (i + j - 2 * SNAP + 1)
    return H


def waypoint_times(ref: WaypointsReference) -> np.ndarray:
    """The times of the waypoints (and of the return, when closed): given, or from the
    distances at [reference] speed."""
    if ref.times is not None:
        return np.array(ref.times, float)
    points = np.array(ref.points + ((ref.points[0],) if ref.closed else ()), float)
    legs = np.hypot(*np.diff(points, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(legs / ref.speed)])


def kkt_system(points: np.ndarray, times: np.ndarray, closed: bool,
               stops: tuple[bool, ...] | None = None):
    """(Q, A, b) in the normalised coefficients: cost aᵀ Q a, constraints A a = b (b has
    a column per axis). `points` has one row per time (closed: the first point again);
    `stops`, one per waypoint, marks those where the path rests."""
    import scipy.sparse as sparse  # here: only waypoint references need SciPy's sparse solvers

    h = np.diff(times)
    pieces = len(h)
    H = _snap_gram()
    Q = sparse.block_diag([H / hk ** (2 * SNAP - 1) for hk in h], format="csr")
    rows, rhs = [], []

    def constraint(entries: list[tuple[int, np.ndarray]], value) -> None:
        row = np.zeros(COEFFICIENTS * pieces)
        for piece, coefficients in entries:
            row[COEFFICIENTS * piece:COEFFICIENTS * (piece + 1)] += coefficients
        rows.append(row)
        rhs.append(value)

    for k in range(pieces):
        constraint([(k, _row(0.0, 0))], points[k])
        constraint([(k, _row(1.0, 0))], points[k + 1])
    joints = [(k, k + 1) for k in range(pieces - 1)] + ([(pieces - 1, 0)] if closed else [])
    stopped = set() if stops is None else {k for k, stop in enumerate(stops) if stop}
    for left, right in joints:
        scale = 0.5 * (h[left] + h[right])  # rows of one size whatever the pieces' lengths
        if right in stopped:  # the joint's waypoint (the right piece's first): at rest
            for d in REST:
                constraint([(left, _row(1.0, d))], np.zeros(2))
                constraint([(right, _row(0.0, d))], np.zeros(2))
            continue
        for d in CONTINUITY:
            constraint([(left, _row(1.0, d) * (scale / h[left]) ** d),
                        (right, -_row(0.0, d) * (scale / h[right]) ** d)], np.zeros(2))
    if not closed:
        for d in REST:
            constraint([(0, _row(0.0, d))], np.zeros(2))
            constraint([(pieces - 1, _row(1.0, d))], np.zeros(2))
    return Q, sparse.csr_matrix(np.array(rows)), np.array(rhs, float)


def _to_local_time(normalised: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(M, 8, 2) coefficients in u → (M, 2, 8) in s = u h."""
    powers = h[:, None] ** -np.arange(COEFFICIENTS)[None, :]
    return np.transpose(normalised, (0, 2, 1)) * powers[:, None, :]


def minimum_snap(points: np.ndarray, times: np.ndarray, closed: bool = False,
                 stops: tuple[bool, ...] | None = None) -> PiecewiseTrajectory:
    """The minimum-snap pieces through `points` (n, 2) at `times` (n, or n + 1 when closed),
    at rest at the points `stops` marks (one per point)."""
    points = np.asarray(points, float)
    times = np.asarray(times, float)
    if closed:
        points = np.vstack([points, points[:1]])
    import scipy.sparse as sparse
    from scipy.sparse.linalg import splu

    Q, A, b = kkt_system(points, times, closed, stops)
    n, m = Q.shape[0], A.shape[0]
    K = sparse.bmat([[2 * Q, A.T], [A, None]], format="csc")
    solution = splu(K).solve(np.vstack([np.zeros((n, 2)), b]))
    normalised = solution[:n].reshape(-1, COEFFICIENTS, 2)
    if not np.all(np.isfinite(normalised)) or m > n:
        raise DesignError("the minimum-snap system is singular for these waypoints")
    return PiecewiseTrajectory(times, _to_local_time(normalised, np.diff(times)), closed)


def snap_cost(trajectory: PiecewiseTrajectory) -> float:
    """∫ ‖p⁽⁴⁾‖² dt over the pieces, exactly (the polynomial integrated term by term)."""
    total = 0.0
    for k, h in enumerate(np.diff(trajectory.knots)):
        for axis in range(2):
            snap = np.polynomial.Polynomial(trajectory.coefficients[k, axis]).deriv(SNAP)
            total += float((snap * snap).integ()(h))
    return total


def waypoints_trajectory(ref: WaypointsReference) -> PiecewiseTrajectory:
    """The minimum-snap trajectory of a [reference] kind = "waypoints"."""
    return minimum_snap(np.array(ref.points, float), waypoint_times(ref), ref.closed, ref.stop)
