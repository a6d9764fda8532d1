"""The plant node's parameters (:data:`PARAMETERS`) and the parameter set they select.

ROS-free data (:class:`~pneu_control.parameters.ParamSpec` rows), declared and checked
by :func:`pneu_control.node_parameters.declare` in :mod:`pneu_twin.plant_node`.
"""
from __future__ import annotations

import dataclasses
from typing import Any

from pneu_control.contract import (AXES, COMMAND_TIMEOUT_S, CONTROL_PERIOD_S,
                                   STATE_QOS as STATE_QOS_SPEC)
from pneu_control.graph_guard import CHECK_GRAPH
from pneu_control.logic import STROKE_RANGE
from pneu_control.parameters import ParamSpec, Range
from pneu_control.runtime import StartupError
from pneu_twin.model.params import ParameterError, load_params

MODES = ('lockstep', 'realtime')
# the twin's default (pneu_control.contract, where the measurements behind it are noted)
DEFAULT_COMMAND_TIMEOUT_S = COMMAND_TIMEOUT_S
REALTIME_VALVE_DEPTH = 1     # keep-last depth of the plant's valve readers in real time
POSITION_RANGE = Range(0.0, STROKE_RANGE.high)    # an initial position [m], before the preset's stroke

PARAMETERS = (
    ParamSpec('preset', str, 'paper', "plant parameter set: a preset name (e.g. 'paper') or a "
              'YAML file path'),
    ParamSpec('mode', str, 'realtime', "'lockstep': sim time, the plant owns /clock and "
              "advances when both valves answered; 'realtime': wall-clock loop, zero-order hold",
              choices=MODES),
    ParamSpec('period_s', float, CONTROL_PERIOD_S, 'control period [s]: one plant step',
              range=Range(0.0, 1.0, low_open=True)),
    *(ParamSpec(f'initial_position_{axis}_m', float, None,
                f"initial piston position of cylinder {axis.upper()} [m] (unset: the "
                "preset's), in [0, stroke]", range=POSITION_RANGE) for axis in AXES),
    ParamSpec('command_timeout_s', float, DEFAULT_COMMAND_TIMEOUT_S,
              'realtime: a valve command older than this [s] drives that valve to 5 V '
              '(centred). Default 1 s: about 3x the longest gap between two commands of '
              'healthy controllers measured with two busy CPU loops beside the graph on 2 '
              'shared cores (348 ms; up to 285 ms without the loops)',
              range=Range(0.0, 3600.0, low_open=True), read_only=False),
    dataclasses.replace(CHECK_GRAPH, description=(
        'stop (exit status 3) when another node publishes the states, /clock or the valve '
        'commands on this ROS domain: a second twin; false only for tests that inject '
        'commands')),
    ParamSpec('duration_s', float, 0.0, 'stop after this much plant time [s] and exit 0; '
              '0 = run until stopped', range=Range(0.0, 1e6)),
    ParamSpec('state_history_depth', int, STATE_QOS_SPEC.depth, 'keep-last depth of the state '
              'publishers: how many periods a reader outside the handshake (recorder, test) '
              'may lag without losing states', range=Range(1, 1_000_000)),
    ParamSpec('wait_for_subscribers', int, 1, 'lockstep: matched subscriptions each state '
              'topic needs before step 0 (1 = the controller; 2 = the controller and a '
              'recorder)', range=Range(1, 100)),
)


def plant_params(values: dict[str, Any]):
    """The preset with the initial positions given as parameters (unset: the preset's)."""
    try:
        params = load_params(values['preset'])
    except ParameterError as error:
        raise StartupError(f'parameter preset: {error}') from None
    overrides = {f'position_{axis}_m': float(values[f'initial_position_{axis}_m'])
                 for axis in AXES if values[f'initial_position_{axis}_m'] is not None}
    if not overrides:
        return params
    try:
        return dataclasses.replace(params, initial=dataclasses.replace(params.initial, **overrides))
    except ParameterError as error:
        raise StartupError(f'parameter initial_position_*: {error}') from None
