"""MCAP I/O: our bags read by rosbags and mcap_ros2, other writers' bags read by us,
the CDR decoder against rclpy, and every kind of bad bag."""
from __future__ import annotations

import os
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from pneu_control.contract import SETPOINT_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC, TWIN_TOPICS
from pneu_twin.bag import BagError, BagWriter, OfferedQos, read_run, read_topics
from pneu_twin.bag import cdr
from pneu_twin.bag.schemas import ros2msg_schema, type_hash
from tests.helpers import REPO
from tests.helpers.synthetic import write_synthetic_run

TYPES = (cdr.SETPOINT, cdr.CYLINDER_STATE, cdr.VALVE_COMMAND, cdr.CLOCK, cdr.RUN_END)


def sample_fields(msgtype: str, k: int, frame_id: str) -> dict[str, object]:
    """Distinct values for message k of a type (every field set)."""
    if msgtype == cdr.CLOCK:
        return {'clock.sec': k, 'clock.nanosec': 1000 * k + 7}
    fields: dict[str, object] = {'header.stamp.sec': 10 + k,
                                 'header.stamp.nanosec': 999_999_000 - k,
                                 'header.frame_id': frame_id}
    base = 0.001 * k + 1e-7
    if msgtype == cdr.SETPOINT:
        fields['position'] = base
    elif msgtype == cdr.CYLINDER_STATE:
        fields.update(position=base, velocity=-base / 3, pressure_cap=6e5 + k / 7,
                      pressure_rod=1.01325e5 - k / 9)
    elif msgtype == cdr.RUN_END:
        fields.update({'states_a': 5001 + k, 'states_b': 5000 + k, 'unpublished_states': k,
                       'period': 1e-3 + base, 'last_state_a.sec': 5 + k,
                       'last_state_a.nanosec': 7 * k, 'last_state_b.sec': 4 + k,
                       'last_state_b.nanosec': 999_999_999 - k, 'ended': 1 + k % 2})
    else:
        fields.update({'voltage': 5.0 + base, 'state_stamp.sec': k, 'state_stamp.nanosec': 3 * k})
    return fields


@pytest.fixture(scope='module')
def rich_bag(tmp_path_factory) -> tuple[Path, list[tuple[str, str, dict[str, object]]]]:
    """Every twin topic, frame_ids of every padding length, a few big-endian messages and
    some with trailing padding (which the writer must cut off)."""
    path = tmp_path_factory.mktemp('rich') / 'rich.mcap'
    written = []
    with BagWriter(path, chunk_size_bytes=4096) as writer:
        for topic in TWIN_TOPICS:
            writer.add_topic(topic.name, offered_qos=[OfferedQos(
                durability='transient_local' if topic.latched else 'volatile')])
        t_ns = 1_000_000_000
        for k in range(40):
            for topic in TWIN_TOPICS:
                fields = sample_fields(topic.msgtype, k, 'frame' + 'x' * (k % 9))
                data = cdr.encode_message(topic.msgtype, fields, big_endian=k % 10 == 3)
                if k % 7 == 5:
                    data += b'\x00' * 8       # trailing padding, as rclpy may leave
                t_ns += 250_000
                writer.write(topic.name, data, log_time_ns=t_ns)
                written.append((topic.name, topic.msgtype, fields))
    return path, written


def ros_fields(message, prefix: str = '') -> dict[str, object]:
    """Flatten a decoded message object (rosbags or mcap_ros2) to ROS field paths."""
    out = {}
    names = getattr(message, '__slots__', None) or getattr(message, '__dataclass_fields__', None)
    for name in (names or vars(message)):
        if name.startswith('_') or name.isupper():    # private, or a constant (RunEnd's)
            continue
        value = getattr(message, name)
        if isinstance(value, (int, float, str)):
            out[prefix + name] = value
        else:
            out.update(ros_fields(value, f'{prefix}{name}.'))
    return out


