"""A long-lived, warmed-up process that runs composed graphs for the study (``pneu doe``).

``python -m pneu_twin.graph_worker [--lanes N]``, started once per study by the study
(:class:`pneu_twin.study.doe_workers.GraphWorker`) under the supervisor and
:mod:`pneu_twin.lifeline`, like every node process.  Why: a child process per trial
paid Python's, rclpy's and the model's (numba) start-up before every trial, about
20 s on a loaded 2-core machine.  This process pays it once: it imports rclpy, the
nodes and the bag writer, loads the compiled model kernel and the message types'
C type support, and then, for each trial, **forks**.  One worker serves every job
of the study (``--lanes``, ``pneu doe --jobs``): up to that many graphs step at once,
each a child of its own, so the warm-up (about 2.5 s of CPU) is paid once, not once
per job.  The forked child inherits all of that warm and is otherwise the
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
- Requests may come before the last one's reply (``pneu doe`` sends a lane's next trial
  while its current one runs): up to ``--lanes`` graphs step at a time; a request
  beyond them is forked at once and **gated**: its child creates its nodes (so their
  discovery and the plant's 1 s discovery settle run meanwhile) and spins them without
  the plant and its setpoint-free start, until this process opens its gate (``GO`` on
  a pipe) when a stepping child says its plant has ended (``STEPPED`` on its status
  pipe); gates open in the order the requests came (the rule:
  :mod:`pneu_twin.graph_lanes`).  So the next trial's
  start-up (about 1.5 s) overlaps a running one, and that one's wind-down (flush,
  drain, bag close, exit) overlaps the next one's stepping.  A child's exit is seen
  as the end of its status pipe.
- ``{"stop": n}`` stops request ``n``'s graph alone (a trial past its time limit): its
  child gets SIGINT, its graph stops cleanly, and its reply follows as usual; the
  other graphs go on.
- End of stdin: exit 0 at once (``os._exit`` after flushing: nothing to clean up, and
  the interpreter's teardown took ~0.8 s of the study's end, each worker in turn).

Stopping: a stop signal to this process while a child runs is passed on to the
child (in a process group of its own, so it gets each signal once), whose graph then
stops cleanly (its bag is closed complete); this process waits for it, replies, and
exits with its status.  A signal while idle ends this process
at once (status 130, 129 for SIGHUP).  A child whose worker
died gets SIGTERM from the kernel (parent-death signal), as a node whose launcher died.
"""
from __future__ import annotations

import gc
import json
import os
import select
import signal
import sys

from pneu_twin.graph_lanes import (GATED_LINE, STEPPED, Child, Gate, must_wait, open_gates,
                                   parse_lanes)
from pneu_twin.graph_warm_up import warm_up

READY = 'pneu-graph-worker: ready'
REPLY = 'pneu-graph-worker: reply '
STOP_EXIT = {signal.SIGINT: 130, signal.SIGTERM: 130, signal.SIGHUP: 129}


class _Stops:
    """This process's stop signals: end at once while idle; while children run, pass
    the signal on to each of them (their clean stop) and wait for them.  The signals
    are blocked around each fork (:func:`start_child`), so one that comes meanwhile is
    handled once the new child's pid is known, and never by the child itself."""

    def __init__(self) -> None:
        self.children: set[int] = set()
        # children sent their stop alone ({"stop": n}): the next stop signal of this
        # process is not passed on to them, as it would be their second ("stop now" to
        # their recorders: no drain); a later one is
        self.stopped_alone: set[int] = set()
        self.seen: int | None = None
        for signum in STOP_EXIT:
            signal.signal(signum, self._handle)

    def _handle(self, signum: int, _frame: object) -> None:
        self.seen = STOP_EXIT[signal.Signals(signum)]
        if not self.children:
            raise SystemExit(self.seen)
        for pid in list(self.children):
            if pid in self.stopped_alone:
                self.stopped_alone.discard(pid)
            else:
                self.forward(pid, signum)

    @staticmethod
    def forward(pid: int, signum: int) -> None:
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            pass


def _stepped(fd: int) -> None:
    """Tell the worker this child's plant has ended."""
    try:
        os.write(fd, STEPPED)
    except OSError:       # the worker is gone: its death signal follows
        pass


