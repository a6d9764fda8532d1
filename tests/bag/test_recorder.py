"""The recorder as a real process over real DDS: nothing dropped at 1 kHz per topic, a
complete file after SIGINT/SIGTERM, a readable one after SIGKILL, sim-time log times.

The test process publishes like the twin's nodes (their QoS: reliable, states keep
last 100, setpoints latched); the recorder runs as ``pneu record`` or as the installed
``ros2 run`` executable.  Counts and values are checked in the file, not in output.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from mcap.reader import NonSeekingReader, make_reader  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from pneu_control.contract import (CLOCK_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC,  # noqa: E402
                                   SETPOINT_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC, VALVE_A_TOPIC,
                                   VALVE_B_TOPIC)
from pneu_control.qos import STATE_QOS as STATE_PUBLISHER_QOS  # noqa: E402
from pneu_interfaces.msg import CylinderState, Setpoint, ValveCommand  # noqa: E402
from pneu_twin.bag import BagError, read_topics  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from tests.helpers import REPO  # noqa: E402

INSTALLED_RECORDER = REPO / 'install' / 'pneu_twin' / 'lib' / 'pneu_twin' / 'recorder'
STREAMS = {STATE_A_TOPIC: CylinderState, STATE_B_TOPIC: CylinderState,
           VALVE_A_TOPIC: ValveCommand, VALVE_B_TOPIC: ValveCommand, CLOCK_TOPIC: Clock}
SETPOINTS = {SETPOINT_TOPIC: 0.1, SETPOINT_A_TOPIC: 0.09, SETPOINT_B_TOPIC: 0.01}
# the twin's publishers' QoS (reliable, keep-last 10,000): a depth-100 writer, which no
# node has, loses samples to a recorder starved for 0.1 s beside busy loops, and the full-
# disk test (no loss allowed in its prefix) failed once so under load (cause not proven)
STREAM_QOS = STATE_PUBLISHER_QOS
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
RATE_HZ = 1000.0
WARM_UP_NS = 1_000_000_000   # warm-up markers are stamped this long before the origin


class TwinPublishers:
    """Publishers of every twin topic in this process, with the nodes' QoS."""

    def __init__(self, node: Node, streams=STREAMS, sim_time_origin_ns: int = 0,
                 setpoints: bool = True) -> None:
        self.node = node
        self.streams = {t: node.create_publisher(c, t, STREAM_QOS) for t, c in streams.items()}
        self.messages = {t: c() for t, c in streams.items()}
        self.latched = {t: node.create_publisher(Setpoint, t, LATCHED_QOS)
                        for t in (SETPOINTS if setpoints else ())}
        self.origin_ns = sim_time_origin_ns
        self.sent = 0

    def publish_setpoints(self) -> None:
        for topic, position in SETPOINTS.items():
            message = Setpoint()
            message.position = position
            self.latched[topic].publish(message)

    def wait_matched(self, timeout_s: float = 20.0) -> None:
        publishers = list(self.streams.values()) + list(self.latched.values())
        deadline = time.monotonic() + timeout_s
        while any(p.get_subscription_count() == 0 for p in publishers):
            assert time.monotonic() < deadline, 'the recorder never subscribed'
            time.sleep(0.05)

    def warm_up(self, bag: Path, timeout_s: float = 30.0) -> None:
        """Send marker messages (stamped a second before the origin) until the recording
        holds one per topic: only then are both ends of every stream matched (a
        publisher sees the recorder's reader before that reader sees it, and what is
        sent in between may never reach a volatile reader)."""
        deadline = time.monotonic() + timeout_s
        sec, nanosec = divmod(self.origin_ns - WARM_UP_NS, 1_000_000_000)
        while True:
            for topic, publisher in self.streams.items():
                message = self.messages[topic]
                stamp = message.clock if topic == CLOCK_TOPIC else message.header.stamp
                stamp.sec, stamp.nanosec = sec, nanosec
                publisher.publish(message)
            counts = live_counts(bag)
            if all(counts.get(topic, 0) for topic in self.streams):
                return
            assert time.monotonic() < deadline, f'streams never reached the recorder: {counts}'
            time.sleep(0.1)

    def stream(self, count: int, topics=None) -> None:
        """``count`` messages per topic at 1 kHz; message k carries k in a field and a stamp."""
        start = time.monotonic()
        for i in range(count):
            k = self.sent
            sec, nanosec = divmod(self.origin_ns + k * 1_000_000, 1_000_000_000)
            for topic in topics or self.streams:
                message = self.messages[topic]
                stamp = message.clock if topic == CLOCK_TOPIC else message.header.stamp
                stamp.sec, stamp.nanosec = sec, nanosec
                if isinstance(message, CylinderState):
                    message.position = k * 1e-6
                elif isinstance(message, ValveCommand):
                    message.voltage = k * 1e-3
                self.streams[topic].publish(message)
            self.sent += 1
            pause = start + (i + 1) / RATE_HZ - time.monotonic()
            if pause > 0:
                time.sleep(pause)


