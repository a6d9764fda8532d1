"""Where a trial's graph runs: in a long-lived worker or in a child process of its own.

ROS-free: both are child processes under the supervisor
(:class:`pneu_twin.launcher.Launcher`); the trial itself (attempts, bag analysis,
result file) is :mod:`.doe_runner`'s.
"""
from __future__ import annotations

import json
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from .doe_trials import TrialPlan

if TYPE_CHECKING:   # annotations only: the model's import costs numba's start-up
    from ..domain import DomainLease
    from ..launcher import ModuleProcess
    from ..model.closed_loop import StepScenario
    from .doe_worker_pool import WorkerPool


def trial_timeout_s(scenario: StepScenario) -> float:
    """Wall-time limit of one graph run [s]: generous, the machine may be loaded.

    A lock-step run takes ~1.7 s of wall time per simulated second on an idle
    2-core machine, plus ~3 s to start the five node processes.
    """
    return 60.0 + 20.0 * scenario.duration_s


def trial_graph(paths: Mapping[str, Path], plan: TrialPlan, scenario: StepScenario,
                composed: bool) -> ModuleProcess:
    """The trial's graph as one supervised process: what ``pneu launch --sim-time
    --params KEY.yaml --setpoint M --duration S --period P --record KEY.mcap`` runs.

    :raises ValueError: parameters the model refuses, or a setpoint beyond their reach
        (the one-line message names the field and the allowed range).
    """
    from pneu_control.logic import SetpointSplitter

    from ..graph_run import FIRST_INSTANT_NS, host_process
    from ..graph_wiring import graph_for_params
    from ..model.params import params_from_dict

    params = params_from_dict(dict(plan.params))
    SetpointSplitter(params.control.split_ratio_a, params.cylinder_a.stroke_m,
                     params.cylinder_b.stroke_m).check(scenario.setpoint_m)
    specs = graph_for_params(params, str(paths['yaml']), sim_time=True,
                             duration_s=scenario.duration_s, wait_for_setpoint=True,
                             record=str(paths['mcap']),
                             plant_parameters={'period_s': scenario.period_s})
    return host_process(specs, setpoint_m=scenario.setpoint_m,
                        setpoint_stamp_ns=FIRST_INSTANT_NS, composed=composed)


# A graph asked to stop (timeout, interrupt) stops its nodes in order first: this
# long before the supervisor sends SIGTERM [s].
STOP_GRACE_S = 15.0


def in_child(graph: ModuleProcess, log_path: Path, append: bool, lease: DomainLease,
             timeout_s: float, cancel: threading.Event | None,
             _pool: object = None) -> int | str:
    """Run the graph in a child process of its own: its exit status, or ``'timeout'``
    / ``'interrupted'``."""
    from ..launcher import Launcher

    start = time.monotonic()
    with open(log_path, 'a' if append else 'w') as log, \
            Launcher(out=log, env=_trial_env(lease), prefix=False) as supervisor:
        supervisor.start([graph])
        outcome = 'timeout'
        while (outcome == 'timeout' and time.monotonic() - start < timeout_s
               and not (cancel is not None and cancel.is_set())):
            outcome = supervisor.wait(until=graph.name, timeout_s=0.5)
        if outcome == 'timeout':
            supervisor.stop(STOP_GRACE_S)
            return 'interrupted' if cancel is not None and cancel.is_set() else 'timeout'
        return supervisor[graph.name].returncode


def in_worker(graph: ModuleProcess, log_path: Path, append: bool, lease: DomainLease,
              timeout_s: float, cancel: threading.Event | None,
              pool: WorkerPool) -> int | str:
    """Run the graph in one of the pool's workers: its exit status, ``'timeout'``,
    ``'interrupted'``, or what a worker that died said."""
    with pool.worker() as worker:
        # the host process's one argument is the graph's description (graph_run)
        outcome = worker.run(json.loads(graph.args[0]), lease.domain_id, log_path, append,
                             timeout_s, cancel)
    if outcome.ended == 'done':
        return outcome.status
    if outcome.ended == 'died':
        return (f'exit status {outcome.status}'
                + (f': {outcome.output.splitlines()[-1]}' if outcome.output else ''))
    return outcome.ended


def _trial_env(lease: DomainLease) -> dict[str, str]:
    """The graph's environment: this process's, on the trial's own domain."""
    import os
    return {**os.environ, **lease.env()}


def last_error(log: Path) -> str:
    """The most telling line of a failed run's log, for a one-line report."""
    try:
        lines = [line.strip() for line in log.read_text().splitlines() if line.strip()]
    except OSError:
        return 'no log'
    for line in reversed(lines):
        if 'error' in line.lower() or 'died' in line:
            return line
    return lines[-1] if lines else 'empty log'
