"""Model core tests: physics, numerics, stick-slip friction, step figures."""