def test_rosbags_decodes_every_message_and_parses_the_schemas(rich_bag):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    path, written = rich_bag
    store = get_typestore(Stores.EMPTY)
    with Reader(path) as reader:
        for connection in reader.connections:
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        hashes = {}
        with open(path, 'rb') as stream:
            for channel in make_reader(stream).get_summary().channels.values():
                hashes[channel.topic] = channel.metadata['topic_type_hash']
        for connection in reader.connections:
            # The hash rosbags computes from our schema text is the one ROS generated.
            assert store.hash_rihs01(connection.msgtype) == hashes[connection.topic]
        got = [(c.topic, ros_fields(store.deserialize_cdr(raw, c.msgtype)))
               for c, _, raw in reader.messages()]
    assert len(got) == len(written)
    for (topic, fields), (want_topic, _, want) in zip(got, written):
        assert topic == want_topic
        assert fields == want


def test_mcap_ros2_decodes_every_message(rich_bag):
    from mcap_ros2.decoder import DecoderFactory

    path, written = rich_bag
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        got = [(channel.topic, schema.encoding, channel.message_encoding, ros_fields(decoded))
               for schema, channel, _, decoded in reader.iter_decoded_messages()]
    assert len(got) == len(written)
    for (topic, schema_encoding, encoding, fields), (want_topic, _, want) in zip(got, written):
        assert (topic, schema_encoding, encoding) == (want_topic, 'ros2msg', 'cdr')
        assert fields == want


def test_our_decoder_reads_every_message(rich_bag):
    path, written = rich_bag
    contents = read_topics(path)
    assert not contents.truncated
    for topic in TWIN_TOPICS:
        want = [fields for name, _, fields in written if name == topic.name]
        data = contents.topics[topic.name]
        assert len(data) == len(want)
        for column in cdr.COLUMNS[topic.msgtype]:
            expected = [expected_column(topic.msgtype, column, fields) for fields in want]
            assert data.columns[column].tolist() == expected, (topic.name, column)


def expected_column(msgtype: str, column: str, fields: dict[str, object]):
    if column == 'clock_ns':
        return fields['clock.sec'] * 10**9 + fields['clock.nanosec']
    if column == 'stamp_ns':
        return fields['header.stamp.sec'] * 10**9 + fields['header.stamp.nanosec']
    if column == 'state_stamp_ns':
        return fields['state_stamp.sec'] * 10**9 + fields['state_stamp.nanosec']
    if column.startswith('last_state_'):
        name = column.removesuffix('_ns')
        return fields[f'{name}.sec'] * 10**9 + fields[f'{name}.nanosec']
    return fields[column]


def test_channel_metadata_is_rosbag2s(rich_bag):
    import yaml
    path, _ = rich_bag
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and summary.chunk_indexes and summary.statistics
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
        assert schema.name in TYPES
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        (profile,) = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert profile['reliability'] == 'reliable' and profile['history'] == 'keep_last'
        assert profile['deadline'] == {'sec': 9223372036, 'nsec': 854775807}
    assert {c.compression for c in summary.chunk_indexes} == {'zstd'}


def test_schema_text_has_its_dependencies_in_rosbag2_layout():
    text = ros2msg_schema(cdr.VALVE_COMMAND)
    parts = text.split('=' * 80 + '\n')
    assert [p.splitlines()[0] for p in parts[1:]] == ['MSG: std_msgs/Header',
                                                      'MSG: builtin_interfaces/Time']
    assert 'float64 voltage' in parts[0]
    assert type_hash(cdr.CLOCK).startswith('RIHS01_')


def test_writer_cuts_rclpys_trailing_padding_and_rosbags_accepts_it(tmp_path):
    pytest.importorskip('rclpy')
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from pneu_interfaces.msg import CylinderState
    state = CylinderState()
    state.header.frame_id = 'rod'
    state.position = 0.123
    raw = serialize_message(state) + b'\x00' * 12
    path = tmp_path / 'pad.mcap'
    with BagWriter(path) as writer:
        writer.add_topic(STATE_A_TOPIC)
        writer.write(STATE_A_TOPIC, raw, log_time_ns=5)
    store = get_typestore(Stores.EMPTY)
    with Reader(path) as reader:
        (connection,) = reader.connections
        store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        ((_, _, data),) = list(reader.messages())
        assert len(data) == cdr.serialized_size(cdr.CYLINDER_STATE, raw) == len(raw) - 12
        assert store.deserialize_cdr(data, connection.msgtype).position == 0.123


