"""The bulk decoder against an independent one on a real recording, and the streamed
analysis (`pneu analyse` without --plot) against the whole-bag analysis.

The whole-bag path (`read_run` + `analyse_run`) is the reference: the streamed one must
give the same JSON to the bit, and must really have streamed (the whole-bag reader is
made to fail inside the streamed call)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import pneu_twin.analysis.bag_analysis as bag_analysis
from pneu_twin.analysis import analyse_run
from pneu_twin.analysis.bag_analysis import analyse_bag
from pneu_twin.analysis.stream_axis import _SpacingCounts
from pneu_twin.analysis.streaming import NotStreamable, StreamingAnalysis
from pneu_twin.bag import read_run, read_topics
from pneu_twin.bag.writer import BagWriter
from tests.helpers import DEMO_BAG
from tests.helpers.synthetic import write_synthetic_run



def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def test_bulk_decoder_equals_mcap_ros2_on_every_message_of_the_demo_bag():
    """Every message of the recorded demo bag, decoded by mcap_ros2 (its own CDR
    reader and the bag's schemas), equals our columns, field by field, in file order."""
    contents = read_topics(DEMO_BAG)
    expected: dict[str, dict[str, list]] = {}
    with open(DEMO_BAG, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, ros in reader.iter_decoded_messages(log_time_order=False):
            columns = expected.setdefault(channel.topic, {'_log': []})
            columns['_log'].append(message.log_time)
            values = {}
            if hasattr(ros, 'header'):
                values['stamp_ns'] = _ns(ros.header.stamp)
                columns['_last_frame_id'] = ros.header.frame_id
                if hasattr(ros, 'states_a'):        # RunEnd's run id, each record's
                    values['run_id'] = ros.header.frame_id
            if hasattr(ros, 'clock'):
                values['clock_ns'] = _ns(ros.clock)
            if hasattr(ros, 'state_stamp'):
                values['state_stamp_ns'] = _ns(ros.state_stamp)
            for name in ('position', 'velocity', 'pressure_cap', 'pressure_rod', 'voltage',
                         'states_a', 'states_b', 'unpublished_states', 'period', 'ended'):
                if hasattr(ros, name):
                    values[name] = getattr(ros, name)
            for name in ('last_state_a', 'last_state_b'):      # RunEnd's
                if hasattr(ros, name):
                    values[f'{name}_ns'] = _ns(getattr(ros, name))
            for name, value in values.items():
                columns.setdefault(name, []).append(value)
    assert set(expected) == set(contents.topics)
    total = 0
    for topic, data in contents.topics.items():
        theirs = expected[topic]
        assert data.log_time_ns.tolist() == theirs.pop('_log'), topic
        assert data.last_frame_id == theirs.pop('_last_frame_id', None), topic
        assert set(theirs) == set(data.columns), topic
        for name, values in theirs.items():
            ours = data.columns[name]
            assert ours.tolist() == values, (topic, name)     # exact: same bits
        total += len(data)
    assert total > 20_000     # a 5 s run at 1 kHz: states, valves, clock


def _multi_step_bag(path: Path) -> Path:
    levels = (0.02, 0.12, 0.05, 0.10, 0.05)
    steps = tuple((0.5 + 2.0 * k, levels[k]) for k in range(len(levels)))
    # Small chunks: steps span many chunks, as in a long recording.
    write_synthetic_run(path, duration_s=11.0, steps=steps, tau_s=0.15,
                        chunk_size_bytes=64 * 1024, batch_s=0.5)
    return path


@pytest.fixture
def no_whole_read(monkeypatch):
    """The streamed analysis must not fall back to reading the bag whole."""
    def refuse(*_args, **_kwargs):
        raise AssertionError('the streamed analysis read the bag whole')
    monkeypatch.setattr(bag_analysis, 'read_run', refuse)


@pytest.mark.parametrize('band', [0.02, 0.05])
def test_streamed_analysis_equals_the_whole_bag_analysis_on_a_multi_step_bag(
        tmp_path, no_whole_read, band):
    bag = _multi_step_bag(tmp_path / 'multi.mcap')
    whole = analyse_run(read_run(bag), band=band)
    assert len(whole.steps) == 5
    assert all(step.total.settled for step in whole.steps)
    assert analyse_bag(bag, band=band).to_json() == whole.to_json()


def test_streamed_analysis_equals_the_whole_bag_analysis_on_the_demo_bag(no_whole_read):
    whole = analyse_run(read_run(DEMO_BAG))
    assert analyse_bag(DEMO_BAG).to_json() == whole.to_json()


def _states_with_a_gap(path: Path, hole_s: tuple[float, float]) -> Path:
    """Two steps, A losing states in ``hole_s``: the gap lines quote the period, which
    the streamed analysis only knows at the end."""
    from pneu_twin.bag import cdr
    from pneu_control.contract import (SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, SETPOINT_TOPIC,
                                       STATE_A_TOPIC, STATE_B_TOPIC)
    with BagWriter(path, chunk_size_bytes=16 * 1024) as writer:
        for topic in (SETPOINT_TOPIC, SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, STATE_A_TOPIC,
                      STATE_B_TOPIC):
            writer.add_topic(topic)
        for t_s, x_m in ((0.2, 0.05), (1.5, 0.1)):
            stamp = int(t_s * 1e9)
            for topic, share in ((SETPOINT_TOPIC, 1.0), (SETPOINT_A_TOPIC, 0.9),
                                 (SETPOINT_B_TOPIC, 0.1)):
                writer.write(topic, cdr.encode_message(cdr.SETPOINT, {
                    'header.stamp.sec': stamp // 10**9,
                    'header.stamp.nanosec': stamp % 10**9, 'position': share * x_m}), stamp)
        times = np.arange(0, 3000) * 1_000_000
        for topic, share in ((STATE_A_TOPIC, 0.9), (STATE_B_TOPIC, 0.1)):
            x = np.where(times <= 0.2e9, 0.0, np.where(times <= 1.5e9, 0.05, 0.1)) * share
            keep = ~((topic == STATE_A_TOPIC) & (times > hole_s[0] * 1e9)
                     & (times < hole_s[1] * 1e9))
            payloads = cdr.encode_columns(cdr.CYLINDER_STATE, {
                'stamp_ns': times[keep], 'position': x[keep]})
            for stamp, payload in zip(times[keep], payloads):
                writer.write(topic, payload, int(stamp))
    return path


def test_streamed_gap_warnings_equal_the_whole_bag_ones(tmp_path, no_whole_read):
    bag = _states_with_a_gap(tmp_path / 'gap.mcap', (0.5, 0.8))
    whole = analyse_run(read_run(bag))
    assert any('gap' in w for w in whole.steps[0].warnings)
    assert analyse_bag(bag).to_json() == whole.to_json()


def test_spacing_counts_give_numpys_median():
    rng = np.random.default_rng(7)
    for n in (2, 3, 10, 11, 1000, 1001):
        values = np.round(rng.normal(1e-3, 1e-5, n), 9)
        counts = _SpacingCounts()
        for part in np.array_split(values, 5):
            counts.add(part)
        assert counts.median() == float(np.median(values))
    assert _SpacingCounts().median() is None


def test_states_out_of_time_order_do_not_stream():
    analysis = StreamingAnalysis()
    analysis.add_states('a', np.array([2, 3], dtype=np.int64), np.zeros(2))
    with pytest.raises(NotStreamable):
        analysis.add_states('a', np.array([1], dtype=np.int64), np.zeros(1))
    assert math.isinf(analysis.frozen_until)