@pytest.fixture
def publishers():
    rclpy.init()
    node = Node('recorder_test_publisher')
    try:
        yield TwinPublishers(node)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def start(command: list[str], **env: str) -> subprocess.Popen:
    process = subprocess.Popen(command, env={**os.environ, **env}, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    seen = []
    for line in process.stdout:          # Fast DDS may log to stdout first
        seen.append(line)
        if 'recording to' in line:
            return process
    process.kill()
    out, err = process.communicate()
    pytest.fail(f'recorder did not start: {"".join(seen)}{out}{err}')


def pneu_record(path: Path, *extra: str, **env: str) -> subprocess.Popen:
    return start([sys.executable, '-m', 'pneu_twin.cli', 'record', '-o', str(path), *extra],
                 **env)


def live_counts(path: Path, origin_ns: int | None = None) -> dict[str, int]:
    """Messages per topic readable in a file still being written; with ``origin_ns``,
    only those stamped from then on (the counted ones, not the warm-up markers)."""
    try:
        topics = read_topics(path).topics
    except BagError:
        return {}
    if origin_ns is None:
        return {topic: len(data) for topic, data in topics.items()}
    return {topic: int(np.sum(stamps(topic, data) >= origin_ns)) for topic, data in topics.items()}


def stamps(topic: str, data) -> np.ndarray:
    return data.columns['clock_ns' if topic == CLOCK_TOPIC else 'stamp_ns']


def wait_for(path: Path, want: dict[str, int], origin_ns: int = 0,
             timeout_s: float = 30.0) -> dict[str, int]:
    """Poll the recording until it holds ``want`` counted messages (it flushes every 0.5 s)."""
    deadline = time.monotonic() + timeout_s
    while True:
        counts = live_counts(path, origin_ns)
        if all(counts.get(topic, 0) >= n for topic, n in want.items()):
            return counts
        if time.monotonic() > deadline:
            return counts
        time.sleep(0.25)


def stop(process: subprocess.Popen, how: signal.Signals) -> tuple[int, str, str]:
    process.send_signal(how)
    out, err = process.communicate(timeout=30)
    return process.returncode, out, err


def check_stream_values(path: Path, count: int, topics=STREAMS) -> None:
    """Every counted message k of every stream, in order, exactly once."""
    contents = read_topics(path)
    for topic in topics:
        data = contents.topics[topic]
        times = stamps(topic, data)
        counted = times >= 0
        # Markers first, then the counted messages, each once, in order.
        assert counted[int(np.argmax(counted)):].all(), topic
        np.testing.assert_array_equal(times[counted], np.arange(count, dtype=np.int64) * 1_000_000,
                                      err_msg=topic)
        assert np.all(np.diff(data.log_time_ns) >= 0), topic   # receive order
    state = contents.topics[STATE_A_TOPIC]
    np.testing.assert_array_equal(state.columns['position'][stamps('', state) >= 0],
                                  np.arange(count) * 1e-6)


def test_sigint_leaves_a_complete_file_with_every_message(tmp_path, publishers):
    count = 2000                                  # 2 s at 1 kHz on 5 topics
    bag = tmp_path / 'run.mcap'
    publishers.publish_setpoints()                # latched before the recorder exists
    recorder = pneu_record(bag)
    want = {**{t: count for t in STREAMS}, **{t: 1 for t in SETPOINTS}}
    try:
        publishers.wait_matched()
        publishers.warm_up(bag)
        publishers.stream(count)
    finally:
        # Right after the last message: what the recorder has not taken yet (it lags
        # when the machine is busy) must still reach the file.
        code, out, err = stop(recorder, signal.SIGINT)
    assert code == 0, err
    assert 'Traceback' not in err
    assert 'wrote' in out and all(topic in out for topic in want)   # the per-topic report

    with open(bag, 'rb') as stream:
        summary = make_reader(stream).get_summary()       # a footer and a summary
    assert summary is not None
    counts = {summary.channels[c].topic: n
              for c, n in summary.statistics.channel_message_counts.items()}
    markers = live_counts(bag)
    markers = {t: markers[t] - live_counts(bag, 0)[t] for t in markers}
    # Nothing dropped, nothing doubled: the file's own statistics.
    assert counts == {t: n + markers[t] for t, n in want.items()}
    contents = read_topics(bag)
    assert not contents.truncated
    check_stream_values(bag, count)
    setpoint = contents.topics[SETPOINT_TOPIC].columns['position']
    assert setpoint.tolist() == [0.1]                       # the latched one, from before
    state = contents.topics[STATE_A_TOPIC]
    # Wall clock: log_time = receive time, publish_time = source time, just before it.
    with open(bag, 'rb') as stream:
        lags = [m.log_time - m.publish_time for _, c, m in
                make_reader(stream).iter_messages(topics=[STATE_A_TOPIC])]
    assert len(lags) == len(state) and 0 <= min(lags) and max(lags) < 10e9

    # The recorder's own bag, every message, through both independent readers.
    assert decode_with_rosbags(bag) == sum(counts.values())
    assert decode_with_mcap_ros2(bag) == sum(counts.values())


def decode_with_rosbags(path: Path) -> int:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.EMPTY)
    with Reader(path) as reader:
        for connection in reader.connections:
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        return sum(1 for c, _, raw in reader.messages() if store.deserialize_cdr(raw, c.msgtype))