def test_cdr_agrees_with_rclpys_serializer_both_ways():
    pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message, serialize_message

    from pneu_interfaces.msg import CylinderState, RunEnd, Setpoint, ValveCommand
    from rosgraph_msgs.msg import Clock
    classes = {cdr.SETPOINT: Setpoint, cdr.CYLINDER_STATE: CylinderState,
               cdr.VALVE_COMMAND: ValveCommand, cdr.CLOCK: Clock, cdr.RUN_END: RunEnd}
    for msgtype, cls in classes.items():
        for k, frame_id in enumerate(['', 'a', 'base_link', 'x' * 13]):
            fields = sample_fields(msgtype, k, frame_id)
            ours = cdr.encode_message(msgtype, fields)
            message = deserialize_message(ours, cls)          # ours -> rclpy
            assert ros_fields_rclpy(message) == fields
            theirs = serialize_message(message)               # rclpy -> ours
            assert cdr.decode_message(msgtype, theirs) == fields
            columns = cdr.decode_columns(msgtype, [theirs, ours])
            for column in cdr.COLUMNS[msgtype]:
                assert columns[column].tolist() == [expected_column(msgtype, column, fields)] * 2


def ros_fields_rclpy(message, prefix: str = '') -> dict[str, object]:
    out = {}
    for name in message.get_fields_and_field_types():
        value = getattr(message, name)
        if hasattr(value, 'get_fields_and_field_types'):
            out.update(ros_fields_rclpy(value, f'{prefix}{name}.'))
        else:
            out[prefix + name] = value
    return out


def test_cdr_refuses_what_it_does_not_know():
    with pytest.raises(cdr.CdrError, match='encapsulation'):
        cdr.decode_columns(cdr.SETPOINT, [b'\x00\x03\x00\x00' + bytes(24)])   # PL_CDR_LE
    with pytest.raises(cdr.CdrError, match='needs'):
        cdr.decode_columns(cdr.CYLINDER_STATE, [cdr.encode_message(cdr.SETPOINT, {})])
    with pytest.raises(cdr.CdrError, match='no decoder'):
        cdr.decode_columns('std_msgs/msg/String', [])


# --- bags written by other tools ---------------------------------------------------------

def shuffled_states(n: int = 300, seed: int = 3):
    """(topic, msgtype, fields, log_time) of both cylinders and a step, in random order."""
    items = []
    for k in range(n):
        stamp = (k + 1) * 1_000_000
        for topic, share in ((STATE_A_TOPIC, 0.9), (STATE_B_TOPIC, 0.1)):
            x = share * 0.1 * (1 - np.exp(-max(k - 50, 0) / 20.0))
            items.append((topic, cdr.CYLINDER_STATE, {
                'header.stamp.sec': stamp // 10**9, 'header.stamp.nanosec': stamp % 10**9,
                'position': float(x), 'velocity': 0.0, 'pressure_cap': 4e5,
                'pressure_rod': 2e5}, stamp + 123))
    # Stamped by a publisher on another clock (as a wall-clock stamp in a sim-time run):
    # the setpoint's time is its receipt, the log_time.
    items.append((SETPOINT_TOPIC, cdr.SETPOINT, {'header.stamp.sec': 1_797_000_000,
                                                 'position': 0.1}, 51_000_000))
    random.Random(seed).shuffle(items)
    return items


def check_sorted_run(run, n: int = 300) -> None:
    assert len(run.a.t_s) == len(run.b.t_s) == n
    assert np.all(np.diff(run.a.t_s) > 0)
    np.testing.assert_allclose(run.a.t_s, (np.arange(n) + 1) * 1e-3, rtol=0, atol=1e-12)
    x = 0.9 * 0.1 * (1 - np.exp(-np.maximum(np.arange(n) - 50, 0) / 20.0))
    np.testing.assert_array_equal(run.a.position_m, x)
    assert run.setpoint.t_s.tolist() == [0.051] and run.setpoint.position_m.tolist() == [0.1]


