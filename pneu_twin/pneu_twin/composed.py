"""The twin's nodes composed: one process, one executor (``pneu launch --composed``).

The way ROS 2 composition runs components: the same node classes the processes run
(plant, two controllers, splitter, and the recorder when asked), each a separate
``rclpy`` Node with its own name, topics, QoS and parameters, all in one context
(one DDS participant) and spun by one executor.  The parameters are the
:class:`~pneu_twin.graph_wiring.NodeSpec` ones, handed to each node as ``cli_args``
(``--ros-args -r __node:=NAME -p k:=v``), so rcl parses them exactly as it parses a
node process's command line.  The nodes are the same code, answering the same
messages, so a lock-step run gives the multi-process graph's states to the bit
(tested); what changes is the transport: endpoints of one participant match at once
and Fast DDS hands samples between them inside the process.

Stopping, the same contract as the processes (:mod:`pneu_control.runtime`):

- SIGINT, SIGTERM and SIGHUP are requests (:class:`~pneu_control.runtime.StopSignals`)
  seen by the spin loop between callbacks; so are the plant's end (``duration_s``), a
  rival twin on the domain (any node's graph guard) and a failed bag write.
- Then, in :func:`~pneu_twin.graph_wiring.stop_order` (the processes' order too): a
  plant that ended as asked flushes its last states; its summary line is printed;
  every node but the recorder leaves the executor (the plant steps no more, nothing
  else is published); the recorder takes what DDS had received
  (:func:`pneu_twin.recorder_node.drain`; a second signal skips it), closes the bag
  and prints its counts; last the nodes are destroyed and the context shut down.
- The stop watchdog is armed when that destruction begins, not at the signal: the
  recorder may need more than the watchdog's 4 s to drain and close a large bag.  It
  is disarmed once ``try_shutdown`` and the restore of the signal handlers have
  returned, so a caller that goes on in the same process (another run, a study) is
  not ended 4 s later; a clean-up that hangs never gets there and is still ended.

Executors: ``'events'`` (default, chosen by measurement) spins every node, the
recorder's too, on rclpy's EventsExecutor (the recorder's only callbacks are steady
timers: it takes its raw taps from one, :mod:`pneu_twin.raw_taps`); ``'single'``
spins them on one SingleThreadedExecutor, which rebuilds its wait set of all the
nodes' entities for every callback (slow).

A gate (``gate``, a graph worker's next trial, :mod:`pneu_twin.graph_worker`): the
nodes are created and spun at once, the plant's discovery settle runs, but the plant
joins the executor only once the gate is done, and at least :data:`GATE_MIN_SPIN_S`
after the others started spinning, so the latched setpoint is through the splitter to
the controllers before state 0 goes out, as on the ungated path, where the plant's 1 s
settle holds state 0 back while the others spin.  ``on_stepped`` is called as soon as
the plant's stepping has ended, before the graph winds down.

There is no lifeline: killing this process kills every node with it.
"""
from __future__ import annotations

import signal
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import IO, Any

from pneu_twin.composed_spin import DEFAULT_EXECUTOR, make_executor
from pneu_twin.graph_wiring import (CONTROLLER_MODULE, PLANT_MODULE, RECORDER_MODULE,
                                    SPLITTER_MODULE, NodeSpec, stop_order)

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
# A gated graph spins without its plant at least this long [s]: the setpoint's way
# through the splitter to the controllers (three callbacks; the ungated path spins
# 0.1-0.4 s before the plant's discovery settle lets state 0 out).
GATE_MIN_SPIN_S = 0.3


@dataclass
class ComposedOutcome:
    """How a composed run ended.

    :param ended: ``'done'`` (the plant's duration), ``'stopped'`` (a signal),
        ``'conflict'`` (another twin on the domain), ``'failed'`` (a node failed to
        start or raised; a bag write failed).
    :param signum: the stop signal, when ``'stopped'``.
    :param conflicts: names of the nodes that found a rival.
    :param errors: one line per failure.
    :param plant_summary: the plant's summary line (None without a plant).
    :param recording: (bag, messages per topic, report) of the recorder, if any.
    :param stop_at_ns: wall-clock time of the first stop signal [ns], when ``'stopped'``.
    :param stepped_ns: wall-clock time the spin ended (the plant stepped no more) [ns].
    """

    ended: str
    signum: int | None = None
    conflicts: tuple[str, ...] = ()
    errors: list[str] = field(default_factory=list)
    plant_summary: str | None = None
    recording: tuple[str, dict[str, int], str] | None = None
    stop_at_ns: int | None = None
    stepped_ns: int | None = None


def component(module: str) -> type:
    """The node class of a :class:`NodeSpec` module (what ``python -m module`` starts).

    :raises ValueError: a module that is not one of the twin's composable nodes.
    """
    if module == PLANT_MODULE:
        from pneu_twin.plant_node import PlantNode as node_class
    elif module == CONTROLLER_MODULE:
        from pneu_control.controller_node import ControllerNode as node_class
    elif module == SPLITTER_MODULE:
        from pneu_control.splitter_node import SplitterNode as node_class
    elif module == RECORDER_MODULE:
        from pneu_twin.recorder_node import Recorder as node_class
    else:
        raise ValueError(f'{module}: not a twin node module (known: {PLANT_MODULE}, '
                         f'{CONTROLLER_MODULE}, {SPLITTER_MODULE}, {RECORDER_MODULE})')
    return node_class


