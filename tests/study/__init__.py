"""Studies: Taguchi, DOE through the graph, robust design, the sweep engine."""
