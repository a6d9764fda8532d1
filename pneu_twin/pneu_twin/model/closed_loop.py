"""Offline closed-loop simulation: splitter, two P controllers and the plant, in lock-step.

The loop is the one the ROS graph runs in lock-step sim time: at each control
instant t_k the controllers read the state at t_k and command the valves, the
plant holds those commands for one period and advances to t_{k+1}.  The control
law is ``pneu_control.logic.p_law_voltage``, the function the controller node
calls, compiled into the loop (:mod:`.loop_kernel`).

:func:`simulate_batch` runs many parameter sets in one compiled call (the L9 trials,
the 81-run factorial); :func:`simulate` is a batch of one.  Beside the result, the
two questions every study asks of it, answered once: :func:`settling_time_s` (as
``pneu analyse`` defines it) and :func:`position_gap` (a recorded run against the
simulation of the same step).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from pneu_control.logic import SetpointSplitter

from ..analysis.run_analysis import analyse_run
from ..analysis.step import DEFAULT_BAND
from ..run import AxisSeries, Run, SetpointEvents
from . import kernel as k
from .loop_kernel import run_closed_loop
from .packing import initial_state, pack
from .params import PlantParams
from .plant import (DEFAULT_PERIOD_S, DEFAULT_REST_SUBSTEP_S, DEFAULT_SUBSTEP_S,
                    substeps_per_period)


@dataclass(frozen=True)
class StepScenario:
    """A setpoint step of the total position X, offline or through the graph.

    :param setpoint_m: total setpoint after the step [m].
    :param duration_s: simulated (plant) time [s], in (0, 3600].
    :param t_step_s: instant of the step [s], in [0, duration).
    :param initial_setpoint_m: total setpoint before the step [m].
    :param period_s: control period [s], > 0.
    """

    setpoint_m: float = 0.1
    duration_s: float = 5.0
    t_step_s: float = 0.0
    initial_setpoint_m: float = 0.0
    period_s: float = DEFAULT_PERIOD_S

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and 0.0 < self.duration_s <= 3600.0):
            raise ValueError(f'duration = {self.duration_s!r} s is outside the allowed range '
                             '(0, 3600] s')
        if not (math.isfinite(self.t_step_s) and 0.0 <= self.t_step_s < self.duration_s):
            raise ValueError(f't_step = {self.t_step_s!r} s is outside the allowed range '
                             f'[0, {self.duration_s}) s')
        if not (math.isfinite(self.period_s) and self.period_s > 0.0):
            raise ValueError(f'period = {self.period_s!r} s must be a finite number > 0 s')

    @property
    def samples(self) -> int:
        """States per axis of a complete run: steps + 1 (state 0 included)."""
        return int(round(self.duration_s / self.period_s)) + 1


@dataclass(frozen=True)
class SimulationResult:
    """Time series of one closed-loop run.

    :param params: the parameters simulated.
    :param scenario: the setpoint scenario.
    :param t_s: control instants [s], shape (n+1,).
    :param states: kernel states at those instants, shape (n+1, 10).
    :param commands_v: valve voltages [V] applied from each instant on, shape (n+1, 2)
        (the last row is what the controllers would command next).
    :param setpoints_m: setpoints of A and B [m] at each instant, shape (n+1, 2).
    :param mass_in_kg: mass delivered into chambers a1, a2, b1, b2 over the run [kg].
    :param friction_work_j: work done against the friction of A and B over the run [J].
    """

    params: PlantParams
    scenario: StepScenario
    t_s: np.ndarray
    states: np.ndarray
    commands_v: np.ndarray
    setpoints_m: np.ndarray
    mass_in_kg: np.ndarray
    friction_work_j: np.ndarray | None = None

    def axis(self, name: str) -> AxisSeries:
        """Cylinder ``'a'`` or ``'b'`` as the series a bag gives (positions, velocities,
        chamber pressures)."""
        o = _axis_offset(name)
        s = self.states
        return AxisSeries(self.t_s, s[:, o + k.X], s[:, o + k.V], s[:, o + k.P1], s[:, o + k.P2])

    @property
    def position_a_m(self) -> np.ndarray:
        """Cylinder A's piston position [m] at each instant, 0 = retracted."""
        return self.states[:, k.X]

    @property
    def position_b_m(self) -> np.ndarray:
        """Cylinder B's piston position [m] (relative to A's rod) at each instant."""
        return self.states[:, k.STATE_AXIS + k.X]

    @property
    def velocity_a_m_s(self) -> np.ndarray:
        """Cylinder A's piston velocity [m/s], positive extending."""
        return self.states[:, k.V]

    @property
    def velocity_b_m_s(self) -> np.ndarray:
        """Cylinder B's piston velocity [m/s], positive extending."""
        return self.states[:, k.STATE_AXIS + k.V]

    @property
    def total_m(self) -> np.ndarray:
        """Total position X = x_a + x_b [m], eq. (4)."""
        return self.position_a_m + self.position_b_m

    def run(self) -> Run:
        """The run as the analysis and plots take it (the same type a bag gives)."""
        sc = self.scenario
        ratio = self.params.control.split_ratio_a
        times, totals = [sc.t_step_s], [sc.setpoint_m]
        if sc.t_step_s > 0.0:
            times, totals = [0.0, sc.t_step_s], [sc.initial_setpoint_m, sc.setpoint_m]
        t = np.array(times)
        x = np.array(totals)
        return Run(a=self.axis('a'), b=self.axis('b'), setpoint=SetpointEvents(t, x),
                   setpoint_a=SetpointEvents(t, ratio * x),
                   setpoint_b=SetpointEvents(t, (1.0 - ratio) * x),
                   source='simulation')


