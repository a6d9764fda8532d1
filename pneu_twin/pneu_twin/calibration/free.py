"""Free parameters of a calibration: dotted names, physical bounds, unit coordinates.

A free parameter is named by a dotted path into :class:`~pneu_twin.model.params.PlantParams`:

- ``cylinder_a.friction.coulomb_n`` (one cylinder), or ``friction.coulomb_n`` (both
  cylinders get the same value; its start is cylinder A's value);
- the same for the valve fields (``valve.sonic_conductance_m3_s_pa``, ...);
- ``control.gain_v_per_m``.

The fit works in unit coordinates ``u`` in [0, 1] across the bounds, linear or
logarithmic (a parameter whose plausible range spans decades, such as a sonic
conductance or a gain, is searched in log space so that every decade gets the same
share of starts and the same finite-difference step).  That is the "x_scale by bounds":
every unit coordinate has the same scale.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from ..model.params import ParameterError, PlantParams


class CalibrationError(ValueError):
    """A calibration that cannot be set up; the message is one line meant for the user."""


@dataclass(frozen=True)
class ParameterSpec:
    """Default physical bounds of one calibratable field.

    :param unit: SI unit of the field.
    :param low: lowest physically plausible value, in ``unit``.
    :param high: highest physically plausible value, in ``unit``.
    :param log: search in log space (needs ``low > 0``).
    :param why: where the bounds come from.
    """

    unit: str
    low: float
    high: float
    log: bool
    why: str


# Bounds are plausibility limits for 25-90 mm bore industrial cylinders with a
# proportional valve, wide on purpose: the data, not the bounds, should decide.
CYLINDER_FIELDS: dict[str, ParameterSpec] = {
    'friction.viscous_n_s_m': ParameterSpec(
        'N s/m', 0.0, 2000.0, False, 'published identifications: 10^1-10^3 N s/m'),
    'friction.coulomb_n': ParameterSpec(
        'N', 0.0, 300.0, False, 'tens to a few hundred N for 25-90 mm bores'),
    'friction.breakaway_n': ParameterSpec(
        'N', 0.0, 500.0, False, 'break-away excess; the paper prints 200 N'),
    'friction.stribeck_velocity_m_s': ParameterSpec(
        'm/s', 1e-3, 1.0, True, 'Stribeck velocities of 1 mm/s to 1 m/s are published'),
    'friction.seal_coefficient_m2': ParameterSpec(
        'm^2', 0.0, 3e-5, False, '0-30 N/MPa; the paper prints 3 (read as N/MPa)'),
    'valve.sonic_conductance_m3_s_pa': ParameterSpec(
        'm^3/(s Pa)', 1e-9, 1e-7, True, '0.1-10 dm^3/(s bar): M5 to 1/2" valves'),
    'valve.critical_pressure_ratio': ParameterSpec(
        '-', 0.1, 0.6, False, 'ISO 6358 b of real valves, 0.1-0.6'),
    'valve.spool_time_constant_s': ParameterSpec(
        's', 0.0, 0.05, False, 'proportional valve spool lags: 0-50 ms'),
    'valve.dead_zone_v': ParameterSpec(
        'V', 0.0, 1.5, False, 'spool overlap: 0-30 % of the 5 V half range'),
}
GLOBAL_FIELDS: dict[str, ParameterSpec] = {
    'control.gain_v_per_m': ParameterSpec(
        'V/m', 1.0, 1e4, True, 'the paper prints "10" without unit: 10 V/m to 10 V/mm'),
}
CYLINDERS = ('cylinder_a', 'cylinder_b')


def allowed_names() -> list[str]:
    """Every name :func:`resolve_free` accepts, in a stable order."""
    names = list(CYLINDER_FIELDS)
    names += [f'{cyl}.{name}' for cyl in CYLINDERS for name in CYLINDER_FIELDS]
    return names + list(GLOBAL_FIELDS)


def spec_of(name: str) -> ParameterSpec:
    """The default bounds of ``name``.

    :raises CalibrationError: an unknown name (the message lists the allowed ones).
    """
    if name in GLOBAL_FIELDS:
        return GLOBAL_FIELDS[name]
    head, _, rest = name.partition('.')
    key = rest if head in CYLINDERS else name
    if key in CYLINDER_FIELDS:
        return CYLINDER_FIELDS[key]
    raise CalibrationError(f'unknown free parameter {name!r} (allowed: '
                           f'{", ".join(allowed_names())})')


def _paths(name: str) -> list[tuple[str, ...]]:
    """Attribute paths in PlantParams that ``name`` sets (two for a shared field)."""
    parts = tuple(name.split('.'))
    if name in GLOBAL_FIELDS or parts[0] in CYLINDERS:
        return [parts]
    return [(cyl, *parts) for cyl in CYLINDERS]


def _get(obj: object, path: Sequence[str]) -> float:
    for attr in path:
        obj = getattr(obj, attr)
    return float(obj)  # type: ignore[arg-type]


def _set(obj: object, path: Sequence[str], value: float) -> object:
    if len(path) == 1:
        return replace(obj, **{path[0]: value})  # type: ignore[type-var]
    return replace(obj, **{path[0]: _set(getattr(obj, path[0]), path[1:], value)})  # type: ignore


@dataclass(frozen=True)
class FreeParameter:
    """One fitted parameter.

    :param name: dotted name (see module docs).
    :param unit: SI unit.
    :param low: lower bound, in ``unit``.
    :param high: upper bound, in ``unit``, > ``low``.
    :param log: unit coordinate is logarithmic in the value.
    :param start: value in the base parameters (cylinder A's for a shared field).
    """

    name: str
    unit: str
    low: float
    high: float
    log: bool
    start: float

    def to_unit(self, value: float) -> float:
        """Value [unit] -> unit coordinate in [0, 1]."""
        if self.log:
            return math.log(value / self.low) / math.log(self.high / self.low)
        return (value - self.low) / (self.high - self.low)

    def from_unit(self, u: float) -> float:
        """Unit coordinate -> value [unit]; ``u`` is clipped to [0, 1]."""
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return self.low * (self.high / self.low) ** u
        return self.low + u * (self.high - self.low)

    def dvalue_du(self, u: float) -> float:
        """d value / d u [unit], to carry Jacobians from unit to physical coordinates."""
        if self.log:
            return self.from_unit(u) * math.log(self.high / self.low)
        return self.high - self.low

    def value_of(self, params: PlantParams) -> float:
        """This parameter's value in ``params`` (cylinder A's for a shared field)."""
        return _get(params, _paths(self.name)[0])


def apply_values(params: PlantParams, free: Sequence[FreeParameter],
                 values: Sequence[float]) -> PlantParams:
    """``params`` with each free parameter set to its value (validated once, at the end).

    :raises ParameterError: a value the model refuses.
    """
    out: object = params
    for parameter, value in zip(free, values, strict=True):
        for path in _paths(parameter.name):
            # Rebuild only the sub-dataclasses; PlantParams validates when rebuilt.
            out = _set(out, path, float(value))
    return out  # type: ignore[return-value]


def parse_bounds(texts: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``NAME=LO:HI`` strings -> {name: (lo, hi)}.

    :raises CalibrationError: malformed text or a non-finite or empty interval.
    """
    out: dict[str, tuple[float, float]] = {}
    for text in texts:
        name, sep, interval = text.partition('=')
        lo_text, sep2, hi_text = interval.partition(':')
        try:
            if not (sep and sep2):
                raise ValueError
            lo, hi = float(lo_text), float(hi_text)
        except ValueError:
            raise CalibrationError(f'bounds {text!r} must read NAME=LO:HI '
                                   '(e.g. friction.coulomb_n=0:300)') from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise CalibrationError(f'bounds {text!r}: need finite LO < HI')
        out[name.strip()] = (lo, hi)
    return out


