"""Readings of the paper: named, documented mappings of its damaged or missing values.

The paper's OCR lost the exponent of the areas (Table II) and of the sonic
conductance C (Table I), the unit of the controller gain, the viscous and Coulomb
friction, and it prints a seal term and a two-term valve law that can be read two
ways (``shared/reference/paper-model.md``).  A :class:`Reading` is one way of reading
those values, written as parameter changes on top of a base parameter set (the
``paper`` preset):

- ``area_scale``: Table II's areas are ``value x 1e-4 m^2`` (scale 1) or ``x 1e-5``
  (scale 0.1); applied to every L9 trial after its sizes are set;
- ``changes``: dotted parameter paths and their values (``valve.*`` and
  ``friction.*`` set both cylinders);
- ``fit``: whether the lost continuous values (viscous, Coulomb, break-away; and the
  dead zone where the reading has one) are fitted to Table IV inside the physical
  bounds of the reading's bores (:mod:`.fidelity_plausibility`);
- ``preset``: a reading that is a preset as it stands (``paper``, ``paper-as-read``,
  ``paper-fit``),
  evaluated without a fit;
- ``not_evaluated``: why a reading cannot be run (a model option it needs).

Every mapping here is a pure parameter mapping; a reading that needs new equations
is listed with the reason instead of being approximated.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from ..model.params import PlantParams, ValveParams, load_params

CYLINDERS = ('cylinder_a', 'cylinder_b')
# The printed "1.462 x 10^?" of C, with each candidate exponent [m^3/(s Pa)].
SONIC_MANTISSA = 1.462
# The printed "gain 10" in each candidate unit, as V per m of error.  "normalised":
# the gain acts on the normalised spool opening, x_r = 10 * e [1/m], i.e. 5 V per
# unit opening * 10 = 50 V/m.
GAIN_READINGS_V_PER_M = {'v-per-m': 10.0, 'v-per-cm': 1000.0, 'v-per-mm': 10000.0,
                         'normalised': 50.0}
DEAD_ZONE_FIELD = 'dead_zone_v'
# The values as read: every reading is a set of changes on it (its results do not move
# when the default preset does).
BASE_PRESET = 'paper-as-read'


class ReadingError(ValueError):
    """An unknown reading name; the message lists the known ones."""


def model_has_dead_zone() -> bool:
    """Whether the model offers ``valve.dead_zone_v`` (the friction branch adds it)."""
    return DEAD_ZONE_FIELD in {f.name for f in dataclasses.fields(ValveParams)}


def _set(obj: Any, path: Sequence[str], value: Any) -> Any:
    if len(path) == 1:
        return replace(obj, **{path[0]: value})
    return replace(obj, **{path[0]: _set(getattr(obj, path[0]), path[1:], value)})


def set_parameter(params: PlantParams, name: str, value: Any) -> PlantParams:
    """``params`` with one dotted parameter set; ``valve.*`` and ``friction.*`` without a
    cylinder set both cylinders (validated when the result is rebuilt).

    :param params: the parameter set.
    :param name: dotted path, e.g. ``valve.sonic_conductance_m3_s_pa``, ``control.gain_v_per_m``.
    :param value: the new value, in the field's SI unit.
    """
    parts = tuple(name.split('.'))
    if parts[0] in ('valve', 'friction'):
        for cylinder in CYLINDERS:
            params = _set(params, (cylinder, *parts), value)
        return params
    return _set(params, parts, value)


@dataclass(frozen=True)
class Reading:
    """One reading of the paper's damaged values (module docs).

    :param name: the name ``pneu fidelity --reading`` takes.
    :param summary: what the reading says, in one line.
    :param area_scale: Table II areas in units of ``1e-4 m^2 x area_scale`` (1 or 0.1).
    :param changes: dotted parameter -> value [SI], applied to the base.
    :param fit: fit the lost friction values to Table IV.
    :param fit_dead_zone: also fit the valve dead zone [V].
    :param preset: evaluate this preset as it stands (no changes, no fit).
    :param not_evaluated: the reason a reading cannot be run, or empty.
    """

    name: str
    summary: str
    area_scale: float = 1.0
    changes: tuple[tuple[str, Any], ...] = ()
    fit: bool = True
    fit_dead_zone: bool = False
    preset: str | None = None
    not_evaluated: str = ''

    def base(self, paper: PlantParams | None = None) -> PlantParams:
        """The reading's base parameters (before sizing and fitting)."""
        if self.preset is not None:
            return load_params(self.preset)
        params = paper if paper is not None else load_params(BASE_PRESET)
        for name, value in self.changes:
            params = set_parameter(params, name, value)
        return replace(params, name=self.name)

    def describe_changes(self) -> dict[str, Any]:
        """The mapping as data (for the JSON's ``params``)."""
        out: dict[str, Any] = {'area_unit_m2': 1e-4 * self.area_scale}
        out.update(dict(self.changes))
        return out


TWO_TERM_REASON = (
    'needs model option valve.flow_law = two-term (new equations, not a parameter '
    'mapping), and as printed it is not well-posed: eqs. (11)-(14) multiply both the '
    'supply and the exhaust term of every chamber by the spool opening x_r, so each '
    'chamber is connected to supply and exhaust at once; for x_r > 0 the pressure goes to '
    'a stable divider value, for x_r < 0 the same equilibrium is unstable and the pressure '
    'runs past P_s (see `stability` in the JSON); clipping it to [P_e, P_s] would be a '
    'new model, not the paper')