def decode_with_mcap_ros2(path: Path) -> int:
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return sum(1 for _ in reader.iter_decoded_messages())


def test_sigterm_on_the_ros2_run_executable_with_sim_time(tmp_path):
    assert INSTALLED_RECORDER.is_file(), 'colcon build installs the recorder console script'
    bag = tmp_path / 'sim.mcap'
    origin_ns = 100 * 1_000_000_000                 # sim time starts at 100 s
    rclpy.init()
    node = Node('recorder_sim_publisher')
    try:
        pubs = TwinPublishers(node, streams={CLOCK_TOPIC: Clock, STATE_A_TOPIC: CylinderState},
                              sim_time_origin_ns=origin_ns, setpoints=False)
        recorder = start([str(INSTALLED_RECORDER), '--ros-args', '-p', f'output:={bag}',
                          '-p', 'use_sim_time:=true', '-p',
                          'topics:=["/clock", "/pneu/a/state"]'])
        try:
            pubs.wait_matched()
            pubs.warm_up(bag)
            pubs.stream(300, topics=[CLOCK_TOPIC])          # the recorder's clock starts
            pubs.stream(700)
            wait_for(bag, {CLOCK_TOPIC: 1000, STATE_A_TOPIC: 700}, origin_ns)
        finally:
            code, out, err = stop(recorder, signal.SIGTERM)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    assert code == 0, err
    with open(bag, 'rb') as stream:
        assert make_reader(stream).get_summary() is not None   # complete after SIGTERM
    assert live_counts(bag, origin_ns) == {CLOCK_TOPIC: 1000, STATE_A_TOPIC: 700}
    # log_time follows /clock: sim time, between the first and the last tick sent.
    state = read_topics(bag).topics[STATE_A_TOPIC]
    log = state.log_time_ns[stamps('', state) >= origin_ns]
    assert origin_ns <= log.min() and log.max() <= origin_ns + 999 * 1_000_000


