"""Small builders shared by the model tests."""
from __future__ import annotations

from dataclasses import replace

from pneu_twin.model.params import PlantParams, load_params


def paper() -> PlantParams:
    return load_params('paper')


def with_options(params: PlantParams, **options) -> PlantParams:
    return replace(params, options=replace(params.options, **options))


def with_cylinders(params: PlantParams, **changes) -> PlantParams:
    """Apply the same field changes to both cylinders (e.g. friction=...)."""
    return replace(params, cylinder_a=replace(params.cylinder_a, **changes),
                   cylinder_b=replace(params.cylinder_b, **changes))


def with_valves(params: PlantParams, **changes) -> PlantParams:
    return replace(params,
                   cylinder_a=replace(params.cylinder_a, valve=replace(params.cylinder_a.valve, **changes)),
                   cylinder_b=replace(params.cylinder_b, valve=replace(params.cylinder_b.valve, **changes)))


def with_friction(params: PlantParams, **changes) -> PlantParams:
    """Apply the same friction changes to both cylinders (e.g. breakaway_n=5000.0)."""
    return replace(params,
                   cylinder_a=replace(params.cylinder_a,
                                      friction=replace(params.cylinder_a.friction, **changes)),
                   cylinder_b=replace(params.cylinder_b,
                                      friction=replace(params.cylinder_b.friction, **changes)))


def motion_intervals(t, x, v, min_travel_m: float = 1e-5) -> list[tuple[float, float]]:
    """(start, end) times [s] of the runs of instants at which an axis moves (v != 0).

    A run that travels less than ``min_travel_m`` is left out (a micro-slip that the
    position cannot show).  The end is the first instant at rest again (or the last).
    """
    moving = list(v != 0.0)
    out = []
    n = 0
    while n < len(moving):
        if not moving[n]:
            n += 1
            continue
        start = n
        while n < len(moving) and moving[n]:
            n += 1
        end = min(n, len(moving) - 1)
        before = x[start - 1] if start > 0 else x[start]
        if max(abs(x[j] - before) for j in range(start, end + 1)) >= min_travel_m:
            out.append((float(t[start]), float(t[end])))
    return out
