"""Physical bounds for the lost values, scaled by the bores of the study, and a verdict.

The same friction and valve values serve every trial of the L9, so a value is judged
against every bore the design uses (Table II levels 1-3 of both cylinders at the
reading's area unit): an upper limit is taken at the smallest bore, a lower limit at
the largest.  The limits are orders of magnitude from published identifications of
industrial cylinders and valve sizing, deliberately generous; a value outside them is
what "implausible" means in ``pneu fidelity``:

- viscous friction f <= 10 N s/m per mm of bore (identifications report roughly
  1-6 N s/m per mm: some 20-100 N s/m for 18-30 mm bores, some 100-500 for 56-90 mm);
- Coulomb friction F_c between 0.5 % and 15 % of the full thrust A_1 (P_s - P_e);
- static friction F_c + F_br at most 25 % of the full thrust, and F_br <= 2 F_c
  (static friction is reported at 1.1-3 times the kinetic);
- valve capacity: the free piston speed rho_0 C R T / A_1 (supply air filling the
  cap side through the fully open valve) between 0.02 and 10 m/s (a 1/2" valve on an
  18 mm bore, or an M5 valve on a 90 mm one, lies outside);
- valve dead zone at most 1 V of the 5 V half range (spool overlap of 0-20 %);
- the seal force k_p (P_s - P_e) at most 10 % of the full thrust.

The controller gain and the initial pressures are design and test choices without a
physical bound.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..model.params import PlantParams
from .sizes import sized_params
from .fidelity_readings import DEAD_ZONE_FIELD

VISCOUS_PER_BORE_N_S_M_PER_M = 1.0e4     # 10 N s/m per mm of bore
COULOMB_FRACTION = (0.005, 0.15)         # of the full thrust
STATIC_FRACTION_MAX = 0.25               # (F_c + F_br) / full thrust
BREAKAWAY_PER_COULOMB_MAX = 2.0          # F_br / F_c
FREE_SPEED_M_S = (0.02, 10.0)
DEAD_ZONE_MAX_V = 1.0
SEAL_FRACTION_MAX = 0.1
# A fitted value this close to a bound (fraction of the range) is reported as "at the bound".
AT_BOUND_FRACTION = 0.01


@dataclass(frozen=True)
class DesignBores:
    """The extreme cylinder sizes of the study at one area unit.

    :param area_min_m2: smallest cap area A_1 [m^2] of any level of either cylinder.
    :param area_max_m2: largest cap area [m^2].
    :param thrust_min_n: smallest full thrust A_1 (P_s - P_e) [N].
    :param thrust_max_n: largest full thrust [N].
    """

    area_min_m2: float
    area_max_m2: float
    thrust_min_n: float
    thrust_max_n: float

    @property
    def bore_min_m(self) -> float:
        return math.sqrt(4.0 * self.area_min_m2 / math.pi)

    @property
    def bore_max_m(self) -> float:
        return math.sqrt(4.0 * self.area_max_m2 / math.pi)


def design_bores(base: PlantParams, area_scale: float) -> DesignBores:
    """The smallest and largest cylinder of the L9 (levels 1 and 3) at ``area_scale``.

    :param base: parameters whose pressures are used.
    :param area_scale: Table II areas in units of 1e-4 m^2 x area_scale.
    """
    small = sized_params(base, (1, 1, 1, 1))
    large = sized_params(base, (3, 3, 3, 3))
    dp = min(c.supply_pressure_pa - c.exhaust_pressure_pa for c in (base.cylinder_a,
                                                                    base.cylinder_b))
    a_min = area_scale * min(small.cylinder_a.area_cap_m2, small.cylinder_b.area_cap_m2)
    a_max = area_scale * max(large.cylinder_a.area_cap_m2, large.cylinder_b.area_cap_m2)
    return DesignBores(a_min, a_max, a_min * dp, a_max * dp)


def friction_bounds(bores: DesignBores) -> dict[str, tuple[float, float]]:
    """Fit bounds of the lost friction values for these bores: a box inside the limits of
    the module docs (every point of it passes :func:`judge` but for F_br <= 2 F_c).

    :returns: {dotted name: (low, high)} in N s/m and N.
    """
    coulomb = (COULOMB_FRACTION[0] * bores.thrust_max_n, COULOMB_FRACTION[1] * bores.thrust_min_n)
    # So that any point of the box keeps static friction within its limit: F_br up to
    # the static limit less the largest Coulomb force.  (F_br <= 2 F_c couples the two
    # and is checked on the result, not imposed by the box.)
    breakaway_high = STATIC_FRACTION_MAX * bores.thrust_min_n - coulomb[1]
    return {'friction.viscous_n_s_m': (0.0, VISCOUS_PER_BORE_N_S_M_PER_M * bores.bore_min_m),
            'friction.coulomb_n': coulomb,
            'friction.breakaway_n': (0.0, breakaway_high)}


DEAD_ZONE_BOUNDS_V = (0.0, 1.5)   # searched a little past the plausible 1 V


def free_speed_m_s(params: PlantParams, axis: str, area_m2: float) -> float:
    """rho_0 C R T / A_1 [m/s]: the piston speed of supply-pressure air filling a cap
    side of area ``area_m2`` through the fully open valve of ``axis``."""
    valve = getattr(params, f'cylinder_{axis}').valve
    gas = params.gas
    return (gas.reference_density_kg_m3 * valve.sonic_conductance_m3_s_pa
            * gas.gas_constant_j_kg_k * gas.temperature_k / area_m2)


def violations(params: PlantParams, bores: DesignBores) -> list[tuple[str, str]]:
    """Every limit of the module docs that ``params`` violates for the study's bores.

    :param params: the reading's parameters (friction and valves; sizes are the trials').
    :param bores: the extreme bores of the study at the reading's area unit.
    :returns: (dotted field, e.g. ``cylinder_a.friction.viscous_n_s_m``, the reason) pairs.
    """
    problems: list[tuple[str, str]] = []
    d_min_mm, d_max_mm = 1e3 * bores.bore_min_m, 1e3 * bores.bore_max_m
    for axis in ('a', 'b'):
        name = f'cylinder_{axis}'
        cyl = getattr(params, name)
        fr = cyl.friction
        f_max = VISCOUS_PER_BORE_N_S_M_PER_M * bores.bore_min_m
        if fr.viscous_n_s_m > f_max:
            problems.append((f'{name}.friction.viscous_n_s_m',
                             f'viscous {fr.viscous_n_s_m:.4g} N s/m > {f_max:.0f} (10 N s/m per '
                             f'mm of the {d_min_mm:.0f} mm bore)'))
        lo = COULOMB_FRACTION[0] * bores.thrust_max_n
        hi = COULOMB_FRACTION[1] * bores.thrust_min_n
        if not lo <= fr.coulomb_n <= hi:
            problems.append((f'{name}.friction.coulomb_n',
                             f'Coulomb {fr.coulomb_n:.4g} N outside {lo:.3g}-{hi:.3g} N (0.5-15 % '
                             f'of the {d_max_mm:.0f}/{d_min_mm:.0f} mm thrust)'))
        static = fr.coulomb_n + fr.breakaway_n
        if static > STATIC_FRACTION_MAX * bores.thrust_min_n:
            problems.append((f'{name}.friction.breakaway_n',
                             f'static friction {static:.4g} N > 25 % of the {d_min_mm:.0f} mm '
                             f"bore's {bores.thrust_min_n:.4g} N thrust"))
        if fr.breakaway_n > BREAKAWAY_PER_COULOMB_MAX * fr.coulomb_n:
            problems.append((f'{name}.friction.breakaway_n',
                             f'break-away excess {fr.breakaway_n:.4g} N > 2 x Coulomb '
                             f'{fr.coulomb_n:.4g} N (static > 3x kinetic)'))
        seal = fr.seal_coefficient_m2 * (cyl.supply_pressure_pa - cyl.exhaust_pressure_pa)
        if seal > SEAL_FRACTION_MAX * bores.thrust_min_n:
            problems.append((f'{name}.friction.seal_coefficient_m2',
                             f'seal force {seal:.3g} N > 10 % of the smallest thrust'))
        v_small = free_speed_m_s(params, axis, bores.area_min_m2)
        v_large = free_speed_m_s(params, axis, bores.area_max_m2)
        if v_small > FREE_SPEED_M_S[1]:
            problems.append((f'{name}.valve.sonic_conductance_m3_s_pa',
                             f'valve too large for the {d_min_mm:.0f} mm bore (free speed '
                             f'{v_small:.3g} m/s > {FREE_SPEED_M_S[1]:g})'))
        if v_large < FREE_SPEED_M_S[0]:
            problems.append((f'{name}.valve.sonic_conductance_m3_s_pa',
                             f'valve too small for the {d_max_mm:.0f} mm bore (free speed '
                             f'{v_large:.3g} m/s < {FREE_SPEED_M_S[0]:g})'))
        dead_zone = getattr(cyl.valve, DEAD_ZONE_FIELD, 0.0)
        if dead_zone > DEAD_ZONE_MAX_V:
            problems.append((f'{name}.valve.{DEAD_ZONE_FIELD}',
                             f'valve dead zone {dead_zone:.3g} V > {DEAD_ZONE_MAX_V:g} V'))
    return problems


def judge(params: PlantParams, bores: DesignBores) -> tuple[bool, str]:
    """Whether the values of ``params`` are physically plausible for the study's bores.

    :returns: (plausible, the reasons: every violated limit once, or what was checked).
    """
    problems = violations(params, bores)
    if problems:
        # The two cylinders usually share values: say each problem once.
        return False, '; '.join(dict.fromkeys(reason for _, reason in problems))
    return True, (f'friction and valve within the physical bounds for '
                  f'{1e3 * bores.bore_min_m:.0f}-{1e3 * bores.bore_max_m:.0f} mm bores')
