"""Frozen results of a calibration, with strict-JSON ``to_dict``/``to_json``."""
from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..model.params import PlantParams


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


@dataclass(frozen=True)
class ParameterEstimate:
    """One fitted parameter.

    :param name: dotted name.
    :param unit: SI unit.
    :param start: value before the fit.
    :param value: fitted value.
    :param low: lower bound.
    :param high: upper bound.
    :param std_error: approximate standard error from ``(J^T J)^-1 s^2`` [unit]; None
        when not meaningful (singular ``J^T J``, no residual degrees of freedom).
    :param profile_interval: (low, high) of the profile grid values whose sum of
        squares is within one residual variance ``s^2`` of the best (an approximate
        1-sigma interval with the others held at the fit) [unit].
    :param determined: False when the data cannot determine it.
    :param reason: why not (empty when determined).
    :param profile_bracket: (low, high) of the profile grid values next outside
        ``profile_interval`` (the interval's true ends lie between the two; a bound
        where the interval reaches it) [unit].
    """

    name: str
    unit: str
    start: float
    value: float
    low: float
    high: float
    std_error: float | None
    profile_interval: tuple[float, float] | None
    determined: bool
    reason: str = ''
    profile_bracket: tuple[float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        return {'name': self.name, 'unit': self.unit, 'start': self.start, 'value': self.value,
                'bounds': [self.low, self.high], 'std_error': _finite(self.std_error),
                'profile_interval': None if self.profile_interval is None
                else list(self.profile_interval),
                'profile_bracket': None if self.profile_bracket is None
                else list(self.profile_bracket),
                'determined': self.determined, 'reason': self.reason}

    def profile_text(self) -> str:
        """The profile interval in words, with the grid values next outside it: an
        interval of the answer alone says only that the grid is too coarse to show it."""
        if self.profile_interval is None:
            return ''
        (lo, hi), out = self.profile_interval, self.profile_bracket
        inside = '' if out is None else f' (its ends inside [{out[0]:.4g}, {out[1]:.4g}])'
        if lo == hi and out is not None:
            return (f'profile narrower than its grid: within one s^2 of the best only at '
                    f'{lo:.4g}{inside}')
        return f'profile [{lo:.4g}, {hi:.4g}]{inside}'

    def describe(self) -> str:
        """One line: value, standard error, profile interval and whether it is determined."""
        std = f' +- {self.std_error:.3g}' if self.std_error is not None else ''
        interval = self.profile_text() and f'  {self.profile_text()}'
        flag = '' if self.determined else f'  UNDETERMINED: {self.reason}'
        return (f'{self.name} = {self.value:.5g}{std} {self.unit} (start {self.start:.5g})'
                f'{interval}{flag}')


@dataclass(frozen=True)
class ItemResidual:
    """How far the fitted twin is from one reference item.

    :param label: the item.
    :param rms: RMS of its residuals [reference unit].
    :param residuals: its residuals when there are few (a table row), else empty.
    :param figures: observed / simulated headline figures.
    """

    label: str
    rms: float
    residuals: tuple[float, ...]
    figures: dict[str, float | None]

    def to_dict(self) -> dict[str, Any]:
        return {'label': self.label, 'rms': self.rms, 'residuals': list(self.residuals),
                **{k: _finite(v) for k, v in self.figures.items()}}


@dataclass(frozen=True)
class Profile:
    """RMS error along one parameter, the others held at the fitted values (a slice,
    not re-optimised).

    :param name: the parameter.
    :param values: grid values [unit].
    :param rms: RMS error at each [reference unit].
    """

    name: str
    values: tuple[float, ...]
    rms: tuple[float, ...]

    def to_dict(self) -> dict[str, Any]:
        return {'name': self.name, 'values': list(self.values), 'rms': list(self.rms)}


@dataclass(frozen=True)
class StartResult:
    """One local fit.

    :param start: start values [units].
    :param start_rms: RMS there.
    :param end: where ``least_squares`` stopped [units].
    :param end_rms: RMS there.
    :param evaluations: residual evaluations it used.
    """

    start: tuple[float, ...]
    start_rms: float
    end: tuple[float, ...]
    end_rms: float
    evaluations: int

    def to_dict(self) -> dict[str, Any]:
        return {'start': list(self.start), 'start_rms': self.start_rms, 'end': list(self.end),
                'end_rms': self.end_rms, 'evaluations': self.evaluations}


@dataclass(frozen=True)
class Stage:
    """Where a fit's simulations and time went: one stage (``starts``, ``local``,
    ``profiles``, ``summary``; a stage repeated, as a polish after a profile, adds up).

    :param name: the stage.
    :param simulations: closed-loop runs it simulated.
    :param wall_time_s: its wall time [s].
    :param cpu_time_s: CPU time of this process and of the simulation pool's workers
        in it [s] (over ``wall_time_s``: how many cores it kept busy).
    """

    name: str
    simulations: int
    wall_time_s: float
    cpu_time_s: float = 0.0


class StageClock:
    """Times the stages of one fit, run one after another (:class:`Stage`)."""

    def __init__(self, cpu_time_s: Callable[[], float] = time.process_time) -> None:
        """:param cpu_time_s: the CPU clock [s] the stages are charged by."""
        self._cpu = cpu_time_s
        self._order: list[str] = []
        self._figures: dict[str, list[float]] = {}
        self._open: tuple[str, int, float, float] | None = None

    def start(self, name: str, simulations: int) -> None:
        """End the open stage (at ``simulations`` runs so far) and open ``name``."""
        self._close(simulations)
        self._open = (name, simulations, time.perf_counter(), self._cpu())

    def _close(self, simulations: int) -> None:
        if self._open is None:
            return
        name, at, began, cpu_began = self._open
        if name not in self._figures:
            self._order.append(name)
            self._figures[name] = [0, 0.0, 0.0]
        self._figures[name][0] += simulations - at
        self._figures[name][1] += time.perf_counter() - began
        self._figures[name][2] += self._cpu() - cpu_began
        self._open = None

    def finish(self, simulations: int) -> tuple[Stage, ...]:
        """End the open stage; every stage's figures, in the order they first ran."""
        self._close(simulations)
        return tuple(Stage(name, int(f[0]), f[1], f[2])
                     for name, f in ((name, self._figures[name]) for name in self._order))


@dataclass(frozen=True)
class CalibrationResult:
    """Everything a calibration found.

    :param reference: the reference's name.
    :param kind: ``table`` or ``steps``.
    :param unit: residual unit (``s`` or ``m``).
    :param parameters: the fitted parameters.
    :param rms: RMS of all residuals at the fit [unit].
    :param start_rms: RMS at the base parameters [unit].
    :param items: per-item residuals.
    :param residual_count: number of residuals m.
    :param residual_variance: ``s^2 = SSR / (m - n)`` [unit^2]; None when m <= n.
    :param jtj_condition: condition number of ``J^T J`` in unit coordinates (inf if singular).
    :param starts: the local fits.
    :param profiles: one per parameter.
    :param simulations: closed-loop runs simulated.
    :param wall_time_s: wall time of the whole calibration [s].
    :param fitted_params: the base parameters with the fitted values.
    :param stages: the simulations and wall time of each stage of the fit (a
        benchmark's figures; not part of :meth:`to_dict`, which stays the answer).
    """

    reference: str
    kind: str
    unit: str
    parameters: tuple[ParameterEstimate, ...]
    rms: float
    start_rms: float
    items: tuple[ItemResidual, ...]
    residual_count: int
    residual_variance: float | None
    jtj_condition: float
    starts: tuple[StartResult, ...]
    profiles: tuple[Profile, ...]
    simulations: int
    wall_time_s: float
    fitted_params: PlantParams
    stages: tuple[Stage, ...] = ()

    @property
    def undetermined(self) -> list[str]:
        """Names of the parameters the data cannot determine."""
        return [p.name for p in self.parameters if not p.determined]

    def to_dict(self) -> dict[str, Any]:
        return {'reference': self.reference, 'kind': self.kind, 'unit': self.unit,
                'rms': self.rms, 'start_rms': self.start_rms,
                'parameters': [p.to_dict() for p in self.parameters],
                'undetermined': self.undetermined,
                'items': [i.to_dict() for i in self.items],
                'residual_count': self.residual_count,
                'residual_variance': _finite(self.residual_variance),
                'jtj_condition': _finite(self.jtj_condition),
                'starts': [s.to_dict() for s in self.starts],
                'profiles': [p.to_dict() for p in self.profiles],
                'simulations': self.simulations, 'wall_time_s': self.wall_time_s}

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)
