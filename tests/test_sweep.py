"""The main job, scripts/sweep.py: bad input fails fast, a killed sweep resumes to the same
results, and sharding the seeds over 4 devices changes nothing."""

import csv
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
SWEEP = [sys.executable, str(ROOT / "scripts" / "sweep.py")]
TINY = ["--quick", "--set", "explore.moves=12", "--set", "explore.guide_leg_moves=6", "--set", "nav.moves=4",
        "--set", "eval.queries_per_place=1",
        "--no-progress"]


def _env(cache, devices=1):
    env = dict(os.environ, SOIAM_JAX_CACHE=str(cache), JAX_PLATFORMS="cpu")
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={devices}"
    return env


def _rows(out):
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("seconds")
    return rows


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("xla-cache")


@pytest.mark.parametrize("args, message", [
    (["--seeds", "0"], "--seeds must be at least 1"),
    (["--scene", "no_such_arena"], "scene 'no_such_arena' not found"),
    (["--set", "colour=blue"], "expected group.field=value with group one of"),
    (["--set", "sigma=2"], "did you mean nav.sigma"),
    (["--protocol", "exp2"], "learns in 2 phases, the sweep in one"),
    (["--protocol", "exp9"], "unknown protocol 'exp9'"),
    (["--set", "explore.moves=many"], "explore.moves needs a int"),
    (["--set", "explore.policy=teleport"], "explore.policy must be one of"),
    (["--tasks", "spawn>kitchen"], "'kitchen' is not 'spawn', 'train:K' or a place"),
    (["--chunk", "0"], "--chunk must be at least 1"),
])
def test_bad_arguments_fail_in_one_line_before_compiling(tmp_path, cache, args, message):
    t0 = time.time()
    proc = subprocess.run(SWEEP + args + ["--out", str(tmp_path / "run")], capture_output=True, text=True,
                          env=_env(cache), timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert time.time() - t0 < 60  # no compilation happened
    assert not (tmp_path / "run" / "config.json").exists()


def test_bad_scene_and_unwritable_out(tmp_path, cache):
    bad = tmp_path / "bad.xml"
    bad.write_text('<mujoco><worldbody><geom type="plane" size="1 1 0.1"/></worldbody></mujoco>')
    proc = subprocess.run(SWEEP + ["--scene", str(bad), "--out", str(tmp_path / "r")], capture_output=True,
                          text=True, env=_env(cache), timeout=120)
    assert proc.returncode == 2 and "no body named 'epuck'" in proc.stderr and "no place_<word> sites" in proc.stderr
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    proc = subprocess.run(SWEEP + ["--out", str(blocker / "run")], capture_output=True, text=True,
                          env=_env(cache), timeout=120)
    assert proc.returncode == 2 and "is not writable" in proc.stderr, proc.stderr


@pytest.fixture(scope="module")
def reference(tmp_path_factory, cache):
    """4 seeds of the tiny sweep on one device, one seed per call: the rows both the resumed
    and the sharded sweep must give."""
    out = tmp_path_factory.mktemp("reference")
    done = subprocess.run(SWEEP + TINY + ["--seeds", "4", "--chunk", "1", "--out", str(out)],
                          capture_output=True, text=True, env=_env(cache), timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return out


def test_killed_sweep_resumes_to_identical_results(tmp_path, cache, reference):
    killed = tmp_path / "killed"
    proc = subprocess.Popen(SWEEP + TINY + ["--seeds", "4", "--chunk", "1", "--out", str(killed)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env(cache))
    deadline = time.time() + 600
    while not (killed / "chunks" / "00001.json").exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (killed / "results.json").exists(), "the sweep finished before it could be killed"
    finished = sorted(p.name for p in (killed / "chunks").glob("*.json"))
    assert 1 <= len(finished) < 4

    resumed = subprocess.run(SWEEP + ["--resume", str(killed), "--no-progress"], capture_output=True, text=True,
                             env=_env(cache), timeout=900)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert _rows(killed) == _rows(reference)
    results = json.loads((killed / "results.json").read_text())
    assert [r["seed"] for r in results["per_seed"]] == list(range(4))  # none lost, none twice

    from soiam_jax import checkpoint
    assert checkpoint.completed_chunks(killed) == list(range(4))
    loaded = checkpoint.load(killed, seed=3)
    again = checkpoint.load(reference, seed=3)
    assert int(loaded["state"].places.alive.sum()) == int(again["state"].places.alive.sum())


def test_sharded_over_four_devices_matches_one_device(tmp_path, cache, reference):
    """Sharding changes nothing: 4 devices with one seed each give the rows of 1 device
    running the seeds one per call. (The same seeds per device: a different batch size
    changes the float rounding of vmapped MJX physics, README.)"""
    four = tmp_path / "four"
    proc = subprocess.run(SWEEP + TINY + ["--seeds", "4", "--chunk", "4", "--out", str(four)],
                          capture_output=True, text=True, env=_env(cache, 4), timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads((four / "results.json").read_text())["device"]["devices"] == 4
    assert _rows(reference) == _rows(four)