def test_reads_a_rosbag2_folder_written_by_rosbags_in_shuffled_order(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    bag = tmp_path / 'rosbags_bag'
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    connections = {}
    with writer:
        for topic, msgtype in ((STATE_A_TOPIC, cdr.CYLINDER_STATE),
                               (STATE_B_TOPIC, cdr.CYLINDER_STATE),
                               (SETPOINT_TOPIC, cdr.SETPOINT)):
            connections[topic] = writer.add_connection(
                topic, msgtype, msgdef=ros2msg_schema(msgtype), rihs01=type_hash(msgtype))
        for topic, msgtype, fields, log_time in shuffled_states():
            writer.write(connections[topic], log_time, cdr.encode_message(msgtype, fields))
    assert (bag / 'metadata.yaml').is_file()
    run = read_run(bag)                       # the folder, as ros2 bag record leaves it
    check_sorted_run(run)
    assert not run.truncated


@pytest.mark.parametrize('compression', [CompressionType.LZ4, CompressionType.NONE])
def test_reads_mcap_ros2s_writer_with_tiny_chunks_in_shuffled_order(tmp_path, compression):
    from mcap_ros2.writer import Writer

    path = tmp_path / 'mcap_ros2.mcap'
    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=512, compression=compression)
        schemas = {t: writer.register_msgdef(t, ros2msg_schema(t))
                   for t in (cdr.CYLINDER_STATE, cdr.SETPOINT)}
        for topic, msgtype, fields, log_time in shuffled_states(seed=7):
            writer.write_message(topic, schemas[msgtype], nested(fields), log_time=log_time)
        writer.finish()
    check_sorted_run(read_run(path))


def nested(fields: dict[str, object]) -> dict[str, object]:
    """{'header.stamp.sec': 1} -> {'header': {'stamp': {'sec': 1}}} (mcap_ros2's input)."""
    out: dict[str, object] = {}
    for path, value in fields.items():
        node = out
        *parents, leaf = path.split('.')
        for parent in parents:
            node = node.setdefault(parent, {})
        node[leaf] = value
    return out


def test_reads_an_unchunked_file_without_a_summary(tmp_path):
    path = tmp_path / 'plain.mcap'
    with open(path, 'wb') as stream:
        writer = McapWriter(stream, use_chunking=False, repeat_channels=False,
                            repeat_schemas=False, use_statistics=False,
                            use_summary_offsets=False)
        writer.start(profile='ros2', library='test')
        schema_ids = {t: writer.register_schema(t, 'ros2msg', ros2msg_schema(t).encode())
                      for t in (cdr.CYLINDER_STATE, cdr.SETPOINT)}
        channels = {}
        for topic, msgtype, fields, log_time in shuffled_states(seed=11):
            if topic not in channels:
                channels[topic] = writer.register_channel(topic, 'cdr', schema_ids[msgtype])
            writer.add_message(channels[topic], log_time, cdr.encode_message(msgtype, fields),
                               log_time)
        writer.finish()
    check_sorted_run(read_run(path))


def test_topics_without_stamps_fall_back_to_log_time(tmp_path):
    path = tmp_path / 'nostamp.mcap'
    with BagWriter(path) as writer:
        for topic in (STATE_A_TOPIC, STATE_B_TOPIC, SETPOINT_TOPIC):
            writer.add_topic(topic)
        for k in range(100):
            for topic in (STATE_A_TOPIC, STATE_B_TOPIC):
                writer.write(topic, cdr.encode_message(cdr.CYLINDER_STATE, {
                    'position': 0.0 if k < 10 else 0.05}), log_time_ns=(100 - k) * 10**7)
        writer.write(SETPOINT_TOPIC, cdr.encode_message(cdr.SETPOINT, {'position': 0.05}),
                     log_time_ns=5 * 10**7)
    run = read_run(path)
    np.testing.assert_allclose(run.a.t_s, np.arange(1, 101) * 1e-2)   # sorted log times
    assert run.setpoint.t_s.tolist() == [0.05]


# --- bad bags --------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def good_bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('good') / 'good.mcap'
    write_synthetic_run(path, duration_s=6.0, steps=((1.0, 0.1), (3.5, 0.05)), tau_s=0.1,
                        chunk_size_bytes=32 * 1024)
    return path


