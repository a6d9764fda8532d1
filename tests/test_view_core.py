"""The live view's ROS-free core: channel table, derived sample, client setpoints, layout.

Serialized messages are built with ``rosbags``' serializer (an implementation
independent of the twin's CDR code) from the ``.msg`` definitions the build
installed, so the core is checked against what DDS would deliver.
"""
from __future__ import annotations

import json
import math

import pytest

from pneu_control.logic import SetpointSplitter
from pneu_twin.bag.cdr import CYLINDER_STATE, SETPOINT
from pneu_twin.bag.schemas import ament_prefixes
from pneu_control.contract import TWIN_TOPICS
from pneu_twin.view.channels import TOTAL_JSON_SCHEMA, TOTAL_TOPIC, channel_table
from pneu_twin.view.client_setpoint import (ClientChannelInfo, ClientSetpointError, accept,
                                            check_channel)
from pneu_twin.view.derived import TotalSample, TotalTracker, stamp_ns
from pneu_twin.view.layout import layout_references, load_layout, split_message_path

PAPER_SPLIT = SetpointSplitter(0.9, 0.3, 0.2)     # reach min(0.3/0.9, 0.2/0.1) = 1/3 m


@pytest.fixture(scope='module')
def typestore():
    """rosbags' type store with the twin's own message types registered from their .msg."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for msgtype in ('pneu_interfaces/msg/CylinderState', 'pneu_interfaces/msg/Setpoint',
                    'pneu_interfaces/msg/ValveCommand'):
        pkg, _, name = msgtype.split('/')
        text = next(p / 'share' / pkg / 'msg' / f'{name}.msg' for p in ament_prefixes()
                    if (p / 'share' / pkg / 'msg' / f'{name}.msg').is_file()).read_text()
        types.update(get_types_from_msg(text, msgtype))
    store.register(types)
    return store


def serialize(store, msgtype: str, stamp_ns_: int, **fields) -> bytes:
    classes = store.types
    Time = store.types['builtin_interfaces/msg/Time']
    Header = store.types['std_msgs/msg/Header']
    header = Header(stamp=Time(sec=stamp_ns_ // 10**9, nanosec=stamp_ns_ % 10**9),
                    frame_id=fields.pop('frame_id', 'pneu_run:0123456789ab'))
    cls = classes[msgtype]
    if msgtype == CYLINDER_STATE:
        msg = cls(header=header, position=fields.get('position', 0.0),
                  velocity=fields.get('velocity', 0.0), pressure_cap=fields.get('pressure_cap', 1e5),
                  pressure_rod=fields.get('pressure_rod', 1e5))
    else:
        msg = cls(header=header, position=fields['position'])
    return bytes(store.serialize_cdr(msg, msgtype))


# --- channel table ------------------------------------------------------------------------

def test_every_twin_topic_is_a_ros2msg_cdr_channel_and_the_total_is_json():
    table = channel_table()
    relayed = {c.topic: c for c in table if c.relayed}
    assert set(relayed) == {t.name for t in TWIN_TOPICS}
    for topic in TWIN_TOPICS:
        channel = relayed[topic.name]
        assert (channel.schema_name, channel.schema_encoding, channel.message_encoding) == \
            (topic.msgtype, 'ros2msg', 'cdr')
    state = relayed['/pneu/a/state'].schema
    # the definition with its dependencies, as rosbag2 writes it (so Foxglove can decode)
    assert 'float64 pressure_cap' in state and 'MSG: std_msgs/Header' in state
    assert 'MSG: builtin_interfaces/Time' in state
    total = [c for c in table if not c.relayed]
    assert [(c.topic, c.message_encoding, c.schema_encoding) for c in total] == \
        [(TOTAL_TOPIC, 'json', 'jsonschema')]
    assert json.loads(total[0].schema) == TOTAL_JSON_SCHEMA


# --- derived sample -----------------------------------------------------------------------

def test_stamp_of_a_serialized_message_little_and_big_endian(typestore):
    data = serialize(typestore, SETPOINT, 12_345_678_901, position=0.1)
    assert stamp_ns(data) == 12_345_678_901
    big = data[:1] + bytes([0]) + data[2:4] + data[4:8][::-1] + data[8:12][::-1]
    assert stamp_ns(big) == 12_345_678_901
    with pytest.raises(ValueError, match='12 bytes'):
        stamp_ns(b'\x00\x01\x00\x00')


def test_total_pairs_states_of_the_same_instant_only(typestore):
    tracker = TotalTracker()
    period = 1_000_000
    # A runs a period ahead of B, as the latest samples of two topics do
    for k in range(5):
        tracker.add_state('a', serialize(typestore, CYLINDER_STATE, k * period, position=0.01 * k))
    for k in range(4):
        tracker.add_state('b', serialize(typestore, CYLINDER_STATE, k * period, position=0.001 * k))
    sample = tracker.take()
    assert sample == TotalSample(3 * period, 0.03, 0.003, None)
    assert sample.x_m == pytest.approx(0.033, abs=1e-15)
    assert tracker.take() is None, 'the same instant is not given twice'
    tracker.add_state('b', serialize(typestore, CYLINDER_STATE, 4 * period, position=0.004))
    assert tracker.take().stamp_ns == 4 * period


def test_total_carries_the_applied_setpoint_and_its_json(typestore):
    tracker = TotalTracker()
    tracker.add_position('a', 0, 0.02)
    tracker.add_position('b', 0, 0.003)
    tracker.add_axis_setpoint('a', serialize(typestore, SETPOINT, 1, position=0.045))
    assert tracker.take().setpoint_m is None, 'one axis setpoint is not the total'
    tracker.add_axis_setpoint('b', serialize(typestore, SETPOINT, 1, position=0.005))
    tracker.add_position('a', 2_500_000_000, 0.04)
    tracker.add_position('b', 2_500_000_000, 0.004)
    out = tracker.take().to_json()
    assert out['timestamp'] == {'sec': 2, 'nsec': 500_000_000}
    assert out['setpoint_m'] == pytest.approx(0.05, abs=1e-15)
    assert out['x_m'] == pytest.approx(0.044, abs=1e-15)
    assert out['error_m'] == pytest.approx(0.006, abs=1e-15)
    assert set(out) == set(TOTAL_JSON_SCHEMA['required'])
    json.dumps(out, allow_nan=False)


def test_a_new_run_restarts_the_pairing():
    tracker = TotalTracker()
    for t in (5_000_000, 6_000_000):
        tracker.add_position('a', t, 0.1)
        tracker.add_position('b', t, 0.01)
    assert tracker.take().stamp_ns == 6_000_000
    tracker.add_position('a', 0, 0.0)      # a lock-step run starting again at t = 0
    tracker.add_position('b', 0, 0.0)
    assert tracker.take() == TotalSample(0, 0.0, 0.0, None)
    assert tracker.restarts == 1


def test_memory_is_bounded():
    tracker = TotalTracker(memory=4)
    for k in range(100):
        tracker.add_position('a', k, 0.0)
    tracker.add_position('b', 50, 0.0)
    assert tracker.take() is None, 'instant 50 of A was forgotten long ago'
    tracker.add_position('b', 99, 0.0)
    assert tracker.take().stamp_ns == 99


# --- client setpoints ---------------------------------------------------------------------

JSON_CHANNEL = ClientChannelInfo('/pneu/setpoint', 'json', 'pneu_interfaces/msg/Setpoint')
CDR_CHANNEL = ClientChannelInfo('/pneu/setpoint', 'cdr', 'pneu_interfaces/msg/Setpoint')


def test_json_and_cdr_setpoints_are_accepted(typestore):
    assert accept(JSON_CHANNEL, b'{"position": 0.05}', PAPER_SPLIT) == 0.05
    assert accept(ClientChannelInfo('/pneu/setpoint', 'json'), b'{"position": 0}', PAPER_SPLIT) == 0.0
    # the Publish panel's template carries a header: ignored, the bridge stamps
    assert accept(JSON_CHANNEL, b'{"header": {"stamp": {"sec": 1, "nanosec": 2}, "frame_id": ""},'
                                b' "position": 0.1}', PAPER_SPLIT) == 0.1
    data = serialize(typestore, SETPOINT, 7, position=0.2, frame_id='')
    assert accept(CDR_CHANNEL, data, PAPER_SPLIT) == 0.2


@pytest.mark.parametrize('payload', [b'{"position": NaN}', b'{"position": Infinity}',
                                     b'{"position": -Infinity}', b'{"position": -0.001}',
                                     b'{"position": 0.34}'])
def test_nan_and_out_of_range_are_refused_with_the_range(payload):
    with pytest.raises(ClientSetpointError) as error:
        accept(JSON_CHANNEL, payload, PAPER_SPLIT)
    text = str(error.value)
    assert 'setpoint position' in text and '[0.0, 0.333333' in text and '\n' not in text


def test_cdr_nan_is_refused(typestore):
    data = serialize(typestore, SETPOINT, 7, position=math.nan)
    with pytest.raises(ClientSetpointError, match='setpoint position = nan'):
        accept(CDR_CHANNEL, data, PAPER_SPLIT)


@pytest.mark.parametrize('payload, field', [
    (b'{"position": "0.05"}', 'position'), (b'{"position": true}', 'position'),
    (b'{"x": 0.05}', 'position'), (b'[0.05]', 'position'), (b'{"position": ', 'not JSON'),
    (b'\xff', 'not JSON')])
def test_malformed_json_names_the_field(payload, field):
    with pytest.raises(ClientSetpointError, match=field):
        accept(JSON_CHANNEL, payload, PAPER_SPLIT)


def test_a_truncated_cdr_message_is_refused(typestore):
    data = serialize(typestore, SETPOINT, 7, position=0.1)
    with pytest.raises(ClientSetpointError, match='not a pneu_interfaces/msg/Setpoint'):
        accept(CDR_CHANNEL, data[:14], PAPER_SPLIT)


@pytest.mark.parametrize('channel, field', [
    (ClientChannelInfo('/pneu/a/setpoint', 'json'), 'topic'),
    (ClientChannelInfo('/pneu/setpoint', 'protobuf'), 'encoding'),
    (ClientChannelInfo('/pneu/setpoint', 'json', 'std_msgs/msg/Float64'), 'schemaName')])
def test_other_channels_are_refused(channel, field):
    with pytest.raises(ClientSetpointError, match=field):
        check_channel(channel)
    with pytest.raises(ClientSetpointError, match=field):
        accept(channel, b'{"position": 0.05}', PAPER_SPLIT)


# --- layout -------------------------------------------------------------------------------

def test_message_paths_split_into_topic_and_field():
    assert split_message_path('/pneu/a/state.position') == ('/pneu/a/state', 'position')
    assert split_message_path('/pneu/a/state') == ('/pneu/a/state', '')
    with pytest.raises(ValueError, match='topic'):
        split_message_path('position')


def test_the_layout_plots_what_the_issue_asks_for_on_the_view_channels():
    layout = load_layout()
    refs = layout_references(layout)
    channels = {c.topic: c for c in channel_table()}
    assert set(refs) <= set(channels), set(refs) - set(channels)
    for axis in 'ab':
        assert {'position', 'pressure_cap', 'pressure_rod'} <= refs[f'/pneu/{axis}/state']
        assert 'voltage' in refs[f'/pneu/{axis}/valve']
    assert {'x_m', 'setpoint_m'} <= refs[TOTAL_TOPIC]
    assert set(refs[TOTAL_TOPIC]) <= set(TOTAL_JSON_SCHEMA['properties'])
    kinds = {panel_id.split('!')[0] for panel_id in layout['configById']}
    assert {'Plot', 'RawMessages', 'Publish'} <= kinds
    publish = next(c for i, c in layout['configById'].items() if i.startswith('Publish!'))
    assert publish['topicName'] == '/pneu/setpoint'
    # the panel's template is a valid setpoint for the paper preset
    assert accept(JSON_CHANNEL, publish['value'].encode(), PAPER_SPLIT) == 0.05
    # every panel the mosaic shows is configured, and every configured one is shown
    shown = []

    def walk(node):
        if isinstance(node, str):
            shown.append(node)
        else:
            walk(node['first'])
            walk(node['second'])
    walk(layout['layout'])
    assert sorted(shown) == sorted(layout['configById'])


# --- bags open with the same layout ---------------------------------------------------------

def root_fields(ros2msg: str) -> set[str]:
    """Field names of the root message of a ``ros2msg`` schema (before its first dependency)."""
    root = ros2msg.split('=' * 80, 1)[0]
    names = set()
    for line in root.splitlines():
        tokens = line.split('#', 1)[0].split()
        if len(tokens) == 2:
            names.add(tokens[1])
    return names


def test_the_layout_topics_are_in_a_recorded_bag_with_their_fields():
    """The shipped reference bag (the recorder's output) carries every layout topic but the
    live-only derived one, as ros2msg/cdr with the fields the panels read."""
    from mcap.reader import make_reader

    from conftest import REPO
    with open(REPO / 'bags' / 'demo-step.mcap', 'rb') as stream:
        summary = make_reader(stream).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    refs = layout_references(load_layout())
    for topic, fields in refs.items():
        if topic == TOTAL_TOPIC:
            continue            # built by the view, live only (README)
        assert topic in channels, f'{topic} is not in the bag'
        channel = channels[topic]
        schema = summary.schemas[channel.schema_id]
        assert (channel.message_encoding, schema.encoding) == ('cdr', 'ros2msg')
        first = {f.split('.')[0] for f in fields if f}
        assert first <= root_fields(schema.data.decode()), (topic, first)
    # and the live channels have the same fields
    live = {c.topic: c for c in channel_table()}
    for topic, fields in refs.items():
        if topic != TOTAL_TOPIC:
            assert {f.split('.')[0] for f in fields if f} <= root_fields(live[topic].schema)
