"""The live view end to end: real graph, real view node, a plain WebSocket client.

The client (``helpers.foxglove_client``) speaks the Foxglove protocol itself; the CDR
payloads it receives are decoded by ``rosbags`` (an independent decoder, with the
twin's types registered from their ``.msg`` files), never by the twin's own code.
"""
from __future__ import annotations

import json
import math
import re
import signal

import pytest

rclpy = pytest.importorskip('rclpy')

from pneu_control.contract import (CYLINDER_STATE_TYPE, SETPOINT_TOPIC,  # noqa: E402
                                   SETPOINT_TYPE, STATE_A_TOPIC, TWIN_TOPICS)
from tests.helpers.foxglove_client import FoxgloveClient, server_url  # noqa: E402
from tests.helpers.processes import Pneu  # noqa: E402
from pneu_twin.bag.schemas import ament_prefixes  # noqa: E402
from pneu_twin.graph_wiring import NodeSpec, graph_for_params  # noqa: E402
from pneu_twin.launcher import Launcher  # noqa: E402
from pneu_twin.setpoint_client import LatchedSetpoint  # noqa: E402
from pneu_twin.model.params import load_params  # noqa: E402

pytestmark = pytest.mark.ros

ALL_TOPICS = [t.name for t in TWIN_TOPICS] + ['/pneu/view/total']
# generous: process start-up and numba's cache on 2 shared, busy cores take tens of s
START_S = 120.0
MOVE_S = 90.0


@pytest.fixture(scope='module')
def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in ('CylinderState', 'Setpoint', 'ValveCommand'):
        path = next(p / 'share' / 'pneu_interfaces' / 'msg' / f'{name}.msg' for p in ament_prefixes()
                    if (p / 'share' / 'pneu_interfaces' / 'msg' / f'{name}.msg').is_file())
        types.update(get_types_from_msg(path.read_text(), f'pneu_interfaces/msg/{name}'))
    store.register(types)
    return store


def decoded(store, client: FoxgloveClient, topic: str) -> list:
    msgtype = client.got.channels[topic]['schemaName']
    return [store.deserialize_cdr(data, msgtype) for _t, data in client.received(topic)]


def latest_total(client: FoxgloveClient) -> dict | None:
    got = client.received('/pneu/view/total')
    return json.loads(got[-1][1]) if got else None


def wait_url(process_lines, timeout_s: float, alive) -> str:
    import time
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        url = server_url(list(process_lines()))
        if url is not None:
            return url
        assert alive(), 'the view or the launch ended before serving'
        time.sleep(0.1)
    raise AssertionError('the view did not print its server line')


def test_live_view_relays_the_graph_and_moves_it_from_a_client(typestore):
    """pneu launch --view (real time): channels, CDR states, X, pneu setpoint, client
    setpoints (refused and applied); a second client that never reads costs no timeout."""
    launch = Pneu('launch', '--view', '0')
    stuck = None
    try:
        url = wait_url(lambda: launch.lines, START_S, lambda: launch.proc.poll() is None)
        client = FoxgloveClient(url)
        # a client that subscribes to everything, then never reads again
        stuck = FoxgloveClient(url, receive_buffer_bytes=4096, max_queue=1)
        assert stuck.wait_channels(ALL_TOPICS, 30.0)
        stuck.subscribe(*ALL_TOPICS)

        assert client.read(lambda got: got.server_info is not None, 30.0)
        info = client.got.server_info
        assert 'clientPublish' in info['capabilities'] and 'json' in info['supportedEncodings']
        assert client.wait_channels(ALL_TOPICS, 30.0), sorted(client.got.channels)
        for topic in TWIN_TOPICS:
            channel = client.got.channels[topic.name]
            assert (channel['encoding'], channel['schemaEncoding'], channel['schemaName']) == \
                ('cdr', 'ros2msg', topic.msgtype)
        assert 'float64 pressure_rod' in client.got.channels[STATE_A_TOPIC]['schema']
        client.subscribe(STATE_A_TOPIC, '/pneu/view/total', SETPOINT_TOPIC)

        # the controllers answer and states flow (start-up of five processes)
        assert client.read(lambda got: len(client.received(STATE_A_TOPIC)) > 10, START_S)
        states = decoded(typestore, client, STATE_A_TOPIC)
        assert states[-1].position < 0.005, 'A rests near 0 before any setpoint'

        def x_a_beyond(limit: float, above: bool = True):
            def done(_got) -> bool:
                got = client.received(STATE_A_TOPIC)
                if not got:
                    return False
                x = typestore.deserialize_cdr(got[-1][1], CYLINDER_STATE_TYPE).position
                return x > limit if above else x < limit
            return done

        # a setpoint from the command line: A moves to 0.9 * 0.05 = 0.045 m
        assert Pneu('setpoint', '0.05', '--timeout', '60').finish(90) == 0
        assert client.read(x_a_beyond(0.040), MOVE_S), decoded(typestore, client, STATE_A_TOPIC)[-1]
        assert client.read(lambda got: (latest_total(client) or {}).get('setpoint_m') is not None
                           and abs(latest_total(client)['setpoint_m'] - 0.05) < 1e-12, 30.0)

        # X is the sum of the two states of one instant: A's part equals A's state then
        by_stamp = {s.header.stamp.sec * 10**9 + s.header.stamp.nanosec: s.position
                    for s in decoded(typestore, client, STATE_A_TOPIC)}
        totals = [json.loads(data) for _t, data in client.received('/pneu/view/total')]
        paired = [t for t in totals
                  if t['timestamp']['sec'] * 10**9 + t['timestamp']['nsec'] in by_stamp]
        assert paired, 'some derived samples share an instant with a relayed state of A'
        for total in paired:
            stamp = total['timestamp']['sec'] * 10**9 + total['timestamp']['nsec']
            assert total['x_a_m'] == by_stamp[stamp]
            assert total['x_m'] == total['x_a_m'] + total['x_b_m']
        # messages are logged at their plant stamp
        t_log, data = client.received(STATE_A_TOPIC)[-1]
        state = typestore.deserialize_cdr(data, CYLINDER_STATE_TYPE)
        assert t_log == state.header.stamp.sec * 10**9 + state.header.stamp.nanosec

        # setpoints from the client: NaN and out of range refused with the range, then 0.1
        channel = client.advertise(SETPOINT_TOPIC, 'json', SETPOINT_TYPE)
        client.publish(channel, b'{"position": NaN}')
        client.publish(channel, b'{"position": 0.5}')
        assert client.read(lambda got: len(got.statuses) >= 2, 30.0), client.got.statuses
        texts = [s['message'] for s in client.got.statuses]
        assert all('setpoint position' in t and '0.333333' in t for t in texts), texts
        assert 'nan' in texts[0] and '0.5' in texts[1]
        client.publish(channel, b'{"position": 0.1}')
        assert client.read(x_a_beyond(0.085), MOVE_S)
        assert client.read(lambda got: abs((latest_total(client) or {}).get('setpoint_m', 0)
                                           - 0.1) < 1e-12, 30.0)
        # a ROS-aware client publishing CDR: back to 0.02 (A to 0.018 m)
        Setpoint = typestore.types[SETPOINT_TYPE]
        Header = typestore.types['std_msgs/msg/Header']
        Time = typestore.types['builtin_interfaces/msg/Time']
        cdr = client.advertise(SETPOINT_TOPIC, 'cdr', SETPOINT_TYPE)
        client.publish(cdr, bytes(typestore.serialize_cdr(
            Setpoint(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=''), position=0.02),
            SETPOINT_TYPE)))
        assert client.read(x_a_beyond(0.025, above=False), MOVE_S)
        # what reached /pneu/setpoint: the two valid values, never a refused one
        sent = [m.position for m in decoded(typestore, client, SETPOINT_TOPIC)]
        assert sent[-2:] == [0.1, 0.02] and all(math.isfinite(v) and 0 <= v <= 0.34 for v in sent)
        client.close()
    finally:
        if launch.proc.poll() is None:
            launch.proc.send_signal(signal.SIGINT)
        status = launch.finish(60)
        if stuck is not None:
            stuck.close()
    out = launch.output()
    assert status == 130, out
    summary = next(line for line in launch.lines if 'realtime summary' in line)
    # the client that never read cost the graph nothing: no valve was centred by the timeout
    assert re.search(r'timeouts 0 \(', summary), summary
    view = next(line for line in launch.lines if 'view summary' in line)
    assert re.search(r'client setpoints accepted 2 refused 2', view), view


