"""Why the printed two-term valve law (eqs. 11-14 as the OCR shows them) is not well-posed.

As printed, each chamber's mass flow is ``m = rho_0 x_r (C P_s w(P/P_s) - C P w(P_e/P))``:
the spool opening x_r multiplies a supply term *and* an exhaust term, so the chamber
is connected to both at once.  The bracket vanishes at a divider pressure P* between
P_e and P_s.  Its slope there is negative, so

- for x_r > 0, dm/dP = rho_0 x_r C (slope) < 0: P* is a stable equilibrium (every
  chamber goes to P*, whichever side it is);
- for x_r < 0, dm/dP > 0: the same equilibrium is unstable; a pressure above P* keeps
  rising, and at P = P_s the bracket is still negative (the supply term is 0, the
  exhaust term is not), so m > 0 drives P past the supply pressure, where the flow
  function is not defined.

So the printed law needs an extra rule for negative openings (a clip to [P_e, P_s],
or a reading of x_r's sign) that the paper does not give: that would be a new model
option, not a parameter mapping, and the study does not evaluate it.  This module
computes P* and the two slopes with the model's own flow function, as evidence.
"""
from __future__ import annotations

from typing import Any

from scipy.optimize import brentq

from ..model.kernel import flow_function
from ..model.params import PlantParams


def two_term_bracket(pressure_pa: float, params: PlantParams) -> float:
    """``C P_s w(P/P_s) - C P w(P_e/P)`` [m^3/s] of cylinder A's cap chamber at ``pressure_pa``."""
    cyl = params.cylinder_a
    c, b = cyl.valve.sonic_conductance_m3_s_pa, cyl.valve.critical_pressure_ratio
    ps, pe = cyl.supply_pressure_pa, cyl.exhaust_pressure_pa
    supply = c * ps * flow_function(min(pressure_pa / ps, 1.0), b, 0.0)
    exhaust = c * pressure_pa * flow_function(pe / pressure_pa, b, 0.0) if pressure_pa > pe else 0.0
    return supply - exhaust


def two_term_stability(params: PlantParams) -> dict[str, Any]:
    """The divider pressure P* [Pa] of the printed law and the slope dm/dP [kg/(s Pa)] of
    the chamber's mass flow there for full opening x_r = +1 and x_r = -1, and the flow
    at P = P_s for x_r = -1 [kg/s] (positive: the pressure is driven past the supply)."""
    cyl = params.cylinder_a
    pe, ps = cyl.exhaust_pressure_pa, cyl.supply_pressure_pa
    rho0 = params.gas.reference_density_kg_m3
    p_star = brentq(two_term_bracket, pe * (1 + 1e-9), ps * (1 - 1e-9), args=(params,),
                    xtol=1e-6)
    h = 1e-3 * (ps - pe)
    slope = (two_term_bracket(p_star + h, params) - two_term_bracket(p_star - h, params)) / (2 * h)
    return {'divider_pressure_pa': float(p_star),
            'dm_dp_open_positive_kg_s_pa': float(rho0 * slope),
            'dm_dp_open_negative_kg_s_pa': float(-rho0 * slope),
            'flow_at_supply_open_negative_kg_s': float(-rho0 * two_term_bracket(ps, params)),
            'verdict': 'stable for x_r > 0, unstable for x_r < 0 (pressure runs past P_s)'}
