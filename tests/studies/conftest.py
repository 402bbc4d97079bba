"""Shared fixtures of the study tests: the default (calibrated) plant and one cached sweep."""

from pathlib import Path

import pytest

from pneumo_twin.config import load_plant
from pneumo_twin.studies.paper_sweep import run_paper_sweep

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def plant():
    """The default plant of config/plant.yaml (units a, b, c: load cases A, B, C)."""
    return load_plant(REPO / "config" / "plant.yaml")


@pytest.fixture(scope="session")
def full_sweep(plant, tmp_path_factory):
    """The 81 work cycles of cases A, B, C (57 distinct), without time histories."""
    cache = tmp_path_factory.mktemp("sweep-cache")
    return run_paper_sweep(plant, cache_dir=cache, trace_interval=None)
