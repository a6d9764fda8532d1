"""The one residual code path: parameter points x reference items -> residual vectors.

Tables and step responses both come here.  For a list of parameter points (one
residual evaluation, the points of a finite-difference Jacobian, the starts of a
search, the grid of a profile), every (point, item) pair becomes one parameter set
and all the sets that share a scenario are simulated in **one**
:func:`~pneu_twin.model.closed_loop.simulate_batch` call (a table has one scenario,
so one call); each item's observation then turns its result into residuals.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from ..model.closed_loop import SimulationResult, StepScenario
from ..model.params import PlantParams
from ..study.sizes import sized_params
from .free import FreeParameter, apply_values
from .reference_data import Reference, ReferenceItem
from .sim_pool import pool_is_open, residuals_of_sets, submit_sets


def item_params(base: PlantParams, item: ReferenceItem) -> PlantParams:
    """``base`` at the item's sizes (areas times the item's area scale) and initial
    positions."""
    params = base if item.levels is None else sized_params(base, item.levels, item.label)
    if item.area_scale != 1.0:
        params = scale_areas(params, item.area_scale)
    if item.initial_position_m is not None:
        # Transducer noise can read a retracted piston a hair below 0: clip to the stroke.
        xa = min(max(item.initial_position_m[0], 0.0), params.cylinder_a.stroke_m)
        xb = min(max(item.initial_position_m[1], 0.0), params.cylinder_b.stroke_m)
        params = replace(params, initial=replace(params.initial, position_a_m=xa,
                                                 position_b_m=xb))
    return params


def scale_areas(params: PlantParams, factor: float) -> PlantParams:
    """``params`` with both cylinders' cap and rod areas multiplied by ``factor`` [-]."""
    return replace(params, **{
        name: replace(cyl, area_cap_m2=cyl.area_cap_m2 * factor,
                      area_rod_m2=cyl.area_rod_m2 * factor)
        for name, cyl in (('cylinder_a', params.cylinder_a), ('cylinder_b', params.cylinder_b))})


def _sets_by_scenario(reference: Reference, base: PlantParams, free: Sequence[FreeParameter],
                      points: Sequence[Sequence[float]]
                      ) -> dict[StepScenario, list[tuple[int, int, PlantParams]]]:
    """(point index, item index, parameter set) of every pair, grouped by scenario."""
    sets: dict[StepScenario, list[tuple[int, int, PlantParams]]] = {}
    for p, values in enumerate(points):
        point_base = apply_values(base, free, values)
        for i, item in enumerate(reference.items):
            sets.setdefault(item.scenario, []).append((p, i, item_params(point_base, item)))
    return sets


def simulate_points(reference: Reference, base: PlantParams, free: Sequence[FreeParameter],
                    points: Sequence[Sequence[float]]) -> list[list[SimulationResult]]:
    """Simulate every item at every point (values in the free parameters' units).

    :returns: ``results[point][item]``.
    """
    return simulate_points_later(reference, base, free, points)()


def simulate_points_later(reference: Reference, base: PlantParams,
                          free: Sequence[FreeParameter], points: Sequence[Sequence[float]]
                          ) -> Callable[[], list[list[SimulationResult]]]:
    """:func:`simulate_points`, started now on an open simulation pool (its runs share
    the pool with the batches that follow); the returned function waits for
    ``results[point][item]``.  Without a pool the runs are made when it is called."""
    n_items = len(reference.items)
    # inside a simulation pool the batch is split over its processes (same results)
    pending = [(group, submit_sets([s for _, _, s in group], scenario))
               for scenario, group in _sets_by_scenario(reference, base, free, points).items()]

    def results() -> list[list[SimulationResult]]:
        out: list[list[SimulationResult | None]] = [[None] * n_items for _ in points]
        for group, wait in pending:
            for (p, i, _), result in zip(group, wait()):
                out[p][i] = result
        return out  # type: ignore[return-value]
    return results


def point_residuals(reference: Reference, base: PlantParams, free: Sequence[FreeParameter],
                    points: Sequence[Sequence[float]]) -> list[np.ndarray]:
    """Each point's stacked residual vector (items in order); the same numbers as
    :func:`simulate_points` then :func:`residuals_of`, which is what runs unless a
    simulation pool is open: then each run's residuals are taken in its worker."""
    if not pool_is_open():
        return [np.concatenate(residuals_of(reference, results))
                for results in simulate_points(reference, base, free, points)]
    n_items = len(reference.items)
    sets = _sets_by_scenario(reference, base, free, points)
    parts: list[list[np.ndarray | None]] = [[None] * n_items for _ in points]
    for scenario, group in sets.items():
        observations = [reference.items[i].observation for _, i, _ in group]
        for (p, i, _), r in zip(group, residuals_of_sets([s for _, _, s in group], scenario,
                                                         observations)):
            parts[p][i] = r
    return [np.concatenate(row) for row in parts]  # type: ignore[arg-type]


def residuals_of(reference: Reference, results: Sequence[SimulationResult]) -> list[np.ndarray]:
    """Per-item residual vectors (simulated minus observed) of one point's results."""
    return [item.observation.residuals(result) for item, result in zip(reference.items, results)]


