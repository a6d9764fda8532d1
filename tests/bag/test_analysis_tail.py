"""The tail check of `pneu analyse` (ROS-free): the plant's end-of-run record against
the states of a bag, and the figures of a step whose end is not in the bag.

Synthetic bags (a first-order step response at 1 kHz) with a `RunEnd` written by the
project's writer; the answers are derived from how many states were written.  The
graph tests (`tests/graph/test_run_end.py`) do the same with real recordings.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from pneu_control.contract import RUN_END_TOPIC, STATE_A_TOPIC, STATE_B_TOPIC
from pneu_twin.analysis import analyse_run
from pneu_twin.analysis.bag_analysis import analyse_bag
from pneu_twin.analysis.tail import COMPLETE, INCOMPLETE, NOT_VERIFIABLE, check_tail
from pneu_twin.bag import BagWriter, cdr, read_run
from tests.helpers.synthetic import write_synthetic_run

DURATION_S = 3.0
N = 3000                       # states 0 .. 2.999 s written per axis
LAST_NS = (N - 1) * 1_000_000


def record(states: int = N, last_ns: int = LAST_NS, ended: int = 1, unpublished: int = 0,
           count: int = 1) -> dict[str, np.ndarray]:
    """RunEnd columns, as the bag reader returns them."""
    values = {'stamp_ns': last_ns, 'states_a': states, 'states_b': states,
              'unpublished_states': unpublished, 'period': 1e-3, 'last_state_a_ns': last_ns,
              'last_state_b_ns': last_ns, 'ended': ended}
    return {k: np.full(count, v, dtype=np.int64 if k.endswith('_ns') else np.float64)
            for k, v in values.items()}


def test_the_three_answers():
    full = {'a': (N, LAST_NS / 1e9), 'b': (N, LAST_NS / 1e9)}
    assert check_tail(record(), full).status == COMPLETE
    cut = {'a': (N - 250, (LAST_NS - 250_000_000) / 1e9), 'b': (N - 250, (LAST_NS - 250e6) / 1e9)}
    tail = check_tail(record(), cut)
    assert (tail.status, tail.missing_after_last) == (INCOMPLETE, {'a': 250, 'b': 250})
    assert tail.covered_until_s == pytest.approx(2.749, abs=1e-12)
    assert 'at most 250 states' in tail.line           # no loss counts: a bound
    assert check_tail({}, full).status == NOT_VERIFIABLE


def test_the_recorders_loss_counts_make_the_count_exact():
    # 40 states of A lost mid-run (counted) and its last 250 missing: 290 not in the bag
    cut = {'a': (N - 290, (LAST_NS - 250e6) / 1e9), 'b': (N, LAST_NS / 1e9)}
    assert check_tail(record(), cut).missing_after_last == {'a': 250, 'b': 0}
    exact = check_tail(record(), cut, lost={'a': 40, 'b': 0})
    assert exact.missing_after_last == {'a': 250, 'b': 0} and 'at most' not in exact.line
    # overruns leave stamps unpublished: the stamps overcount, the counts do not
    overrun = {'a': (N - 100, (LAST_NS - 250e6) / 1e9), 'b': (N, LAST_NS / 1e9)}
    tail = check_tail(record(unpublished=150), overrun, lost={'a': 0, 'b': 0})
    assert tail.missing_after_last == {'a': 100, 'b': 0} and 'at most' not in tail.line
    assert check_tail(record(unpublished=150), overrun).line.startswith(
        'tail incomplete: at most 100 states')


def test_losses_before_the_last_state_leave_the_tail_complete_and_are_said():
    tail = check_tail(record(), {'a': (N - 7, LAST_NS / 1e9), 'b': (N, LAST_NS / 1e9)})
    assert tail.status == COMPLETE and 'A 7 before it missing' in tail.line


def test_one_axis_short_is_incomplete_with_its_own_count():
    tail = check_tail(record(), {'a': (N, LAST_NS / 1e9), 'b': (N - 3, (LAST_NS - 3e6) / 1e9)})
    assert tail.status == INCOMPLETE and tail.missing_after_last == {'a': 0, 'b': 3}
    assert '(A 0, B 3)' in tail.line


def test_a_record_that_does_not_describe_the_states_is_not_verifiable():
    later = {'a': (N + 10, (LAST_NS + 10e6) / 1e9), 'b': (N + 10, (LAST_NS + 10e6) / 1e9)}
    assert check_tail(record(), later).status == NOT_VERIFIABLE
    # every published state is in the bag, yet the last is not: another run's record
    shifted = {'a': (N, (LAST_NS - 5e6) / 1e9), 'b': (N, (LAST_NS - 5e6) / 1e9)}
    assert check_tail(record(), shifted).status == NOT_VERIFIABLE


def test_several_records_use_the_latest_and_say_so():
    columns = record(count=2)
    columns['stamp_ns'][0] = 1_000_000
    tail = check_tail(columns, {'a': (N, LAST_NS / 1e9), 'b': (N, LAST_NS / 1e9)})
    assert tail.status == COMPLETE and '2 end-of-run records in the bag' in tail.line


def test_the_record_of_the_last_states_run_is_used():
    # a recording over two runs: the first ran longer, so its record has the later stamp
    columns = record(count=2)
    columns['stamp_ns'][0] = columns['last_state_a_ns'][0] = LAST_NS + 5_000_000
    columns['last_state_b_ns'][0] = LAST_NS + 5_000_000
    columns['run_id'] = np.array(['run-one', 'run-two'], dtype=object)
    full = {'a': (N, LAST_NS / 1e9), 'b': (N, LAST_NS / 1e9)}
    ours = check_tail(columns, full, run_ids={'a': 'run-two', 'b': 'run-two'})
    assert ours.status == COMPLETE and 'the latest of this run is used' in ours.line
    # by stamp alone (no run ids known) the other run's record is taken and refused
    assert check_tail(columns, full).status == NOT_VERIFIABLE


def test_no_record_of_the_states_run_is_not_verifiable():
    columns = record()
    columns['run_id'] = np.array(['run-one'], dtype=object)
    full = {'a': (N, LAST_NS / 1e9), 'b': (N, LAST_NS / 1e9)}
    # the counts and stamps agree, yet the record is another run's: not this run's tail
    tail = check_tail(columns, full, run_ids={'a': 'run-two', 'b': 'run-two'})
    assert tail.status == NOT_VERIFIABLE
    assert 'no end-of-run record of plant run run-two' in tail.line and 'run-one' in tail.line
    mixed = check_tail(columns, full, run_ids={'a': 'run-one', 'b': 'run-two'})
    assert mixed.status == NOT_VERIFIABLE and 'B\'s of run run-two' in mixed.line
    # states without a run id (a client that claims none, an old bag): by stamp
    assert check_tail(columns, full, run_ids={'a': '', 'b': ''}).status == COMPLETE


def test_a_bag_with_another_runs_record_is_not_verifiable_both_ways(tmp_path):
    source = tmp_path / 'states.mcap'
    write_synthetic_run(source, duration_s=DURATION_S, steps=((0.5, 0.1),), tau_s=0.1,
                        run_id='run-two')
    for record_of, status in (('run-two', COMPLETE), ('run-one', NOT_VERIFIABLE)):
        path = with_record(source, tmp_path / f'{record_of}.mcap', N, run_id=record_of)
        run = read_run(path)
        assert run.run_ids == {'a': 'run-two', 'b': 'run-two'}
        assert list(run.end_records['run_id']) == [record_of]
        whole, streamed = analyse_run(run), analyse_bag(path)
        assert whole.tail.status == streamed.tail.status == status, record_of
        assert whole.to_json() == streamed.to_json()


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('tail') / 'run.mcap'
    write_synthetic_run(path, duration_s=DURATION_S, steps=((0.5, 0.1),), tau_s=0.1)
    return path


def with_record(source: Path, target: Path, keep_states: int, states: int = N,
                run_id: str = '') -> Path:
    """``source`` copied with its first ``keep_states`` states per axis and one RunEnd
    (of plant run ``run_id``)."""
    with open(source, 'rb') as stream, BagWriter(target) as writer:
        topics = set()
        for _s, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            if channel.topic in (STATE_A_TOPIC, STATE_B_TOPIC) and \
                    message.log_time >= keep_states * 1_000_000:
                continue
            if channel.topic not in topics:
                writer.add_topic(channel.topic)
                topics.add(channel.topic)
            writer.write(channel.topic, message.data, message.log_time)
        writer.add_topic(RUN_END_TOPIC)
        writer.write(RUN_END_TOPIC, cdr.encode_message(cdr.RUN_END, {
            'header.frame_id': run_id, 'header.stamp.sec': 2, 'header.stamp.nanosec': 999_000_000, 'states_a': states,
            'states_b': states, 'period': 1e-3, 'last_state_a.sec': 2,
            'last_state_a.nanosec': 999_000_000, 'last_state_b.sec': 2,
            'last_state_b.nanosec': 999_000_000, 'ended': 2}), LAST_NS + 1)
    return target


def test_an_incomplete_tail_refuses_the_end_figures_of_the_last_step_only(bag, tmp_path):
    complete = analyse_run(read_run(with_record(bag, tmp_path / 'full.mcap', N)))
    assert complete.tail.status == COMPLETE and complete.tail.ended == 'stopped'
    cut_run = read_run(with_record(bag, tmp_path / 'cut.mcap', 2000))
    cut = analyse_run(cut_run)
    assert cut.tail.status == INCOMPLETE and cut.tail.missing_after_last == {'a': N - 2000, 'b': N - 2000}
    (step,) = cut.steps
    for figures, whole in ((step.total, complete.steps[0].total), (step.a, complete.steps[0].a)):
        assert figures.settling_time_s is None and figures.settled is None
        assert figures.final_m is None and figures.peak_m is None
        assert figures.rise_time_s == whole.rise_time_s        # inside the data: kept
    assert step.warnings[0] == cut.tail.line
    # without the record the same states give figures (judged against their last one)
    plain = analyse_run(replace(cut_run, end_records={}))
    assert plain.tail.status == NOT_VERIFIABLE and plain.steps[0].total.settled
    # and a simulation (no recording) has no tail at all
    assert analyse_run(replace(cut_run, end_records=None)).tail is None
    assert 'tail' not in analyse_run(replace(cut_run, end_records=None)).to_dict()


def test_streamed_and_whole_reads_give_the_same_tail(bag, tmp_path):
    for keep in (N, 2000):
        path = with_record(bag, tmp_path / f'k{keep}.mcap', keep)
        assert analyse_bag(path).to_json() == analyse_run(read_run(path)).to_json()