def resolve_free(names: Sequence[str], base: PlantParams,
                 bounds: Mapping[str, tuple[float, float]] | None = None) -> tuple[FreeParameter, ...]:
    """The free parameters, with default or given bounds, their starts taken from ``base``.

    :param names: dotted names, each once.
    :param base: the parameter set the fit starts from.
    :param bounds: {name: (low, high)} overriding the default bounds.
    :raises CalibrationError: unknown or repeated names, bounds for a parameter that is
        not free, a log-scaled parameter with ``low <= 0``, or bounds that exclude the
        start value.
    """
    bounds = dict(bounds or {})
    if not names:
        raise CalibrationError(f'no free parameter given (allowed: {", ".join(allowed_names())})')
    for name in bounds:
        if name not in names:
            spec_of(name)  # an unknown name says so first
            raise CalibrationError(f'bounds given for {name!r}, which is not free '
                                   f'(free: {", ".join(names)})')
    out = []
    touched: dict[tuple[str, ...], str] = {}
    for name in names:
        spec = spec_of(name)
        for path in _paths(name):
            if path in touched:
                raise CalibrationError(f'free parameters {touched[path]!r} and {name!r} both set '
                                       f'{".".join(path)}')
            touched[path] = name
        low, high = bounds.get(name, (spec.low, spec.high))
        if spec.log and low <= 0.0:
            raise CalibrationError(f'bounds of {name}: {low!r}:{high!r} must be > 0 '
                                   '(searched in log space)')
        start = _get(base, _paths(name)[0])
        if not low <= start <= high:
            raise CalibrationError(f'bounds of {name} [{low:g}, {high:g}] {spec.unit} exclude its '
                                   f'start value {start:g} (from the base parameters)')
        free = FreeParameter(name, spec.unit, float(low), float(high), spec.log, start)
        _check_bounds_physical(base, free)
        out.append(free)
    return tuple(out)


def _check_bounds_physical(base: PlantParams, free: FreeParameter) -> None:
    """Refuse bounds whose ends are impossible parameters before any search runs.

    Each end is tried with every other value at the base's: a search that would
    reach an impossible set only after minutes of runs must fail at once, naming
    the field and its allowed range.
    """
    for end, value in (('low', free.low), ('high', free.high)):
        try:
            apply_values(base, (free,), (value,))
        except ParameterError as error:
            raise CalibrationError(f'bounds of {free.name}: the {end} end {value:g} {free.unit} '
                                   f'is not a physical parameter: {error}') from None
