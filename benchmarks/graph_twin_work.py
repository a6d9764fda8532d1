"""The twin's own work in a composed lock-step step, without DDS (for graph_composed.py).

The real plant node and the two real controller nodes (one context, their parameters
as ``pneu launch --sim-time`` gives them) with their callbacks called directly, in the
order the composed graph runs them: controller A answers state A, controller B state
B, the plant takes answer A, then answer B (which steps the model and publishes the
next states).  Their publish functions are swapped for a list's ``append``, so what
is left is the Python the twin runs per step, and the model step: the part of a
composed step that ``graph_floor.py`` (DDS and the executor, no twin work) does not
have.  With ``--profile`` the same loop runs under cProfile (its overhead inflates
the small functions; read it for where, not how much).

Prints ``twin work <us> us/step, model <us> us/step`` (CPU of this thread; the model
alone: ``Plant.advance_period`` over the same commands).
"""
from __future__ import annotations

import sys
import time

WARM_UP_STEPS = 200


class _Captured:
    """The last bytes a node published (stands in for the raw publish function)."""

    def __init__(self) -> None:
        self.data = b''

    def __call__(self, data: bytes) -> None:
        self.data = data


def build(context):
    """(plant, controller a, controller b, captured states a/b, captured commands a/b)."""
    from pneu_control.controller_node import ControllerNode
    from pneu_twin.graph_wiring import graph_for_params
    from pneu_twin.model.params import load_params
    from pneu_twin.plant_node import PlantNode
    specs = {s.name: s for s in graph_for_params(load_params('paper'), 'paper', sim_time=True,
                                                 wait_for_setpoint=True)}
    plant = PlantNode(context=context, cli_args=specs['plant'].ros_args())
    controllers = [ControllerNode(context=context, cli_args=specs[f'controller_{a}'].ros_args())
                   for a in 'ab']
    states = [_Captured(), _Captured()]
    commands = [_Captured(), _Captured()]
    plant._publish_a, plant._publish_b = states
    plant._publish_clock = _Captured()
    for controller, command, setpoint in zip(controllers, commands, (0.09, 0.01)):
        controller._publish = command
        controller._setpoint_m = setpoint
    return plant, controllers, states, commands


def run(n_steps: int, profile: bool = False) -> None:
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context, args=[])
    plant, (ctrl_a, ctrl_b), (state_a, state_b), (cmd_a, cmd_b) = build(context)
    plant.scheduler._current_ns = plant.publish_state()     # state 0 (as after start-up)
    on_state_a, on_state_b = ctrl_a._on_state, ctrl_b._on_state
    on_valve = plant._on_valve

    def steps(n: int) -> None:
        for _ in range(n):
            on_state_a(state_a.data)
            on_state_b(state_b.data)
            on_valve('a', cmd_a.data)
            on_valve('b', cmd_b.data)

    steps(WARM_UP_STEPS)
    if profile:
        import cProfile
        import pstats
        profiler = cProfile.Profile()
        profiler.runcall(steps, n_steps)
        pstats.Stats(profiler).sort_stats('tottime').print_stats(25)
    cpu = time.thread_time()
    steps(n_steps)
    work_us = (time.thread_time() - cpu) / n_steps * 1e6
    # the model alone over the same periods (the same closed loop's voltages, found first)
    from pneu_control.logic import p_law_voltage
    from pneu_twin.model.layout import STATE_AXIS, X
    from pneu_twin.model.plant import Plant
    model = Plant(plant.params, plant.period_s)
    gain = plant.params.control.gain_v_per_m
    voltages = []
    for _ in range(WARM_UP_STEPS + n_steps):
        s = model.state_vector
        voltages.append((p_law_voltage(gain, 0.09, s[X]), p_law_voltage(gain, 0.01, s[STATE_AXIS + X])))
        model.advance_period(*voltages[-1])
    model.reset()
    for va, vb in voltages[:WARM_UP_STEPS]:
        model.advance_period(va, vb)
    cpu = time.thread_time()
    for va, vb in voltages[WARM_UP_STEPS:]:
        model.advance_period(va, vb)
    model_us = (time.thread_time() - cpu) / n_steps * 1e6
    print(f'twin work {work_us:.1f} us/step, model {model_us:.1f} us/step '
          f'({plant.plant.steps} steps)', flush=True)
    for node in (plant, ctrl_a, ctrl_b):
        node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    args = [a for a in sys.argv[1:] if not a.startswith('--')]
    run(int(args[0]) if args else 5000, profile='--profile' in sys.argv)
