"""Fixtures of the sweep tests."""

import pytest

from tests.experiments.faults import ended_owner


@pytest.fixture
def dead_owner():
    """An owner (this host, a pid and start time) whose process has ended."""
    return ended_owner()
