"""Noise factors of the robust-design study and the outer arrays they are laid on.

A noise file (YAML; a name such as ``default`` is ``presets/noise/NAME.yaml``, kept
apart from the parameter presets) lists each noise factor
with its levels::

    factors:
      load_mass_kg: [2.0, 3.0, 4.0]          # load M_L on B's rod [kg]
      supply_pressure_pa: [5.0e+5, 6.0e+5, 7.0e+5]   # both valves' supply [Pa abs]
      friction_scale: [0.7, 1.0, 1.3]        # x viscous, Coulomb, break-away of A and B [-]
      move_m: [0.05, 0.075, 0.1]             # the step setpoint X [m]

A factor with one level is held at it (no column); a factor left out keeps the base
parameters' value (``move_m``: the paper's 0.1 m).  The varied factors take the
columns of the outer array in file order.  A 2-level array (L4, L8) uses the first
and the last listed level of each factor; a 3-level array (L9) needs exactly three.
The arrays are pyDOE3's (``L4(2^3)``, ``L8(2^7)``, ``L9(3^4)``), levels numbered
from 1 here.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from ..model.params import PRESET_DIR, PlantParams

NOISE_FACTORS: dict[str, str] = {
    'load_mass_kg': 'load mass M_L [kg]',
    'supply_pressure_pa': 'supply pressure of both cylinders [Pa abs]',
    'friction_scale': 'scale of viscous, Coulomb and break-away friction of A and B [-]',
    'move_m': 'step setpoint X, from 0 [m]',
}
"""Allowed noise factors and what each changes."""

_RANGES: dict[str, tuple[float, float]] = {
    # open-closed ranges (low, high]; the parameter validation checks the rest
    'load_mass_kg': (0.0, 1e4), 'supply_pressure_pa': (0.0, 1e8),
    'friction_scale': (0.0, 10.0), 'move_m': (0.0, 10.0),
}

DEFAULT_MOVE_M = 0.1
"""The step when ``move_m`` is not a noise factor: the paper's 0 -> 100 mm."""

OUTER_ARRAYS: dict[str, tuple[str, int, int]] = {
    'L4': ('L4(2^3)', 2, 3), 'L8': ('L8(2^7)', 2, 7), 'L9': ('L9(3^4)', 3, 4)}
"""Outer array name -> (pyDOE3 name, levels per factor, columns)."""

DEFAULT_NOISE = 'default'
NOISE_DIR = PRESET_DIR / 'noise'


class NoiseError(ValueError):
    """A noise file or outer array that cannot be used; one line naming the field."""


@dataclass(frozen=True)
class NoiseFactor:
    """One noise factor and its levels (in the factor's unit, see :data:`NOISE_FACTORS`)."""

    name: str
    levels: tuple[float, ...]


@dataclass(frozen=True)
class NoiseSpec:
    """The noise factors of a study, in file order.

    :param factors: every factor named in the file (held ones have one level).
    :param source: the file they came from.
    """

    factors: tuple[NoiseFactor, ...]
    source: str

    @property
    def varied(self) -> tuple[NoiseFactor, ...]:
        return tuple(f for f in self.factors if len(f.levels) > 1)


@dataclass(frozen=True)
class OuterCondition:
    """One run of the outer array: a value for every noise factor.

    :param run: 1-based row of the outer array.
    :param levels: level (1-based) of each varied factor, in :attr:`NoiseSpec.varied` order.
    :param values: value of every factor (varied, held, and ``move_m`` always).
    """

    run: int
    levels: tuple[int, ...]
    values: Mapping[str, float]

    @property
    def move_m(self) -> float:
        return self.values['move_m']

    def to_dict(self) -> dict[str, Any]:
        return {'run': self.run, 'levels': list(self.levels), **dict(self.values)}