def _child(request: dict, stops: _Stops, status_fd: int, go_fd: int | None,
           inherited: list[int]) -> None:
    """The forked child: the trial's graph, its output in its log; never returns.

    In a process group of its own, so a signal to the worker's group reaches it once,
    passed on by the worker (a second stop signal means "stop now" to the recorder).

    :param inherited: the worker's descriptors this child must not keep (the other
        children's pipes: a child's exit is seen as the end of its own).
    """
    status = 1
    try:
        for signum in STOP_EXIT:     # until the graph installs its own stop handling
            signal.signal(signum, signal.default_int_handler)
        os.setpgid(0, 0)
        # blocked since before the fork: one sent meanwhile to the worker's group
        # reached this child too and raises here (the worker passes it on as well)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_EXIT)
        if stops.seen is not None:   # the worker was stopping already
            raise KeyboardInterrupt
        for fd in inherited:
            os.close(fd)
        from pneu_twin.lifeline import set_parent_death_signal
        set_parent_death_signal()
        if os.getppid() != request['_worker_pid']:
            os._exit(130)            # the worker died before the call
        devnull = os.open(os.devnull, os.O_RDONLY)   # the requests are the worker's
        os.dup2(devnull, 0)
        os.close(devnull)
        log = os.open(request['log'], os.O_WRONLY | os.O_CREAT
                      | (os.O_APPEND if request.get('append') else os.O_TRUNC), 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        os.environ['ROS_DOMAIN_ID'] = str(int(request['domain_id']))
        if go_fd is not None:
            print(GATED_LINE, flush=True)
        from pneu_twin.graph_run import main
        if request['graph'].get('composed'):
            status = main([json.dumps(request['graph'])],
                          gate=None if go_fd is None else Gate(go_fd),
                          on_stepped=lambda: _stepped(status_fd))
        else:   # a process per node: the whole graph waits for its gate, then runs
            if go_fd is not None:
                select.select([go_fd], [], [])
            status = main([json.dumps(request['graph'])])
    except KeyboardInterrupt:        # stopped before the graph's own handling
        status = 130
    except BaseException:            # noqa: BLE001  reported in the log, status 1
        import traceback
        traceback.print_exc()
    finally:
        signal.pthread_sigmask(signal.SIG_BLOCK, STOP_EXIT)   # nothing may skip the exit
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(status)         # not the worker's exit handlers: they are not ours


def start_child(request: dict, stops: _Stops, children: list[Child], lanes: int) -> Child:
    """Fork the child for ``request``: gated if it :func:`must_wait`."""
    gated = must_wait(children, lanes)
    status_r, status_w = os.pipe()
    go_r, go_w = os.pipe() if gated else (None, None)
    inherited = [status_r] + ([go_w] if gated else []) + [
        fd for child in children for fd in (child.status_fd, child.go_fd) if fd is not None]
    sys.stdout.flush()
    sys.stderr.flush()
    request = {**request, '_worker_pid': os.getpid()}
    # a stop signal during the fork waits until the child's pid is known (and is not
    # handled by the child with this process's handler, which would pass it on to the
    # other children a second time: "stop now" to their recorders)
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_EXIT)
    try:
        pid = os.fork()
        if pid == 0:
            _child(request, stops, status_w, go_r, inherited)
        stops.children.add(pid)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
    os.close(status_w)
    if go_r is not None:
        os.close(go_r)
    return Child(pid, int(request['seq']), status_r, go_w)


def _reap(child: Child, stops: _Stops) -> None:
    """The child has exited (its status pipe ended): its reply."""
    os.close(child.status_fd)
    if child.go_fd is not None:
        os.close(child.go_fd)
        child.go_fd = None
    _pid, code = os.waitpid(child.pid, 0)
    stops.children.discard(child.pid)
    stops.stopped_alone.discard(child.pid)
    status = os.waitstatus_to_exitcode(code) if os.WIFEXITED(code) else 128 + os.WTERMSIG(code)
    print(REPLY + json.dumps({'seq': child.seq, 'status': status}), flush=True)


def _stop_one(request: dict, stops: _Stops, children: list[Child]) -> None:
    """``{"stop": n}``: SIGINT to request ``n``'s child (its graph stops cleanly), once;
    one that has ended already has its reply sent or coming, and while this process
    stops (``stops.seen``) every child has had its signal already.  A gated child
    stopped so never gets its gate and frees its place in the queue.  The stop signals
    are blocked meanwhile: one handled between the look at ``stops.seen`` and the
    SIGINT would make this the child's second."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_EXIT)
    try:
        for child in children:
            if child.seq == int(request['stop']) and not child.stopping and stops.seen is None:
                child.stopping = True
                stops.stopped_alone.add(child.pid)
                stops.forward(child.pid, signal.SIGINT)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def serve(stops: _Stops, lanes: int = 1) -> int:
    """Take requests from stdin and run their graphs, up to ``lanes`` stepping at once,
    until the end of stdin (0) or a stop signal (its status, once every child has ended
    and been answered)."""
    children: list[Child] = []
    stdin_fd = sys.stdin.fileno()
    reading, pending = True, b''
    while reading or children:
        fds = [child.status_fd for child in children] + ([stdin_fd] if reading else [])
        for fd in select.select(fds, [], [])[0]:
            if fd == stdin_fd:
                data = os.read(stdin_fd, 1 << 16)
                reading = bool(data)
                *lines, pending = (pending + data).split(b'\n')
                for line in filter(bytes.strip, lines):
                    request = json.loads(line)
                    if 'stop' in request:
                        _stop_one(request, stops, children)
                    elif stops.seen is not None:    # stopping: no new graph
                        print(REPLY + json.dumps({'seq': request['seq'], 'status': stops.seen}),
                              flush=True)
                    else:
                        children.append(start_child(request, stops, children, lanes))
                continue
            child = next(c for c in children if c.status_fd == fd)
            if os.read(fd, 64):
                child.stepped = True
            else:
                _reap(child, stops)
                children.remove(child)
        open_gates(children, lanes)
        if stops.seen is not None and not children:
            return stops.seen
    return 0


def main(argv: list[str] | None = None) -> int:
    lanes = parse_lanes(sys.argv[1:] if argv is None else argv)
    stops = _Stops()
    # the node processes' settings (pneu_twin.launcher): logs on stdout, plain text
    os.environ.setdefault('RCUTILS_LOGGING_USE_STDOUT', '1')
    os.environ['RCUTILS_COLORIZED_OUTPUT'] = '0'
    warm_up()
    # What the warm-up loaded stays: no collection walks it again, here or in the
    # forked children (whose collections then see only the trial's own objects)
    gc.collect()
    gc.freeze()
    print(READY, flush=True)
    return serve(stops, lanes)


def _exit_now(status: int) -> None:
    """End this process without the interpreter's teardown (see the module docstring)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


if __name__ == '__main__':
    _exit_now(main())