def run_composed(specs: Sequence[NodeSpec], *, setpoint_m: float | None = None,
                 setpoint_stamp_ns: int | None = None, out: IO[str] | None = sys.stdout,
                 executor: str = DEFAULT_EXECUTOR,
                 on_started: Callable[[], None] | None = None, gate: Any = None,
                 on_stepped: Callable[[], None] | None = None) -> ComposedOutcome:
    """Run ``specs`` as nodes of one process until the plant ends, a stop signal, a
    rival twin or a failure; then stop them in order (module docstring).

    :param setpoint_m: total setpoint [m] published latched by a client node of the
        same context (as ``pneu launch --setpoint``), or None.
    :param setpoint_stamp_ns: its header stamp [ns] (None: the wall clock now).
    :param out: where the summary lines go (``[plant] ...``, ``[recorder] ...``).
    :param executor: ``'events'`` or ``'single'``.
    :param on_started: called once every node exists and the setpoint is published.
    :param gate: anything with ``done()``: the plant joins the executor once it is
        done (module docstring); None: at once.
    :param on_stepped: called once the plant's stepping has ended (the spin is over).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from pneu_control.spinning import spin_executor
    from pneu_control.runtime import StopSignals
    from pneu_twin.recorder_node import RecordingFailed, drain
    from pneu_twin.setpoint_client import LatchedSetpoint

    say = (lambda text: print(text, file=out, flush=True)) if out is not None \
        else (lambda text: None)
    stop = StopSignals('pneu launch --composed', signals=STOP_SIGNALS, second_raises=False,
                       watchdog_on_signal=False)
    context = Context()
    rclpy.init(context=context, args=[], signal_handler_options=SignalHandlerOptions.NO)
    nodes: dict[str, Any] = {}     # the node classes' own attributes are used below
    setpoint = None
    spinner = None
    outcome = ComposedOutcome('failed')
    try:
        for spec in specs:
            try:
                nodes[spec.name] = component(spec.module)(context=context,
                                                          cli_args=spec.ros_args())
            except Exception as error:     # a refused parameter, an unwritable bag, ...
                outcome.errors.append(f'{spec.name}: error: {error}')
                return outcome
        spinner = make_executor(executor, context)
        recorder = nodes.get('recorder')
        plant = nodes.get('plant')
        held = plant if gate is not None else None    # joins once the gate is done
        spinning = [node for node in nodes.values() if node is not held]
        for node in spinning:
            spinner.add_node(node)
        if setpoint_m is not None:
            setpoint = LatchedSetpoint(setpoint_m, node_name='pneu_launch_setpoint',
                                       stamp_ns=setpoint_stamp_ns, context=context)
            spinner.add_node(setpoint.node)
        if on_started is not None:
            on_started()
        guards = [n.guard for n in nodes.values() if getattr(n, 'guard', None) is not None]

        def finished() -> bool:
            return (stop.done() or (plant is not None and plant.done.done())
                    or any(g.failed.done() for g in guards)
                    or (recorder is not None and recorder.writer.error is not None))

        try:
            if held is not None:
                gated_at = time.monotonic()
                spin_executor(spinner, spinning[0], _Done(lambda: finished() or (
                    gate.done() and time.monotonic() - gated_at >= GATE_MIN_SPIN_S)))
                if not finished():
                    spinner.add_node(held)
                    spinning.append(held)
            spin_executor(spinner, spinning[0], _Done(finished))
        except Exception as error:     # a callback raised: this graph's nodes are unsound
            outcome.errors.append(f'a node raised: {error!r}')
            traceback.print_exc()
        outcome.stepped_ns = time.time_ns()
        if on_stepped is not None:
            on_stepped()
        conflicts = tuple(name for name, n in nodes.items()
                          if getattr(n, 'guard', None) is not None and n.guard.conflict)
        if outcome.errors:
            pass
        elif conflicts:
            outcome.ended, outcome.conflicts = 'conflict', conflicts
        elif stop.done():
            outcome.ended, outcome.signum = 'stopped', stop.signum
            outcome.stop_at_ns = stop.at_ns
        elif recorder is not None and recorder.writer.error is not None:
            outcome.ended = 'failed'
        else:
            outcome.ended = 'done'
        if plant is not None:
            plant.wrap_up(stopped=outcome.ended != 'done')
            outcome.plant_summary = plant.summary()
            say(f'[plant] {outcome.plant_summary}')
        # the graph stops in the launcher's order: all but the recorder leave the
        # executor, so only the recorder is spun from here on
        for name in stop_order(list(nodes))[0]:
            if nodes[name] is not recorder and nodes[name] in spinning:
                spinner.remove_node(nodes[name])
        if setpoint is not None:
            spinner.remove_node(setpoint.node)
        if recorder is not None:
            if recorder.writer.error is None:
                drain(recorder, spinner, stop)
            try:
                outcome.recording = recorder.conclude()
                path, _counts, report = outcome.recording
                say('\n'.join(f'[recorder] {line}' for line in f'wrote {path}\n{report}'.split('\n')))
            except RecordingFailed as error:
                outcome.ended = 'failed'
                outcome.errors.append(f'recorder: error: {error}')
        return outcome
    finally:
        stop.cleanup_started()
        if spinner is not None:
            spinner.shutdown()
        if setpoint is not None:
            setpoint.close()
        for node in nodes.values():     # the recorder's bag is closed by now
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        stop.restore()
        stop.cleanup_finished()     # clean: disarmed, so the caller's process lives on


class _Done:
    """``done()`` from a function (the spin loop's stop test)."""

    def __init__(self, test: Callable[[], bool]) -> None:
        self.done = test