def _number(text_path: str, name: str, index: int, value: Any) -> float:
    low, high = _RANGES[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise NoiseError(f'{text_path}: {name} level {index} = {value!r} must be a finite number')
    if not low < value <= high:
        raise NoiseError(f'{text_path}: {name} level {index} = {value!r} is outside the allowed '
                         f'range ({low:g}, {high:g}]')
    return float(value)


def load_noise(source: str | Path = DEFAULT_NOISE) -> NoiseSpec:
    """Read a noise file: a preset name (``default``: ``presets/noise/default.yaml``) or a path.

    :raises NoiseError: missing or unreadable file, unknown factor, bad level.
    """
    path = Path(source)
    if not path.suffix and not path.exists():
        path = NOISE_DIR / f'{source}.yaml'
        if not path.is_file():
            names = ', '.join(sorted(p.stem for p in NOISE_DIR.glob('*.yaml')))
            raise NoiseError(f'--noise {source}: no such noise file or preset (presets: {names})')
    where = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
        reason = ' '.join(str(error).split())
        raise NoiseError(f'--noise {source}: cannot read a noise file: {reason}') from None
    if not isinstance(data, dict) or not isinstance(data.get('factors'), dict) \
            or set(data) - {'factors'}:
        raise NoiseError(f'{where}: a noise file is a mapping with one key, factors: '
                         '{name: [levels]}')
    factors = []
    for name, levels in data['factors'].items():
        if name not in NOISE_FACTORS:
            raise NoiseError(f'{where}: unknown noise factor {name!r} (allowed: '
                             f'{", ".join(NOISE_FACTORS)})')
        if not isinstance(levels, list) or not levels:
            raise NoiseError(f'{where}: {name} must be a list of 1 to 3 levels, got {levels!r}')
        if len(levels) > 3:
            raise NoiseError(f'{where}: {name} has {len(levels)} levels; allowed 1 to 3')
        values = tuple(_number(where, name, i, v) for i, v in enumerate(levels, start=1))
        if len(set(values)) != len(values):
            raise NoiseError(f'{where}: {name} lists a level twice: {list(values)}')
        factors.append(NoiseFactor(name, values))
    spec = NoiseSpec(tuple(factors), where)
    if not spec.varied:
        raise NoiseError(f'{where}: no factor has two or more levels: nothing to vary')
    return spec


def outer_array(name: str) -> "Any":
    """An outer array from pyDOE3, levels numbered from 1.

    :param name: ``L4``, ``L8`` or ``L9``.
    :returns: int array (runs, columns).
    """
    import numpy as np
    import pyDOE3

    if name not in OUTER_ARRAYS:
        raise NoiseError(f'--outer {name!r} must be one of {", ".join(OUTER_ARRAYS)}')
    return np.array(pyDOE3.get_orthogonal_array(OUTER_ARRAYS[name][0]), dtype=int) + 1


def outer_conditions(spec: NoiseSpec, array: str) -> list[OuterCondition]:
    """Every run of the outer array ``array`` with the factors of ``spec``.

    :raises NoiseError: more varied factors than columns, or the wrong level count.
    """
    _, level_count, columns = OUTER_ARRAYS.get(array, (None, 0, 0))
    if level_count == 0:
        raise NoiseError(f'--outer {array!r} must be one of {", ".join(OUTER_ARRAYS)}')
    varied = spec.varied
    if len(varied) > columns:
        raise NoiseError(f'--outer {array} holds at most {columns} noise factors; '
                         f'{spec.source} varies {len(varied)} ({", ".join(f.name for f in varied)})'
                         ': use a larger array or hold a factor at one level')
    used: dict[str, tuple[float, ...]] = {}
    for factor in varied:
        if level_count == 2:
            used[factor.name] = (factor.levels[0], factor.levels[-1])
        elif len(factor.levels) != level_count:
            raise NoiseError(f'--outer {array} needs {level_count} levels per factor; '
                             f'{spec.source}: {factor.name} has {len(factor.levels)}')
        else:
            used[factor.name] = factor.levels
    held = {f.name: f.levels[0] for f in spec.factors if len(f.levels) == 1}
    conditions = []
    for run, row in enumerate(outer_array(array), start=1):
        levels = tuple(int(level) for level in row[:len(varied)])
        chosen = {f.name: used[f.name][level - 1] for f, level in zip(varied, levels)}
        # file order, then the move when the file does not name it
        values = {f.name: chosen.get(f.name, held.get(f.name)) for f in spec.factors}
        values.setdefault('move_m', DEFAULT_MOVE_M)
        conditions.append(OuterCondition(run, levels, values))
    return conditions


def _scaled_friction(cylinder, scale: float):
    f = cylinder.friction
    return replace(cylinder, friction=replace(
        f, viscous_n_s_m=f.viscous_n_s_m * scale, coulomb_n=f.coulomb_n * scale,
        breakaway_n=f.breakaway_n * scale))


def apply_noise(params: PlantParams, condition: OuterCondition) -> PlantParams:
    """``params`` under a noise condition (the move is the run's setpoint, not a parameter).

    :raises ParameterError: the noisy set is impossible (e.g. supply below exhaust).
    """
    values = condition.values
    a, b = params.cylinder_a, params.cylinder_b
    if 'supply_pressure_pa' in values:
        a = replace(a, supply_pressure_pa=values['supply_pressure_pa'])
        b = replace(b, supply_pressure_pa=values['supply_pressure_pa'])
    if 'friction_scale' in values:
        a, b = _scaled_friction(a, values['friction_scale']), _scaled_friction(b, values['friction_scale'])
    load = values.get('load_mass_kg', params.load_mass_kg)
    return replace(params, cylinder_a=a, cylinder_b=b, load_mass_kg=load)


def describe(spec: NoiseSpec, conditions: Sequence[OuterCondition]) -> list[str]:
    """One line per noise factor: what it changes and the levels used."""
    lines = []
    for factor in spec.factors:
        used = sorted({c.values[factor.name] for c in conditions})
        what = 'held' if len(factor.levels) == 1 else 'levels'
        lines.append(f'{factor.name} ({NOISE_FACTORS[factor.name]}): {what} '
                     + ', '.join(f'{v:g}' for v in used))
    return lines
