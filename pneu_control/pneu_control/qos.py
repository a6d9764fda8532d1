"""rclpy QoS profiles of the twin's topics, made from the contract's plain specs.

Topic names, types and the QoS table with its reasons are in
:mod:`pneu_control.contract`.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

from . import contract

_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {'transient_local': DurabilityPolicy.TRANSIENT_LOCAL,
               'volatile': DurabilityPolicy.VOLATILE}


def profile(spec: contract.QosSpec, depth: int | None = None) -> QoSProfile:
    """The rclpy profile of a contract QoS spec (keep-last history).

    :param depth: another history depth [samples] (the plant's ``state_history_depth``).
    """
    return QoSProfile(depth=spec.depth if depth is None else depth,
                      history=HistoryPolicy.KEEP_LAST,
                      reliability=_RELIABILITY[spec.reliability],
                      durability=_DURABILITY[spec.durability])


SETPOINT_QOS = profile(contract.SETPOINT_QOS)
STATE_QOS = profile(contract.STATE_QOS)
VALVE_QOS = profile(contract.VALVE_QOS)
CLOCK_QOS = profile(contract.CLOCK_QOS)
SETPOINT_DEFAULT_QOS = profile(contract.SETPOINT_DEFAULT_QOS)
SETPOINT_ANY_QOS = profile(contract.SETPOINT_ANY_QOS)
SETPOINT_INPUT_QOS = tuple(profile(spec) for spec in contract.SETPOINT_INPUT_QOS)


def overridable() -> QoSOverridingOptions:
    """QoS overrides from parameters (``-p qos_overrides./pneu/a/state.subscription.
    reliability:=best_effort``), so a node can meet a real rig's drivers."""
    return QoSOverridingOptions.with_default_policies()
