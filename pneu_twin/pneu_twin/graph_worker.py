"""A long-lived, warmed-up process that runs composed graphs one after another (``pneu doe``).

``python -m pneu_twin.graph_worker``, started once per job by the study
(:class:`pneu_twin.study.doe_workers.GraphWorker`) under the supervisor and
:mod:`pneu_twin.lifeline`, like every node process.  Why: a child process per trial
paid Python's, rclpy's and the model's (numba) start-up before every trial, about
20 s on a loaded 2-core machine.  This process pays it once: it imports rclpy, the
nodes and the bag writer and loads the compiled model kernel, and then, for each
trial, **forks**.  The forked child inherits all of that warm and is otherwise the
child process a trial always had: it joins the trial's ROS domain through its
environment (``ROS_DOMAIN_ID``, set before its rclpy context exists), runs
:func:`pneu_twin.graph_run.main` (the composed graph, its own DDS participant, its
own bag), with its output in the trial's log, and exits with the graph's status.
Nothing ROS is initialised here before a fork (no context, no DDS participant, no
threads of rclpy), so every child starts clean, and whatever one trial leaves
behind (signal handlers, its stop watchdog, rcutils' logging state) ends with it.

The protocol, one JSON object per line:

- stdin, one request per graph: ``{"seq": n, "graph": <graph_run.host_process
  description>, "domain_id": id, "log": path, "append": bool}``.
- stdout: :data:`READY` once warm, then after each graph ``REPLY {"seq": n,
  "status": s}`` with the child's exit status (128 + N for a child killed by signal N).
- End of stdin: exit 0 at once (``os._exit`` after flushing: this process holds nothing
  to clean up between graphs, and the interpreter's own teardown of rclpy, numba and
  the rest took about 0.8 s of the study's end, each worker in turn).

Stopping: a stop signal to this process while a child runs is passed on to the
child (in a process group of its own, so it gets each signal once), whose graph then
stops cleanly (its bag is closed complete); this process waits for it, replies, and
exits with its status.  A signal while idle ends this process
at once (status 130, 129 for SIGHUP).  A child whose worker
died gets SIGTERM from the kernel (parent-death signal), as a node whose launcher died.
"""
from __future__ import annotations

import json
import os
import signal
import sys

READY = 'pneu-graph-worker: ready'
REPLY = 'pneu-graph-worker: reply '
STOP_EXIT = {signal.SIGINT: 130, signal.SIGTERM: 130, signal.SIGHUP: 129}


class _Stops:
    """This process's stop signals: end at once while idle; while a child runs, pass
    the signal on to it (its clean stop) and wait for it."""

    def __init__(self) -> None:
        self.child: int | None = None   # 0 while forking
        self.seen: int | None = None
        self.pending: int | None = None    # a signal that came while forking
        for signum in STOP_EXIT:
            signal.signal(signum, self._handle)

    def _handle(self, signum: int, _frame: object) -> None:
        self.seen = STOP_EXIT[signal.Signals(signum)]
        if self.child is None:
            raise SystemExit(self.seen)
        if self.child == 0:
            self.pending = signum
        else:
            self.forward(signum)

    def forward(self, signum: int) -> None:
        try:
            os.kill(self.child, signum)
        except ProcessLookupError:
            pass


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


def _child(request: dict, stops: _Stops) -> None:
    """The forked child: the trial's graph, its output in its log; never returns.

    In a process group of its own, so a signal to the worker's group reaches it once,
    passed on by the worker (a second stop signal means "stop now" to the recorder).
    """
    status = 1
    try:
        for signum in STOP_EXIT:     # until the graph installs its own stop handling
            signal.signal(signum, signal.default_int_handler)
        os.setpgid(0, 0)
        if stops.seen is not None:   # a signal came before the handlers above
            raise KeyboardInterrupt
        from pneu_twin.lifeline import set_parent_death_signal
        set_parent_death_signal()
        if os.getppid() != request['_worker_pid']:
            os._exit(130)            # the worker died before the call
        log = os.open(request['log'], os.O_WRONLY | os.O_CREAT
                      | (os.O_APPEND if request.get('append') else os.O_TRUNC), 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        os.environ['ROS_DOMAIN_ID'] = str(int(request['domain_id']))
        from pneu_twin.graph_run import main
        status = main([json.dumps(request['graph'])])
    except KeyboardInterrupt:        # stopped before the graph's own handling
        status = 130
    except BaseException:            # noqa: BLE001  reported in the log, status 1
        import traceback
        traceback.print_exc()
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(status)         # not the worker's exit handlers: they are not ours


def run_request(request: dict, stops: _Stops) -> int:
    """Fork the child for ``request`` and wait for it; its exit status."""
    sys.stdout.flush()
    sys.stderr.flush()
    request = {**request, '_worker_pid': os.getpid()}
    stops.child = 0      # forking: a signal now is passed on once the pid is known
    try:
        pid = os.fork()
        if pid == 0:
            _child(request, stops)
        stops.child = pid
        if stops.pending is not None:
            stops.forward(stops.pending)
        _pid, code = os.waitpid(pid, 0)
    finally:
        stops.child = None
    return os.waitstatus_to_exitcode(code) if os.WIFEXITED(code) else 128 + os.WTERMSIG(code)


def main() -> int:
    stops = _Stops()
    # the node processes' settings (pneu_twin.launcher): logs on stdout, plain text
    os.environ.setdefault('RCUTILS_LOGGING_USE_STDOUT', '1')
    os.environ['RCUTILS_COLORIZED_OUTPUT'] = '0'
    warm_up()
    print(READY, flush=True)
    for line in sys.stdin:
        if not line.strip():
            continue
        request = json.loads(line)
        status = run_request(request, stops)
        print(REPLY + json.dumps({'seq': request['seq'], 'status': status}), flush=True)
        if stops.seen is not None:   # the supervisor asked us to stop
            return stops.seen
    return 0


def _exit_now(status: int) -> None:
    """End this process without the interpreter's teardown (see the module docstring)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


if __name__ == '__main__':
    _exit_now(main())
