"""Every wrong `--params` source ends in one line naming it, with status 2 (no traceback)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest


def write(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


CASES = {
    'binary file': (lambda t: write(t, 'noise.yaml', bytes(range(256)) * 4),
                    'not a YAML parameter file (not UTF-8 text)'),
    'a YAML list': (lambda t: write(t, 'list.yaml', b'- 1\n- 2\n'),
                    'parameters must be a YAML mapping of sections'),
    'a YAML number': (lambda t: write(t, 'number.yaml', b'42\n'),
                      'not a int'),
    'broken YAML': (lambda t: write(t, 'broken.yaml', b'cylinder_a: [1\n'),
                    'cannot read parameters'),
    'a folder': (lambda t: t, 'is a folder, not a parameter file'),
    'a missing file': (lambda t: t / 'missing.yaml', 'No such file'),
    'a missing preset': (lambda t: 'no-such-preset', "preset 'no-such-preset' does not exist"),
}


@pytest.mark.parametrize('command', ['simulate', 'launch'])
@pytest.mark.parametrize('case', list(CASES))
def test_bad_params_source_is_one_line(tmp_path, case, command):
    make, needle = CASES[case]
    source = make(tmp_path)
    extra = ['--duration', '0.1'] if command == 'simulate' else ['--sim-time', '--duration', '0.1']
    done = subprocess.run([sys.executable, '-m', 'pneu_twin.cli', command, '--params',
                           str(source), *extra], env=os.environ.copy(), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'pneu {command}: error: '), done.stderr
    assert needle in lines[0]
