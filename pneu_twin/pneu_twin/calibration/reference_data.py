"""Reference data a calibration fits: items of (size combination, scenario, observation).

One abstraction for both kinds of data the issue names, so they share the residual
code path (:mod:`.residuals`):

- a **table** of settling times per size combination (the paper's Table IV): one
  item per trial, levels P1..P4, the 0 -> 100 mm step, a
  :class:`SettlingTimeObservation` (residual in s);
- **step responses** (bags from the graph or a rig, or any :class:`~pneu_twin.run.Run`):
  one item per run, the base parameters' sizes, the run's first setpoint step, a
  :class:`TrajectoryObservation` of positions A and B (residual in m).  The total X is
  A + B, so it adds no information and is not weighted twice.

An observation turns one :class:`~pneu_twin.model.closed_loop.SimulationResult` into
a residual vector (simulated minus observed), finite in every case.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from ..analysis.step import DEFAULT_BAND, DEFAULT_HOLD_FRACTION
from ..model.closed_loop import SimulationResult, StepScenario
from ..run import Run
from .free import CalibrationError
from .settling import total_settling_time_s

# Trajectories are compared every 10 ms: a 1 kHz bag has ~10x more samples than the
# step's dynamics (tens of ms and slower) need; fewer residuals keep the Jacobian small.
DEFAULT_RESAMPLE_PERIOD_S = 0.01


class Observation(Protocol):
    """What was observed for one item, and how far a simulation is from it."""

    unit: str

    def residuals(self, result: SimulationResult) -> np.ndarray:
        """Simulated minus observed, in :attr:`unit`; finite."""
        ...

    def summary(self, result: SimulationResult | None) -> dict[str, float | None]:
        """Observed (and, with a result, simulated) headline figures, for reports."""
        ...


@dataclass(frozen=True)
class SettlingTimeObservation:
    """Measured settling time(s) of the total position, one per repeated run.

    Not settled (the twin's response is still outside the band in the last
    ``hold_fraction`` of the run) counts as settling at the run's **duration**: every
    settled time is at most ``(1 - hold_fraction) * duration``, so this is finite, is
    at least ``hold_fraction * duration`` (1 s for 5 s runs) worse than any settled
    answer, and keeps the least-squares cost bounded and ordered: not settling is
    always worse than settling late.

    :param settling_times_s: observed settling times [s], > 0.
    :param band: settling band, fraction of the step [-].
    """

    settling_times_s: tuple[float, ...]
    band: float = DEFAULT_BAND
    unit: str = 's'

    def simulated(self, result: SimulationResult) -> float:
        """The twin's settling time [s], the run's duration when it does not settle."""
        value = total_settling_time_s(result, self.band)
        return result.scenario.duration_s if value is None else value

    def residuals(self, result: SimulationResult) -> np.ndarray:
        return self.simulated(result) - np.asarray(self.settling_times_s, dtype=np.float64)

    def summary(self, result: SimulationResult | None) -> dict[str, float | None]:
        out: dict[str, float | None] = {
            'observed_settling_time_s': float(np.mean(self.settling_times_s))}
        if result is not None:
            out['simulated_settling_time_s'] = total_settling_time_s(result, self.band)
        return out


@dataclass(frozen=True)
class TrajectoryObservation:
    """Observed positions of A and B after a step, on the simulation's clock.

    :param t_s: sample times [s] from the start of the run (the step's clock), sorted.
    :param position_a_m: cylinder A's position at those times [m].
    :param position_b_m: cylinder B's position at those times [m].
    """

    t_s: np.ndarray
    position_a_m: np.ndarray
    position_b_m: np.ndarray
    unit: str = 'm'

    def residuals(self, result: SimulationResult) -> np.ndarray:
        a = np.interp(self.t_s, result.t_s, result.axis('a').position_m)
        b = np.interp(self.t_s, result.t_s, result.axis('b').position_m)
        return np.concatenate([a - self.position_a_m, b - self.position_b_m])

    def summary(self, result: SimulationResult | None) -> dict[str, float | None]:
        out: dict[str, float | None] = {
            'observed_final_total_m': float(self.position_a_m[-1] + self.position_b_m[-1])}
        if result is not None:
            out['simulated_final_total_m'] = float(result.total_m[-1])
        return out


@dataclass(frozen=True)
class ReferenceItem:
    """One thing the twin must reproduce.

    :param label: name in reports (``trial-3``, a bag's file name).
    :param scenario: the setpoint step to simulate.
    :param observation: what was observed.
    :param levels: size levels (P1..P4, each 1-3), or None for the base sizes.
    :param initial_position_m: (x_a, x_b) at t = 0 [m], or None for the base's.
    :param area_scale: factor on the areas of the levels [-], > 0: Table II's areas are
        read as ``value x 1e-4 m^2`` (1, the level file's unit) or ``x 1e-5`` (0.1).
    """

    label: str
    scenario: StepScenario
    observation: SettlingTimeObservation | TrajectoryObservation
    levels: tuple[int, int, int, int] | None = None
    initial_position_m: tuple[float, float] | None = None
    area_scale: float = 1.0


@dataclass(frozen=True)
class Reference:
    """The data of one calibration: items sharing one residual unit.

    :param name: where it came from (a file, ``synthetic``), for provenance.
    :param kind: ``table`` or ``steps``.
    :param items: the items, at least one.
    """

    name: str
    kind: str
    items: tuple[ReferenceItem, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if not self.items:
            raise CalibrationError(f'reference {self.name!r} has no items')
        units = {item.observation.unit for item in self.items}
        if len(units) != 1:
            raise CalibrationError(f'reference {self.name!r} mixes residual units '
                                   f'{sorted(units)}: fit tables and step responses separately')

    @property
    def unit(self) -> str:
        return self.items[0].observation.unit


def _check_levels(levels: Sequence[int], where: str) -> tuple[int, int, int, int]:
    if len(levels) != 4:
        raise CalibrationError(f'{where}: {len(levels)} levels, need 4 (P1..P4)')
    for factor, level in enumerate(levels, start=1):
        if level not in (1, 2, 3):
            raise CalibrationError(f'{where}: P{factor} level {level!r} is outside 1-3')
    return tuple(int(v) for v in levels)  # type: ignore[return-value]


def table_reference(design_levels: Sequence[Sequence[int]],
                    settling_times_s: Sequence[float | Sequence[float]], *,
                    scenario: StepScenario = StepScenario(setpoint_m=0.1, duration_s=5.0),
                    band: float = DEFAULT_BAND, name: str = 'table',
                    area_scale: float = 1.0) -> Reference:
    """A table of settling times per size combination (like Table IV).

    :param design_levels: levels (P1..P4) of each row.
    :param settling_times_s: each row's settling time [s], or its repeated runs.
    :param scenario: the step every row was measured with (Table IV: 0 -> 100 mm).
    :param band: settling band [-] of the measurements.
    :param area_scale: factor on the levels' areas [-], > 0 (see :class:`ReferenceItem`).
    :raises CalibrationError: levels outside 1-3, rows of unequal count, times <= 0,
        or times the scenario cannot produce (above ``(1 - hold) * duration``).
    """
    if len(design_levels) != len(settling_times_s):
        raise CalibrationError(f'{name}: {len(design_levels)} rows of levels but '
                               f'{len(settling_times_s)} settling times')
    if not (math.isfinite(area_scale) and area_scale > 0.0):
        raise CalibrationError(f'{name}: area scale {area_scale!r} must be a finite number > 0')
    horizon = (1.0 - DEFAULT_HOLD_FRACTION) * scenario.duration_s
    items = []
    for row, (levels, times) in enumerate(zip(design_levels, settling_times_s), start=1):
        runs = tuple(float(t) for t in (times if isinstance(times, Sequence) else (times,)))
        for t in runs:
            if not (math.isfinite(t) and 0.0 < t <= horizon):
                raise CalibrationError(f'{name} row {row}: settling time {t!r} s is outside '
                                       f'(0, {horizon:g}] s, what a {scenario.duration_s:g} s '
                                       'run can show settled')
        items.append(ReferenceItem(f'trial-{row}', scenario,
                                   SettlingTimeObservation(runs, band),
                                   levels=_check_levels(levels, f'{name} row {row}'),
                                   area_scale=float(area_scale)))
    return Reference(name, 'table', tuple(items))


def table_reference_from_csv(path: str | Path, *,
                             scenario: StepScenario = StepScenario(setpoint_m=0.1, duration_s=5.0),
                             band: float = DEFAULT_BAND) -> Reference:
    """A table reference from a CSV shaped like the paper's Table IV (P1..P4,
    ``settling_time_s``), read by :func:`pneu_twin.study.table_csv.read_taguchi_csv`.

    :raises CalibrationError: the table's own one-line error (missing column, level
        outside 1-3, ...), or those of :func:`table_reference`.
    """
    from ..study.table_csv import TableError, read_taguchi_csv
    try:
        table = read_taguchi_csv(path)
    except TableError as error:
        raise CalibrationError(str(error)) from None
    return table_reference(table.design_levels, table.responses, scenario=scenario, band=band,
                           name=str(path))


def run_reference_item(run: Run, label: str = '',
                       resample_period_s: float = DEFAULT_RESAMPLE_PERIOD_S) -> ReferenceItem:
    """A step-response item from one run (a bag, or a simulation standing in for one).

    The run's first change of the total setpoint is the step; the samples from the
    start of the run up to the next change (or the end) are compared, on a grid of
    ``resample_period_s``.  The simulation starts from the run's first positions.

    :raises CalibrationError: a run without a setpoint step or with too few samples.
    """
    label = label or run.source or 'run'
    changes = run.setpoint_changes()
    if len(changes.t_s) == 0:
        raise CalibrationError(f'{label}: no setpoint step to fit')
    t_step, setpoint = float(changes.t_s[0]), float(changes.position_m[0])
    t_end = float(changes.t_s[1]) if len(changes.t_s) > 1 else float(
        min(run.a.t_s[-1], run.b.t_s[-1]))
    t0 = float(max(run.a.t_s[0], run.b.t_s[0]))
    if t_end - t0 < 2 * resample_period_s:
        raise CalibrationError(f'{label}: {t_end - t0:g} s of samples, too few to fit')
    before = run.setpoint.position_m[run.setpoint.t_s < t_step]
    # Without a setpoint before the step the twin held its position: the first total
    # position (noise can read a retracted piston below 0, which no splitter accepts).
    initial_setpoint = float(before[-1]) if len(before) else max(run.position_at('total', t0),
                                                                 0.0)
    # The simulation clock starts at the run's first sample.
    scenario = StepScenario(setpoint_m=setpoint, duration_s=t_end - t0,
                            t_step_s=max(t_step - t0, 0.0), initial_setpoint_m=initial_setpoint)
    grid = np.arange(t0, t_end + 1e-12, resample_period_s)
    observation = TrajectoryObservation(
        grid - t0, np.interp(grid, run.a.t_s, run.a.position_m),
        np.interp(grid, run.b.t_s, run.b.position_m))
    return ReferenceItem(label, scenario, observation,
                         initial_position_m=(float(run.a.position_m[0]),
                                             float(run.b.position_m[0])))


def runs_reference(runs: Sequence[Run], labels: Sequence[str] | None = None, *,
                   name: str = 'runs',
                   resample_period_s: float = DEFAULT_RESAMPLE_PERIOD_S) -> Reference:
    """A step-response reference from runs (see :func:`run_reference_item`)."""
    labels = list(labels) if labels is not None else [r.source or f'run-{i}'
                                                      for i, r in enumerate(runs, start=1)]
    items = tuple(run_reference_item(r, label, resample_period_s) for r, label in zip(runs, labels))
    return Reference(name, 'steps', items)


def bag_reference(paths: Sequence[str | Path],
                  resample_period_s: float = DEFAULT_RESAMPLE_PERIOD_S) -> Reference:
    """A step-response reference from recorded bags (``.mcap`` files or bag folders).

    :raises CalibrationError: a bag that cannot be read (the reader's one-line message).
    """
    from ..bag import BagError, read_run
    runs = []
    for path in paths:
        try:
            runs.append(read_run(path))
        except BagError as error:
            raise CalibrationError(str(error)) from None
    return runs_reference(runs, [Path(p).name for p in paths],
                          name=', '.join(str(p) for p in paths),
                          resample_period_s=resample_period_s)
