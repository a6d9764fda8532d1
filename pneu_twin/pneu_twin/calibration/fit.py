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
   A third, off by default: ``min_trial_step`` ends a local fit at its last accepted
   point when its next trial moves every coordinate by less than that fraction of the
   step (on Table IV, 0.1 saves 15 % of the runs within the benchmark's tolerance
   with 3 friction/gain parameters, not with the valve's conductance free, and on a
   smooth residual it stops fits that small steps were still improving).
3. The answer is the best point **ever evaluated** (a search on plateaus can pass a
   better point than where it stops).

Uncertainty.  At the answer, with the same large-step Jacobian J (physical units),
``cov = (J^T J)^-1 s^2``, ``s^2 = SSR / (m - n)``; reported when ``J^T J`` is
well-conditioned and m > n.  It is a local, linearised figure; for the discontinuous
table residual the 1-D profiles (RMS against each parameter across its bounds, the
others held at the fit) are the more honest picture, and a parameter is flagged
undetermined when its profile stays within one ``s^2`` of the best SSR over at least
half its bounds, when it does not change the residuals at all, or when ``J^T J`` is
singular in it.  With ``profile_stop`` (on in ``pneu calibrate``) each side of a
profile ends at its first grid point above that threshold (:mod:`.profiles`): on
Table IV 7 points instead of 27, the same intervals and flags.
"""
from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import qmc

from ..model.params import PlantParams
from .engine_jobs import EngineEvaluator
from .fit_result import CalibrationResult, StageClock, StartResult
from .fit_summary import summarise
from .free import FreeParameter
from .profiles import profiles_around
from .reference_data import Reference
from .residuals import simulate_points_later
from .sim_pool import cpu_time_s, simulation_pool

# Finite-difference step in unit coordinates, per reference kind: a settling time is
# piecewise constant, so the step must span several plateaus (5 % of the bounds);
# a trajectory changes with any parameter change, only stick-slip makes it rough at
# small scales, so 1 % follows it more closely.
DEFAULT_DIFF_STEP = {'table': 0.05, 'steps': 0.01}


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
    :param min_trial_step: a local fit ends at its last accepted point when it proposes
        a trial moving every coordinate by less than this fraction of ``diff_step``,
        in [0, 1) (0: never, ``least_squares``' own tolerances end it).
    :param profile_stop: each side of a profile ends at its first point more than one
        s^2 above the best (:mod:`.profiles`; False: every grid point).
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
    min_trial_step: float = 0.0
    profile_stop: bool = False

    def __post_init__(self) -> None:
        if self.starts < 1 or self.refine < 0 or self.max_nfev < 1:
            raise ValueError('starts >= 1, refine >= 0, max_nfev >= 1 are needed')
        if self.diff_step is not None and not 0.0 < self.diff_step <= 0.5:
            raise ValueError(f'diff_step = {self.diff_step!r} is outside (0, 0.5]')
        if not 0.0 <= self.jacobian_reuse <= 1.0:
            raise ValueError(f'jacobian_reuse = {self.jacobian_reuse!r} is outside [0, 1]')
        if not 0.0 <= self.min_trial_step < 1.0:
            raise ValueError(f'min_trial_step = {self.min_trial_step!r} is outside [0, 1)')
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
    stages = StageClock(cpu_time_s)
    free = tuple(free)
    n = len(free)
    evaluate = EngineEvaluator(reference, base, free, executor)
    stages.start('starts', evaluate.simulations)
    u0 = np.array([p.to_unit(p.start) for p in free])

    # 1. global stage: every start at once, in chunks of points (engine jobs)
    candidates = np.vstack([u0[None, :], _latin_hypercube(n, options.starts - 1, options.seed)])
    costs = [0.5 * float(r @ r) for r in evaluate.many(list(candidates))]
    start_rms = _rms(evaluate(u0))

    step = options.diff_step if options.diff_step is not None else \
        DEFAULT_DIFF_STEP[reference.kind]

    def local_fits(starts_u: list[np.ndarray]) -> None:
        stages.start('local', evaluate.simulations)
        for answer in evaluate.local_fits(starts_u, step, options.max_nfev,
                                          options.jacobian_reuse, options.min_trial_step):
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
    # The answer's runs for the per-item figures start first, on the pool beside the
    # profiles' batches (if a profile point moves the answer, they are spent).
    best_runs = None
    for round_ in range(3):
        best_u = np.array(evaluate.best_u)
        best_cost = evaluate.best_cost
        stages.start('profiles', evaluate.simulations)
        if best_runs is not None:
            best_runs()
            evaluate.simulations += len(reference.items)
        best_runs = simulate_points_later(reference, base, free, [evaluate.values(best_u)])
        profiles_u = profiles_around(evaluate, best_u, options.profile_points, step,
                                     options.profile_stop)
        if evaluate.best_cost >= best_cost or round_ == 2:
            break
        if options.refine > 0:
            local_fits([np.array(evaluate.best_u)])
    return summarise(reference, base, free, evaluate, best_u, start_rms, local, profiles_u,
                     options.undetermined_fraction, step, began, stages, best_runs)


