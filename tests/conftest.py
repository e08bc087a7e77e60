"""Test tiers. Every test is one of:

- unit (no marker): one layer against an independent reference, seconds each;
- `integration`: tiny experiments, the sweep, checkpoints, notebooks, the report (minutes:
  they compile whole vmapped programs);
- `statistical`: many seeds, an outcome asserted with a significance test.

`pytest -q` runs every tier (what CI runs); `pytest -m "not integration and not statistical"`
the unit tier alone, `pytest -m statistical` the statistical one.
"""

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

INTEGRATION = {"test_checkpoint.py", "test_experiments.py", "test_learned_features.py", "test_notebooks.py",
               "test_reproduce.py", "test_sweep.py", "test_renderer.py", "test_textures.py", "test_incremental.py"}


def _tier(item) -> int:
    return 0 if item.get_closest_marker("statistical") else 1 if item.get_closest_marker("integration") else 2


def pytest_collection_modifyitems(config, items):
    """Mark the integration files, then run the longest tiers first: with one file per worker
    (`--dist loadfile`), the statistical files start at once instead of ending the run alone."""
    for item in items:
        if item.get_closest_marker("statistical") is None and os.path.basename(str(item.fspath)) in INTEGRATION:
            item.add_marker(pytest.mark.integration)
    items.sort(key=_tier)  # stable: each file's tests keep their order
