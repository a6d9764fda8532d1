"""The fit: a global stage over the bounds, then bounded least squares from the best starts.

Why this method.  The table residual (a settling time) is a piecewise-constant,
discontinuous function of the parameters: the first sample after which the response
stays in the band moves in 1 ms jumps, and jumps by hundreds of ms when a stick-slip
hop or an overshoot crosses the band edge.  So:

1. **Global stage**: the base point plus a Latin hypercube of ``starts - 1`` points
   over the bounds (unit coordinates, log space for parameters spanning decades), all
   simulated at once (in chunks of about one task's runs, as engine jobs that run in
   parallel on a Dask cluster: :mod:`.engine_jobs`).  Derivative-free, so the plateaus and jumps cannot stall it.
2. **Local stage**: ``scipy.optimize.least_squares`` (``trf``, bounds [0, 1] in unit
   coordinates, which is an ``x_scale`` by the bounds) from the ``refine`` best
   starts, with our own forward-difference Jacobian whose step is ``diff_step`` of the
   bounds (default 5 %), not the default ~1e-8 relative step: a tiny step lands on a
   plateau (zero Jacobian, the fit stops at once) or straddles a jump (a huge one);
   a step of a few % of the range averages over the plateaus and follows the trend.
   The perturbed points of a Jacobian are simulated at once (one job per chunk); each
   local fit is one engine job, all starts' fits at once.  Two economies, both
   options (off in :class:`FitOptions`, on in ``pneu calibrate``): a Jacobian is kept
   while the point has moved less than ``jacobian_reuse`` of the step (a 5 % forward
   difference is the slope averaged over a window 5 % wide: a point moved by a
   fraction of it sees nearly the same window), and a start is refined only when
   its RMS is within ``refine_within`` times the best start's (a local fit here
   gains 0.2-13 % of its start's RMS, never the factor a far worse start needs).
3. The answer is the best point **ever evaluated** (a search on plateaus can pass a
   better point than where it stops).

Uncertainty.  At the answer, with the same large-step Jacobian J (physical units),
``cov = (J^T J)^-1 s^2``, ``s^2 = SSR / (m - n)``; reported when ``J^T J`` is
well-conditioned and m > n.  It is a local, linearised figure; for the discontinuous
table residual the 1-D profiles (RMS against each parameter across its bounds, the
others held at the fit) are the more honest picture, and a parameter is flagged
undetermined when its profile stays within one ``s^2`` of the best SSR over at least
half its bounds, when it does not change the residuals at all, or when ``J^T J`` is
singular in it.
"""
from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.stats import qmc

from ..model.params import PlantParams
from .engine_jobs import EngineEvaluator
from .free import FreeParameter, apply_values
from .reference_data import Reference
from .residuals import Evaluator, residuals_of, simulate_points
from .sim_pool import simulation_pool
from .fit_result import CalibrationResult, ItemResidual, ParameterEstimate, Profile, StartResult

# J^T J with a larger condition number (unit coordinates) is treated as singular.
SINGULAR_CONDITION = 1e10
# Finite-difference step in unit coordinates, per reference kind: a settling time is
# piecewise constant, so the step must span several plateaus (5 % of the bounds);
# a trajectory changes with any parameter change, only stick-slip makes it rough at
# small scales, so 1 % follows it more closely.
DEFAULT_DIFF_STEP = {'table': 0.05, 'steps': 0.01}
# Per-item residuals are listed in full up to this many (a table row has one).
LIST_RESIDUALS_UP_TO = 10


