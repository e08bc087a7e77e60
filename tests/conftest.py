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


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("statistical") is None and os.path.basename(str(item.fspath)) in INTEGRATION:
            item.add_marker(pytest.mark.integration)
