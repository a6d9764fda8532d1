"""What a graph worker loads once for every trial it forks (:mod:`pneu_twin.graph_worker`).

Imports only; nothing ROS is initialised (no context, no DDS participant, no threads of
rclpy), so the forked children start clean.
"""
from __future__ import annotations


def warm_up() -> None:
    """Import what every graph needs (rclpy, the nodes, the bag writer) and load the
    compiled model kernel (numba), once for every trial this worker runs."""
    import pneu_twin.composed             # noqa: F401  rclpy, the executors
    import pneu_twin.graph_run            # noqa: F401
    import pneu_twin.plant_node           # noqa: F401
    import pneu_twin.recorder_node        # noqa: F401  the bag writer
    import pneu_control.controller_node   # noqa: F401
    import pneu_control.splitter_node     # noqa: F401
    from pneu_control.logic import VALVE_CENTRE_V
    from pneu_twin.model.params import load_params
    from pneu_twin.model.plant import Plant

    Plant(load_params('paper')).step(VALVE_CENTRE_V, VALVE_CENTRE_V)
    _load_type_supports()


def _load_type_supports() -> None:
    """Load the C type support of every message and service a graph's nodes use:
    ours, /clock's and those of each node's own parameter services, type description
    service, /rosout and /parameter_events.  rclpy loads each one at its first
    publisher, subscription or service, which made the first node of every forked
    child cost about 0.4 s of CPU; loaded here (libraries only: no context, no DDS
    participant) they are the children's for free."""
    from pneu_interfaces.msg import CylinderState, RunEnd, Setpoint, ValveCommand
    from rcl_interfaces.msg import Log, ParameterEvent
    from rcl_interfaces.srv import (DescribeParameters, GetParameters, GetParameterTypes,
                                    ListParameters, SetParameters, SetParametersAtomically)
    from rclpy.type_support import check_for_type_support
    from rosgraph_msgs.msg import Clock
    from type_description_interfaces.srv import GetTypeDescription

    for kind in (CylinderState, RunEnd, Setpoint, ValveCommand, Clock, Log, ParameterEvent,
                 DescribeParameters, GetParameters, GetParameterTypes, ListParameters,
                 SetParameters, SetParametersAtomically, GetTypeDescription):
        check_for_type_support(kind)