@dataclass(frozen=True)
class FitOptions:
    """Settings of :func:`calibrate`.

    :param starts: points of the global stage (the base point included), >= 1.
    :param refine: how many of the best starts ``least_squares`` refines, >= 0.
    :param max_nfev: residual evaluations per local fit (``least_squares`` max_nfev).
    :param diff_step: finite-difference step in unit coordinates, in (0, 0.5]; None
        for :data:`DEFAULT_DIFF_STEP` of the reference's kind.
    :param profile_points: grid points of each profile across the bounds (0 = none).
    :param undetermined_fraction: a profile flat (within one s^2) over at least this
        fraction of the bounds flags the parameter undetermined.
    :param seed: seed of the Latin hypercube.
    :param jacobian_reuse: a local fit keeps its last Jacobian while the point has
        moved less than this fraction of ``diff_step`` in every coordinate, in [0, 1]
        (0: a new Jacobian at every accepted point, as before).
    :param refine_within: refine only the starts whose RMS is at most this factor
        times the best start's, >= 1 (None: the ``refine`` best, whatever their RMS).
    """

    starts: int = 8
    refine: int = 2
    max_nfev: int = 20
    diff_step: float | None = None
    profile_points: int = 9
    undetermined_fraction: float = 0.5
    seed: int = 0
    jacobian_reuse: float = 0.0
    refine_within: float | None = None

    def __post_init__(self) -> None:
        if self.starts < 1 or self.refine < 0 or self.max_nfev < 1:
            raise ValueError('starts >= 1, refine >= 0, max_nfev >= 1 are needed')
        if self.diff_step is not None and not 0.0 < self.diff_step <= 0.5:
            raise ValueError(f'diff_step = {self.diff_step!r} is outside (0, 0.5]')
        if not 0.0 <= self.jacobian_reuse <= 1.0:
            raise ValueError(f'jacobian_reuse = {self.jacobian_reuse!r} is outside [0, 1]')
        if self.refine_within is not None and not self.refine_within >= 1.0:
            raise ValueError(f'refine_within = {self.refine_within!r} must be >= 1')


def _rms(r: np.ndarray) -> float:
    return float(math.sqrt(float(r @ r) / len(r))) if len(r) else 0.0


def _latin_hypercube(n_dim: int, count: int, seed: int) -> np.ndarray:
    if count <= 0:
        return np.zeros((0, n_dim))
    try:
        engine = qmc.LatinHypercube(d=n_dim, rng=np.random.default_rng(seed))
    except TypeError:   # scipy < 1.15 names it seed
        engine = qmc.LatinHypercube(d=n_dim, seed=seed)
    return engine.random(count)


def _covariance(jac_x: np.ndarray, s2: float | None) -> tuple[np.ndarray | None, float]:
    """(cov or None, condition number of J^T J in the given coordinates)."""
    jtj = jac_x.T @ jac_x
    if jtj.size == 0:
        return None, math.inf
    singular = np.linalg.svd(jtj, compute_uv=False)
    condition = math.inf if singular[-1] <= 0 else float(singular[0] / singular[-1])
    if s2 is None or condition > SINGULAR_CONDITION:
        return None, condition
    return np.linalg.inv(jtj) * s2, condition


def _profile_interval(grid_u: np.ndarray, ssr: np.ndarray, threshold: float) -> tuple[float, float]:
    inside = grid_u[ssr <= threshold]
    return (float(inside.min()), float(inside.max())) if len(inside) else (math.nan, math.nan)


def calibrate(reference: Reference, base: PlantParams, free: Sequence[FreeParameter],
              options: FitOptions = FitOptions(), executor: Any = None,
              jobs: int = 1) -> CalibrationResult:
    """Fit the free parameters of ``base`` to ``reference`` (method: module docs).

    The simulations run as jobs of the sweep engine (:mod:`.engine_jobs`): the
    global-stage starts, Jacobians and profiles in chunks of points, each local fit
    from its start as one job; the result is the same on every executor.

    :param reference: the data (table or step responses).
    :param base: the parameter set; its values of the free parameters are the start.
    :param free: the free parameters with their bounds (:func:`.free.resolve_free`).
    :param options: search, Jacobian and profile settings.
    :param executor: where the jobs run (:mod:`pneu_twin.engine.executors`); None:
        in this process, without Dask.
    :param jobs: processes the simulations of an in-process fit are split over
        (:mod:`.sim_pool`; the result does not depend on it), >= 1; ignored on Dask.
    """
    from ..engine.executors import InProcessExecutor

    executor = executor if executor is not None else InProcessExecutor()
    in_process = getattr(executor, 'kind', 'in-process') == 'in-process'
    with simulation_pool(jobs if in_process else 1, warm_up=base):
        return _calibrate(reference, base, free, options, executor)


