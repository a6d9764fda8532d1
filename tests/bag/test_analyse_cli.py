"""`pneu analyse`: table, JSON, plot, --band, and one clear line for every bad bag."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from pneu_control.contract import (SETPOINT_A_TOPIC, SETPOINT_B_TOPIC, SETPOINT_TOPIC,
                                   STATE_A_TOPIC, STATE_B_TOPIC)
from pneu_twin.bag import BagWriter
from pneu_twin.bag import cdr
from tests.helpers.synthetic import SHARE_A, write_synthetic_run
from pneu_twin.cli import main

TAU_S = 0.1
STEPS = ((1.0, 0.1), (4.0, 0.03))       # (t [s], X [m]): a step up, then one down
DT = 1e-3


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('cli') / 'run.mcap'
    write_synthetic_run(path, duration_s=7.0, steps=STEPS, tau_s=TAU_S,
                        chunk_size_bytes=16 * 1024)
    return path


def pneu(capsys, *args: str) -> tuple[int, str, str]:
    code = main(['analyse', *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_json_figures_are_the_analytic_ones(capsys, bag):
    code, out, err = pneu(capsys, str(bag), '--json')
    assert code == 0, err
    data = json.loads(out)
    assert [s['t_step_s'] for s in data['steps']] == [t for t, _ in STEPS]
    crossing = -TAU_S * math.log(0.02)          # first order: t_s = -tau ln(band)
    for step, (_, x) in zip(data['steps'], STEPS):
        assert step['setpoint_m'] == x
        for name, share in (('total', 1.0), ('a', SHARE_A), ('b', 1 - SHARE_A)):
            figures = step[name]
            assert crossing - 1e-6 <= figures['settling_time_s'] <= crossing + DT + 1e-6
            assert figures['rise_time_s'] == pytest.approx(TAU_S * math.log(9), abs=DT + 1e-9)
            assert figures['final_m'] == pytest.approx(share * x, abs=1e-9)
            assert figures['steady_state_error_m'] == pytest.approx(0.0, abs=1e-9)
            assert figures['overshoot_pct'] == 0.0


def test_band_changes_the_settling_time(capsys, bag):
    code, out, _ = pneu(capsys, str(bag), '--json', '--band', '0.05')
    assert code == 0
    settling = json.loads(out)['steps'][0]['total']['settling_time_s']
    crossing = -TAU_S * math.log(0.05)
    assert crossing - 1e-6 <= settling <= crossing + DT + 1e-6


def test_table_and_plot(capsys, bag, tmp_path):
    png = tmp_path / 'fig3.png'
    code, out, err = pneu(capsys, str(bag), '--plot', str(png))
    assert code == 0, err
    assert 'step 1' in out and 'step 2' in out and 'total X' in out
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    from matplotlib.image import imread
    height, width = imread(png).shape[:2]
    assert (width, height) == (9 * 120, 7 * 120)    # 9 x 7 in at 120 dpi


@pytest.mark.parametrize('band', ['0', '1', '-0.1', '1.5', 'nan'])
def test_band_out_of_range_names_the_field_and_the_range(capsys, bag, band):
    code, _, err = pneu(capsys, str(bag), '--band', band)
    assert code == 2
    assert '--band' in err and '(0, 1)' in err
    assert len(err.strip().splitlines()) == 1


def test_truncated_bag_is_analysed_and_says_so(capsys, bag, tmp_path):
    data = bag.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:int(len(data) * 0.6)])
    code, out, err = pneu(capsys, str(cut))
    assert code == 0, err
    assert 'TRUNCATED' in out and 'truncated' in err
    code, out, _ = pneu(capsys, str(cut), '--json')
    assert code == 0 and json.loads(out)['truncated'] is True


def bad_bags(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """Each bad bag and the words its error must contain."""
    text = tmp_path / 'text.mcap'
    text.write_text('not a bag')
    no_states = tmp_path / 'no_states.mcap'
    with BagWriter(no_states) as writer:
        writer.add_topic(SETPOINT_TOPIC)
        writer.write(SETPOINT_TOPIC, cdr.encode_message(cdr.SETPOINT, {'position': 0.1}), 1)
    no_change = tmp_path / 'no_change.mcap'
    write_synthetic_run(no_change, duration_s=1.0, steps=())
    return {'not mcap': (text, 'not an MCAP file'),
            'no state topics': (no_states, 'no state messages'),
            'no setpoint change': (no_change, 'no setpoint'),
            'missing': (tmp_path / 'missing.mcap', 'no such file')}


def test_bad_bags_give_one_line_and_exit_1(capsys, tmp_path):
    for case, (path, words) in bad_bags(tmp_path).items():
        code, out, err = pneu(capsys, str(path))
        assert code == 1, case
        assert out == '', case
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('pneu analyse: error: '), (case, err)
        assert words in lines[0], (case, err)


def test_the_real_command_never_shows_a_traceback(tmp_path, bag):
    """As a user runs it: a separate process, for a bad bag and for a bad --band."""
    text, _ = bad_bags(tmp_path)['not mcap']
    for args, expected in (([str(text)], 1), ([str(bag), '--band', '2'], 2)):
        done = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'analyse', *args],
                              env=os.environ.copy(), capture_output=True, text=True, timeout=120)
        assert done.returncode == expected, done.stderr
        assert 'Traceback' not in done.stderr
        assert len(done.stderr.strip().splitlines()) == 1


# --- data that is not whole: said, never analysed as if it were ------------------------------

def write_with_mcap_ros2(path: Path, *, hole_s: tuple[float, float] | None = None,
                         origin_ns: int = 0, duration_s: float = 3.0,
                         axis_setpoints=((0.5, 0.09, 0.01),)) -> None:
    """An independent writer (``mcap_ros2``, its own CDR encoder): both cylinders follow a
    step at 0.5 s as first-order lags (tau 0.1 s), states every 1 ms except inside
    ``hole_s``; stamps from ``origin_ns`` (a wall-clock bag when it is the epoch)."""
    from mcap_ros2.writer import Writer

    from pneu_twin.bag.schemas import ros2msg_schema
    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=16 * 1024)
        state = writer.register_msgdef(cdr.CYLINDER_STATE, ros2msg_schema(cdr.CYLINDER_STATE))
        setpoint = writer.register_msgdef(cdr.SETPOINT, ros2msg_schema(cdr.SETPOINT))

        def stamp(t_s: float) -> dict:
            ns = origin_ns + int(round(t_s * 1e9))
            return {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': ''}
        t_step = 0.5
        writer.write_message(SETPOINT_TOPIC, setpoint,
                             {'header': stamp(t_step), 'position': 0.1},
                             log_time=origin_ns + int(t_step * 1e9))
        for t_sp, a, b in axis_setpoints:
            for topic, value in ((SETPOINT_A_TOPIC, a), (SETPOINT_B_TOPIC, b)):
                writer.write_message(topic, setpoint, {'header': stamp(t_sp), 'position': value},
                                     log_time=origin_ns + int(t_sp * 1e9))
        for k in range(int(duration_s * 1000) + 1):
            t = k * DT
            if hole_s and hole_s[0] < t < hole_s[1]:
                continue
            for topic, share in ((STATE_A_TOPIC, SHARE_A), (STATE_B_TOPIC, 1 - SHARE_A)):
                x = 0.0 if t < t_step else share * 0.1 * (1 - math.exp(-(t - t_step) / TAU_S))
                writer.write_message(topic, state, {
                    'header': stamp(t), 'position': x, 'velocity': 0.0,
                    'pressure_cap': 5e5, 'pressure_rod': 1e5},
                    log_time=origin_ns + int(round(t * 1e9)))
        writer.finish()


def test_a_300_ms_hole_in_the_states_is_flagged_and_not_analysed_across(capsys, tmp_path):
    whole, holed = tmp_path / 'whole.mcap', tmp_path / 'holed.mcap'
    write_with_mcap_ros2(whole)
    # 300 ms without states, early in the rise: the 10-90 % and the band crossing are
    # known to lie after it, but the extreme could lie in it.
    write_with_mcap_ros2(holed, hole_s=(0.6, 0.9))
    code, out, err = pneu(capsys, str(whole), '--json')
    assert code == 0, err
    clean = json.loads(out)['steps'][0]
    assert clean['warnings'] == []
    assert json.loads(out)['losses'] is None            # not our recorder: unknown, not 0
    code, out, err = pneu(capsys, str(holed), '--json')
    assert code == 0, err
    step = json.loads(out)['steps'][0]
    text = ' | '.join(step['warnings'])
    assert 'A: a gap in the state stamps longer than 5 periods (5 ms), the longest 300 ms' in text
    assert 'B: a gap' in text
    for name in ('total', 'a', 'b'):
        assert step[name]['peak_m'] is None and step[name]['overshoot_pct'] is None, name
        assert 'peak and overshoot' in text
    # Settling (-tau ln 0.02 = 0.391 s after the step, at t = 0.891 s) and the 90 %
    # sample (t = 0.730 s, inside the hole: unknown) are after its start.
    assert step['a']['rise_time_s'] is None and 'rise time' in text
    assert step['a']['settling_time_s'] is None and 'settling time' in text
    assert step['a']['final_m'] == clean['a']['final_m']            # a measured fact
    code, out, err = pneu(capsys, str(holed))
    assert code == 0 and 'WARNING: A: a gap in the state stamps' in out
    assert 'unknown' in out.splitlines()[out.splitlines().index(
        next(line for line in out.splitlines() if line.startswith('  A ')))]


def test_a_hole_before_the_step_leaves_the_figures_alone(capsys, tmp_path):
    holed = tmp_path / 'early_hole.mcap'
    write_with_mcap_ros2(holed, hole_s=(0.1, 0.4))         # before the step at 0.5 s
    code, out, err = pneu(capsys, str(holed), '--json')
    step = json.loads(out)['steps'][0]
    assert step['warnings'] == [] and step['a']['settling_time_s'] is not None


def test_per_axis_setpoints_from_another_step_are_flagged(capsys, tmp_path):
    stale = tmp_path / 'stale.mcap'
    # The splitter's answer to X = 100 mm is missing; A and B still hold 20 + 2 mm.
    write_with_mcap_ros2(stale, axis_setpoints=((-0.0, 0.0, 0.0), (0.001, 0.018, 0.002)))
    code, out, err = pneu(capsys, str(stale), '--json')
    assert code == 0, err
    result = json.loads(out)
    # the pair at 1 ms answers a total the bag lacks: analysed as a step of its own, said so
    assert [s['setpoint_m'] for s in result['steps']] == pytest.approx([0.02, 0.1])
    assert any('1 setpoint(s) the splitter applied' in n for n in result['notes'])
    step = result['steps'][1]
    text = ' | '.join(step['warnings'])
    assert 'setpoints disagree: A 18.000 mm + B 2.000 mm = 20.000 mm, the total is 100.000 mm' \
        in text
    assert step['a']['steady_state_error_m'] is None and step['b']['steady_state_error_m'] is None
    assert step['total']['steady_state_error_m'] is not None


def test_a_wall_clock_bag_is_shown_from_its_start_and_keeps_the_stamps(capsys, tmp_path):
    origin_ns = 1_797_000_000 * 10**9
    bag = tmp_path / 'wall.mcap'
    write_with_mcap_ros2(bag, origin_ns=origin_ns)
    code, out, err = pneu(capsys, str(bag))
    assert code == 0, err
    assert 'step 1 at t = 0.500 s' in out and '1797' not in out.split('times:')[0]
    assert 'times: wall clock, in seconds from the first state' in out
    code, out, err = pneu(capsys, str(bag), '--json')
    step = json.loads(out)['steps'][0]
    assert step['t_step_s'] == pytest.approx(1_797_000_000.5, abs=1e-6)
    assert step['t_step_from_start_s'] == pytest.approx(0.5, abs=1e-6)
    assert step['a']['settling_time_s'] == pytest.approx(-TAU_S * math.log(0.02), abs=DT)


def test_a_step_after_the_last_state_says_it_ends_before_it_starts(capsys, tmp_path):
    from pneu_twin.analysis import analyse_run
    from pneu_twin.bag import read_run
    from pneu_twin.run import Run, SetpointEvents
    bag = tmp_path / 'late.mcap'
    write_with_mcap_ros2(bag)
    run = read_run(bag)
    late = Run(a=run.a, b=run.b, setpoint=SetpointEvents(np.array([0.5, 4.0]),
                                                         np.array([0.1, 0.05])))
    last = analyse_run(late).steps[-1]
    assert any('before it starts' in w for w in last.warnings)
    assert last.total.final_m is None and last.total.settled is False


def corrupt_chunk(source: Path, target: Path, after_s: float) -> tuple[int, int]:
    """Copy ``source`` with garbage in the compressed data of the first chunk that starts
    after ``after_s``; returns that chunk's (first, last) log time [ns]."""
    data = bytearray(source.read_bytes())
    with open(source, 'rb') as stream:
        index = next(i for i in sorted(make_reader(stream).get_summary().chunk_indexes,
                                       key=lambda i: i.chunk_start_offset)
                     if i.message_start_time > after_s * 1e9)
    middle = index.chunk_start_offset + index.chunk_length // 2
    data[middle:middle + 16] = bytes(range(16))
    target.write_bytes(bytes(data))
    return index.message_start_time, index.message_end_time


