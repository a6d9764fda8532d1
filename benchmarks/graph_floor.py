"""The floor of a composed lock-step step (run by graph_composed.py for bench_graph.py).

The composed graph's step without the twin's Python: one process, one context, one
EventsExecutor, a 'plant' node publishing two CylinderState byte strings and two
'controller' nodes answering each with a ValveCommand byte string, the plant's
next pair going out once both answers are in: the same fan-out and fan-in, topics'
types, QoS and raw publishing (``pneu_control.raw_publish``) as the twin, with
callbacks that do nothing else.  What is left per step is rclpy's EventsExecutor
(take, dispatch: four callbacks) and Fast DDS's in-process delivery (four
publications): the part of a composed step the twin's code does not own.

Prints ``floor <steps/s> steps/s, <us> us cpu/step`` (CPU of this thread, which does
all the work: Fast DDS delivers in-process on the publishing thread).
"""
from __future__ import annotations

import sys
import time

WARM_UP_STEPS = 100


def main(n_steps: int) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.task import Future

    from pneu_control.qos import STATE_QOS, VALVE_QOS
    from pneu_control.raw_publish import raw_publish
    from pneu_control.wire import frame_bytes, pack_command, pack_state
    from pneu_interfaces.msg import CylinderState, ValveCommand

    context = Context()
    rclpy.init(context=context, args=[])
    frame = frame_bytes('pneu_run:0123456789ab')
    state = pack_state(10**6, frame, 0.1, 0.2, 3e5, 4e5)
    command = pack_command(10**6, frame, 5.0, 10**6)
    plant = Node('floor_plant', context=context)
    publishers = [plant.create_publisher(CylinderState, f'/floor/{axis}/state', STATE_QOS)
                  for axis in 'ab']
    send = [raw_publish(pub) for pub in publishers]
    nodes = [plant]
    for axis in 'ab':
        node = Node(f'floor_controller_{axis}', context=context)
        answer = raw_publish(node.create_publisher(ValveCommand, f'/floor/{axis}/valve',
                                                   VALVE_QOS))
        node.create_subscription(CylinderState, f'/floor/{axis}/state',
                                 lambda _data, answer=answer: answer(command), STATE_QOS,
                                 raw=True)
        nodes.append(node)
    answered = {'a': False, 'b': False}
    steps = [0]
    marks: dict[str, float] = {}
    done = Future()

    def on_valve(axis: str, _data: bytes) -> None:
        answered[axis] = True
        if not (answered['a'] and answered['b']):
            return
        answered['a'] = answered['b'] = False
        steps[0] += 1
        if steps[0] == WARM_UP_STEPS:
            marks['wall'], marks['cpu'] = time.monotonic(), time.thread_time()
        if steps[0] >= WARM_UP_STEPS + n_steps:
            marks['wall_end'], marks['cpu_end'] = time.monotonic(), time.thread_time()
            done.set_result(True)
            return
        send[0](state)
        send[1](state)

    for axis in 'ab':
        plant.create_subscription(ValveCommand, f'/floor/{axis}/valve',
                                  lambda data, axis=axis: on_valve(axis, data), VALVE_QOS,
                                  raw=True)
    executor = EventsExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    while any(pub.get_subscription_count() < 1 for pub in publishers):
        executor.spin_once(timeout_sec=0.05)
    send[0](state)
    send[1](state)
    executor.spin_until_future_complete(done, timeout_sec=300)
    wall = marks['wall_end'] - marks['wall']
    cpu = marks['cpu_end'] - marks['cpu']
    print(f'floor {n_steps / wall:.1f} steps/s, {cpu / n_steps * 1e6:.1f} us cpu/step', flush=True)
    executor.shutdown()
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5000)
