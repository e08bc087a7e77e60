"""The main job, scripts/sweep.py: bad input fails fast, and a sweep sharded over 2 devices,
killed and resumed, gives the rows of one device running the seeds one per call."""

import csv
import dataclasses
import importlib.util
import json
import signal
import subprocess
import time

import numpy as np
import pytest

from conftest import SWEEP, TINY, TINY_SEEDS, sweep_env


@pytest.fixture(scope="module")
def sweep_script():
    """scripts/sweep.py as a module, its process-wide JAX settings restored afterwards."""
    import jax
    saved = {k: getattr(jax.config, k) for k in ("jax_compilation_cache_dir", "jax_persistent_cache_min_compile_time_secs")}
    spec = importlib.util.spec_from_file_location("sweep_script", SWEEP[1])
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
    for k, v in saved.items():
        jax.config.update(k, v)


def _rows(out):
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("seconds")
    return rows


@pytest.mark.parametrize("args, message", [
    (["--seeds", "0"], "--seeds must be at least 1"),
    (["--scene", "no_such_arena"], "scene 'no_such_arena' not found"),
    (["--set", "colour=blue"], "expected group.field=value"),
    (["--set", "sigma=2"], "did you mean nav.sigma"),
    (["--set", "nav.foo=1"], "nav has no field 'foo'"),
    (["--set", "nav.sigm=3"], "did you mean nav.sigma"),
    (["--set", "eval.belief=true"], "or repeat.belief?"),
    (["--set", "colour.red=1"], "no config group 'colour'"),
    (["--protocol", "exp2"], "learns in 2 phases, the sweep in one"),
    (["--protocol", "exp9"], "unknown protocol 'exp9'"),
    (["--set", "explore.moves=many"], "explore.moves needs a int"),
    (["--set", "explore.policy=teleport"], "explore.policy must be one of"),
    (["--tasks", "spawn>kitchen"], "'kitchen' is not 'spawn', 'train:K' or a place"),
    (["--chunk", "0"], "--chunk must be at least 1"),
])
def test_bad_arguments_fail_in_one_line_before_compiling(tmp_path, capsys, sweep_script, args, message):
    """Run in this process (`main(argv)`): the subprocess path is the next test's."""
    t0 = time.time()
    assert sweep_script.main(args + ["--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and message in lines[0], err
    assert time.time() - t0 < 20  # no compilation happened
    assert not (tmp_path / "run" / "config.json").exists()


def test_print_config_lists_every_field_with_its_value_and_help(tmp_path, capsys, sweep_script):
    """`--print-config` prints the run's config, one `group.field = value  # help` a line,
    with the default beside every changed field, and runs nothing."""
    from soiam_jax import protocols
    from soiam_jax.config import GROUPS, Config

    assert sweep_script.main(["--print-config", "--set", "nav.sigma=2.5", "--out", str(tmp_path / "run")]) == 0
    lines = capsys.readouterr().out.splitlines()
    fields = [line.split(" = ")[0].strip() for line in lines if " = " in line]
    assert fields == [f"{g}.{f.name}" for g, kind in GROUPS.items() for f in dataclasses.fields(kind)]
    sigma = next(line for line in lines if line.strip().startswith("nav.sigma = "))
    assert sigma.strip().startswith(f"nav.sigma = 2.5  (default {Config().nav.sigma!r})  # "), sigma
    assert any(line.strip().startswith(f"repeat.belief = {protocols.TOUR.config().repeat.belief!r}") for line in lines)
    assert not (tmp_path / "run").exists()


def test_bad_scene_and_unwritable_out(tmp_path, sweep_cache):
    bad = tmp_path / "bad.xml"
    bad.write_text('<mujoco><worldbody><geom type="plane" size="1 1 0.1"/></worldbody></mujoco>')
    proc = subprocess.run(SWEEP + ["--scene", str(bad), "--out", str(tmp_path / "r")], capture_output=True,
                          text=True, env=sweep_env(sweep_cache), timeout=120)
    assert proc.returncode == 2 and "no body named 'epuck'" in proc.stderr and "no place_<word> sites" in proc.stderr
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    proc = subprocess.run(SWEEP + ["--out", str(blocker / "run")], capture_output=True, text=True,
                          env=sweep_env(sweep_cache), timeout=120)
    assert proc.returncode == 2 and "is not writable" in proc.stderr, proc.stderr


def test_sharded_killed_sweep_resumes_to_the_rows_of_one_device(tmp_path, sweep_cache, tiny_sweep):
    """The tiny sweep's seeds sharded over 2 devices, 2 seeds a call, killed after its first
    call and resumed: every seed once, and the rows of one device running the seeds one per
    call (the same seeds per device: a different batch size changes the float rounding of
    vmapped MJX physics, README)."""
    killed = tmp_path / "killed"
    proc = subprocess.Popen(SWEEP + TINY + ["--seeds", str(TINY_SEEDS), "--chunk", "2", "--out", str(killed)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=sweep_env(sweep_cache, 2))
    deadline = time.time() + 600
    while not (killed / "chunks" / "00000.json").exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (killed / "results.json").exists(), "the sweep finished before it could be killed"
    assert sorted(p.name for p in (killed / "chunks").glob("*.json")) == ["00000.json"]

    resumed = subprocess.run(SWEEP + ["--resume", str(killed), "--no-progress"], capture_output=True, text=True,
                             env=sweep_env(sweep_cache, 2), timeout=900)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    results = json.loads((killed / "results.json").read_text())
    assert results["device"]["devices"] == 2
    assert [r["seed"] for r in results["per_seed"]] == list(range(TINY_SEEDS))  # none lost, none twice
    assert _rows(killed) == _rows(tiny_sweep)
    # Per task: the same as one device's, and the per-seed rows' counts split by task.
    per_task = results["per_task"]
    assert per_task == json.loads((tiny_sweep / "results.json").read_text())["per_task"]
    assert [e["task"] for e in per_task] == ["spawn>camera", "spawn>coffee", "spawn>chelsea", "spawn>rocket"]
    assert len(results["tasks"]) == len(per_task) and all(e["seeds"] == TINY_SEEDS for e in per_task)
    for name, row_key in (("success", "successes"), ("baseline_success", "baseline_successes"),
                          ("goal_visited", "goals_visited")):
        assert sum(e[name]["count"] for e in per_task) == sum(r[row_key] for r in results["per_seed"]), name

    from soiam_jax import checkpoint
    assert checkpoint.completed_chunks(killed) == [0, 1]
    loaded = checkpoint.load(killed, seed=3)
    again = checkpoint.load(tiny_sweep, seed=3)
    assert int(loaded["state"].places.alive.sum()) == int(again["state"].places.alive.sum())
    # The exploration's trace is saved too (the repeat navigator's views): the same run's on
    # both, and its first view is taken at the tour's start, the arena's centre (ground truth).
    for name in ("poses", "move_from", "actions", "strips"):
        np.testing.assert_array_equal(getattr(loaded["trace"], name), getattr(again["trace"], name), err_msg=name)
    assert loaded["trace"].strips.shape[1:] == (24, 40) and loaded["trace"].encoder is None
    np.testing.assert_allclose(np.asarray(loaded["trace"].poses[0, :2]), [0.0, 0.0], atol=0.03)


def test_resume_runs_again_every_damaged_chunk_and_times_the_whole_sweep(tmp_path, sweep_cache, tiny_sweep):
    """A finished tiny sweep with chunk 1's checkpoint truncated and chunk 2's rows cut
    short: `--resume` names both, runs them again (their programs loaded from the cache),
    and gives the rows, checkpoints and per-task table of the intact run; results.json's
    running time is the whole sweep's (every chunk's)."""
    import shutil

    from soiam_jax import checkpoint

    damaged = tmp_path / "damaged"
    shutil.copytree(tiny_sweep, damaged)
    step = damaged / "checkpoints" / "1"
    biggest = max((p for p in step.rglob("*") if p.is_file()), key=lambda p: p.stat().st_size)
    biggest.write_bytes(biggest.read_bytes()[: biggest.stat().st_size // 2])
    rows_file = damaged / "chunks" / "00002.json"
    rows_file.write_text(rows_file.read_text()[:40])
    assert checkpoint.chunk_problem(damaged, 1) and "truncated" in checkpoint.chunk_problem(damaged, 1)
    assert checkpoint.chunk_problem(damaged, 0) is None
    (damaged / "results.json").unlink()

    resumed = subprocess.run(SWEEP + ["--resume", str(damaged), "--no-progress"], capture_output=True, text=True,
                             env=sweep_env(sweep_cache), timeout=900)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    said = [line for line in resumed.stdout.splitlines() if "is run again" in line]
    assert len(said) == 2 and "chunk 1 " in said[0] and "truncated" in said[0] and "chunk 2 " in said[1], resumed.stdout
    assert _rows(damaged) == _rows(tiny_sweep)
    results = json.loads((damaged / "results.json").read_text())
    intact = json.loads((tiny_sweep / "results.json").read_text())
    assert results["per_task"] == intact["per_task"]
    # The resumed process ran seeds 1 and 2 first; the summary still draws seed 0's map, from its checkpoint.
    assert results["summary_map_seed"] == intact["summary_map_seed"] == 0
    assert all(checkpoint.chunk_problem(damaged, i) is None for i in range(TINY_SEEDS))
    chunks = sum(json.loads((damaged / "chunks" / f"{i:05d}.json").read_text())["seconds"] for i in range(TINY_SEEDS))
    assert results["timing"]["run_s"] == pytest.approx(chunks) and results["timing"]["this_process_run_s"] < chunks
    np.testing.assert_array_equal(checkpoint.load(damaged, seed=1)["trace"].strips,
                                  checkpoint.load(tiny_sweep, seed=1)["trace"].strips)


def test_ctrl_c_says_how_to_resume_and_runs_go_under_the_current_directory(tmp_path, sweep_cache, tiny_sweep):
    """The tiny sweep started without --out from another directory, interrupted (SIGINT)
    after its first chunk: exit 130, no traceback, a line naming the run and the command
    that resumes it; the run lies under that directory's runs/; and mujoco-mjx's probe for
    its optional Warp backend printed nothing."""
    proc = subprocess.Popen(SWEEP + TINY + ["--seeds", "8", "--chunk", "1"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=sweep_env(sweep_cache))
    deadline = time.time() + 600
    while not list(tmp_path.glob("runs/*/chunks/00000.json")) and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=300)
    (run,) = (tmp_path / "runs").iterdir()
    assert not (run / "results.json").exists(), "the sweep finished before it could be interrupted"
    assert proc.returncode == 130, err[-3000:]
    assert "Traceback" not in err and f"python scripts/sweep.py --resume {run}" in err, err[-3000:]
    assert "Failed to import" not in out + err


def test_a_second_run_loads_its_programs_and_gives_the_same_rows(tmp_path, sweep_cache, tiny_sweep):
    """The tiny sweep again in a new process: both stages come from the export cache (no
    tracing), XLA's executables from its persistent cache, and every row is the first run's."""
    again = tmp_path / "again"
    done = subprocess.run(SWEEP + TINY + ["--seeds", str(TINY_SEEDS), "--chunk", "1", "--out", str(again)],
                          capture_output=True, text=True, env=sweep_env(sweep_cache), timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    timing = json.loads((again / "results.json").read_text())["timing"]
    assert timing["programs"] == "loaded", timing
    assert _rows(again) == _rows(tiny_sweep)
    assert json.loads((again / "results.json").read_text())["per_task"] == \
        json.loads((tiny_sweep / "results.json").read_text())["per_task"]


@pytest.mark.parametrize("args, message", [
    (["--protocol", "tour"], "learns in one phase: run it with scripts/sweep.py"),
    (["--seeds", "0"], "--seeds must be at least 1"),
    (["--set", "nav.heading_gate=-1"], "heading_gate"),
    (["--navigators", "repeat,bogus"], "navigator"),
])
def test_the_phases_script_fails_in_one_line_before_compiling(capsys, args, message):
    """scripts/phases.py (the protocols that learn in phases) answers bad input in one line."""
    spec = importlib.util.spec_from_file_location("phases_script", SWEEP[1].replace("sweep.py", "phases.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    t0 = time.time()
    assert module.main(args) == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and message in lines[0], lines
    assert time.time() - t0 < 20


def test_the_progress_bar_starts_again_once_compiling_is_done(sweep_script, sweep_cache, tiny_sweep, tmp_path,
                                                             monkeypatch):
    """The bar says it compiles, and is reset when compiling is done, before the first seed
    counts: its rate and time are the running's alone (the compile's are printed apart)."""
    import tqdm.auto

    events = []

    class Bar:
        def __init__(self, total, **kwargs):
            events.append(("open", total))

        def write(self, line):
            events.append(("write", line))

        def reset(self):
            events.append(("reset",))

        def update(self, n):
            events.append(("update", n))

        def set_postfix(self, **kwargs):
            pass

        def close(self):
            events.append(("close",))

    monkeypatch.setenv("SOIAM_JAX_CACHE", str(sweep_cache))
    monkeypatch.setattr(tqdm.auto, "tqdm", Bar)
    quiet = [a for a in TINY if a != "--no-progress"]
    assert sweep_script.main(quiet + ["--seeds", "2", "--chunk", "1", "--out", str(tmp_path / "run")]) == 0
    kinds = [e[0] for e in events]
    assert kinds[0] == "open" and events[0][1] == 2 and kinds[-1] == "close"
    assert kinds.index("reset") > max(i for i, e in enumerate(events) if e[0] == "write" and "compil" in e[1].lower())
    assert kinds.index("reset") < kinds.index("update") and kinds.count("update") == 2


def test_the_summary_figure_names_the_navigator_and_plots_every_task(tiny_sweep):
    """From the tiny sweep's results: the legend names the navigator that ran (the tour's
    repeat navigator), the seed axis has whole-number ticks, every task has a bar for the
    navigator and one for the random walk, and the map panel names the arena's places."""
    from soiam_jax import sweep

    results = json.loads((tiny_sweep / "results.json").read_text())
    places = sweep._places(results["config"]["world"]["scene"])
    fig = sweep.summary_figure(results["per_seed"], None, results["config"]["nav"]["navigator"], results["per_task"],
                               places)
    per_seed, per_task = fig.axes[0], fig.axes[1]
    assert sorted(t.get_text() for t in fig.axes[3].texts) == sorted(places) and len(places) == 4
    assert {t.get_text() for t in per_seed.get_legend().get_texts()} == {"repeat navigator", "random walk"}
    ticks = [t for t in per_seed.get_xticks() if per_seed.get_xlim()[0] <= t <= per_seed.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks), ticks
    assert len(per_task.patches) == 2 * len(results["tasks"])
    assert [t.get_text() for t in per_task.get_xticklabels()] == [e["task"] for e in results["per_task"]]


def test_quiet_prints_one_line_where_the_results_went(sweep_script, sweep_cache, tiny_sweep, tmp_path, capsys,
                                                     monkeypatch):
    monkeypatch.setenv("SOIAM_JAX_CACHE", str(sweep_cache))
    out = tmp_path / "run"
    assert sweep_script.main(TINY + ["--quiet", "--seeds", "2", "--chunk", "1", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"results: {out / 'results.json'}"), lines


def test_a_broken_scene_file_is_named_in_one_line(sweep_script, tmp_path, capsys):
    """A malformed MJCF and one whose texture file is missing: exit 2 and one line on stderr
    that names the scene file (and MuJoCo's reason), before anything is compiled."""
    malformed = tmp_path / "malformed.xml"
    malformed.write_text("<mujoco><worldbody><geom type='box' size='1 1'</worldbody></mujoco>")
    textured = tmp_path / "textured.xml"
    textured.write_text("<mujoco><asset><texture name='t' type='2d' file='no_such_photo.png'/>"
                        "<material name='m' texture='t'/></asset><worldbody/></mujoco>")
    for scene, reason in ((malformed, ""), (textured, "no_such_photo.png")):
        assert sweep_script.main(["--scene", str(scene), "--out", str(tmp_path / "run")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(scene) in err[0] and reason in err[0], err
