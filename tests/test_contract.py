"""The contract pinned literally: the README's topic table, spelled here a second time.

``pneu_control.contract`` is the one module of the packages that spells topic names
and message types (``test_architecture.py`` checks that).  This test is the only place
in the tests that spells them again, so a change of the contract is a change here and
in the README's table, never a silent one.  ROS-free.
"""
from __future__ import annotations

import re

from pneu_control import contract
from tests.helpers import REPO

# the README's table "Topics: the twin's contract": topic -> (type, publisher's QoS)
SETPOINT = ('pneu_interfaces/msg/Setpoint', (1, 'reliable', 'transient_local'))
STATE = ('pneu_interfaces/msg/CylinderState', (10_000, 'reliable', 'volatile'))
VALVE = ('pneu_interfaces/msg/ValveCommand', (10_000, 'reliable', 'volatile'))
CLOCK = ('rosgraph_msgs/msg/Clock', (10_000, 'reliable', 'volatile'))
RUN_END = ('pneu_interfaces/msg/RunEnd', (1, 'reliable', 'transient_local'))
TOPICS = {
    '/pneu/setpoint': SETPOINT,
    '/pneu/a/setpoint': SETPOINT,
    '/pneu/b/setpoint': SETPOINT,
    '/pneu/a/state': STATE,
    '/pneu/b/state': STATE,
    '/pneu/a/valve': VALVE,
    '/pneu/b/valve': VALVE,
    '/clock': CLOCK,
    '/pneu/plant/run_end': RUN_END,
}


def readme_topic_table() -> dict[str, str]:
    """topic -> type, from the README's table (a row may name several topics)."""
    section = (REPO / 'README.md').read_text().split("## Topics: the twin's contract", 1)[1]
    lines = section.splitlines()
    start = next(n for n, line in enumerate(lines) if line.startswith('| topic'))
    rows = []
    for line in lines[start + 2:]:            # after the header and its rule
        if not line.startswith('|'):
            break
        rows.append(line)
    found = {}
    for row in rows:
        names_cell, type_cell = row.split('|')[1:3]
        (msgtype,) = re.findall(r'`([^`]+)`', type_cell)
        for name in re.findall(r'`([^`]+)`', names_cell):
            found[name] = msgtype
    return found


def test_the_readme_table_is_the_literal_one():
    assert readme_topic_table() == {name: msgtype for name, (msgtype, _) in TOPICS.items()}


def test_the_contract_module_is_the_literal_one():
    got = {t.name: (t.msgtype, (t.qos.depth, t.qos.reliability, t.qos.durability))
           for t in contract.TWIN_TOPICS}
    assert got == TOPICS
    assert len(contract.TWIN_TOPICS) == len(TOPICS)          # no topic twice
    assert contract.TOPICS_BY_NAME.keys() == TOPICS.keys()


def test_the_contract_names_by_axis_and_role():
    assert contract.AXES == ('a', 'b')
    assert (contract.SETPOINT_TOPIC, contract.CLOCK_TOPIC) == ('/pneu/setpoint', '/clock')
    assert [contract.axis_setpoint_topic(a) for a in 'ab'] == ['/pneu/a/setpoint',
                                                                '/pneu/b/setpoint']
    assert [contract.state_topic(a) for a in 'ab'] == ['/pneu/a/state', '/pneu/b/state']
    assert [contract.valve_topic(a) for a in 'ab'] == ['/pneu/a/valve', '/pneu/b/valve']
    assert (contract.SETPOINT_TYPE, contract.CYLINDER_STATE_TYPE, contract.VALVE_COMMAND_TYPE,
            contract.CLOCK_TYPE) == (SETPOINT[0], STATE[0], VALVE[0], CLOCK[0])


def test_a_setpoint_input_takes_latched_default_and_best_effort_publishers():
    assert [(q.depth, q.reliability, q.durability) for q in contract.SETPOINT_INPUT_QOS] == [
        (1, 'reliable', 'transient_local'), (10, 'reliable', 'volatile'),
        (10, 'best_effort', 'volatile')]
