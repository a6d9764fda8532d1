"""Which of a graph worker's forked graphs step and which wait at their gate (ROS-free).

The rule of :mod:`pneu_twin.graph_worker`'s lanes: up to ``lanes`` plants step at once; a
request beyond them (or behind a child already waiting) is forked **gated**, and gates
open first come first as plants end (:data:`STEPPED` from a child) or children are
stopped alone.  Here: the worker's record of each child, the child's side of its gate,
the rule, and the worker's ``--lanes`` option.
"""
from __future__ import annotations

import os
import select
from dataclasses import dataclass

STEPPED = b'S'   # child -> worker: my plant has ended, the next graph may step
GO = b'G'        # worker -> gated child: step now
# the first line of a gated child's log
GATED_LINE = '[graph-worker] gated: the plant steps once a lane is free'


@dataclass
class Child:
    """A forked graph: its request's seq, its status pipe (read end) and, while it is
    gated, the write end of its gate."""

    pid: int
    seq: int
    status_fd: int
    go_fd: int | None
    stepped: bool = False
    stopping: bool = False    # sent its stop alone ({"stop": n}): holds no lane


class Gate:
    """A gated child's start (``done()``): the worker wrote :data:`GO`, or died (the
    end of the pipe; the parent-death signal then stops this child)."""

    def __init__(self, fd: int) -> None:
        self._fd = fd
        self._open = False

    def done(self) -> bool:
        if not self._open and select.select([self._fd], [], [], 0)[0]:
            os.read(self._fd, 1)
            self._open = True
        return self._open


def stepping(children: list[Child]) -> int:
    """How many children's plants step (their gates open, their plants not ended, not
    stopped alone)."""
    return sum(1 for child in children
               if child.go_fd is None and not child.stepped and not child.stopping)


def waiting(children: list[Child]) -> bool:
    """Some child waits at its gate (and has not been stopped)."""
    return any(child.go_fd is not None and not child.stopping for child in children)


def must_wait(children: list[Child], lanes: int) -> bool:
    """A new request's child is gated: ``lanes`` plants step, or an older child waits at
    its gate (first come first: the new one must not take the lane it is waiting for)."""
    return stepping(children) >= lanes or waiting(children)


def open_gates(children: list[Child], lanes: int) -> None:
    """Start gated children, first come first, while fewer than ``lanes`` plants step."""
    free = lanes - stepping(children)
    for child in children:
        if free <= 0:
            return
        if child.go_fd is not None and not child.stopping:
            try:
                os.write(child.go_fd, GO)
            except OSError:      # it has ended already (stopped): its reply follows
                pass
            os.close(child.go_fd)
            child.go_fd = None
            free -= 1


def parse_lanes(argv: list[str]) -> int:
    """``--lanes N`` (default 1): how many graphs may step at once.

    :raises SystemExit: another argument, or N not an integer >= 1 (status 2).
    """
    import argparse

    parser = argparse.ArgumentParser(prog='python -m pneu_twin.graph_worker')
    parser.add_argument('--lanes', type=int, default=1, metavar='N',
                        help='graphs stepping at once, >= 1 (default 1)')
    lanes = parser.parse_args(argv).lanes
    if lanes < 1:
        parser.error(f'--lanes {lanes} is outside the allowed range [1, inf)')
    return lanes