def _calibrate(reference: Reference, base: PlantParams, free: Sequence[FreeParameter],
               options: FitOptions, executor: Any) -> CalibrationResult:
    began = time.perf_counter()
    free = tuple(free)
    n = len(free)
    evaluate = EngineEvaluator(reference, base, free, executor)
    u0 = np.array([p.to_unit(p.start) for p in free])

    # 1. global stage: every start at once, in chunks of points (engine jobs)
    candidates = np.vstack([u0[None, :], _latin_hypercube(n, options.starts - 1, options.seed)])
    costs = [0.5 * float(r @ r) for r in evaluate.many(list(candidates))]
    start_rms = _rms(evaluate(u0))

    step = options.diff_step if options.diff_step is not None else \
        DEFAULT_DIFF_STEP[reference.kind]

    def local_fits(starts_u: list[np.ndarray]) -> None:
        for answer in evaluate.local_fits(starts_u, step, options.max_nfev,
                                          options.jacobian_reuse):
            local.append(StartResult(tuple(answer['start']), answer['start_rms'],
                                     tuple(answer['end']), answer['end_rms'],
                                     answer['evaluations']))

    # 2. local stage from the best starts, all at once (one job each)
    local: list[StartResult] = []
    order = np.argsort(costs, kind='stable')[:options.refine]
    if options.refine_within is not None and len(order):
        # cost = SSR / 2, so an RMS factor f is a cost factor f^2
        order = [i for i in order if costs[i] <= options.refine_within ** 2 * costs[order[0]]]
    local_fits([candidates[index] for index in order])

    # 3. the best point ever evaluated; profiles around it.  A profile point can beat
    # it (the search is not exhaustive): then polish from there and profile again.
    for round_ in range(3):
        best_u = np.array(evaluate.best_u)
        best_cost = evaluate.best_cost
        profiles_u = _profiles(evaluate, best_u, options.profile_points)
        if evaluate.best_cost >= best_cost or round_ == 2:
            break
        if options.refine > 0:
            local_fits([np.array(evaluate.best_u)])
    return _summarise(reference, base, free, evaluate, best_u, start_rms, local, profiles_u,
                      options, step, began)


def _profiles(evaluate: Evaluator, best_u: np.ndarray,
              points: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(grid in unit coordinates, SSR) per parameter, all simulated in one batch."""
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
    residuals = evaluate.many(batch)
    out, k = [], 0
    for grid in grids:
        ssr = np.array([float(r @ r) for r in residuals[k:k + len(grid)]])
        out.append((grid, ssr))
        k += len(grid)
    return out


def _summarise(reference: Reference, base: PlantParams, free: tuple[FreeParameter, ...],
               evaluate: Evaluator, best_u: np.ndarray, start_rms: float,
               local: list[StartResult], profiles_u: list[tuple[np.ndarray, np.ndarray]],
               options: FitOptions, step: float, began: float) -> CalibrationResult:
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
    cov_u, _ = _covariance(jac_u[:, active], s2)
    _, condition = _covariance(jac_u, s2)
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
            lo_u, hi_u = _profile_interval(grid, prof_ssr, threshold)
            if math.isfinite(lo_u):
                interval = (p.from_unit(lo_u), p.from_unit(hi_u))
                if hi_u - lo_u >= options.undetermined_fraction:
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
        wall_time_s=time.perf_counter() - began, fitted_params=fitted)
