"""Test tiers. Every test is one of:

- unit (no marker): one layer against an independent reference, seconds each;
- `integration`: tiny experiments, the sweep, checkpoints, notebooks, the report (minutes:
  they compile whole vmapped programs);
- `statistical`: many seeds, an outcome asserted with a significance test.

`pytest -q` runs every tier (what CI runs); `pytest -m "not integration and not statistical"`
the unit tier alone, `pytest -m statistical` the statistical one.
"""

import os
import pathlib
import subprocess
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

INTEGRATION = {"test_checkpoint.py", "test_packaging.py", "test_experiments.py", "test_learned_features.py", "test_notebooks.py",
               "test_reproduce.py", "test_sweep.py", "test_renderer.py", "test_textures.py", "test_incremental.py",
               "test_registry.py"}


def _tier(item) -> int:
    return 0 if item.get_closest_marker("statistical") else 1 if item.get_closest_marker("integration") else 2


# Files that run on one worker, so that they share one tiny sweep (`tiny_sweep`).
SAME_WORKER = {"test_notebooks.py": "test_sweep.py", "test_packaging.py": "test_sweep.py"}  # the tiny sweep, run once


# Seconds a worker spends on a group with an empty cache (fresh-clone CI, 2026-12-25): groups
# are handed out longest first, so that no long group starts late and ends the run alone.
GROUP_SECONDS = {"test_statistical_navigators.py": 480, "test_sweep.py": 400, "test_policies.py": 200,
                 "test_statistical_exp2.py": 130, "test_statistical_tour.py": 125, "test_memory_reference.py": 110,
                 "test_repeat.py": 100, "test_learned_features.py": 80, "test_experiments.py": 70,
                 "test_registry.py": 65, "test_env.py": 60, "test_programs.py": 60}


def pytest_collection_modifyitems(config, items):
    """Mark the integration files, send each file to one worker (`--dist loadgroup`, one
    group per file or per set of files in `SAME_WORKER`), then order the groups longest
    first (`GROUP_SECONDS`; the rest by tier, statistical first): the long ones start at
    once instead of ending the run alone."""
    for item in items:
        name = os.path.basename(str(item.fspath))
        if item.get_closest_marker("statistical") is None and name in INTEGRATION:
            item.add_marker(pytest.mark.integration)
        item.add_marker(pytest.mark.xdist_group(SAME_WORKER.get(name, name)))

    def order(item):
        group = SAME_WORKER.get(os.path.basename(str(item.fspath)), os.path.basename(str(item.fspath)))
        return -GROUP_SECONDS.get(group, 0), _tier(item)

    items.sort(key=order)  # stable: each file's tests keep their order


ROOT = pathlib.Path(__file__).resolve().parent.parent
SWEEP = [sys.executable, str(ROOT / "scripts" / "sweep.py")]
# The tiny sweep: the tour (the main job's protocol) shrunk to seconds of running.
TINY = ["--quick", "--set", "explore.moves=12", "--set", "explore.guide_leg_moves=6", "--set", "nav.moves=4",
        "--set", "eval.queries_per_place=1", "--no-progress"]
TINY_SEEDS = 4


def sweep_env(cache, devices=1):
    """A sweep subprocess's environment: CPU, `devices` host devices, programs cached in `cache`."""
    env = dict(os.environ, SOIAM_JAX_CACHE=str(cache), JAX_PLATFORMS="cpu")
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    return env


# One cache folder for every process of the suite (the library's, `soiam_jax.programs.cache_dir`):
# nothing compiled twice across the two workers, the sweep subprocesses and a later run.
from soiam_jax import programs  # noqa: E402

programs.enable_cache()


@pytest.fixture(scope="session")
def sweep_cache():
    return programs.cache_dir()


@pytest.fixture(scope="session")
def tiny_sweep(tmp_path_factory, sweep_cache):
    """`TINY_SEEDS` seeds of the tiny sweep on one device, one seed per call: the reference
    rows of the sweep tests and the run the notebooks load."""
    out = tmp_path_factory.mktemp("tiny-sweep") / "run"
    done = subprocess.run(SWEEP + TINY + ["--seeds", str(TINY_SEEDS), "--chunk", "1", "--out", str(out)],
                          capture_output=True, text=True, env=sweep_env(sweep_cache), timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return out
