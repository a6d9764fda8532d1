"""A node's :class:`~pneu_control.parameters.ParamSpec` table as ROS parameters.

:func:`declare` registers one ``on_set_parameters`` callback that checks every value
against its row (so a start-up value is checked too: the callback is registered
before the declarations) and declares each row with a ``ParameterDescriptor``
(description, read-only, ``additional_constraints``, and the range as a
``FloatingPointRange`` / ``IntegerRange``).  rclpy checks the descriptor's closed range
first (its refusal says ``Min:`` / ``Max:``); the callback adds what a descriptor cannot
say (open bounds, finite numbers, choices).  A refused start-up value makes
``declare_parameter`` raise ``InvalidParameterValueException``, which the node's
``main`` (:func:`pneu_control.runtime.run_node`) prints as one line, exit status 1.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from pneu_control.parameters import ParamSpec

_UNSET_TYPES = {float: Parameter.Type.DOUBLE, int: Parameter.Type.INTEGER,
                bool: Parameter.Type.BOOL, str: Parameter.Type.STRING,
                list: Parameter.Type.STRING_ARRAY}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ROS descriptor of one row."""
    out = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                              additional_constraints=spec.rule)
    bounds = spec.range
    if bounds is not None and bounds.low is not None and bounds.high is not None:
        if spec.kind is int:
            out.integer_range = [IntegerRange(from_value=int(bounds.low),
                                              to_value=int(bounds.high), step=1)]
        else:
            out.floating_point_range = [FloatingPointRange(from_value=float(bounds.low),
                                                           to_value=float(bounds.high))]
    return out


def declare(node: Node, specs: Sequence[ParamSpec],
            on_change: Callable[[str, Any], None] | None = None) -> dict[str, Any]:
    """Declare ``specs`` on ``node`` and validate every value set later.

    :param on_change: called with (name, value) for each accepted change of a
        writable parameter after start-up.
    :returns: the start-up value of every row (None for one declared unset).
    :raises rclpy.exceptions.InvalidParameterValueException: a start-up value refused.
    """
    by_name = {spec.name: spec for spec in specs}
    declared: set[str] = set()

    def on_set(params: list[Parameter]) -> SetParametersResult:
        for param in params:
            spec = by_name.get(param.name)
            reason = spec.refusal(param.value) if spec is not None else None
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        if on_change is not None:
            for param in params:
                if param.name in declared:
                    on_change(param.name, param.value)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    values = {}
    for spec in specs:
        default = _UNSET_TYPES[spec.kind] if spec.default is None else spec.default
        node.declare_parameter(spec.name, default, descriptor(spec))
        declared.add(spec.name)
        try:
            values[spec.name] = node.get_parameter(spec.name).value
        except ParameterUninitializedException:
            values[spec.name] = None
    return values