def test_sigkill_leaves_a_file_readable_up_to_its_last_chunk(tmp_path, publishers):
    bag = tmp_path / 'killed.mcap'
    # UDP only: a process killed while it holds Fast DDS shared-memory locks can leave
    # other participants on this machine waiting on them.
    recorder = pneu_record(bag, FASTDDS_BUILTIN_TRANSPORTS='UDPv4')
    try:
        publishers.wait_matched()
        publishers.warm_up(bag)
        publishers.stream(1500)
        flushed = wait_for(bag, {t: 1500 for t in STREAMS})
        publishers.stream(300)                       # still flowing when the kill comes
    finally:
        recorder.send_signal(signal.SIGKILL)
        recorder.communicate(timeout=30)
    assert all(flushed.get(t, 0) == 1500 for t in STREAMS), flushed

    contents = read_topics(bag)
    assert contents.truncated
    # The mcap library, reading on its own until the file ends, finds the same messages.
    independent: dict[str, int] = {}
    with open(bag, 'rb') as stream:
        try:
            for _, channel, _ in NonSeekingReader(stream).iter_messages(log_time_order=False):
                independent[channel.topic] = independent.get(channel.topic, 0) + 1
        except Exception:  # noqa: BLE001 - the cut end, in whichever way the library says
            pass
    assert {t: len(d) for t, d in contents.topics.items()} == independent
    for topic in STREAMS:
        times = stamps(topic, contents.topics[topic])
        counted = times[times >= 0]
        assert 1500 <= len(counted) <= 1800, topic     # all that was flushed before the kill
        np.testing.assert_array_equal(counted, np.arange(len(counted)) * 1_000_000)  # a prefix


# --- losses counted, setpoints of every QoS, a disk that fills up ---------------------------

def recording_losses(path: Path) -> dict:
    """The recorder's own record, read with the mcap library (not our reader)."""
    import json
    with open(path, 'rb') as stream:
        records = [m for m in make_reader(stream).iter_metadata()
                   if m.name == 'pneu_twin.recording']
    assert len(records) == 1, 'one pneu_twin.recording metadata record'
    return json.loads(records[0].metadata['topics'])


def test_losses_are_counted_exactly_and_stored_in_the_bag(tmp_path):
    """A recorder stopped (SIGSTOP) while a shallow reliable writer goes on loses samples;
    the count it stores must equal the holes in the stamps of what it wrote."""
    bag = tmp_path / 'lossy.mcap'
    shallow = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
    rclpy.init()
    node = Node('recorder_loss_publisher')
    try:
        pub = node.create_publisher(CylinderState, STATE_A_TOPIC, shallow)
        recorder = pneu_record(bag, '--topics', STATE_A_TOPIC)
        try:
            deadline = time.monotonic() + 20
            while pub.get_subscription_count() == 0:
                assert time.monotonic() < deadline
                time.sleep(0.05)
            message = CylinderState()
            sent = 0

            def send(count: int, pause_s: float) -> None:
                nonlocal sent
                for _ in range(count):
                    message.header.stamp.sec, message.header.stamp.nanosec = divmod(
                        sent * 1_000_000, 1_000_000_000)
                    pub.publish(message)
                    sent += 1
                    time.sleep(pause_s)
            send(300, 0.001)                           # matched and flowing
            wait_for(bag, {STATE_A_TOPIC: 1}, origin_ns=0)
            recorder.send_signal(signal.SIGSTOP)       # a recorder starved of CPU
            # More than the socket buffers hold, and the writer keeps only 5.
            send(30_000, 0.0)
            recorder.send_signal(signal.SIGCONT)
            send(300, 0.001)
            time.sleep(1.0)
        finally:
            recorder.send_signal(signal.SIGCONT)
            code, out, err = stop(recorder, signal.SIGINT)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    assert code == 0, err
    data = read_topics(bag).topics[STATE_A_TOPIC]
    k = np.unique(stamps(STATE_A_TOPIC, data)) // 1_000_000
    holes = int(k[-1] - k[0] + 1 - len(k))            # independent: from the stamps
    losses = recording_losses(bag)[STATE_A_TOPIC]
    assert holes > 100, 'the stop must have lost samples, or the test proves nothing'
    assert losses['lost'] == holes and losses['received'] == len(data)
    assert losses['method'] == 'publication sequence numbers'
    assert f'{holes} lost' in out and f'{holes} missing by header stamps' in out
    # ... and our reader hands them to the analysis.
    assert read_topics(bag).losses[STATE_A_TOPIC].lost == holes


SETPOINT_PROFILES = {
    'latched': QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL),
    'ros default': QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE),
    'sensor data': QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE),
}


