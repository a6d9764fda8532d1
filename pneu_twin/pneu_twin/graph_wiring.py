"""The twin's graph as data: which nodes, with which parameters, stopped in which order.

ROS-free.  One description for both ways of running it: :mod:`pneu_twin.launcher`
starts each :class:`NodeSpec` as a process (``python -m MODULE --ros-args ...``),
:mod:`pneu_twin.composed` builds the same node classes in one process and hands each
the same ``--ros-args`` as ``cli_args``.  Both stop the graph in :func:`stop_order`.
"""
from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

PLANT_MODULE = 'pneu_twin.plant_node'
CONTROLLER_MODULE = 'pneu_control.controller_node'
SPLITTER_MODULE = 'pneu_control.splitter_node'
RECORDER_MODULE = 'pneu_twin.recorder_node'
VIEW_MODULE = 'pneu_twin.view_node'

# Stopped after every other node has stopped: it records what they published last.
LAST_TO_STOP = ('recorder',)
# Keep-last depth of the controllers' state readers in a real-time graph: only the newest
# state is worth answering (with 10,000 a controller behind the plant worked through a
# backlog: answer delays p99 about 210 ms beside two busy loops, issue 12); lock-step
# keeps the controllers' default, every state (the plant waits for each answer).
REALTIME_CONTROLLER_STATE_DEPTH = 1


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph.

    :param name: log prefix and ROS node name.
    :param module: the node module, run with ``python -m``.
    :param parameters: ROS parameters (``-p name:=value``).
    """

    name: str
    module: str
    parameters: Mapping[str, object] = field(default_factory=dict)

    def argv(self, lifeline: bool = True) -> list[str]:
        """The command line; with ``lifeline`` run under :mod:`pneu_twin.lifeline`."""
        wrapper = ['-m', 'pneu_twin.lifeline', self.module] if lifeline else ['-m', self.module]
        return [sys.executable, '-u', *wrapper, *self.ros_args()]

    def ros_args(self) -> list[str]:
        """``--ros-args -r __node:=NAME -p k:=v ...``: the node's name and parameters, for
        a process's command line or a composed node's ``cli_args`` (parsed alike by rcl)."""
        args = ['--ros-args', '-r', f'__node:={self.name}']
        for key, value in self.parameters.items():
            args += ['-p', f'{key}:={ros_value(value)}']
        return args

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON), for a graph handed to another process."""
        return {'name': self.name, 'module': self.module, 'parameters': dict(self.parameters)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> NodeSpec:
        return cls(str(data['name']), str(data['module']), dict(data.get('parameters', {})))


def ros_value(value: object) -> str:
    """A Python value as a ``-p name:=value`` literal (YAML, as rcl parses it)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        text = repr(value)
        return text if any(c in text for c in '.eEn') else text + '.0'
    return str(value)


def graph(preset: str, ratio_a: float, stroke_a_m: float, stroke_b_m: float, gain_v_per_m: float,
          *, sim_time: bool, duration_s: float = 0.0, wait_for_setpoint: bool = False,
          extra_state_subscribers: int = 0, record: str | None = None,
          plant_parameters: Mapping[str, object] | None = None,
          node_parameters: Mapping[str, Mapping[str, object]] | None = None) -> list[NodeSpec]:
    """The nodes of the twin: plant, two controllers, splitter (and recorder).

    :param preset: the plant's parameters, a preset name or YAML file.
    :param ratio_a: the splitter's share of a move for A [-].
    :param stroke_a_m: A's stroke [m] (the splitter's reach).
    :param stroke_b_m: B's stroke [m].
    :param gain_v_per_m: the controllers' P gain [V/m].
    :param sim_time: lock-step sim time (the plant owns ``/clock``) instead of real time.
    :param duration_s: plant time after which the plant ends [s]; 0: until stopped.
    :param wait_for_setpoint: controllers stay silent until they have a setpoint, so a
        lock-step plant does not pass step 0 before the scenario's setpoint is in place.
    :param extra_state_subscribers: state subscribers beyond the controllers that a
        lock-step plant waits for before step 0 (a recorder, a test).
    :param record: MCAP output of a recorder node, or None for no recorder.
    :param plant_parameters: more plant parameters (``{'period_s': 0.001}``).
    :param node_parameters: more parameters per node name (``{'controller_a':
        {'check_graph': False}}``), applied last.
    :raises ValueError: ``node_parameters`` names a node the graph does not have.
    """
    plant = {'preset': preset, 'mode': 'lockstep' if sim_time else 'realtime',
             'duration_s': float(duration_s),
             'wait_for_subscribers': 1 + extra_state_subscribers + (1 if record else 0)}
    plant.update(plant_parameters or {})
    specs = [NodeSpec('plant', PLANT_MODULE, plant)]
    for axis in ('a', 'b'):
        specs.append(NodeSpec(f'controller_{axis}', CONTROLLER_MODULE,
                              {'axis': axis, 'gain_v_per_m': float(gain_v_per_m),
                               'wait_for_setpoint': bool(wait_for_setpoint),
                               **({} if sim_time else
                                  {'state_history_depth': REALTIME_CONTROLLER_STATE_DEPTH})}))
    specs.append(NodeSpec('splitter', SPLITTER_MODULE,
                          {'ratio_a': float(ratio_a), 'stroke_a_m': float(stroke_a_m),
                           'stroke_b_m': float(stroke_b_m)}))
    if record:
        specs.append(NodeSpec('recorder', RECORDER_MODULE,
                              {'output': record, 'use_sim_time': bool(sim_time)}))
    extra = node_parameters or {}
    unknown = set(extra) - {spec.name for spec in specs}
    if unknown:
        raise ValueError(f'node_parameters: no node named {", ".join(sorted(unknown))}')
    return [NodeSpec(s.name, s.module, {**s.parameters, **extra.get(s.name, {})}) for s in specs]


def graph_for_params(params: Any, preset: str, **kwargs: Any) -> list[NodeSpec]:
    """:func:`graph` with the split, strokes and gain of a loaded ``PlantParams``."""
    return graph(preset, params.control.split_ratio_a, params.cylinder_a.stroke_m,
                 params.cylinder_b.stroke_m, params.control.gain_v_per_m, **kwargs)


def stop_order(names: Sequence[str]) -> list[list[str]]:
    """The nodes ``names`` in the groups they stop in, first group first.

    Every node but the recorder stops first (the plant steps no more, nothing else is
    published); the recorder last, so it takes everything they published.
    """
    first = [name for name in names if name not in LAST_TO_STOP]
    last = [name for name in names if name in LAST_TO_STOP]
    return [group for group in (first, last) if group]
