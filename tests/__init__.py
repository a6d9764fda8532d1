"""The test suite, by area; shared helpers in :mod:`tests.helpers`, fixtures in each area's conftest."""
