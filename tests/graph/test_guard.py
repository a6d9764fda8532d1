"""The ROS-free parts of the graph guard and the lifeline: run ids, rival reports, pipes."""
from __future__ import annotations

import os
import subprocess
import sys

from pneu_control.contract import STATE_A_TOPIC
from pneu_control.graph_guard import (NOT_YET_NAMED, RUN_ID_PREFIX, Endpoint, RunTracker,
                                      _qualified, is_run_id, new_run_id, rival_line)
from pneu_twin.lifeline import BrokenPipeSafe


def test_run_ids_are_fresh_and_of_one_length():
    ids = {new_run_id() for _ in range(1000)}
    assert len(ids) == 1000
    assert {len(i) for i in ids} == {len(RUN_ID_PREFIX) + 12}
    assert all(is_run_id(i) for i in ids)
    assert not is_run_id('') and not is_run_id('base_link') and not is_run_id(RUN_ID_PREFIX)


def test_run_tracker_adopts_a_restart_but_flags_interleaving():
    first, second = new_run_id(), new_run_id()
    tracker = RunTracker()
    assert tracker.observe(first) == (True, None)
    assert tracker.observe(first) == (False, None)
    assert tracker.observe('') == (False, None)          # claims no run: not judged
    assert tracker.observe(second) == (True, None)       # a restarted plant
    changed, conflict = tracker.observe(first)           # ... but the first is back
    assert not changed and first in conflict and second in conflict


def test_rival_line_names_domain_topic_and_nodes():
    assert rival_line(7, 'plant', STATE_A_TOPIC, [Endpoint('/plant')]) is None
    line = rival_line(7, 'plant', STATE_A_TOPIC, [Endpoint('/plant'), Endpoint('/rogue')])
    assert 'ROS_DOMAIN_ID 7' in line and STATE_A_TOPIC in line
    assert '/plant, /rogue' in line and '\n' not in line


def test_a_publisher_discovery_has_not_named_yet_is_said_so():
    """rmw gives an endpoint whose node's name has not come yet as
    _NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_: a conflict line says it in words."""
    assert _qualified('_NODE_NAMESPACE_UNKNOWN_', '_NODE_NAME_UNKNOWN_') == NOT_YET_NAMED
    assert _qualified('/', 'plant') == '/plant'
    assert _qualified('/rig', 'plant') == '/rig/plant'
    assert _qualified('', 'plant') == '/plant'


def test_output_survives_a_dead_reader():
    """Writes after the reader of stdout died go to /dev/null instead of raising."""
    read, write = os.pipe()
    os.close(read)
    with os.fdopen(write, 'w') as raw:
        stream = BrokenPipeSafe(raw)
        stream.write('x' * 100_000)
        stream.flush()
        assert stream.write('more\n') == 5


def test_lifeline_ends_the_child_when_the_pipe_closes():
    """The pipe mechanism alone (no parent-death signal): EOF -> SIGTERM -> exit."""
    read, write = os.pipe()
    env = dict(os.environ, PNEU_LIFELINE_FD=str(read), PNEU_LIFELINE_PID=str(os.getpid()))
    # any module will do as the node: this one would sleep for a minute
    child = subprocess.Popen([sys.executable, '-m', 'pneu_twin.lifeline', 'timeit', '-n', '1',
                              '-r', '1', 'import time; time.sleep(60)'],
                             env=env, pass_fds=(read,), stdout=subprocess.DEVNULL)
    os.close(read)
    try:
        os.close(write)                     # the "launcher" is gone
        assert child.wait(20) == -15        # SIGTERM
    finally:
        if child.poll() is None:
            child.kill()
            child.wait(5)
