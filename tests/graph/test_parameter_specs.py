"""Parameters declared once: the Range and ParamSpec rules, and that nodes and cores share them.

ROS-free except the last test, which imports the node modules (not a running graph) to
check that their parameter tables hold the very rule objects the cores check.
"""
from __future__ import annotations

import math

import pytest

from pneu_control.logic import GAIN_RANGE, SPLIT_RATIO_RANGE, STROKE_RANGE, SetpointSplitter
from pneu_control.parameters import ParamSpec, Range


@pytest.mark.parametrize('range_, inside, outside', [
    (Range(0.0, 1.0), [0.0, 0.5, 1.0], [-1e-12, 1.0 + 1e-12]),
    (Range(0.0, 1.0, low_open=True, high_open=True), [1e-12, 0.5, 1 - 1e-12], [0.0, 1.0]),
    (Range(None, 2.0), [-1e300, 2.0], [2.0 + 1e-12]),
    (Range(-3.0, None, low_open=True), [-2.999, 1e300], [-3.0]),
])
def test_range_bounds_open_and_closed(range_: Range, inside: list[float],
                                      outside: list[float]) -> None:
    assert all(range_.contains(value) for value in inside)
    assert not any(range_.contains(value) for value in outside)


@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf, True, '0.5', None])
def test_range_refuses_what_is_not_a_finite_number(value: object) -> None:
    # an unbounded range still refuses NaN, infinities, a bool and a string
    assert not Range().contains(value)
    assert Range().refusal('x', value) is not None


def test_refusal_names_the_field_the_value_and_the_range() -> None:
    line = Range(0.0, 1e6, low_open=True).refusal('gain_v_per_m', 0.0)
    assert line == 'gain_v_per_m = 0.0 is outside the allowed range (0.0, 1000000.0]'
    assert Range(0.0, 1.0).refusal('ratio', 0.5) is None
    assert Range().refusal('x', math.nan, say_finite=True) == 'x = nan must be a finite number'
    with pytest.raises(ValueError, match=r'^ratio = 2 is outside the allowed range \[0, 1\]$'):
        Range(0, 1).check('ratio', 2)


def test_param_spec_choices_and_ranges() -> None:
    mode = ParamSpec('mode', str, 'realtime', 'how the plant is scheduled',
                     choices=('realtime', 'lockstep'))
    assert mode.refusal('lockstep') is None
    assert mode.refusal('fast') == "mode = 'fast' must be one of realtime, lockstep"
    period = ParamSpec('period_s', float, 1e-3, 'control period [s]',
                       range=Range(0.0, 1.0, low_open=True))
    assert period.rule == 'in (0.0, 1.0]'
    assert period.refusal(0.0) is not None and period.refusal(1e-3) is None
    assert period.refusal(None) is None        # unset: the node's fallback applies


def test_the_splitter_core_checks_the_shared_rules() -> None:
    with pytest.raises(ValueError, match=r'stroke_a_m = 10\.5 is outside the allowed range'):
        SetpointSplitter(0.9, 10.5, 0.2)
    with pytest.raises(ValueError, match=r'ratio_a = 1\.0 is outside the allowed range'):
        SetpointSplitter(1.0, 0.3, 0.2)
    # the largest reachable total setpoint keeps both axes inside their strokes
    splitter = SetpointSplitter(0.9, 0.3, 0.2)
    a, b = splitter.split(splitter.max_setpoint_m)
    assert a <= 0.3 + 1e-15 and b <= 0.2 + 1e-15
    with pytest.raises(ValueError, match='setpoint position'):
        splitter.split(math.nan)


def test_node_tables_hold_the_cores_rule_objects() -> None:
    pytest.importorskip('rclpy')
    from pneu_control import controller_node, splitter_node

    by_name = {spec.name: spec for spec in controller_node.PARAMETERS}
    assert by_name['gain_v_per_m'].range is GAIN_RANGE
    by_name = {spec.name: spec for spec in splitter_node.PARAMETERS}
    assert by_name['ratio_a'].range is SPLIT_RATIO_RANGE
    assert by_name['stroke_a_m'].range is STROKE_RANGE
    assert by_name['stroke_b_m'].range is STROKE_RANGE
