"""Fixtures of the foundation tests."""

import pytest

from .foundation_fakes import fake_registry


@pytest.fixture
def registry():
    """A registry of fake built-ins, independent of the real backends."""
    return fake_registry()
