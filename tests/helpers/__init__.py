"""Test-only helpers, in one place: test nodes, clients, process tools, builders, synthetic bags.

Imported as ``tests.helpers.<module>`` (the suite is a package, so test modules of the
same name in two areas do not collide).  Nothing here is part of the packages.
"""
from __future__ import annotations

from pathlib import Path

HELPERS = Path(__file__).resolve().parent
REPO = HELPERS.parents[1]
DEMO_BAG = REPO / 'bags' / 'demo-step.mcap'   # the reference recording shipped in bags/
