"""The lock-step hot path's short cuts give what the general path gives, and only then.

The controller answers a state of the run it answered last with one compiled unpack
and pack; the plant takes a command echoing its run id the same way.  Here the real
nodes (one context, not spun) get bytes straight into their callbacks, their publish
functions swapped for a recorder of the bytes: every answer of the short path must be
the general path's to the byte (stamps at the edges of a second, extreme and NaN
positions), a state of another run or another layout must leave the short path, and a
NaN or out-of-range command arriving by the short path must be refused as before.
"""
from __future__ import annotations

import math

import pytest

pytest.importorskip('rclpy')

from pneu_control import wire  # noqa: E402

pytestmark = pytest.mark.ros

RUN = 'pneu_run:0123456789ab'
OTHER_RUN = 'pneu_run:ba9876543210'
STAMPS_NS = [0, 1, 999_999_999, 10**9, 10**9 + 1, 5 * 10**9 - 1, 2**31 * 10**9 - 1]
POSITIONS_M = [0.0, -0.0, 0.0899, 0.09, 0.1, -1e-300, 1e300, math.inf, -math.inf, math.nan]


@pytest.fixture
def nodes():
    import rclpy
    from rclpy.context import Context

    from pneu_control.controller_node import ControllerNode
    from pneu_twin.graph_wiring import graph_for_params
    from pneu_twin.model.params import load_params
    from pneu_twin.plant_node import PlantNode
    context = Context()
    rclpy.init(context=context, args=[])
    specs = {s.name: s for s in graph_for_params(load_params('paper'), 'paper', sim_time=True,
                                                 wait_for_setpoint=True)}
    plant = PlantNode(context=context, cli_args=specs['plant'].ros_args())
    controller = ControllerNode(context=context, cli_args=specs['controller_a'].ros_args())
    sent: list[bytes] = []
    controller._publish = sent.append
    controller._setpoint_m = 0.09
    yield plant, controller, sent
    plant.destroy_node()
    controller.destroy_node()
    rclpy.try_shutdown(context=context)


def _state(run: str, t_ns: int, position: float) -> bytes:
    return wire.pack_state(t_ns, wire.frame_bytes(run), position, 0.01, 2e5, 1e5)


def test_controller_short_path_answers_as_the_general_path(nodes):
    _plant, controller, sent = nodes
    controller._on_state(_state(RUN, 0, 0.0))      # the general path sets the short one up
    assert controller._fast is not None and sent
    for t_ns in STAMPS_NS:
        for position in POSITIONS_M:
            data = _state(RUN, t_ns, position)
            sent.clear()
            controller._on_state(data)
            assert controller._fast is not None     # taken: still set up
            controller._answer(data)                # the general path, every check
            assert len(sent) == 2 and sent[0] == sent[1], (t_ns, position)
            answer = wire.unpack_command(sent[0])
            assert answer.state_stamp_ns == answer.stamp_ns == t_ns
            assert answer.frame_id == RUN


def test_controller_leaves_the_short_path_for_another_run_or_layout(nodes):
    _plant, controller, sent = nodes
    controller._on_state(_state(RUN, 0, 0.0))
    # a nanosec field of a second or more: its answer is normalized by the general path
    raw = bytearray(_state(RUN, 0, 0.05))
    raw[8:12] = (10**9 + 7).to_bytes(4, 'little')
    sent.clear()
    controller._on_state(bytes(raw))
    assert wire.unpack_command(sent[-1]).state_stamp_ns == 10**9 + 7
    assert sent[-1][4:12] == wire.pack_command(10**9 + 7, b'\0', 0.0, 0)[4:12]  # 1 s, 7 ns
    # a restarted plant (another run id): answered by the general path, then short again
    sent.clear()
    controller._on_state(_state(OTHER_RUN, 10**6, 0.05))
    assert wire.unpack_command(sent[-1]).frame_id == OTHER_RUN
    short = controller._fast
    assert short[1] == wire.frame_bytes(OTHER_RUN)
    # the first run's states again: two plants interleave, the rival is caught, no answer
    sent.clear()
    controller._on_state(_state(RUN, 2 * 10**6, 0.05))
    assert sent == [] and controller.guard.conflict is not None
    # a rival found by the periodic graph check while the short path is set up: no answer
    controller._fast = short
    controller._on_state(_state(OTHER_RUN, 3 * 10**6, 0.05))
    assert sent == []


def test_plant_refuses_a_nan_or_out_of_range_command_on_the_short_path(nodes):
    plant, _controller, _sent = nodes
    states: list[bytes] = []
    plant._publish_a = plant._publish_b = states.append
    scheduler = plant.scheduler
    scheduler._current_ns = plant.publish_state()       # state 0, as after start-up
    frame = wire.frame_bytes(plant.run_id)
    for bad in (math.nan, -0.1, 10.5, math.inf):
        refused = plant.refused_commands
        plant._on_valve('a', wire.pack_command(0, frame, bad, 0))
        assert plant.refused_commands == refused + 1
        assert scheduler._answers['a'] == 5.0             # held: the centre before any
        scheduler._answers['a'] = None                      # let the next one answer again
        scheduler._accepted_ns['a'] = -1
    # a valid pair steps the model once, with what was sent
    steps = plant.plant.steps
    plant._on_valve('a', wire.pack_command(0, frame, 6.0, 0))
    plant._on_valve('b', wire.pack_command(0, frame, 5.5, 0))
    assert plant.plant.steps == steps + 1 and plant.held == {'a': 6.0, 'b': 5.5}
    # a short or foreign-layout message takes the general path: refused with its reason
    refused = plant.refused_commands
    plant._on_valve('a', b'\x00\x01\x00\x00\x00')
    assert plant.refused_commands == refused + 1
