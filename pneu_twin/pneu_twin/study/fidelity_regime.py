"""Regime map: sign and size of the P1 effect over valve capacity and viscous friction.

The P1 effect is the L9's mean settling time of X at P1 level 3 minus level 1 [s]
(not settled counts as the run's duration); negative means "a larger cylinder A is
faster", as the paper finds (Table IV: 1.37 - 2.50 = -1.13 s).

Axes: the valve capacity as the product C x K_p (sonic conductance times P gain),
varied by scaling C on both valves by ``capacity_factor`` (below valve saturation only
the product enters the P law's flow; scaling C keeps the error at which the valve
saturates), and the viscous friction f on both cylinders.  Coulomb and break-away
are held at fixed fractions of the smallest full thrust of the area unit
(:data:`COULOMB_FRACTION_OF_THRUST`, :data:`BREAKAWAY_FRACTION_OF_THRUST`), so the map
does not depend on any fit.  Everything else is the paper preset.  One batch per area
unit.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.closed_loop import simulate_batch
from ..model.params import PlantParams, load_params
from .sizes import paper_trials
from .fidelity_metrics import settling_time_s
from .fidelity_plausibility import design_bores
from .fidelity_readings import BASE_PRESET, set_parameter
from .fidelity_runner import reading_reference
from ..calibration.residuals import item_params

CAPACITY_FACTORS = (0.1, 0.3, 1.0, 3.0, 10.0)
VISCOUS_N_S_M = (30.0, 100.0, 300.0, 1000.0, 3000.0)
COULOMB_FRACTION_OF_THRUST = 0.03
BREAKAWAY_FRACTION_OF_THRUST = 0.03
AREA_SCALES = (1.0, 0.1)


@dataclass(frozen=True)
class RegimeMap:
    """The P1 effect on a grid, for one area unit.

    :param area_unit_m2: Table II area unit [m^2].
    :param capacity_v_m2_s_pa: C x K_p at each capacity factor [m^3/(s Pa) x V/m].
    :param capacity_factors: factors on the paper's C.
    :param viscous_n_s_m: viscous friction values [N s/m].
    :param coulomb_n: Coulomb force used [N]; :param breakaway_n: break-away used [N].
    :param p1_effect_s: [capacity][viscous] mean settling at P1=3 minus P1=1 [s].
    :param unsettled: [capacity][viscous] trials (of 9) not settled.
    """

    area_unit_m2: float
    capacity_v_m2_s_pa: tuple[float, ...]
    capacity_factors: tuple[float, ...]
    viscous_n_s_m: tuple[float, ...]
    coulomb_n: float
    breakaway_n: float
    p1_effect_s: tuple[tuple[float, ...], ...]
    unsettled: tuple[tuple[int, ...], ...]

    def to_dict(self) -> dict[str, Any]:
        return {'area_unit_m2': self.area_unit_m2,
                'capacity_c_times_gain': list(self.capacity_v_m2_s_pa),
                'capacity_factors': list(self.capacity_factors),
                'viscous_n_s_m': list(self.viscous_n_s_m),
                'coulomb_n': self.coulomb_n, 'breakaway_n': self.breakaway_n,
                'p1_effect_s': [list(row) for row in self.p1_effect_s],
                'unsettled': [list(row) for row in self.unsettled],
                'larger_a_faster': [[bool(e < 0) for e in row] for row in self.p1_effect_s]}


def p1_effect_s(times: Sequence[float | None], duration_s: float) -> float:
    """Mean settling at P1 level 3 minus level 1 over the L9 [s] (None = duration)."""
    y = np.array([duration_s if t is None else t for t in times])
    p1 = np.array([levels[0] for levels in paper_trials()])
    return float(y[p1 == 3].mean() - y[p1 == 1].mean())


def regime_map(area_scale: float, base: PlantParams | None = None,
               capacity_factors: Sequence[float] = CAPACITY_FACTORS,
               viscous_n_s_m: Sequence[float] = VISCOUS_N_S_M) -> RegimeMap:
    """The P1 effect over (capacity factor, viscous friction) at one area unit.

    :param area_scale: Table II areas x 1e-4 m^2 x area_scale.
    :param base: parameters to vary (default: the values as read, ``paper-as-read``).
    """
    base = base if base is not None else load_params(BASE_PRESET)
    thrust = design_bores(base, area_scale).thrust_min_n
    coulomb = COULOMB_FRACTION_OF_THRUST * thrust
    breakaway = BREAKAWAY_FRACTION_OF_THRUST * thrust
    base = set_parameter(set_parameter(base, 'friction.coulomb_n', coulomb),
                         'friction.breakaway_n', breakaway)
    c0 = base.cylinder_a.valve.sonic_conductance_m3_s_pa
    reference = reading_reference(area_scale)
    sets = []
    for factor in capacity_factors:
        for f in viscous_n_s_m:
            point = set_parameter(set_parameter(base, 'valve.sonic_conductance_m3_s_pa',
                                                c0 * factor), 'friction.viscous_n_s_m', f)
            sets += [item_params(point, item) for item in reference.items]
    results = simulate_batch(sets, reference.items[0].scenario)
    n = len(reference.items)
    effects, unsettled = [], []
    k = 0
    for _ in capacity_factors:
        row_e, row_u = [], []
        for _ in viscous_n_s_m:
            times = [settling_time_s(r) for r in results[k:k + n]]
            row_e.append(p1_effect_s(times, results[k].scenario.duration_s))
            row_u.append(sum(t is None for t in times))
            k += n
        effects.append(tuple(row_e))
        unsettled.append(tuple(row_u))
    gain = base.control.gain_v_per_m
    return RegimeMap(1e-4 * area_scale, tuple(c0 * fac * gain for fac in capacity_factors),
                     tuple(capacity_factors), tuple(viscous_n_s_m), coulomb, breakaway,
                     tuple(effects), tuple(unsettled))


def regime_maps() -> list[RegimeMap]:
    """The map at both area units."""
    return [regime_map(scale) for scale in AREA_SCALES]
