"""A calibration's work as jobs of the sweep engine: point evaluations and local fits.

The fit (:func:`.fit.calibrate`) hands the engine two kinds of job:

- :func:`evaluate_points`: the residual vectors of a chunk of points (the starts of
  the global stage, the points of a Jacobian, the grid of the profiles with the
  Jacobian at their centre), about one
  task's worth of runs (:data:`~pneu_twin.engine.tasks.DEFAULT_BATCH_SIZE`) each;
- :func:`local_fit`: one ``least_squares`` fit from one start, on its own
  :class:`~.residuals.Evaluator` seeded with the points the client already knows.

The chunks and the seeds depend only on the fit's inputs, never on the executor,
and answers come back as JSON data (floats by ``repr``), so a calibration is
identical to the bit in-process, on a local cluster and on a remote scheduler.
:class:`EngineEvaluator` is the client's evaluator: the same cache and "best
point ever evaluated" as :class:`~.residuals.Evaluator`, filled from the jobs'
answers in job order.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..engine.jobs import make_jobs, run_jobs
from ..engine.tasks import DEFAULT_BATCH_SIZE
from ..model.params import PlantParams
from .free import FreeParameter
from .reference_data import Reference
from .residuals import Evaluator
from .sim_pool import pool_is_open


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(float(r @ r) / len(r))) if len(r) else 0.0


def evaluate_points(reference: Reference, base: PlantParams, free: Sequence[FreeParameter],
                    points_u: Sequence[Sequence[float]]) -> list[list[float]]:
    """Residual vectors of points in unit coordinates (one simulated batch).

    :returns: one flat residual list per point.
    """
    return [r.tolist() for r in Evaluator(reference, base, free).many(points_u)]


class _Jacobian:
    """The fit's Jacobian, taken anew only when the point has moved far enough.

    A forward difference with a step ``h`` of the bounds is the slope averaged over a
    window ``h`` wide; a point that moved by less than ``reuse * h`` in every
    coordinate has nearly the same window, so the last Jacobian stands (0: always anew).
    """

    def __init__(self, evaluate: Evaluator, step: float, reuse: float) -> None:
        self.evaluate, self.step, self.reuse = evaluate, step, reuse
        self.at: np.ndarray | None = None
        self.jac: np.ndarray | None = None
        # least_squares asks for the Jacobian at its start and at every accepted point
        self.accepted: np.ndarray | None = None

    def __call__(self, u: np.ndarray) -> np.ndarray:
        self.accepted = np.array(u, dtype=np.float64)
        if self.jac is None or self.at is None or \
                np.max(np.abs(u - self.at)) >= self.reuse * self.step:
            self.at, self.jac = np.array(u, dtype=np.float64), self.evaluate.jacobian(u, self.step)
        return self.jac.copy()


class _TrialTooSmall(Exception):
    """A local fit's trial step is below its resolution (``min_trial_step``)."""


