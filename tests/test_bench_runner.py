"""`make bench`'s runner (benchmarks/run_all.py) on two stand-in scripts: each runs to
its end in its own process (one that calls sys.exit does not stop the others), the
aim lines are gathered at the end, and a failed script makes the runner fail."""
from __future__ import annotations

import runpy
from pathlib import Path

RUNNER = Path(__file__).resolve().parents[1] / 'benchmarks' / 'run_all.py'


def test_every_script_runs_and_the_aims_are_gathered(tmp_path, monkeypatch, capsys):
    (tmp_path / 'bench_a.py').write_text(
        "print('rate 4.2x   aim >= 5x: not met')\nimport sys\nsys.exit(3)\n")
    (tmp_path / 'bench_b.py').write_text("print('no figure named here')\n")
    (tmp_path / 'helper.py').write_text("raise RuntimeError('not a benchmark')\n")
    runner = runpy.run_path(str(RUNNER))
    monkeypatch.setitem(runner['main'].__globals__, 'HERE', tmp_path)
    status = runner['main']([])
    out = capsys.readouterr().out
    assert status == 1
    assert out.count('== bench_') == 2 and 'not a benchmark' not in out
    table = out.split("== the aims")[1]
    assert 'bench_a.py  (exited 3)\n  rate 4.2x   aim >= 5x: not met' in table
    assert 'bench_b.py\n  (prints no aim)' in table
    assert 'failed: bench_a.py' in table
    assert runner['main'](['bench_b']) == 0      # only the scripts named
