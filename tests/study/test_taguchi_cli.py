"""`pneu taguchi` through the real command line, in a subprocess: results and bad input.

Every bad table must end in exit status 2 and exactly one stderr line
``pneu taguchi: error: ...`` naming the field and the allowed range, never a traceback.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PAPER_SN_DB = [-7.60422, -7.9588, -8.29947, -7.60422, -6.84845, -5.10545, -3.52183, -1.58362,
               -2.92256]
HEADER = 'trial,P1,P2,P3,P4,settling_time_s'
PAPER_ROWS = ['1,1,1,1,1,2.4', '2,1,2,2,2,2.5', '3,1,3,3,3,2.6', '4,2,1,2,3,2.4',
              '5,2,2,3,1,2.2', '6,2,3,1,2,1.8', '7,3,1,3,2,1.5', '8,3,2,1,3,1.2',
              '9,3,3,2,1,1.4']
# the way `pneu` runs the command line
CLI = ['-m', 'pneu_twin.cli']


def run_pneu(*args: str | Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *CLI, *(str(arg) for arg in args)], cwd=cwd,
                          env=os.environ.copy(), capture_output=True, text=True, timeout=120)


def write_table(directory: Path, lines: list[str], name: str = 'table.csv') -> Path:
    path = directory / name
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


def replace_cell(rows: list[str], row: int, column: int, text: str) -> list[str]:
    """PAPER_ROWS with the cell (row, column), both 0-based in the data, set to text."""
    changed = list(rows)
    cells = changed[row].split(',')
    cells[column] = text
    changed[row] = ','.join(cells)
    return changed


def test_paper_example_reproduces_tables_iv_v_vi(tmp_path):
    result = run_pneu('taguchi', '--paper-example', '--json', cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    np.testing.assert_allclose(data['sn_db'], PAPER_SN_DB, rtol=0, atol=0.5e-4)
    assert data['optimal_levels'] == [3, 3, 1, 2]
    factors = data['numeric_anova']['factors']
    np.testing.assert_allclose([row['seq_ss'] for row in factors],
                               [1.92667, 0.04167, 0.13500, 0.00667], atol=0.5e-5)
    np.testing.assert_allclose([row['f_value'] for row in factors],
                               [51.3778, 1.1111, 3.6000, 0.1778], atol=0.5e-4)
    assert data['numeric_anova']['error']['seq_ss'] == pytest.approx(0.15, abs=0.5e-5)


def test_table_file_with_report_and_plot(tmp_path):
    from pneu_twin.study.table_csv import paper_table_iv_path

    shipped = paper_table_iv_path()
    assert shipped.is_file()
    result = run_pneu('taguchi', shipped, '--report', tmp_path / 'study.md', '--plot',
                      tmp_path / 'effects.png', cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout == (tmp_path / 'study.md').read_text(encoding='utf-8')
    assert (tmp_path / 'effects.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_repeated_runs_as_columns_and_ignored_columns(tmp_path):
    second = [2.5, 2.4, 2.7, 2.3, 2.2, 1.9, 1.4, 1.3, 1.4]
    lines = [HEADER.replace('settling_time_s', 'settling_time_s_1,settling_time_s_2,notes')]
    lines += [f'{row},{run},ok' for row, run in zip(PAPER_ROWS, second)]
    result = run_pneu('taguchi', write_table(tmp_path, lines), '--json', cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stderr.strip() == 'pneu taguchi: note: ignored column(s) notes'
    first = [float(row.rsplit(',', 1)[1]) for row in PAPER_ROWS]
    runs = np.column_stack([first, second])
    data = json.loads(result.stdout)
    np.testing.assert_allclose(data['sn_db'], -10 * np.log10(np.mean(runs ** 2, axis=1)),
                               rtol=1e-12)
    assert data['categorical_anova']['error']['df'] == 9


def test_other_response_name_rows_out_of_order_and_parameter_headers(tmp_path):
    lines = ['Parameter 1,Parameter 2,Parameter 3,Parameter 4,overshoot_mm,trial']
    lines += [f'{",".join(row.split(",")[1:5])},{float(row.rsplit(",", 1)[1]) * 10},'
              f'{row.split(",")[0]}' for row in reversed(PAPER_ROWS)]
    result = run_pneu('taguchi', write_table(tmp_path, lines), '--response', 'overshoot_mm',
                      '--json', cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data['response_unit'] == 'mm'
    # Rows are put in trial order, so trial 1 is (1, 1, 1, 1) again; y * 10 shifts S/N by -20 dB.
    assert data['design_levels'][0] == [1, 1, 1, 1]
    np.testing.assert_allclose(data['sn_db'], np.array(PAPER_SN_DB) - 20, atol=0.5e-4)


# (name, table lines, fragments the one-line message must contain)
BAD_TABLES = [
    ('missing level column', [HEADER.replace(',P3', '')]
     + [','.join(row.split(',')[:3] + row.split(',')[4:]) for row in PAPER_ROWS],
     ['missing level column P3', 'levels 1-3']),
    ('missing response column', [HEADER.replace('settling_time_s', 'time')] + PAPER_ROWS,
     ["missing response column 'settling_time_s'"]),
    ('level above range', [HEADER] + replace_cell(PAPER_ROWS, 2, 2, '4'),
     ['line 4, column P2', "level '4' is outside 1-3"]),
    ('level zero', [HEADER] + replace_cell(PAPER_ROWS, 0, 1, '0'),
     ['line 2, column P1', 'outside 1-3']),
    ('fractional level', [HEADER] + replace_cell(PAPER_ROWS, 5, 4, '1.5'),
     ['line 7, column P4', "level '1.5' is not a whole number", '1-3']),
    ('non-numeric level', [HEADER] + replace_cell(PAPER_ROWS, 3, 3, 'high'),
     ['line 5, column P3', "'high' is not a number", '1-3']),
    ('non-numeric response', [HEADER] + replace_cell(PAPER_ROWS, 6, 5, 'slow'),
     ['line 8, column settling_time_s', "'slow' is not a number", '> 0']),
    ('negative response', [HEADER] + replace_cell(PAPER_ROWS, 1, 5, '-2.5'),
     ['line 3, column settling_time_s', "'-2.5' is not > 0"]),
    ('zero response', [HEADER] + replace_cell(PAPER_ROWS, 1, 5, '0'),
     ['line 3, column settling_time_s', 'not > 0']),
    ('nan response', [HEADER] + replace_cell(PAPER_ROWS, 8, 5, 'nan'),
     ['line 10, column settling_time_s', 'not finite']),
    ('infinite response', [HEADER] + replace_cell(PAPER_ROWS, 8, 5, 'inf'),
     ['line 10', 'not finite', 'finite number > 0']),
    ('empty response', [HEADER] + replace_cell(PAPER_ROWS, 4, 5, ''),
     ['line 6, column settling_time_s', 'empty']),
    ('unbalanced levels', [HEADER] + replace_cell(PAPER_ROWS, 8, 4, '2'),
     ['not orthogonal', 'P4', 'equally often']),
    ('unbalanced pairs', [HEADER] + replace_cell(replace_cell(PAPER_ROWS, 0, 4, '2'), 1, 4, '1'),
     ['not orthogonal', 'P2 x P4', 'level pairs']),
    ('dropped trial', [HEADER] + PAPER_ROWS[:8], ['not orthogonal']),
    ('repeated levels', [HEADER] + PAPER_ROWS + ['10,1,1,1,1,2.5'],
     ['line 11', 'same levels as line 2', 'settling_time_s_1']),
    ('short row', [HEADER] + PAPER_ROWS[:3] + ['4,2,1,2,3'] + PAPER_ROWS[4:],
     ['line 5', '5 fields, the header has 6']),
    ('trial numbers', [HEADER] + replace_cell(PAPER_ROWS, 8, 0, '10'),
     ['trial numbers must be 1-9']),
    ('duplicate header', [HEADER + ',P1'] + [row + ',1' for row in PAPER_ROWS],
     ['line 1', "column 'P1' appears twice"]),
    ('empty file', [''], ['empty file']),
    ('header only', [HEADER], ['no trial rows']),
]


@pytest.mark.parametrize('lines, fragments', [case[1:] for case in BAD_TABLES],
                         ids=[case[0] for case in BAD_TABLES])
def test_bad_table_is_one_line_error_and_exit_2(tmp_path, lines, fragments):
    result = run_pneu('taguchi', write_table(tmp_path, lines), cwd=tmp_path)
    assert result.returncode == 2
    assert result.stdout == ''
    assert 'Traceback' not in result.stderr
    error_lines = result.stderr.splitlines()
    assert len(error_lines) == 1, result.stderr
    assert error_lines[0].startswith('pneu taguchi: error: ')
    for fragment in fragments:
        assert fragment in error_lines[0]


@pytest.mark.parametrize('args, fragment', [
    (['missing.csv'], 'cannot read missing.csv: No such file or directory'),
    ([], 'give either TABLE.csv or --paper-example'),
    (['--paper-example', '--report', 'no/such/dir/study.md'], '--report: folder no/such/dir does not exist'),
])
def test_unusable_arguments_are_one_line_errors(tmp_path, args, fragment):
    result = run_pneu('taguchi', *args, cwd=tmp_path)
    error_lines = result.stderr.splitlines()
    assert result.returncode == 2
    assert len(error_lines) == 1 and error_lines[0].startswith('pneu taguchi: error: ')
    assert fragment in error_lines[0]


def test_python_dash_m_entry_reports_usage_errors_in_one_line(tmp_path):
    result = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', 'taguchi', 'missing.csv'],
                            cwd=tmp_path, env=os.environ.copy(), capture_output=True, text=True,
                            timeout=120)
    assert (result.returncode, len(result.stderr.splitlines())) == (2, 1), result.stderr
