"""`pneu robust --graph`: runs through the composed ROS graph (real nodes over real DDS,
recorded and read back from the bag) give the offline engine's outcomes to the bit."""
from __future__ import annotations

from pneu_twin.engine.executors import InProcessExecutor
from pneu_twin.engine.graph import GraphExecutor
from pneu_twin.engine.store import TaskStore
from pneu_twin.engine.sweep import run_sweep
from pneu_twin.study.robust_study import RobustConfig, plan_study

DURATION_S = 1.0


def test_graph_runs_equal_offline_runs(tmp_path):
    noise = tmp_path / 'noise.yaml'
    noise.write_text('factors:\n  load_mass_kg: [2.0, 4.0]\n  move_m: [0.01, 0.02]\n')
    config = RobustConfig(noise=str(noise), outer='L4', duration_s=DURATION_S)
    plan = plan_study(config)
    # trial 3 (1333) settles within 1 s at both moves; outer runs 1 and 4 (light/10 mm,
    # heavy/20 mm... as the L4 lays them) in one task of two runs each
    runs = [plan.runs_at([1, 3, 3, 3], 'trial-3', config)[i] for i in (0, 2)]
    offline = run_sweep(runs, InProcessExecutor())
    store = TaskStore(tmp_path / 'graph-tasks')
    graph = run_sweep(runs, GraphExecutor(tmp_path / 'graph', jobs=2), store)
    assert graph == offline
    assert any(o.settled for o in offline)
    assert len(list((tmp_path / 'graph').glob('*.mcap'))) == 2
