"""The smooth regime the calibration's speed tests fit in (break-away 20 N, 1.5 s
steps), so each fit takes seconds: the base parameters and a table of the twin's own
settling times at known values."""
from __future__ import annotations

from collections.abc import Sequence

from pneu_twin.calibration import apply_values, resolve_free, table_reference
from pneu_twin.model.closed_loop import StepScenario, settling_time_s, simulate_batch
from pneu_twin.model.params import PlantParams, load_params
from pneu_twin.study.sizes import sized_params

SHORT = StepScenario(setpoint_m=0.1, duration_s=1.5)
LEVELS = [(1, 1, 1, 1), (2, 2, 3, 1), (3, 3, 2, 1), (3, 2, 1, 3), (2, 3, 1, 2)]


def smooth_params() -> PlantParams:
    """The paper preset with a break-away force of 20 N."""
    paper = load_params('paper')
    return apply_values(paper, resolve_free(['friction.breakaway_n'], paper), [20.0])


def twin_table(base: PlantParams, free: Sequence, values: Sequence[float], digits: int):
    """The twin's own settling times at ``values`` of ``free``, rounded to ``digits``
    decimals [s] as a table prints them."""
    truth = apply_values(base, free, list(values))
    times = [settling_time_s(r)
             for r in simulate_batch([sized_params(truth, lv) for lv in LEVELS], SHORT)]
    assert all(t is not None for t in times)
    return table_reference(LEVELS, [round(t, digits) for t in times], scenario=SHORT,
                           name='synthetic')
