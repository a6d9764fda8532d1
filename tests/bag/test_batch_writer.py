"""The batched recorder path against the per-message one it replaced: the same input
gives the same file, byte for byte, and independent readers read back the same
messages (topic, data, log and publish times, sequence); the payload check refuses
what ``cdr.serialized_size`` refuses; the batched delivery counts equal the per-message
ones.  ROS-free except the last test, which drives the recorder node's own two paths."""
from __future__ import annotations

import random
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from pneu_control.contract import (CLOCK_TOPIC, SETPOINT_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC,
                                   TOPICS_BY_NAME, VALVE_A_TOPIC)
from pneu_twin.bag import cdr
from pneu_twin.bag.payload_check import PayloadCheck
from pneu_twin.bag.queued_writer import QueuedWriter
from pneu_twin.bag.recording_info import BY_SEQUENCE, TopicLoss
from pneu_twin.bag.take_ledger import TakeLedger
from pneu_twin.bag.writer import BagWriter

TOPICS = (STATE_A_TOPIC, STATE_B_TOPIC, VALVE_A_TOPIC, CLOCK_TOPIC, SETPOINT_TOPIC)


def payload(topic: str, k: int, rnd: random.Random) -> bytes:
    """Message k of a topic: varied frame_ids, byte orders, trailing padding, and now
    and then something that is not the type at all."""
    msgtype = TOPICS_BY_NAME[topic].msgtype
    t_ns = k * 1_000_000
    if msgtype == cdr.CLOCK:
        fields = {'clock.sec': t_ns // 10**9, 'clock.nanosec': t_ns % 10**9}
    else:
        fields = {'header.stamp.sec': t_ns // 10**9, 'header.stamp.nanosec': t_ns % 10**9,
                  'header.frame_id': 'a' * rnd.choice((0, 1, 1, 1, 5)),
                  'position': rnd.random(), 'voltage': rnd.random()}
    data = cdr.encode_message(msgtype, fields, big_endian=rnd.random() < 0.05)
    if rnd.random() < 0.1:
        data += b'\0' * rnd.randrange(1, 8)            # rclpy's trailing padding
    if rnd.random() < 0.02:
        data = rnd.choice((data[:10], b'\x07\x01' + data[2:], data[:-9]))   # invalid
    return data


def takes(count: int, seed: int) -> list[tuple[str, list[tuple[bytes, dict]], int]]:
    """A recording's takes: (topic, samples as rclpy gives them, sim clock [ns]), batches
    of 0-40 samples, sequence numbers with gaps and restarts, setpoints duplicated as
    two subscriptions deliver them."""
    rnd = random.Random(seed)
    sequence = {topic: 0 for topic in TOPICS}
    out = []
    k = 0
    while k < count:
        clock_ns = k * 1_000_000
        for topic in TOPICS:
            samples = []
            for _ in range(rnd.choice((0, 1, 3, 10, 17, 40)) if topic != SETPOINT_TOPIC
                           else rnd.choice((0, 0, 0, 1))):
                sequence[topic] += rnd.choice((1, 1, 1, 1, 2, 5))
                if rnd.random() < 0.01:
                    sequence[topic] = 1                 # a new publisher
                info = {'source_timestamp': clock_ns + rnd.randrange(10**6),
                        'received_timestamp': 10**18 + k,
                        'publication_sequence_number': sequence[topic]}
                sample = (payload(topic, k, rnd), info)
                samples.append(sample)
                if topic == SETPOINT_TOPIC and rnd.random() < 0.5:
                    samples.append(sample)              # the same sample, another QoS
                k += 1
            out.append((topic, samples, clock_ns))
    return out


def record(path: Path, recording, baseline: bool, chunk_size_bytes: int,
           compression: str = 'zstd',
           flush_period_s: float = 1e6) -> tuple[dict, TakeLedger, int]:
    """The recorder's path minus DDS: ledger, queue, writer thread, bag.  The timed
    flush (a chunk closed every ``flush_period_s`` of wall time) is off by default, so
    chunks close by size alone, where the same input puts them."""
    ledger = TakeLedger(TOPICS, dedup_topics=[SETPOINT_TOPIC],
                        periodic_topics=[STATE_A_TOPIC, STATE_B_TOPIC, CLOCK_TOPIC])
    writer = QueuedWriter(BagWriter(path, chunk_size_bytes=chunk_size_bytes,
                                    compression=compression,
                                    engine='mcap' if baseline else 'batch'),
                          flush_period_s)
    registered = set()
    for topic, samples, clock_ns in recording:
        if baseline:
            for data, info in samples:
                source = ledger.one(topic, data, info, clock_ns)
                if source is not None:
                    if topic not in registered:
                        registered.add(topic)
                        writer.add_topic(topic)
                    writer.write(topic, data, clock_ns, source)
        elif samples:
            batch = ledger.batch(topic, samples, clock_ns)
            if batch is not None:
                if topic not in registered:
                    registered.add(topic)
                    writer.add_topic(topic)
                writer.write_batch(topic, *batch)
    losses = {t: d.result() for t, d in ledger.delivery.items()}
    return writer.close(losses), ledger, writer.invalid


def read_back(path: Path) -> list[tuple]:
    """Every message as the mcap library's reader reads it, in file order."""
    with open(path, 'rb') as stream:
        return [(channel.topic, message.data, message.log_time, message.publish_time,
                 message.sequence)
                for _schema, channel, message in make_reader(stream).iter_messages(
                    log_time_order=False)]


@pytest.mark.parametrize('chunk_size_bytes,compression', [
    (1024 * 1024, 'zstd'), (700, 'zstd'), (5000, 'lz4'), (1, 'none')])
def test_batched_and_per_message_paths_write_the_same_file(tmp_path, chunk_size_bytes,
                                                           compression):
    recording = takes(3000, seed=chunk_size_bytes)
    old, new = tmp_path / 'old.mcap', tmp_path / 'new.mcap'
    counts_old, ledger_old, invalid_old = record(old, recording, True, chunk_size_bytes,
                                                 compression)
    counts_new, ledger_new, invalid_new = record(new, recording, False, chunk_size_bytes,
                                                 compression)
    assert counts_new == counts_old and invalid_new == invalid_old > 0
    assert new.read_bytes() == old.read_bytes()
    messages = read_back(new)
    assert messages == read_back(old) and len(messages) == sum(counts_new.values())
    # what went in is what comes out: valid payloads, trimmed, with their times
    for topic in TOPICS:
        written = [m for m in messages if m[0] == topic]
        assert [m[4] for m in written] == list(range(1, len(written) + 1))
        for _topic, data, _log, _publish, _seq in written:
            assert len(data) == cdr.serialized_size(TOPICS_BY_NAME[topic].msgtype, data)
    for topic, delivery in ledger_new.delivery.items():
        assert delivery.result() == ledger_old.delivery[topic].result()
    for topic, gaps in ledger_new.stamp_gaps.items():
        assert list(gaps.stamps_ns()) == list(ledger_old.stamp_gaps[topic].stamps_ns())
        assert gaps.missing() == ledger_old.stamp_gaps[topic].missing()


def test_rosbags_and_our_reader_read_the_batched_file(tmp_path):
    from rosbags.highlevel import AnyReader

    from pneu_twin.bag import read_topics
    recording = takes(3000, seed=7)
    path = tmp_path / 'new.mcap'
    _counts, ledger, _invalid = record(path, recording, False, 4096, flush_period_s=0.01)
    expected = read_back(path)
    with AnyReader([path]) as reader:
        seen = [(c.topic, bytes(raw), t) for c, t, raw in reader.messages()]
    assert sorted(seen) == sorted((m[0], m[1], m[2]) for m in expected)
    contents = read_topics(path)
    for topic in TOPICS:
        log_times = [m[2] for m in expected if m[0] == topic]
        assert list(contents.topics[topic].log_time_ns) == sorted(log_times), topic
    assert contents.losses == {t: d.result() for t, d in ledger.delivery.items()}


def test_the_payload_check_refuses_what_serialized_size_refuses():
    rnd = random.Random(3)
    check = PayloadCheck()
    for msgtype in (cdr.CYLINDER_STATE, cdr.VALVE_COMMAND, cdr.SETPOINT, cdr.CLOCK):
        good = cdr.encode_message(msgtype, {'header.frame_id': 'abc'})
        for _ in range(1500):
            data = bytearray(good + b'\0' * rnd.randrange(0, 6))
            for _ in range(rnd.randrange(0, 3)):     # bytes changed anywhere
                data[rnd.randrange(len(data))] = rnd.randrange(256)
            data = bytes(data[:rnd.randrange(len(data) - 4, len(data) + 1)])
            try:
                want = cdr.serialized_size(msgtype, data)
            except cdr.CdrError:
                want = None
            # alone, then as a batch of identical payloads, then mixed with a good one
            try:
                got = check.size(msgtype, data)
            except cdr.CdrError:
                got = None
            assert got == want
            kept, invalid = check.batch(msgtype, [data] * 4)
            assert (invalid == [0, 1, 2, 3]) if want is None else \
                (kept == [data[:want]] * 4 and not invalid)
            kept, invalid = check.batch(msgtype, [good, data])
            assert invalid == ([] if want is not None else [1])


def test_batched_delivery_counts_equal_one_by_one():
    rnd = random.Random(11)
    for dedup in (False, True):
        one, many = TakeLedger([STATE_A_TOPIC], dedup_topics=[STATE_A_TOPIC] if dedup else []), \
            TakeLedger([STATE_A_TOPIC], dedup_topics=[STATE_A_TOPIC] if dedup else [])
        sequence = 0
        for _ in range(400):
            samples = []
            for _ in range(rnd.randrange(1, 30)):
                sequence = rnd.choice((sequence + 1, sequence + 1, sequence + 3, 0, 1,
                                       max(1, sequence - 2)))
                data = cdr.encode_message(cdr.CYLINDER_STATE, {'position': sequence})
                samples.append((data, {'publication_sequence_number': sequence,
                                       'source_timestamp': sequence}))
            for data, info in samples:
                one.one(STATE_A_TOPIC, data, info, 5)
            many.batch(STATE_A_TOPIC, samples, 5)
        assert many.delivery[STATE_A_TOPIC].result() == one.delivery[STATE_A_TOPIC].result()
        assert many.taken == one.taken
    clean = TakeLedger([STATE_A_TOPIC])
    clean.batch(STATE_A_TOPIC, [(b'', {'publication_sequence_number': s})
                                for s in (4, 5, 7, 10)], 0)
    assert clean.delivery[STATE_A_TOPIC].result() == TopicLoss(4, 3, BY_SEQUENCE)


def test_the_recorder_nodes_two_paths_write_the_same_bag(tmp_path, monkeypatch):
    """The node's own code: ``_take`` per sample (``PNEU_RECORDER_PATH=baseline``) and
    ``take_all``'s ``_take_batch``, on sim time, fed the same takes."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.parameter import Parameter
    from rclpy.time import Time

    from pneu_twin.recorder_node import BASELINE_ENV, Recorder
    recording = takes(1500, seed=5)
    rclpy.init()
    try:
        bags = {}
        for path_kind in ('baseline', 'batched'):
            monkeypatch.setenv(BASELINE_ENV, path_kind)
            bag = tmp_path / f'{path_kind}.mcap'
            node = Recorder(parameter_overrides=[
                Parameter('output', value=str(bag)), Parameter('use_sim_time', value=True),
                Parameter('flush_period_s', value=1e6), Parameter('topics', value=list(TOPICS))])
            try:
                for topic, samples, clock_ns in recording:
                    node.get_clock().set_ros_time_override(Time(nanoseconds=clock_ns))
                    if path_kind == 'baseline':
                        for data, info in samples:
                            node._take(topic, data, info)
                    elif samples:
                        node._take_batch(topic, samples, node.get_clock().now().nanoseconds)
                bags[path_kind] = (node.conclude(), node.losses())
            finally:
                node.destroy_node()
        assert bags['batched'][0][1:] == bags['baseline'][0][1:]     # counts, report
        assert bags['batched'][1] == bags['baseline'][1]
        new, old = tmp_path / 'batched.mcap', tmp_path / 'baseline.mcap'
        assert new.read_bytes() == old.read_bytes()
        assert len(read_back(new)) == sum(bags['batched'][0][1].values()) > 1000
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize('chunk_size_bytes', [300, 64 * 1024])
def test_single_writes_and_batches_mixed_give_the_librarys_file(tmp_path, chunk_size_bytes):
    """``write`` one by one and ``write_batch`` interleaved on the same channels (as the
    synthetic bags and the recorder do): the library's file, byte for byte."""
    recording = takes(1500, seed=chunk_size_bytes + 1)
    paths = {engine: tmp_path / f'{engine}.mcap' for engine in ('mcap', 'batch')}
    for engine, path in paths.items():
        pick = random.Random(1)
        with BagWriter(path, chunk_size_bytes=chunk_size_bytes, engine=engine) as writer:
            for topic in TOPICS:
                writer.add_topic(topic)
            for topic, samples, clock_ns in recording:
                payloads = [data for data, _info in samples]
                publish = [info['source_timestamp'] for _data, info in samples]
                if engine == 'mcap' or pick.random() < 0.5:
                    for data, time_ns in zip(payloads, publish):
                        try:
                            writer.write(topic, data, clock_ns, time_ns)
                        except cdr.CdrError:
                            pass
                else:
                    writer.write_batch(topic, payloads, clock_ns, publish)
    assert paths['batch'].read_bytes() == paths['mcap'].read_bytes()


def test_a_write_that_raises_stops_the_recording_loudly_not_the_thread_silently(tmp_path):
    """A time outside MCAP's unsigned 64-bit range makes the writer raise (not OSError):
    the queue's thread must record the failure (what the recorder reports and stops on),
    not die and leave the recording running into a queue nobody empties."""
    queued = QueuedWriter(BagWriter(tmp_path / 'bad.mcap'), flush_period_s=1e6)
    queued.add_topic(STATE_A_TOPIC)
    good = cdr.encode_message(cdr.CYLINDER_STATE, {'header.stamp.sec': 1, 'position': 0.1})
    queued.write(STATE_A_TOPIC, good, -1, -1)
    queued.write_batch(STATE_A_TOPIC, [good, good], [1, 2], [1, 2])
    deadline = time.monotonic() + 30.0
    while queued.error is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert queued.error is not None and 'the bag writer failed' in str(queued.error)
    queued.close()
    assert queued.dropped == 2         # the batch after the failure is counted, not written