@pytest.mark.slow   # about 40 s: 10 s of plant time at 1 kHz to overflow every buffer (-m slow)
def test_lockstep_run_with_a_client_that_never_reads():
    """Lock-step with the view at 1 kHz and a client that stops reading at once: every step
    is taken, no command is stale, the view keeps relaying to the end, the client lost
    messages (dropped by the server's backlog, not queued against the graph)."""
    # long enough that what the view sends (about 0.6 MB per second of wall time at
    # 1 kHz) exceeds every buffer on the way (the kernel's socket buffers: at most
    # 4 MB here), so the server must drop
    duration_s = 10.0
    n_steps = int(round(duration_s * 1e3))
    params = load_params('paper')
    specs = graph_for_params(params, 'paper', sim_time=True, duration_s=duration_s,
                             wait_for_setpoint=True, extra_state_subscribers=1)
    specs.append(NodeSpec('view', 'pneu_twin.view_node',
                          {'port': 0, 'rate_hz': 1000.0, 'backlog': 16, 'use_sim_time': True}))
    setpoint = None
    with Launcher(out=None) as launcher:
        launcher.start(specs)
        view = launcher['view']
        url = wait_url(lambda: view.lines, START_S, lambda: view.returncode is None)
        stuck = FoxgloveClient(url, receive_buffer_bytes=4096, max_queue=1)
        assert stuck.wait_channels(ALL_TOPICS, 30.0)
        stuck.subscribe(*ALL_TOPICS)
        # from here on the client reads nothing until the run is over
        setpoint = LatchedSetpoint(0.1, node_name='view_test_setpoint', stamp_ns=1)
        try:
            assert launcher.wait(until='plant', timeout_s=300) == 'done', \
                launcher['plant'].output()
        finally:
            setpoint.close()
        launcher.stop()
        plant_log, view_log = launcher['plant'].output(), view.output()
    assert launcher['plant'].returncode == 0, plant_log
    assert f'{n_steps} steps to t = {duration_s:.6f} s' in plant_log, plant_log
    assert 'stale commands 0, refused 0' in plant_log, plant_log
    summary = next(line for line in view_log.splitlines() if 'view summary' in line)
    assert f'latest plant time {duration_s:.6f} s' in summary, summary
    relayed = int(re.search(r'/pneu/a/state (\d+)', summary).group(1))
    # now read what reached the client: the backlog and socket buffers, far from all
    stuck.read(lambda got: False, 3.0)
    stuck.close()
    got = len(stuck.received(STATE_A_TOPIC))
    print(f'relayed {relayed} states of A, the stuck client got {got}; {summary}')
    assert relayed > 200, summary
    assert got < relayed, (got, relayed)
