"""Fixtures of the graph tests (real nodes over real DDS in their own processes)."""
from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.helpers.processes import busy_loops


@pytest.fixture
def two_busy_loops() -> Iterator[None]:
    """Two processes spinning at 100 % CPU for the test, as a loaded 2-core machine
    (:func:`tests.helpers.processes.busy_loops`, for a test that loads only a part)."""
    with busy_loops(2):
        yield