def test_setpoints_of_every_conventional_qos_are_recorded_once(tmp_path):
    bag = tmp_path / 'setpoints.mcap'
    rclpy.init()
    node = Node('recorder_qos_publisher')
    try:
        pubs = {name: node.create_publisher(Setpoint, SETPOINT_TOPIC, qos)
                for name, qos in SETPOINT_PROFILES.items()}
        recorder = pneu_record(bag, '--topics', SETPOINT_TOPIC)
        try:
            deadline = time.monotonic() + 20
            while any(p.get_subscription_count() == 0 for p in pubs.values()):
                assert time.monotonic() < deadline, 'a profile never matched the recorder'
                time.sleep(0.05)
            time.sleep(1.0)      # the recorder's readers see the writers a little later
            for k, (name, pub) in enumerate(pubs.items()):
                message = Setpoint()
                message.position = 0.01 * (k + 1)
                pub.publish(message)
            want = {0.01, 0.02, 0.03}
            deadline = time.monotonic() + 20
            while True:
                contents = {} if not bag.exists() else live_counts(bag)
                if contents.get(SETPOINT_TOPIC, 0) >= 3 or time.monotonic() > deadline:
                    break
                time.sleep(0.25)
        finally:
            code, out, err = stop(recorder, signal.SIGINT)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    assert code == 0, err
    assert 'incompatible' not in err.lower()
    positions = read_topics(bag).topics[SETPOINT_TOPIC].columns['position'].tolist()
    assert sorted(positions) == sorted(want)          # each once: duplicates dropped


def test_a_full_disk_stops_the_recording_with_one_line_and_a_readable_bag(tmp_path, publishers):
    """The file-size limit (RLIMIT_FSIZE: EFBIG, the same path as ENOSPC through the
    writer) reached during a recording: exit 1, one line, the bag readable up to its
    last complete chunk."""
    import resource
    bag = tmp_path / 'full.mcap'
    limit = 256 * 1024

    def small_disk() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)    # get EFBIG, not a killing signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    process = subprocess.Popen([sys.executable, '-m', 'pneu_twin.recorder_node', '--ros-args',
                                '-p', f'output:={bag}', '-p', 'flush_period_s:=0.1'],
                               env=os.environ.copy(), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, preexec_fn=small_disk)
    try:
        publishers.wait_matched()
        deadline = time.monotonic() + 60
        while process.poll() is None and time.monotonic() < deadline:
            publishers.stream(200)
    finally:
        if process.poll() is None:
            process.kill()
        out, err = process.communicate(timeout=30)
    assert process.returncode == 1, (out, err)
    errors = [line for line in err.splitlines() if 'error' in line.lower()]
    assert len(errors) == 1 and 'File too large' in errors[0] and 'Traceback' not in err
    assert bag.stat().st_size <= limit
    contents = read_topics(bag)
    assert contents.truncated and contents.losses is None
    state = contents.topics[STATE_A_TOPIC]
    counted = stamps(STATE_A_TOPIC, state)
    assert len(counted) > 100
    np.testing.assert_array_equal(np.diff(counted), 1_000_000)    # a whole prefix


@pytest.fixture
def small_mounts(tmp_path):
    """A read-only and a 2 MB tmpfs (root only: skipped where mount is refused)."""
    mounts = {'read-only': (tmp_path / 'ro', 'size=1m,ro'), 'full': (tmp_path / 'full', 'size=2m')}
    done = []
    try:
        for folder, options in mounts.values():
            folder.mkdir()
            result = subprocess.run(['mount', '-t', 'tmpfs', '-o', options, 'tmpfs', str(folder)],
                                    capture_output=True, text=True)
            if result.returncode != 0:
                pytest.skip(f'cannot mount a tmpfs here: {result.stderr.strip()}')
            done.append(folder)
        yield {name: folder for name, (folder, _) in mounts.items()}
    finally:
        for folder in done:
            subprocess.run(['umount', str(folder)], capture_output=True)


@pytest.mark.parametrize('command', [['record', '-o'], ['launch', '--sim-time', '--setpoint',
                                                        '0.1', '--duration', '1', '--record']])
def test_a_bag_on_a_read_only_or_full_file_system_is_refused_before_anything_starts(
        small_mounts, command):
    for case, words in (('read-only', 'read-only file system'), ('full', 'MB free')):
        bag = small_mounts[case] / 'run.mcap'
        done = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', *command, str(bag)],
                              capture_output=True, text=True, timeout=60, env=os.environ.copy())
        assert done.returncode == 2, (case, done.stdout, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], (case, done.stderr)
        assert done.stdout == ''                         # no node was started
        assert not bag.exists()
