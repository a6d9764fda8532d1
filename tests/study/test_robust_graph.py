"""`pneu robust --graph`: runs through the composed ROS graph (real nodes over real DDS,
recorded and read back from the bag) give the offline engine's outcomes: positions to
the bit; settling instants to the nanosecond, because the bag's times are integer-ns
stamps (0.568 s) and the offline loop's are k x period (0.5680000000000001 s)."""
from __future__ import annotations

from pneu_twin.engine.executors import InProcessExecutor
from pneu_twin.engine.graph import GraphExecutor
from pneu_twin.engine.store import TaskStore
from pneu_twin.engine.sweep import run_sweep
from pneu_twin.study.robust_study import RobustConfig, plan_study

DURATION_S = 2.0   # the 10 mm moves settle in it (1.37 s with the paper preset)


def test_graph_runs_equal_offline_runs(tmp_path):
    noise = tmp_path / 'noise.yaml'
    noise.write_text('factors:\n  load_mass_kg: [2.0, 4.0]\n  move_m: [0.01, 0.02]\n')
    config = RobustConfig(noise=str(noise), outer='L4', duration_s=DURATION_S)
    plan = plan_study(config)
    # trial 3 (1333) under outer runs 1 and 3 (2 kg and 4 kg, both 10 mm): one task of
    # two runs, two graphs at once
    runs = [plan.runs_at([1, 3, 3, 3], 'trial-3', config)[i] for i in (0, 2)]
    offline = run_sweep(runs, InProcessExecutor())
    store = TaskStore(tmp_path / 'graph-tasks')
    graph = run_sweep(runs, GraphExecutor(tmp_path / 'graph', jobs=2), store)
    for on_graph, alone in zip(graph, offline):
        assert on_graph.final_x_m == alone.final_x_m
        assert on_graph.settled == alone.settled
        assert abs(on_graph.response_s - alone.response_s) <= 1e-9
    assert any(o.settled for o in offline)
    assert len(list((tmp_path / 'graph').glob('*.mcap'))) == 2