def local_fit(reference: Reference, base: PlantParams, free: Sequence[FreeParameter],
              u_start: Sequence[float], step: float, max_nfev: int,
              known: Sequence[tuple[Sequence[float], Sequence[float]]],
              jacobian_reuse: float = 0.0, min_trial_step: float = 0.0) -> dict[str, Any]:
    """``least_squares`` from ``u_start`` (the method of :mod:`.fit`).

    :param u_start: start in unit coordinates (moved 1e-9 inside the bounds).
    :param step: finite-difference step in unit coordinates.
    :param max_nfev: residual evaluations of the fit.
    :param known: (point, residuals) pairs already evaluated, seeding the cache.
    :param jacobian_reuse: keep the last Jacobian while the point moved less than this
        fraction of ``step`` (0: a new one at every accepted point).
    :param min_trial_step: end the fit, at its last accepted point, when it proposes a
        trial that moves every coordinate by less than this fraction of ``step`` (0:
        never; ``least_squares`` then ends by its own tolerances).
    :returns: the start and end (values and RMS), the evaluations it used, and every
        point it simulated with its residuals, in evaluation order.
    """
    evaluate = Evaluator(reference, base, free)
    for u, r in known:
        evaluate.seed(u, np.asarray(r, dtype=np.float64))
    seen = len(evaluate.evaluated)
    u0 = np.clip(np.asarray(u_start, dtype=np.float64), 1e-9, 1.0 - 1e-9)
    jacobian = _Jacobian(evaluate, step, jacobian_reuse)
    smallest = min_trial_step * step

    def residuals(u: np.ndarray) -> np.ndarray:
        if jacobian.accepted is not None and np.max(np.abs(u - jacobian.accepted)) < smallest:
            raise _TrialTooSmall
        return evaluate(u)

    try:
        fit = least_squares(residuals, u0, jac=jacobian,
                            bounds=(0.0, 1.0), method='trf', x_scale=1.0,
                            xtol=1e-3, ftol=1e-4, gtol=1e-8, max_nfev=max_nfev)
        end_u, end_r = fit.x, fit.fun
    except _TrialTooSmall:
        end_u = jacobian.accepted
        end_r = evaluate(end_u)
    return {'start': evaluate.values(u0), 'start_rms': _rms(evaluate(u0)),
            'end': evaluate.values(end_u), 'end_rms': _rms(end_r),
            'evaluations': evaluate.simulations // len(reference.items),
            'simulations': evaluate.simulations,
            'evaluated': [[u.tolist(), r.tolist()] for u, r in evaluate.evaluated[seen:]]}


class EngineEvaluator(Evaluator):
    """:class:`~.residuals.Evaluator` whose simulations run as engine jobs.

    :param reference: the data.
    :param base: parameters the free ones are applied to.
    :param free: the free parameters.
    :param executor: an executor of :mod:`pneu_twin.engine.executors`.
    """

    def __init__(self, reference: Reference, base: PlantParams,
                 free: Sequence[FreeParameter], executor: Any) -> None:
        super().__init__(reference, base, free)
        self.executor = executor
        self.points_per_job = max(1, DEFAULT_BATCH_SIZE // len(reference.items))

    def _args(self) -> tuple[Any, ...]:
        return (self.reference, self.base, self.free)

    def _simulate(self, points_u: list[np.ndarray]) -> list[np.ndarray]:
        """The new points of :meth:`Evaluator.many`, simulated in chunks on the executor
        (answers in point order)."""
        # In this process with a simulation pool open, one job of every point lets
        # the pool balance the whole batch over its processes (same answers).
        step = len(points_u) if pool_is_open() else self.points_per_job
        chunks = [points_u[i:i + step] for i in range(0, len(points_u), step)]
        jobs = make_jobs([(f'points {i * step}-{i * step + len(chunk) - 1}', evaluate_points,
                           (*self._args(), [u.tolist() for u in chunk]), None)
                          for i, chunk in enumerate(chunks)])
        return [np.asarray(r, dtype=np.float64)
                for answer in run_jobs(jobs, self.executor) for r in answer]

    def local_fits(self, starts_u: Sequence[np.ndarray], step: float, max_nfev: int,
                   jacobian_reuse: float = 0.0,
                   min_trial_step: float = 0.0) -> list[dict[str, Any]]:
        """Local fits from each start, one job each, all at once; merged in start order.

        Each fit's evaluator is seeded with the points known now, so the answer does
        not depend on which fits finish first.
        """
        known = [[u.tolist(), r.tolist()] for u, r in self.evaluated]
        jobs = make_jobs([(f'local fit {i + 1}', local_fit,
                           (*self._args(), np.asarray(u).tolist(), step, max_nfev, known,
                            jacobian_reuse, min_trial_step), None)
                          for i, u in enumerate(starts_u)])
        answers = run_jobs(jobs, self.executor)
        for answer in answers:
            for u, r in answer['evaluated']:
                self.seed(np.asarray(u, dtype=np.float64), np.asarray(r, dtype=np.float64),
                          simulated=False)
            self.simulations += answer['simulations']
        return answers