def _axis_offset(name: str) -> int:
    if name not in ('a', 'b'):
        raise ValueError(f"axis {name!r}: 'a' or 'b'")
    return 0 if name == 'a' else k.STATE_AXIS


def settling_time_s(source: SimulationResult | Run, band: float = DEFAULT_BAND) -> float | None:
    """Settling time [s] of the total position X after the first setpoint step, as
    ``pneu analyse`` defines it (:mod:`pneu_twin.analysis.step`).

    :param source: a simulation, or a run (a bag read back) analysed the same way.
    :param band: settling band, fraction of the step [-].
    :returns: None when X does not settle within the run (or the run has no step).
    """
    run = source.run() if isinstance(source, SimulationResult) else source
    steps = analyse_run(run, band=band).steps
    return steps[0].total.settling_time_s if steps else None


@dataclass(frozen=True)
class PositionGap:
    """A run against the simulation of the same step, sample for sample.

    :param samples: samples compared (the simulation's).
    :param max_m: largest |run - simulation| of A's and B's positions over them [m].
    :param final_m: largest |run - simulation| of A's and B's final positions [m].
    """

    samples: int
    max_m: float
    final_m: float


def position_gap(run: Run, result: SimulationResult) -> PositionGap:
    """How far a run (a lock-step graph's bag) is from the offline simulation.

    The lock-step graph computes the same states, so a healthy run's gap is 0.

    :raises ValueError: the run holds fewer samples of A or B than the simulation.
    """
    n = len(result.t_s)
    if len(run.a.t_s) < n or len(run.b.t_s) < n:
        raise ValueError(f'the run holds {len(run.a.t_s)} states of A and {len(run.b.t_s)} '
                         f'of B; the simulation has {n}')
    gap_a = np.abs(run.a.position_m[:n] - result.position_a_m)
    gap_b = np.abs(run.b.position_m[:n] - result.position_b_m)
    return PositionGap(n, float(max(gap_a.max(), gap_b.max())), float(max(gap_a[-1], gap_b[-1])))


def _splitter(params: PlantParams) -> SetpointSplitter:
    return params.splitter()


def simulate_batch(param_sets: Sequence[PlantParams], scenario: StepScenario = StepScenario(),
                   period_s: float | None = None,
                   substep_s: float = DEFAULT_SUBSTEP_S,
                   rest_substep_s: float = DEFAULT_REST_SUBSTEP_S) -> list[SimulationResult]:
    """Closed-loop runs of many parameter sets in one call.

    :param param_sets: validated parameter sets (all must accept the scenario's setpoints).
    :param scenario: the setpoint step, the same for every set.
    :param period_s: control period [s]; None: the scenario's (given, it replaces the
        scenario's, so each result's scenario says the period it ran at).
    :param substep_s: longest integrator substep [s] while anything moves.
    :param rest_substep_s: longest substep [s] while both pistons rest.
    :raises ValueError: a setpoint outside a set's reachable range (names the set).
    """
    n_sets = len(param_sets)
    if n_sets == 0:
        return []
    if period_s is None:
        period_s = scenario.period_s
    elif period_s != scenario.period_s:
        scenario = replace(scenario, period_s=period_s)
    n_sub = substeps_per_period(period_s, substep_s)
    n_rest = substeps_per_period(period_s, rest_substep_s)
    n_steps = int(round(scenario.duration_s / period_s))
    # per-set setpoints of A and B before and after the step
    before = np.empty((n_sets, 2))
    after = np.empty((n_sets, 2))
    for i, params in enumerate(param_sets):
        splitter = _splitter(params)
        try:
            before[i] = splitter.split(scenario.initial_setpoint_m)
            after[i] = splitter.split(scenario.setpoint_m)
        except ValueError as error:
            raise ValueError(f'{params.name or f"set {i}"}: {error}') from None
    gains = np.array([p.control.gain_v_per_m for p in param_sets])
    packed = np.stack([pack(p) for p in param_sets])
    state = np.stack([initial_state(p) for p in param_sets])
    mass_in = np.zeros((n_sets, 4))
    work = np.zeros((n_sets, 2))
    states = np.empty((n_steps + 1, n_sets, k.N_STATE))
    commands = np.empty((n_steps + 1, n_sets, 2))
    setpoints = np.empty((n_steps + 1, n_sets, 2))
    step_index = int(math.ceil(scenario.t_step_s / period_s - 1e-9))
    run_closed_loop(state, packed, gains, before, after, step_index, n_steps, period_s, n_sub,
                    n_rest, states, commands, setpoints, mass_in, work)
    t = np.arange(n_steps + 1) * period_s
    return [SimulationResult(param_sets[i], scenario, t, states[:, i].copy(),
                             commands[:, i].copy(), setpoints[:, i].copy(), mass_in[i].copy(),
                             work[i].copy())
            for i in range(n_sets)]


def simulate(params: PlantParams, scenario: StepScenario = StepScenario(),
             period_s: float | None = None,
             substep_s: float = DEFAULT_SUBSTEP_S,
             rest_substep_s: float = DEFAULT_REST_SUBSTEP_S) -> SimulationResult:
    """One closed-loop run (a batch of one, so single and batch runs are the same code)."""
    return simulate_batch([params], scenario, period_s, substep_s, rest_substep_s)[0]