def test_not_an_mcap_file(tmp_path):
    text = tmp_path / 'notes.mcap'
    text.write_text('this is not a bag\n')
    empty = tmp_path / 'empty.mcap'
    empty.write_bytes(b'')
    for path in (text, empty):
        with pytest.raises(BagError, match='not an MCAP file'):
            read_run(path)
    with pytest.raises(BagError, match='no such file'):
        read_run(tmp_path / 'missing.mcap')
    (tmp_path / 'folder').mkdir()
    with pytest.raises(BagError, match='without .mcap files'):
        read_run(tmp_path / 'folder')


def test_a_bag_without_state_topics(tmp_path):
    path = tmp_path / 'setpoints_only.mcap'
    with BagWriter(path) as writer:
        writer.add_topic(SETPOINT_TOPIC)
        writer.write(SETPOINT_TOPIC, cdr.encode_message(cdr.SETPOINT, {'position': 0.1}), 1)
    with pytest.raises(BagError, match=r'no state messages on /pneu/a/state and /pneu/b/state'):
        read_run(path)


def test_a_bag_without_a_setpoint_change(tmp_path):
    no_setpoint = tmp_path / 'no_setpoint.mcap'
    write_synthetic_run(no_setpoint, duration_s=1.0, steps=())
    with pytest.raises(BagError, match='no setpoint on /pneu/setpoint'):
        read_run(no_setpoint)
    unchanged = tmp_path / 'unchanged.mcap'
    write_synthetic_run(unchanged, duration_s=1.0, steps=((0.5, 0.0),))   # already there
    with pytest.raises(BagError, match='never changes'):
        read_run(unchanged)


def test_a_truncated_bag_is_read_up_to_its_last_complete_chunk(tmp_path, good_bag):
    full = read_run(good_bag)
    data = good_bag.read_bytes()
    with open(good_bag, 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    # Cut inside a chunk two thirds in (after the steps): every message of the chunks
    # before it must come back, in order.
    k = 2 * len(chunks) // 3
    assert k >= 3
    cut_at = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:cut_at])
    run = read_run(cut)
    assert run.truncated and not full.truncated
    with open(good_bag, 'rb') as stream:
        before = sum(1 for _, channel, message in make_reader(stream).iter_messages(
            topics=[STATE_A_TOPIC], log_time_order=False)
            if message.log_time <= chunks[k - 1].message_end_time)
    assert 0 < len(run.a.t_s) == before < len(full.a.t_s)
    np.testing.assert_array_equal(run.a.position_m, full.a.position_m[:before])
    # The footer alone missing: everything there, still flagged.
    no_footer = tmp_path / 'no_footer.mcap'
    no_footer.write_bytes(data[:chunks[-1].chunk_start_offset + chunks[-1].chunk_length])
    whole = read_run(no_footer)
    assert whole.truncated and len(whole.a.t_s) == len(full.a.t_s)


def test_cut_before_any_state_is_a_bag_error_that_says_truncated(tmp_path, good_bag):
    cut = tmp_path / 'stub.mcap'
    cut.write_bytes(good_bag.read_bytes()[:300])
    with pytest.raises(BagError, match='truncated'):
        read_run(cut)


def test_damaged_bags_give_a_bag_error_or_the_true_data_never_anything_else(tmp_path, good_bag):
    # Damage in the data is caught (chunk CRCs are checked); damage in the indexes and
    # summary, which a streaming read does not need, leaves the run intact.
    full = read_run(good_bag)
    data = bytearray(good_bag.read_bytes())
    rng = random.Random(17)
    outcomes = set()
    for trial in range(40):
        damaged = bytearray(data)
        where = rng.randrange(8, len(data))
        for i in range(where, min(where + rng.choice((1, 4, 64)), len(data))):
            damaged[i] = rng.randrange(256)
        path = tmp_path / f'damaged{trial}.mcap'
        path.write_bytes(bytes(damaged))
        try:
            run = read_run(path)
        except BagError as error:
            assert '\n' not in str(error)
            outcomes.add('error')
            continue
        outcomes.add('run')
        for got, want in ((run.a, full.a), (run.b, full.b)):
            # The true samples (a skipped chunk leaves a hole, a cut leaves a prefix) ...
            where = np.searchsorted(want.t_s, got.t_s)
            np.testing.assert_array_equal(got.t_s, want.t_s[where])
            np.testing.assert_array_equal(got.position_m, want.position_m[where])
            np.testing.assert_array_equal(got.pressure_cap_pa, want.pressure_cap_pa[where])
            # ... and never fewer without saying so.
            if len(got.t_s) < len(want.t_s):
                outcomes.add('partial')
                assert run.truncated or any('skipped' in note for note in run.notes), trial
    assert 'partial' in outcomes     # damage is seen, and said