class Evaluator:
    """Residuals of a reference as a function of the free parameters, counted and cached.

    Works in unit coordinates ``u`` (see :mod:`.free`); remembers the best point it has
    ever evaluated, because on a piecewise-constant cost the best point seen during a
    search may beat where the local optimiser stops.

    :param reference: the data.
    :param base: parameters the free ones are applied to.
    :param free: the free parameters.
    """

    def __init__(self, reference: Reference, base: PlantParams,
                 free: Sequence[FreeParameter]) -> None:
        self.reference = reference
        self.base = base
        self.free = tuple(free)
        self.simulations = 0
        self.batches = 0
        self._cache: dict[bytes, np.ndarray] = {}
        # simulated, not yet asked for (:meth:`many`'s ahead), and just simulated
        self._ahead: dict[bytes, np.ndarray] = {}
        self.evaluated: list[tuple[np.ndarray, np.ndarray]] = []
        self.best_u: np.ndarray | None = None
        self.best_cost = np.inf

    def values(self, u: Sequence[float]) -> list[float]:
        """Unit coordinates -> values in the parameters' units."""
        return [p.from_unit(x) for p, x in zip(self.free, u)]

    def many(self, us: Sequence[Sequence[float]],
             ahead: Sequence[Sequence[float]] = ()) -> list[np.ndarray]:
        """Stacked residual vectors of many points, simulated in one batch per scenario.

        :param ahead: points to simulate in the same batch, ahead of need: their
            residuals are kept aside, counted in :attr:`simulations` now, and taken
            (cached, listed, weighed as the best) only when a later call asks for them,
            so the fit goes exactly as if they were simulated then.
        """
        keys = [np.asarray(u, dtype=np.float64).tobytes() for u in us]
        todo = self._unknown(us, {})
        later = self._unknown(ahead, todo)
        points = [*todo.values(), *later.values()]
        if points:
            residuals = self._simulate(points)
            self.simulations += len(points) * len(self.reference.items)
            self.batches += 1
            for key, r in zip([*todo, *later], residuals):
                self._ahead[key] = r
        for key, u in zip(keys, us):
            if key in self._ahead:
                self.seed(u, self._ahead.pop(key))
        return [self._cache[key] for key in keys]

    def _unknown(self, us: Sequence[Sequence[float]],
                 taken: dict[bytes, np.ndarray]) -> dict[bytes, np.ndarray]:
        """{key: point} of the points of ``us`` neither simulated nor in ``taken``, each
        once, in order."""
        out: dict[bytes, np.ndarray] = {}
        for u in us:
            point = np.asarray(u, dtype=np.float64)
            key = point.tobytes()
            if key not in self._cache and key not in self._ahead and key not in taken \
                    and key not in out:
                out[key] = point
        return out

    def _simulate(self, points_u: list[np.ndarray]) -> list[np.ndarray]:
        """Residual vectors of new points (unit coordinates), one batch."""
        return point_residuals(self.reference, self.base, self.free,
                               [self.values(u) for u in points_u])

    def seed(self, u: Sequence[float], r: np.ndarray, simulated: bool = False) -> None:
        """Take the residuals ``r`` of point ``u`` (simulated here or elsewhere): cache
        them, list them in :attr:`evaluated`, and keep the best point (the first of
        equal costs).  A point already cached is left as it is.

        :param simulated: count the point's simulations in :attr:`simulations`.
        """
        u = np.asarray(u, dtype=np.float64)
        key = u.tobytes()
        if simulated:
            self.simulations += len(self.reference.items)
        if key in self._cache:
            self._cache[key] = r
            return
        self._cache[key] = r
        self.evaluated.append((u, r))
        cost = 0.5 * float(r @ r)
        if cost < self.best_cost:
            self.best_cost, self.best_u = cost, u

    def __call__(self, u: Sequence[float]) -> np.ndarray:
        return self.many([u])[0]

    def jacobian(self, u: Sequence[float], step: float) -> np.ndarray:
        """Forward-difference Jacobian d r / d u with a step of ``step`` unit coordinates
        (stepping inward at an upper bound), all points in one batch."""
        u = np.asarray(u, dtype=np.float64)
        points, steps = jacobian_points(u, step)
        r0, *shifted_r = self.many([u, *points])
        return np.column_stack([(r - r0) / h for r, h in zip(shifted_r, steps)]) \
            if points else np.zeros((len(r0), 0))


def jacobian_points(u: np.ndarray, step: float) -> tuple[list[np.ndarray], list[float]]:
    """The shifted points of :meth:`Evaluator.jacobian` at ``u`` and their steps: ``u``
    plus ``step`` in one coordinate each, minus ``step`` where that would pass 1."""
    points, steps = [], []
    for j in range(len(u)):
        h = step if u[j] + step <= 1.0 else -step
        shifted = np.array(u, dtype=np.float64)
        shifted[j] += h
        points.append(shifted)
        steps.append(h)
    return points, steps
