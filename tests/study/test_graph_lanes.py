"""The graph worker's lanes (:mod:`pneu_twin.graph_lanes`): which forked graphs step
and which wait at their gate.  The gate rule alone, on real pipes, without ROS: a
child is gated while ``lanes`` plants step, and gates open first come first as
plants end.  (The worker running two lanes' graphs at once is in test_doe_workers.)
"""
from __future__ import annotations

import os

import pytest

from pneu_twin.graph_lanes import GO, Child, must_wait, open_gates, parse_lanes, stepping


def _child(seq: int, gated: bool, stepped: bool = False) -> tuple[Child, int | None]:
    """A child record; for a gated one also the read end of its gate (what it reads)."""
    if not gated:
        return Child(pid=0, seq=seq, status_fd=-1, go_fd=None, stepped=stepped), None
    read_fd, write_fd = os.pipe()
    return Child(pid=0, seq=seq, status_fd=-1, go_fd=write_fd), read_fd


def _opened(read_fd: int) -> bool:
    """The gate's pipe carries GO and was closed by the worker."""
    data = os.read(read_fd, 8)
    os.close(read_fd)
    return data == GO


@pytest.mark.parametrize('lanes', [1, 2, 3])
def test_gates_open_while_fewer_than_lanes_plants_step(lanes):
    # one plant stepping, one ended (winding down), four gated in request order
    running, _ = _child(1, gated=False)
    ended, _ = _child(2, gated=False, stepped=True)
    gated = [_child(seq, gated=True) for seq in range(3, 7)]
    children = [running, ended, *(child for child, _ in gated)]
    assert stepping(children) == 1
    open_gates(children, lanes)
    # the first (lanes - 1) gated children in request order step now, the rest wait
    opened = [child.seq for child, _ in gated if child.go_fd is None]
    assert opened == list(range(3, 3 + lanes - 1))
    assert stepping(children) == lanes
    for child, read_fd in gated:
        if child.go_fd is None:
            assert _opened(read_fd)
        else:
            os.close(child.go_fd)
            os.close(read_fd)


def test_an_ended_plant_frees_its_lane_for_the_next_gate():
    first, _ = _child(1, gated=False)
    second, second_gate = _child(2, gated=True)
    children = [first, second]
    open_gates(children, 1)
    assert second.go_fd is not None          # one lane, one plant stepping: it waits
    first.stepped = True                     # the first plant ended (STEPPED)
    open_gates(children, 1)
    assert second.go_fd is None and _opened(second_gate)


def test_a_new_request_waits_behind_a_gated_one_even_with_a_lane_free():
    """First come first: a STEPPED and a new request in the same select() round must not
    let the new one take the lane the older gated child waits for."""
    ended, _ = _child(1, gated=False, stepped=True)
    waiting, gate = _child(2, gated=True)
    children = [ended, waiting]
    assert stepping(children) == 0
    assert must_wait(children, 1)            # the lane is free, but 2 came first
    assert must_wait(children, 2)
    open_gates(children, 1)                 # what the round ends with: 2 steps
    assert _opened(gate) and not must_wait(children, 2) and must_wait(children, 1)


def test_a_child_stopped_alone_holds_no_lane_and_never_gets_its_gate():
    """{"stop": n}: a stopped stepping child frees its lane at once; a stopped gated one
    leaves the queue (it is ending: it must not be counted as stepping)."""
    stopped_running, _ = _child(1, gated=False)
    stopped_running.stopping = True
    stopped_gated, stopped_gate = _child(2, gated=True)
    stopped_gated.stopping = True
    live_gated, live_gate = _child(3, gated=True)
    children = [stopped_running, stopped_gated, live_gated]
    assert stepping(children) == 0
    open_gates(children, 1)
    assert live_gated.go_fd is None and _opened(live_gate)       # the live one steps
    assert stopped_gated.go_fd is not None                      # no GO for the stopped one
    assert not must_wait(children[:2], 1)    # a stopped gated child blocks no new request
    os.close(stopped_gated.go_fd)
    assert os.read(stopped_gate, 8) == b''   # closed at its reaping, never opened
    os.close(stopped_gate)


@pytest.mark.parametrize('argv, lanes', [([], 1), (['--lanes', '2'], 2), (['--lanes', '9'], 9)])
def test_lanes_option(argv, lanes):
    assert parse_lanes(argv) == lanes


@pytest.mark.parametrize('argv', [['--lanes', '0'], ['--lanes', 'two'], ['--other']])
def test_bad_lanes_are_refused(argv, capsys):
    with pytest.raises(SystemExit) as exit_info:
        parse_lanes(argv)
    assert exit_info.value.code == 2
    assert '--lanes' in capsys.readouterr().err or argv == ['--other']
