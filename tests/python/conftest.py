"""Fixtures of the Python suite: the paths ctest passes (tests/CMakeLists.txt)."""

import os
from pathlib import Path

import pytest

SOURCE = Path(os.environ.get("FIELDSENSE_SOURCE_DIR", Path(__file__).resolve().parents[2]))


@pytest.fixture(scope="session")
def source_dir():
    return SOURCE


@pytest.fixture(scope="session")
def truth_cache():
    d = os.environ.get("FIELDSENSE_TRUTH_CACHE")
    if not d:
        pytest.skip("FIELDSENSE_TRUTH_CACHE not set (ctest sets it)")
    return d


@pytest.fixture(scope="session")
def small_overrides(truth_cache):
    """The small scenario's first 20 s, its truth from the suite's cache."""
    return ["ground_truth.cache_dir=" + truth_cache, "run.end_time=20"]


@pytest.fixture(scope="session")
def small_scenario(source_dir, small_overrides):
    import fieldsense

    return fieldsense.Scenario(str(source_dir / "configs" / "small.yaml"), small_overrides)
