"""Fixtures of the supply-network tests; the parameter sets are in ``supply_cases``."""

import dataclasses

import pytest

from supply_cases import make_machine


@pytest.fixture
def machine():
    """The Section 4.2 machine with two units."""
    return make_machine()


@pytest.fixture
def machine_factory():
    """``make_machine(**overrides)``."""
    return make_machine


@pytest.fixture
def replace():
    """``dataclasses.replace``."""
    return dataclasses.replace
