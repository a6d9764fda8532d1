"""The 1-D profiles around a fit's answer: the SSR along each parameter across its
bounds, the others held at the answer (slices, not re-optimised), and the interval
of the profile within one residual variance of the best.

A profile's grid is ``points`` values evenly across the bounds plus the answer's own.
Two ways to take it (:class:`.fit.FitOptions` ``profile_stop``):

- **full** (off): every grid point of every profile, in one batch;
- **stopping** (on, ``pneu calibrate``'s default): each side of each profile walks
  outward from the answer, nearest point first, and ends at its first point above
  the threshold (SSR more than one residual variance above the best); the open sides
  of all profiles advance together, one batch per step of the walk.  The grid also
  holds the point of the standard errors' Jacobian on that parameter's line (the
  answer moved by the finite-difference step), which is simulated anyway.

The walk's points are points of the full grid (or the Jacobian's), so their SSR are
the same numbers.  The interval is then the contiguous run of points under the
threshold around the answer: the full grid's interval (the lowest to the highest
grid point under it), unless a profile dips under the threshold again beyond a point
above it (a second minimum along the slice, which the walk does not look for);
``pneu calibrate --full-profiles`` takes every point.

Every batch also simulates, ahead of need, the points of the Jacobian at the answer
(:meth:`.residuals.Evaluator.many`'s ``ahead``), which :func:`.fit_summary.summarise`
takes if the answer stands.
"""
from __future__ import annotations

import math

import numpy as np

from .residuals import Evaluator, jacobian_points


def profile_threshold(r_best: np.ndarray, n_free: int) -> float:
    """The SSR a profile point may have to count as within one residual variance of
    the best: ``SSR + s^2``, ``s^2 = SSR / (m - n)`` (``SSR / m`` when m <= n).

    :param r_best: the residuals at the answer [reference unit].
    :param n_free: free parameters n.
    """
    m = len(r_best)
    ssr = float(r_best @ r_best)
    s2 = ssr / (m - n_free) if m > n_free else None
    return ssr + (s2 if s2 is not None else ssr / max(m, 1))


def profile_interval(grid_u: np.ndarray, ssr: np.ndarray, threshold: float) -> tuple[float, float]:
    """(lowest, highest) grid value [unit coordinates] whose SSR is within ``threshold``
    (NaN, NaN when none is)."""
    inside = grid_u[ssr <= threshold]
    return (float(inside.min()), float(inside.max())) if len(inside) else (math.nan, math.nan)


def profile_bracket(grid_u: np.ndarray, ssr: np.ndarray,
                    threshold: float) -> tuple[float, float]:
    """The grid values next outside :func:`profile_interval` [unit coordinates]: the
    interval's true ends lie between its own and these (a grid's step is coarse: on
    Table IV the interval is often the answer alone).  Where the interval reaches the
    end of the grid, that end; (NaN, NaN) when no point is within ``threshold``."""
    lo, hi = profile_interval(grid_u, ssr, threshold)
    if not math.isfinite(lo):
        return math.nan, math.nan
    below, above = grid_u[grid_u < lo], grid_u[grid_u > hi]
    return (float(below.max()) if len(below) else lo, float(above.min()) if len(above) else hi)


def _on_line(best_u: np.ndarray, j: int, value: float) -> np.ndarray:
    u = best_u.copy()
    u[j] = value
    return u


def profiles_around(evaluate: Evaluator, best_u: np.ndarray, points: int, step: float,
                    stop: bool = False) -> list[tuple[np.ndarray, np.ndarray]]:
    """(grid values taken in unit coordinates, sorted; their SSR) per parameter.

    :param evaluate: the fit's evaluator (the answer's residuals are cached in it).
    :param best_u: the answer, unit coordinates.
    :param points: grid points across the bounds per parameter (0: no profiles).
    :param step: finite-difference step of the standard errors' Jacobian [unit
        coordinates]; its points are simulated with the first batch.
    :param stop: walk each side outward and end it above the threshold (module docs);
        False: every grid point in one batch.
    """
    if points <= 0:
        return []
    ahead = jacobian_points(best_u, step)[0]
    grids = [np.unique(np.append(np.linspace(0.0, 1.0, points), best_u[j]))
             for j in range(len(best_u))]
    if not stop:
        batch = [_on_line(best_u, j, value) for j, grid in enumerate(grids) for value in grid]
        residuals = evaluate.many(batch, ahead=ahead)
        out, k = [], 0
        for grid in grids:
            out.append((grid, np.array([float(r @ r) for r in residuals[k:k + len(grid)]])))
            k += len(grid)
        return out
    return _walked_profiles(evaluate, best_u, grids, ahead)


def _walked_profiles(evaluate: Evaluator, best_u: np.ndarray, grids: list[np.ndarray],
                     ahead: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The stopping profiles (module docs): every side's walk, one batch per step."""
    r_best = evaluate(best_u)
    threshold = profile_threshold(r_best, len(best_u))
    taken: list[dict[float, float]] = [{float(best_u[j]): float(r_best @ r_best)}
                                       for j in range(len(best_u))]
    sides: list[tuple[int, list[float]]] = []
    for j, grid in enumerate(grids):
        line = np.unique(np.append(grid, ahead[j][j]))  # the Jacobian's point on this line
        sides.append((j, [float(v) for v in line[line < best_u[j]][::-1]]))
        sides.append((j, [float(v) for v in line[line > best_u[j]]]))
    while any(walk for _, walk in sides):
        stepping = [(j, walk) for j, walk in sides if walk]
        values = [walk.pop(0) for _, walk in stepping]
        residuals = evaluate.many([_on_line(best_u, j, v) for (j, _), v in zip(stepping, values)],
                                  ahead=ahead)
        for (j, walk), value, r in zip(stepping, values, residuals):
            ssr = float(r @ r)
            taken[j][value] = ssr
            if ssr > threshold:
                walk.clear()
    out = []
    for profile in taken:
        grid = np.array(sorted(profile))
        out.append((grid, np.array([profile[v] for v in grid])))
    return out
