"""The end of a fit: its uncertainty, the profiles' intervals and the result.

Split from :mod:`.fit` (the search); the method is described there, the profiles in
:mod:`.profiles`.  The profiles' batches have already simulated the points of the
Jacobian the standard errors are taken from, and the answer's runs for the per-item
figures were started on the simulation pool before them (:func:`.fit.calibrate`), so
the end of a fit adds no batch of its own when the answer stands.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..model.closed_loop import SimulationResult
from ..model.params import PlantParams
from .fit_result import (CalibrationResult, ItemResidual, ParameterEstimate, Profile,
                         StageClock, StartResult)
from .free import FreeParameter, apply_values
from .reference_data import Reference
from .profiles import profile_bracket, profile_interval, profile_threshold
from .residuals import Evaluator, residuals_of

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


def summarise(reference: Reference, base: PlantParams, free: tuple[FreeParameter, ...],
              evaluate: Evaluator, best_u: np.ndarray, start_rms: float,
              local: list[StartResult], profiles_u: list[tuple[np.ndarray, np.ndarray]],
              undetermined_fraction: float, step: float, began: float,
              stages: StageClock,
              best_runs: Callable[[], list[list[SimulationResult]]]) -> CalibrationResult:
    """The result at ``best_u``: standard errors from the Jacobian there, profile
    intervals, per-item residuals and figures (from the best point's runs, simulated
    once more), the stages' figures.

    :param best_runs: waits for the runs of every item at ``best_u``
        (:func:`.residuals.simulate_points_later` of that one point).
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
    threshold = profile_threshold(r_best, n)
    estimates, profiles = [], []
    for j, p in enumerate(free):
        interval = bracket = None
        reasons = []
        if profiles_u:
            grid, prof_ssr = profiles_u[j]
            profiles.append(Profile(p.name, tuple(p.from_unit(g) for g in grid),
                                    tuple(math.sqrt(s / m) for s in prof_ssr)))
            lo_u, hi_u = profile_interval(grid, prof_ssr, threshold)
            if math.isfinite(lo_u):
                interval = (p.from_unit(lo_u), p.from_unit(hi_u))
                bracket = tuple(p.from_unit(u) for u in
                                profile_bracket(grid, prof_ssr, threshold))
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
            determined=not reasons, reason='; '.join(reasons), profile_bracket=bracket))

    fitted = replace(apply_values(base, free, values), name='calibrated')
    best_results = best_runs()[0]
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