def test_a_bag_with_one_corrupt_chunk_is_analysed_where_readable(capsys, bag, tmp_path):
    damaged = tmp_path / 'damaged.mcap'
    first, last = corrupt_chunk(bag, damaged, after_s=1.5)      # during the first step
    code, out, err = pneu(capsys, str(damaged), '--json')
    assert code == 0, err
    data = json.loads(out)
    (note,) = [n for n in data['notes'] if 'skipped' in n]
    assert 'skipped the chunk at bytes' in note and STATE_A_TOPIC in note
    assert 'CRC' in note or 'corrupt' in note
    # The hole it leaves is seen as a gap by the step it falls in.
    hole_step = [s for s in data['steps']
                 if s['t_step_s'] <= first / 1e9 < (s['t_end_s'])][0]
    assert any('gap in the state stamps' in w for w in hole_step['warnings'])
    code, out, err = pneu(capsys, str(damaged))
    assert code == 0 and 'note: skipped the chunk' in out


def test_a_bag_cut_at_99_percent_gets_a_note(capsys, bag, tmp_path):
    cut = tmp_path / 'cut99.mcap'
    data = bag.read_bytes()
    cut.write_bytes(data[:int(len(data) * 0.99)])
    code, out, err = pneu(capsys, str(cut))
    assert code == 0, err
    assert 'note:' in out and ('summary or footer' in out or 'TRUNCATED' in out)


def test_plot_into_a_missing_folder_is_one_line(capsys, bag, tmp_path):
    code, out, err = pneu(capsys, str(bag), '--plot', str(tmp_path / 'nope' / 'x.png'))
    assert code == 2 and out == ''
    assert err.strip() == f'pneu analyse: error: --plot: folder {tmp_path / "nope"} does not exist'
