"""An event-driven reference of the plant: ``solve_ivp`` with stuck and sliding modes.

The check on the stepper's exact friction (:mod:`.stick_slip`), and nothing else
uses it.  It integrates the same equations in a different way and shares none of
the stepper's friction code (only the valve, flow and pressure functions of
:mod:`.kernel`; the equations per mode are :mod:`.event_model`'s):

- each axis is either **stuck** (v = 0, x frozen; the friction is whatever force
  keeps it there) or **sliding** one way;
- ``solve_ivp`` runs each mode combination as a smooth ODE and stops at events: a
  sliding velocity reaching zero, a sliding piston reaching an end stop (inelastic:
  it rests there), a stuck axis whose holding force exceeds its static friction
  L(0) (on a stop only the pull away from it counts);
- at each event (and each control instant) the axes at rest get their modes from
  the accelerations: an axis sticks if the holding force it needs is within static
  friction, else it slides the way it accelerates.

The closed loop is the one of :func:`closed_loop.simulate`: the P law
``pneu_control.logic.p_law_voltage`` sampled every control period, its commands
held over the period (zero-order hold).  Slow (seconds per simulated second);
for tests and benchmarks.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from pneu_control.logic import p_law_voltage

from . import kernel as k
from .closed_loop import SimulationResult, StepScenario, _splitter
from .event_model import STUCK, EventModel
from .packing import initial_state
from .params import PlantParams
from .plant import DEFAULT_PERIOD_S

_MAX_EVENTS_PER_PERIOD = 200


def _tolerances(params: PlantParams, rtol: float) -> np.ndarray:
    scale = np.empty(k.N_STATE)
    for offset, cyl in ((0, params.cylinder_a), (k.STATE_AXIS, params.cylinder_b)):
        scale[offset + k.X] = cyl.stroke_m
        scale[offset + k.V] = 1.0
        scale[offset + k.P1] = scale[offset + k.P2] = cyl.supply_pressure_pa
        scale[offset + k.XR] = 1.0
    return scale * rtol


def _advance_period(model: EventModel, y: np.ndarray, modes: tuple[int, int], t0: float,
                    t1: float, method: str, rtol: float, atol: np.ndarray
                    ) -> tuple[np.ndarray, tuple[int, int]]:
    """Integrate [t0, t1] under the held commands, switching modes at events."""
    t = t0
    modes = model.choose_modes(y, modes)
    for _ in range(_MAX_EVENTS_PER_PERIOD):
        tagged = model.events(y, modes)
        sol = solve_ivp(lambda _t, s: model.derivative(s, modes), (t, t1), y, method=method,
                        rtol=rtol, atol=atol, events=[fn for _, _, fn in tagged])
        if sol.status < 0:
            raise RuntimeError(f'solve_ivp failed at t = {t:.6f} s: {sol.message}')
        if sol.status == 0:
            return sol.y[:, -1].copy(), modes
        # the earliest terminal event
        hits = [(ev[0], n) for n, ev in enumerate(sol.t_events) if len(ev)]
        t_hit, n = min(hits)
        axis, kind, _ = tagged[n]
        y = sol.y_events[n][0].copy()
        t = float(t_hit)
        o = model.axes[axis].offset
        leave = [False, False]
        if kind in ('stop', 'end'):
            y[o + k.V] = 0.0
            if kind == 'end':
                y[o + k.X] = 0.0 if modes[axis] < 0 else model.axes[axis].stroke
            modes = tuple(STUCK if i == axis else modes[i] for i in range(2))
        else:
            leave[axis] = True
        for i in range(2):   # a stuck axis stays exactly where it is
            if modes[i] == STUCK:
                y[model.axes[i].offset + k.V] = 0.0
        modes = model.choose_modes(y, modes, tuple(leave))
        if t >= t1:
            return y, modes
    raise RuntimeError(f'more than {_MAX_EVENTS_PER_PERIOD} mode changes in the period '
                       f'starting at {t0:.6f} s')


def simulate_events(params: PlantParams, scenario: StepScenario = StepScenario(),
                    period_s: float = DEFAULT_PERIOD_S, method: str = 'DOP853',
                    rtol: float = 1e-9, open_loop_v: tuple[float, float] | None = None
                    ) -> SimulationResult:
    """The closed loop of :func:`closed_loop.simulate`, integrated event by event.

    :param params: validated plant parameters.
    :param scenario: the setpoint step.
    :param period_s: control period [s] of the zero-order hold.
    :param method: ``solve_ivp`` method.
    :param rtol: relative tolerance; absolute tolerances follow each state's scale.
    :param open_loop_v: hold these valve voltages [V] instead of the P law (open loop).
    """
    model = EventModel(params)
    splitter = _splitter(params)
    before = np.array(splitter.split(scenario.initial_setpoint_m))
    after = np.array(splitter.split(scenario.setpoint_m))
    gain = params.control.gain_v_per_m
    atol = _tolerances(params, rtol)
    n_steps = int(round(scenario.duration_s / period_s))
    step_index = int(np.ceil(scenario.t_step_s / period_s - 1e-9))
    y = initial_state(params)
    states = np.empty((n_steps + 1, k.N_STATE))
    commands = np.empty((n_steps + 1, 2))
    setpoints = np.empty((n_steps + 1, 2))
    modes = (STUCK, STUCK)
    for step in range(n_steps + 1):
        target = after if step >= step_index else before
        states[step] = y
        if open_loop_v is None:
            model.u[0] = p_law_voltage(gain, target[0], y[k.X])
            model.u[1] = p_law_voltage(gain, target[1], y[k.STATE_AXIS + k.X])
        else:
            model.u[:] = open_loop_v
        for i, cyl in enumerate((params.cylinder_a, params.cylinder_b)):
            if cyl.valve.spool_time_constant_s <= 0.0:   # as the stepper stores it
                y[model.axes[i].offset + k.XR] = k.spool_target(model.u[i], cyl.valve.dead_zone_v)
        commands[step] = model.u
        setpoints[step] = target
        if step < n_steps:
            y, modes = _advance_period(model, y, modes, step * period_s, (step + 1) * period_s,
                                       method, rtol, atol)
    t = np.arange(n_steps + 1) * period_s
    return SimulationResult(params, scenario, t, states, commands, setpoints,
                            np.full(4, np.nan))
