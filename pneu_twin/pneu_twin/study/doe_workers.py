"""A long-lived graph worker for the study's trials: one process for every job, graph after graph.

ROS-free (the graphs run in :mod:`pneu_twin.graph_worker`, a child process under the
supervisor, :class:`pneu_twin.launcher.Launcher`).  The worker pays Python's, rclpy's
and the model's start-up once (about 2.5 s of CPU; it was once per job); each trial
then costs only its graph (a child forked from the warm worker, on the trial's own
leased domain, with fresh nodes and its own bag).  It has one **lane** per job: up to
that many graphs step at once.  A trial past its time limit has its graph stopped
alone (the others go on); a worker that dies or is interrupted is stopped and
dropped, which fails every trial it held, and the next trial starts a fresh one.

The pool that lends it to the trials' threads: :mod:`.doe_worker_pool`.  Each lane
takes up to :data:`PIPELINE_DEPTH` trials at once: the next one's graph
starts up (gated) while the current one steps, and steps once a stepping plant has
ended (:mod:`pneu_twin.graph_worker`).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..launcher import Launcher, ModuleProcess

WORKER_MODULE = 'pneu_twin.graph_worker'
WORKER_NAME = 'graph-worker'
# the worker's protocol lines (pneu_twin.graph_worker.READY / REPLY; not imported:
# that module is the ROS side)
READY = 'pneu-graph-worker: ready'
REPLY = 'pneu-graph-worker: reply '
POLL_S = 0.2    # how often a waiting trial looks at its cancel flag [s]
# Trials a lane holds at once: one stepping, the next one starting up behind it.
# More would only queue: the gated ones wait for a stepping one, one at a time.
PIPELINE_DEPTH = 2
# A graph past its time limit is told to stop (SIGINT: a clean stop, its bag closed);
# if it has not ended this long after [s], the whole worker is stopped.
STOP_ONE_GRACE_S = 15.0
CLOSE_WAIT_S = 5.0   # an idle worker told to end (end of its input) has this long [s]


@dataclass(frozen=True)
class WorkerOutcome:
    """How one graph run in a worker ended.

    :param ended: ``'done'`` (the graph ran and stopped; see ``status``),
        ``'died'`` (the worker ended without a reply), ``'timeout'``, ``'interrupted'``.
    :param status: the graph's exit status (:func:`pneu_twin.graph_run.run_graph`)
        when done, else the worker's exit status if it ended, else None.
    :param output: the worker's own output lines when it died (import errors), else ''.
    """

    ended: str
    status: int | None = None
    output: str = ''


def worker_env() -> dict[str, str]:
    """A worker's environment: this process's, discovery on localhost, and no
    ``ROS_DOMAIN_ID`` (each graph's child sets its trial's leased domain)."""
    env = {key: value for key, value in os.environ.items() if key != 'ROS_DOMAIN_ID'}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


class GraphWorker:
    """One :mod:`pneu_twin.graph_worker` process and its supervisor.

    :param lanes: how many of its graphs may step at once (its ``--lanes``).
    """

    def __init__(self, lanes: int = 1) -> None:
        self._launcher = Launcher(out=None, env=worker_env(), prefix=False, stdin=True)
        self._launcher.start([ModuleProcess(WORKER_NAME, WORKER_MODULE,
                                            ('--lanes', str(lanes)))])
        self._process = self._launcher[WORKER_NAME]
        self._seq = 0
        self._send_lock = threading.Lock()   # its trials' threads (one per slot)
        self._stop_lock = threading.Lock()
        self._stopped = False
        self._interrupted = False

    @property
    def alive(self) -> bool:
        return self._process.returncode is None

    @property
    def usable(self) -> bool:
        """Alive and not told to stop: it may take another trial (a stopping worker
        answers every new request with its stop status at once)."""
        return self.alive and not (self._stopped or self._interrupted)

    def run(self, graph: Mapping[str, Any], domain_id: int, log: Path, append: bool,
            timeout_s: float, cancel: threading.Event | None = None) -> WorkerOutcome:
        """Run one graph (a :func:`pneu_twin.graph_run.host_process` description) on
        ``domain_id`` with its output in ``log``; wait for its end, at most ``timeout_s``
        [s] of wall time (start-up of a fresh worker included) after the graph its lane
        runs before it (:data:`PIPELINE_DEPTH`), so ``PIPELINE_DEPTH * timeout_s`` in all.

        A timeout stops this graph alone (:meth:`_stop_graph`); an interrupt stops the
        worker (its graphs stop cleanly first).
        """
        with self._send_lock:
            self._seq += 1
            seq = self._seq
            marker = f'{REPLY}{{"seq": {seq},'
            request = {'seq': seq, 'graph': dict(graph), 'domain_id': domain_id,
                       'log': str(log), 'append': append}
            sent = self._process.send(json.dumps(request))
        deadline = time.monotonic() + PIPELINE_DEPTH * timeout_s
        if not sent:
            return self._died()
        while not self._process.wait_for_line(marker, POLL_S):
            if not self.alive:
                if self._process.wait_for_line(marker, 0.0):   # replied, then ended
                    break
                return self._died()
            if cancel is not None and cancel.is_set():
                self.stop()
                return WorkerOutcome('interrupted')
            if time.monotonic() > deadline:
                self._stop_graph(seq, marker)
                return WorkerOutcome('timeout')
        line = next(text for text in reversed(self._process.output().splitlines())
                    if text.startswith(marker))
        return WorkerOutcome('done', int(json.loads(line[len(REPLY):])['status']))

    def _stop_graph(self, seq: int, marker: str) -> None:
        """Stop request ``seq``'s graph alone (cleanly) and wait for its reply, at most
        :data:`STOP_ONE_GRACE_S`; then, or if the request cannot be sent, the worker.
        A worker already stopping has sent every graph its stop: nothing more (a second
        SIGINT would mean "stop now" to that graph's recorder)."""
        if self._stopped or self._interrupted:
            return
        with self._send_lock:
            sent = self._process.send(json.dumps({'stop': seq}))
        if sent and self._process.wait_for_line(marker, STOP_ONE_GRACE_S):
            return
        self.stop()

    def _died(self) -> WorkerOutcome:
        self._process.join_output()
        lines = [line for line in self._process.output().splitlines()
                 if line and line != READY and not line.startswith(REPLY)]
        return WorkerOutcome('died', self._process.returncode, '\n'.join(lines[-20:]))

    def stop(self, grace_s: float = 15.0) -> None:
        """End the worker: its graphs stop cleanly (SIGINT), an idle worker exits.

        Once: several trials of a worker may ask (a cancel), and a second SIGINT, passed on
        to the graphs, would mean "stop now" to their recorders (no drain: a bag
        without its last states and run-end record).  A second caller waits for the
        first one's stop."""
        with self._stop_lock:
            if not self._stopped:
                self._stopped = True
                if self._interrupted:    # SIGINT sent already: not a second one
                    try:
                        self._process.proc.wait(grace_s)
                    except subprocess.TimeoutExpired:
                        pass             # the supervisor's escalation follows
                self._launcher.stop(grace_s)

    def interrupt(self) -> None:
        """Send the worker its stop (SIGINT: its graphs stop cleanly) now, once, without
        waiting: the study's Ctrl-C, which does not wait for each trial's next look at
        its cancel flag (:data:`POLL_S`).  :meth:`stop` then waits for the worker."""
        with self._stop_lock:
            if self._stopped or self._interrupted or not self.alive:
                return
            self._interrupted = True
            self._process.stop_requested = True
            self._process.signal(signal.SIGINT)

    @property
    def ready(self) -> bool:
        """Warm: its imports are done (it said :data:`READY`)."""
        return self._process.wait_for_line(READY, 0.0)

    def close(self) -> None:
        """End an idle worker by closing its input (one still warming up is stopped at
        once), then make sure it is gone."""
        self.end_input()
        self.join()

    def end_input(self) -> None:
        """Tell an idle worker to end (close its input) without waiting for it; one
        still warming up is stopped at once."""
        if not self.ready:
            self.stop()
            return
        stdin = self._process.proc.stdin
        if stdin is not None and not stdin.closed:
            try:
                stdin.close()
            except BrokenPipeError:
                pass

    def join(self) -> None:
        """Wait (at most :data:`CLOSE_WAIT_S`) for a worker told to end, then make sure
        it is gone."""
        try:
            self._process.proc.wait(CLOSE_WAIT_S)
        except Exception:     # subprocess.TimeoutExpired: the supervisor stops it
            pass
        self._launcher.stop()