def _variants(area_scale: float, tag: str) -> list[Reading]:
    """The one-at-a-time alternatives around the base reading of one area unit."""
    unit = f'1e-{4 if area_scale == 1.0 else 5} m^2'
    out = [Reading(f'area-{tag}', f'Table II areas x {unit}; everything else as the paper '
                                  'preset reads it', area_scale)]
    for exponent in (9, 7):
        out.append(Reading(
            f'area-{tag}+c-1e-{exponent}',
            f'areas x {unit}; C = {SONIC_MANTISSA} x 1e-{exponent} m^3/(s Pa)', area_scale,
            (('valve.sonic_conductance_m3_s_pa', SONIC_MANTISSA * 10.0 ** -exponent),)))
    for unit_name in ('v-per-cm', 'v-per-mm', 'normalised'):
        gain = GAIN_READINGS_V_PER_M[unit_name]
        out.append(Reading(f'area-{tag}+gain-{unit_name}',
                           f'areas x {unit}; gain "10" read as {unit_name} = {gain:g} V/m',
                           area_scale, (('control.gain_v_per_m', gain),)))
    out.append(Reading(f'area-{tag}+seal-dissipative',
                       f'areas x {unit}; seal force k_p |P1 - P2| sgn(v), opposing motion',
                       area_scale, (('options.seal_term', 'dissipative'),)))
    dead_zone = Reading(f'area-{tag}+dead-zone',
                        f'areas x {unit}; proportional valve with a fitted dead zone (the '
                        "paper's introduction names it)", area_scale, fit_dead_zone=True)
    if not model_has_dead_zone():
        dead_zone = replace(dead_zone, not_evaluated='needs model option valve.dead_zone_v '
                                                     '(not in this model)')
    out.append(dead_zone)
    for label, pressure in (('supply', 6.0e5), ('mid', 3.5e5)):
        out.append(Reading(f'area-{tag}+initial-{label}',
                           f'areas x {unit}; all chambers start at {pressure / 1e5:g} bar '
                           f'({label})', area_scale, (('initial.pressure_pa', pressure),)))
    return out


def all_readings() -> list[Reading]:
    """Every reading of the full study, in report order."""
    return [
        Reading('paper', 'the paper preset as it stands: the most plausible reading found '
                         '(no fit)', fit=False, preset='paper'),
        Reading('paper-as-read', 'the paper-as-read preset as it stands: the values as read, '
                                 'the base of the other readings (no fit)', fit=False,
                preset='paper-as-read'),
        Reading('paper-fit', 'the paper-fit preset as it stands: the closest reproduction of '
                             'Table IV found (no fit)', fit=False, preset='paper-fit'),
        *_variants(1.0, '1e-4'),
        Reading('area-1e-4+seal-dissipative+rod-atmosphere',
                'areas x 1e-4 m^2; dissipative seal; the atmosphere acts on the rod '
                'cross-section (absolute chamber pressures balanced at rest): the paper preset\'s '
                'reading', 1.0, (('options.seal_term', 'dissipative'),
                                 ('options.rod_atmospheric_force', True))),
        *_variants(0.1, '1e-5'),
        Reading('two-term', 'the printed two-term form of eqs. (11)-(14)', fit=False,
                not_evaluated=TWO_TERM_REASON),
    ]


def reading_names() -> list[str]:
    return [r.name for r in all_readings()]


def select_readings(names: Sequence[str] | None) -> list[Reading]:
    """The named readings (all of them for ``None`` or an empty list), in the given order.

    :raises ReadingError: an unknown or repeated name.
    """
    readings = {r.name: r for r in all_readings()}
    if not names:
        return list(readings.values())
    seen: set[str] = set()
    out = []
    for name in names:
        if name not in readings:
            raise ReadingError(f'--reading {name!r} is not a known reading (known: '
                               f'{", ".join(readings)})')
        if name in seen:
            raise ReadingError(f'--reading {name!r} is given twice')
        seen.add(name)
        out.append(readings[name])
    return out


AREA_SCALES = (1.0, 0.1)   # Table II areas x 1e-4 m^2 or x 1e-5 m^2


def area_scale_of(params: PlantParams) -> float:
    """The area unit a preset's sizes imply: 1 when its cap areas are Table II levels in
    1e-4 m^2 (as ``study/data/l9_levels.yaml`` stores them), 0.1 when in 1e-5 m^2.

    :raises ReadingError: areas that are no Table II level at either unit.
    """
    from .sizes import sized_params
    levels = [sized_params(params, (lv, 1, lv, 1)) for lv in (1, 2, 3)]
    for scale in AREA_SCALES:
        if all(any(math.isclose(getattr(params, cyl).area_cap_m2,
                                scale * getattr(sized, cyl).area_cap_m2, rel_tol=1e-9)
                   for sized in levels) for cyl in CYLINDERS):
            return scale
    raise ReadingError(f'preset {params.name!r}: cap areas {params.cylinder_a.area_cap_m2:g}, '
                       f'{params.cylinder_b.area_cap_m2:g} m^2 are no Table II level at '
                       '1e-4 or 1e-5 m^2')