def test_a_bag_defining_the_type_differently_is_refused(tmp_path):
    path = tmp_path / 'other_definition.mcap'
    with open(path, 'wb') as stream:
        writer = McapWriter(stream)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema(cdr.CYLINDER_STATE, 'ros2msg',
                                        b'std_msgs/Header header\nfloat32 position\n')
        channel = writer.register_channel(STATE_A_TOPIC, 'cdr', schema)
        writer.add_message(channel, 1, cdr.encode_message(cdr.CYLINDER_STATE, {}), 1)
        writer.finish()
    with pytest.raises(BagError, match='defines pneu_interfaces/msg/CylinderState as'):
        read_run(path)


def test_writer_refuses_to_overwrite_and_unknown_types(tmp_path):
    path = tmp_path / 'x.mcap'
    path.write_bytes(b'keep me')
    with pytest.raises(FileExistsError):
        BagWriter(path)
    assert path.read_bytes() == b'keep me'
    with BagWriter(tmp_path / 'y.mcap') as writer:
        with pytest.raises(ValueError, match='not a twin topic'):
            writer.add_topic('/other')
        with pytest.raises(ValueError, match='only the twin types'):
            writer.add_topic('/other', 'std_msgs/msg/String')


def test_cores_are_ros_free_and_do_not_load_matplotlib():
    code = ('import sys; import pneu_twin.analysis, pneu_twin.bag, pneu_twin.run_plot, '
            'tests.helpers.synthetic; '
            'bad = [m for m in ("rclpy", "matplotlib", "rosbags", "mcap_ros2") '
            'if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)')
    # from the repository root: the synthetic writer is a test helper (``tests.helpers``)
    done = subprocess.run([sys.executable, '-c', code], env=os.environ.copy(), cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr


def test_setpoints_are_dated_by_a_stamp_on_the_run_clock_else_by_receipt(tmp_path):
    # lock-step: the launcher stamps its setpoint at the run's first instant, and the
    # recorder may hear of it seconds of sim time later; a wall-clock stamp (later
    # than any receipt on a sim clock) and an unset stamp fall back to the receipt
    path = tmp_path / 'stamped.mcap'
    with BagWriter(path) as writer:
        for topic in (STATE_A_TOPIC, STATE_B_TOPIC, SETPOINT_TOPIC):
            writer.add_topic(topic)
        for k in range(100):
            for topic in (STATE_A_TOPIC, STATE_B_TOPIC):
                writer.write(topic, cdr.encode_message(cdr.CYLINDER_STATE, {
                    'header.stamp.nanosec': k * 10**7, 'position': 0.01 * k}),
                    log_time_ns=k * 10**7)
        for stamp_ns, received_ns, position in ((1, 3 * 10**8, 0.05),
                                                (1_797_000_000 * 10**9, 5 * 10**8, 0.07),
                                                (0, 7 * 10**8, 0.09)):
            sec, nanosec = divmod(stamp_ns, 10**9)
            writer.write(SETPOINT_TOPIC, cdr.encode_message(cdr.SETPOINT, {
                'header.stamp.sec': sec, 'header.stamp.nanosec': nanosec,
                'position': position}), log_time_ns=received_ns)
    run = read_run(path)
    np.testing.assert_allclose(run.setpoint.t_s, [1e-9, 0.5, 0.7])
    np.testing.assert_allclose(run.setpoint.position_m, [0.05, 0.07, 0.09])
