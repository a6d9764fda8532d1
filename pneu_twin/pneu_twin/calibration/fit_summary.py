"""The end of a fit: the profiles around the answer, its uncertainty and the result.

Split from :mod:`.fit` (the search); the method is described there.  The profile
batch also simulates, ahead of need, the points of the Jacobian the standard errors
are taken from (:meth:`.residuals.Evaluator.many`'s ``ahead``), so the last stage of a
fit is one batch that keeps every process of a simulation pool busy to its end,
instead of a large batch and a small one after it.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..model.params import PlantParams
from .fit_result import (CalibrationResult, ItemResidual, ParameterEstimate, Profile,
                         StageClock, StartResult)
from .free import FreeParameter, apply_values
from .reference_data import Reference
from .residuals import Evaluator, jacobian_points, residuals_of, simulate_points

# J^T J with a larger condition number (unit coordinates) is treated as singular.
SINGULAR_CONDITION = 1e10
# Per-item residuals are listed in full up to this many (a table row has one).
LIST_RESIDUALS_UP_TO = 10


def _rms(r: np.ndarray) -> float:
    return float(math.sqrt(float(r @ r) / len(r))) if len(r) else 0.0


def covariance(jac_x: np.ndarray, s2: float | None) -> tuple[np.ndarray | None, float]:
    """(cov or None, condition number of J^T J in the given coordinates)."""
    jtj = jac_x.T @ jac_x
    if jtj.size == 0:
        return None, math.inf
    singular = np.linalg.svd(jtj, compute_uv=False)
    condition = math.inf if singular[-1] <= 0 else float(singular[0] / singular[-1])
    if s2 is None or condition > SINGULAR_CONDITION:
        return None, condition
    return np.linalg.inv(jtj) * s2, condition


def profile_interval(grid_u: np.ndarray, ssr: np.ndarray, threshold: float) -> tuple[float, float]:
    inside = grid_u[ssr <= threshold]
    return (float(inside.min()), float(inside.max())) if len(inside) else (math.nan, math.nan)


def profiles_around(evaluate: Evaluator, best_u: np.ndarray, points: int,
                    step: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(grid in unit coordinates, SSR) per parameter, all simulated in one batch.

    The batch also simulates the points of the Jacobian at ``best_u`` with a step of
    ``step`` unit coordinates (ahead of :func:`summarise`, which needs them if
    ``best_u`` stays the answer; if a profile point beats it, they are spent).
    """
    if points <= 0:
        return []
    grids, batch = [], []
    for j in range(len(best_u)):
        grid = np.unique(np.append(np.linspace(0.0, 1.0, points), best_u[j]))
        grids.append(grid)
        for value in grid:
            u = best_u.copy()
            u[j] = value
            batch.append(u)
    residuals = evaluate.many(batch, ahead=jacobian_points(best_u, step)[0])
    out, k = [], 0
    for grid in grids:
        ssr = np.array([float(r @ r) for r in residuals[k:k + len(grid)]])
        out.append((grid, ssr))
        k += len(grid)
    return out


def summarise(reference: Reference, base: PlantParams, free: tuple[FreeParameter, ...],
              evaluate: Evaluator, best_u: np.ndarray, start_rms: float,
              local: list[StartResult], profiles_u: list[tuple[np.ndarray, np.ndarray]],
              undetermined_fraction: float, step: float, began: float,
              stages: StageClock) -> CalibrationResult:
    """The result at ``best_u``: standard errors from the Jacobian there, profile
    intervals, per-item residuals (the best point's runs simulated once more for their
    figures), the stages' figures.

    :param undetermined_fraction: see :class:`.fit.FitOptions`.
    :param step: finite-difference step of the Jacobian, unit coordinates.
    :param began: ``time.perf_counter()`` at the start of the fit [s].
    """
    stages.start('summary', evaluate.simulations)
    n = len(free)
    r_best = evaluate(best_u)
    m = len(r_best)
    ssr = float(r_best @ r_best)
    s2 = ssr / (m - n) if m > n else None
    jac_u = evaluate.jacobian(best_u, step)
    active = np.linalg.norm(jac_u, axis=0) > 0.0
    # Conditioning is judged in unit coordinates (physical units differ by 10^10 between
    # a conductance and a force); cov_x = D cov_u D with D = diag(dx/du), the same as
    # (J_x^T J_x)^-1 s^2 for J_x = J_u D^-1.
    cov_u, _ = covariance(jac_u[:, active], s2)
    _, condition = covariance(jac_u, s2)
    std = np.full(n, math.nan)
    if cov_u is not None:
        scale = np.array([p.dvalue_du(u) for p, u in zip(free, best_u)])[active]
        std[active] = np.sqrt(np.maximum(np.diag(cov_u), 0.0)) * np.abs(scale)
    cov = cov_u

    values = evaluate.values(best_u)
    # the threshold of the profile interval: SSR within one residual variance of the best
    threshold = ssr + (s2 if s2 is not None else ssr / max(m, 1))
    estimates, profiles = [], []
    for j, p in enumerate(free):
        interval = None
        reasons = []
        if profiles_u:
            grid, prof_ssr = profiles_u[j]
            profiles.append(Profile(p.name, tuple(p.from_unit(g) for g in grid),
                                    tuple(math.sqrt(s / m) for s in prof_ssr)))
            lo_u, hi_u = profile_interval(grid, prof_ssr, threshold)
            if math.isfinite(lo_u):
                interval = (p.from_unit(lo_u), p.from_unit(hi_u))
                if hi_u - lo_u >= undetermined_fraction:
                    reasons.append(f'profile within one s^2 of the best over '
                                   f'{100 * (hi_u - lo_u):.0f} % of the bounds')
            if np.ptp(prof_ssr) == 0.0:
                reasons.append('the residuals do not change across the bounds')
        if not active[j]:
            reasons.append(f'no change of the residuals for a {100 * step:g} % step')
        elif cov is None and s2 is not None:
            reasons.append(f'J^T J singular (condition {condition:.1e})')
        if math.isfinite(std[j]) and std[j] > 0.5 * (p.high - p.low):
            reasons.append('standard error wider than half the bounds')
        estimates.append(ParameterEstimate(
            p.name, p.unit, p.start, values[j], p.low, p.high,
            float(std[j]) if math.isfinite(std[j]) else None, interval,
            determined=not reasons, reason='; '.join(reasons)))

    fitted = replace(apply_values(base, free, values), name='calibrated')
    best_results = simulate_points(reference, base, free, [values])[0]
    items = []
    for item, result, r in zip(reference.items, best_results,
                               residuals_of(reference, best_results)):
        items.append(ItemResidual(item.label, _rms(r),
                                  tuple(float(x) for x in r) if len(r) <= LIST_RESIDUALS_UP_TO
                                  else (), item.observation.summary(result)))
    return CalibrationResult(
        reference=reference.name, kind=reference.kind, unit=reference.unit,
        parameters=tuple(estimates), rms=_rms(r_best), start_rms=start_rms, items=tuple(items),
        residual_count=m, residual_variance=s2, jtj_condition=condition,
        starts=tuple(local), profiles=tuple(profiles),
        simulations=evaluate.simulations + len(reference.items),
        wall_time_s=time.perf_counter() - began, fitted_params=fitted,
        stages=stages.finish(evaluate.simulations + len(reference.items)))
