"""soiam_jax.checkpoint: orbax save/restore of a multi-seed sweep's learned memories."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import soiam_jax
from soiam_jax import checkpoint as ck
from soiam_jax import experiment, graph, learner

DIM = 8
CONFIG = experiment.Config().replace({"memory.place_capacity": 16, "memory.action_capacity": 8,
                                      "memory.assoc_capacity": 16, "eval.tasks": ("spawn>red", "red>blue"),
                                      "explore.guide_targets": ("red", "blue")})
PARAMS = experiment.learner_params(CONFIG)
SEEDS = np.arange(10, 16, dtype=np.int32)  # chunk 0: 10-12, chunk 1: 13-15


@pytest.fixture(scope="module")
def learned():
    """Six seeds' memories, each learned online on its own random moves (observe_next), and
    their maps, stacked over the seeds."""
    step = jax.jit(lambda s, before, action, windows, after: learner.observe_next(
        PARAMS, s, before, action, windows, after)[0])
    build = jax.jit(lambda s: learner.build_map(PARAMS, s))
    states, maps = [], []
    for seed in SEEDS:
        rng = np.random.default_rng(int(seed))
        # a few places visited in a loop, so that associations repeat and the map has edges
        centres = rng.normal(size=(4, DIM)).astype(np.float32) * 3
        moves = rng.normal(size=(4, 2)).astype(np.float32)
        s = learner.init(place_dim=DIM, place_capacity=16, action_capacity=8, assoc_capacity=16)
        before = centres[0]
        for t in range(14):
            i = (t + 1) % 4
            windows = centres[i] + 0.05 * rng.normal(size=(3, DIM)).astype(np.float32)
            s = step(s, before, moves[t % 4], windows, windows[0])
            before = windows[0]
        states.append(s)
        maps.append(build(s))
    stack = lambda xs: jax.tree.map(lambda *a: jnp.stack(a), *xs)
    state, the_map = stack(states), stack(maps)
    assert int(jnp.sum(state.places.alive)) > 0 and int(jnp.sum(state.assoc.valid)) > 0
    assert int(jnp.sum(jnp.isfinite(the_map.cost))) > 0
    keys = jax.random.key_data(jax.vmap(jax.random.key)(jnp.asarray(SEEDS)))
    return dict(state=state, map=the_map, seeds=jnp.asarray(SEEDS), keys=keys)


def _chunk(learned, which, encoder=None):
    part = slice(0, 3) if which == 0 else slice(3, 6)
    tree = dict(state=jax.tree.map(lambda a: a[part], learned["state"]),
                map=jax.tree.map(lambda a: a[part], learned["map"]),
                seeds=learned["seeds"][part], keys=learned["keys"][part])
    if encoder is not None:
        tree["encoder"] = encoder
    return tree


def _encoder(batch: int | None, seed=0):
    rng = np.random.default_rng(seed)
    lead = () if batch is None else (batch,)
    return {"w0": jnp.asarray(rng.normal(size=lead + (DIM, 5)), jnp.float32),
            "b0": jnp.asarray(rng.normal(size=lead + (5,)), jnp.float32)}


@pytest.fixture(scope="module")
def saved_run(learned, tmp_path_factory):
    """A run with two chunks; chunk 1 is saved first (orbax skips steps below its latest
    step unless forced) and carries a per-seed encoder."""
    run = tmp_path_factory.mktemp("sweep") / "run"
    ck.write_config(run, CONFIG, dict(seeds=SEEDS.tolist(), chunk_size=3, jax=jax.__version__))
    ck.save_chunk(run, 1, _chunk(learned, 1, encoder=_encoder(3)))
    ck.save_chunk(run, 0, _chunk(learned, 0))
    return run


@pytest.fixture
def run_copy(saved_run, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(saved_run, copy)
    return copy


def _assert_same(a, b):
    assert type(a) is type(b)
    la, ta = jax.tree_util.tree_flatten_with_path(a)
    lb, tb = jax.tree_util.tree_flatten_with_path(b)
    assert ta == tb
    for (path, x), (_, y) in zip(la, lb):
        assert isinstance(x, jax.Array), path
        assert x.dtype == y.dtype and x.shape == y.shape, path
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=str(path))


def test_round_trip_exact(saved_run, learned):
    assert ck.completed_chunks(saved_run) == [0, 1]
    assert ck.read_config(saved_run) == CONFIG
    assert ck.read_config(saved_run).eval.tasks == ("spawn>red", "red>blue")
    assert ck.read_meta(saved_run)["chunk_size"] == 3 and ck.read_extra(saved_run) == ck.read_meta(saved_run)
    for which in (0, 1):
        expected = _chunk(learned, which)
        got = ck.restore_chunk(saved_run, which)
        assert set(got) == ({"state", "map", "seeds", "keys", "encoder"} if which else {"state", "map", "seeds", "keys"})
        assert isinstance(got["state"], learner.LearnerState) and isinstance(got["map"], graph.Map)
        for name in ("state", "map", "seeds", "keys"):
            _assert_same(got[name], expected[name])
    assert ck.saved_seeds(saved_run) == {0: [10, 11, 12], 1: [13, 14, 15]}
    config = json.loads((saved_run / "config.json").read_text())
    assert config["config"] == json.loads(json.dumps(dataclasses.asdict(CONFIG)))


def test_load_one_seed_plans_and_keeps_learning(saved_run, learned):
    i = 4  # seed 14, the second of chunk 1
    out = ck.load(saved_run, int(SEEDS[i]))
    assert set(out) == {"state", "map", "config", "key", "encoder", "trace"}
    assert out["config"] == CONFIG
    _assert_same(out["state"], jax.tree.map(lambda a: a[i], learned["state"]))
    _assert_same(out["map"], jax.tree.map(lambda a: a[i], learned["map"]))
    np.testing.assert_array_equal(jax.random.key_data(out["key"]), learned["keys"][i])
    np.testing.assert_array_equal(jax.random.uniform(out["key"]), jax.random.uniform(jax.random.key(int(SEEDS[i]))))
    _assert_same(out["encoder"], jax.tree.map(lambda a: a[1], _encoder(3)))

    # continue training the loaded place memory
    places, info = jax.jit(soiam_jax.step)(PARAMS.places, out["state"].places, jnp.full((DIM,), 9.0))
    assert not bool(info.rejected) and int(places.steps) == int(out["state"].places.steps) + 1
    # plan on the loaded map along one of its edges
    src, dst = (int(v) for v in np.argwhere(np.isfinite(np.asarray(out["map"].cost)))[0])
    plan_fn = jax.jit(graph.plan)
    plan = plan_fn(out["map"], src, dst)
    assert bool(plan.reachable) and int(plan.num_nodes) == 2
    reference = plan_fn(jax.tree.map(lambda a: a[i], learned["map"]), src, dst)
    np.testing.assert_array_equal(plan.actions, reference.actions)

    no_encoder = ck.load(saved_run, int(SEEDS[0]))
    assert no_encoder["encoder"] is None


def test_missing_seed_lists_saved_seeds(saved_run):
    with pytest.raises(ValueError, match=r"seed 3 is not in any completed chunk.*saved seeds: 10-15") as error:
        ck.load(saved_run, 3)
    assert not isinstance(error.value, ck.CheckpointError)
    with pytest.raises(ValueError, match=r"chunk 7 is not a completed chunk.*\[0, 1\]"):
        ck.restore_chunk(saved_run, 7)


def _data_file(run: Path, chunk: int, kind: str = "data") -> Path:
    """A file of the chunk's array item: the largest data file of orbax's OCDBT store, or
    its tree metadata (JSON)."""
    arrays = run / "checkpoints" / str(chunk) / "arrays"
    if kind == "metadata":
        return arrays / "_METADATA"
    files = [p for p in arrays.rglob("*") if p.is_file() and p.parent.name == "d"]
    return max(files, key=lambda p: p.stat().st_size)


def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    if how == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif how == "delete":
        path.unlink()
    elif how == "garbage":
        path.write_bytes(np.random.default_rng(0).bytes(len(data)))
    elif how == "flip":
        b = bytearray(data)
        b[len(b) // 2] ^= 0x01
        path.write_bytes(bytes(b))


@pytest.mark.parametrize("kind", ["data", "metadata"])
@pytest.mark.parametrize("how", ["truncate", "delete", "garbage", "flip"])
def test_damaged_file_is_named_and_other_chunks_load(run_copy, learned, how, kind):
    victim = _data_file(run_copy, 1, kind)
    _damage(victim, how)
    assert ck.completed_chunks(run_copy) == [0, 1]  # orbax cannot tell; restoring can
    with pytest.raises(ck.CheckpointError, match="chunk 1") as error:
        ck.restore_chunk(run_copy, 1)
    assert str(victim) in str(error.value)
    with pytest.raises(ck.CheckpointError, match=str(victim)):
        ck.load(run_copy, 14)
    _assert_same(ck.load(run_copy, 11)["state"], jax.tree.map(lambda a: a[1], learned["state"]))


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # orbax's event loop on errors
@pytest.mark.parametrize("how", ["truncate", "delete", "garbage", "flip"])
def test_damage_found_without_manifest(run_copy, how):
    """A save killed after orbax's commit but before the manifest: orbax's own errors and
    the per-array digests still catch the damage (naming the step directory). Every file
    of the OCDBT store is damaged, since OCDBT keeps some files it no longer reads."""
    (run_copy / "manifests" / "1.json").unlink()
    for path in (run_copy / "checkpoints" / "1" / "arrays").rglob("*"):
        if path.is_file() and path.parent.name == "d":
            _damage(path, how)
    with pytest.raises(ck.CheckpointError, match=str(run_copy / "checkpoints" / "1")):
        ck.restore_chunk(run_copy, 1)
    ck.restore_chunk(run_copy, 0)


def test_damaged_metadata_and_config(run_copy):
    meta = run_copy / "checkpoints" / "1" / "_CHECKPOINT_METADATA"  # orbax itself ignores damage here
    _damage(meta, "truncate")
    with pytest.raises(ck.CheckpointError, match=f"{meta} has .* bytes"):
        ck.restore_chunk(run_copy, 1)
    (run_copy / "manifests" / "0.json").write_text("{not json")
    with pytest.raises(ck.CheckpointError, match="manifest .*0.json"):
        ck.restore_chunk(run_copy, 0)
    (run_copy / "config.json").write_text("{")
    with pytest.raises(ck.CheckpointError, match="config.json is not valid JSON"):
        ck.read_config(run_copy)


def test_missing_run_dir_or_config(tmp_path, saved_run):
    missing = tmp_path / "nope"
    for call in (lambda: ck.load(missing, 0), lambda: ck.restore_chunk(missing, 0),
                 lambda: ck.completed_chunks(missing), lambda: ck.read_config(missing)):
        with pytest.raises(FileNotFoundError, match=str(missing)):
            call()
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match=str(empty / "config.json")):
        ck.load(empty, 0)
    assert ck.completed_chunks(empty) == []


@pytest.mark.parametrize("name", ["2.orbax-checkpoint-tmp", "2.orbax-checkpoint-tmp-1718000000000000000"])
def test_leftover_tmp_directory_is_not_a_chunk(run_copy, learned, name):
    # orbax writes a step into <step>.orbax-checkpoint-tmp (0.12; -<timestamp> added in
    # earlier versions) and renames it to <step> on commit
    tmp = run_copy / "checkpoints" / name
    (tmp / "arrays").mkdir(parents=True)
    (tmp / "arrays" / "_METADATA").write_text("{}")
    assert ck.completed_chunks(run_copy) == [0, 1]
    with pytest.raises(ValueError, match="chunk 2 is not a completed chunk"):
        ck.restore_chunk(run_copy, 2)
    # the next save of that chunk replaces the leftover
    tree = _chunk(learned, 0)
    tree["seeds"] = tree["seeds"] + 100
    ck.save_chunk(run_copy, 2, tree)
    assert ck.completed_chunks(run_copy) == [0, 1, 2]
    assert not tmp.exists()
    _assert_same(ck.load(run_copy, 110)["state"], jax.tree.map(lambda a: a[0], learned["state"]))


def test_save_killed_before_commit_is_not_a_chunk(run_copy, learned):
    """SIGKILL just before orbax renames the step directory into place: every file and
    item written (and the items renamed), the step not committed."""
    script = textwrap.dedent(f"""
        import os, signal
        from pathlib import Path
        from orbax.checkpoint._src.path import async_path
        from soiam_jax import checkpoint as ck

        rename = async_path.rename

        async def killed(src, dst):
            if Path(dst).name == "2":  # the step itself; items (arrays, meta) pass
                os.kill(os.getpid(), signal.SIGKILL)
            return await rename(src, dst)

        async_path.rename = killed
        tree = ck.restore_chunk({str(run_copy)!r}, 0)
        tree["seeds"] = tree["seeds"] + 100
        ck.save_chunk({str(run_copy)!r}, 2, tree)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=False,
                          cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == -9, done.stderr[-2000:]
    leftovers = [p.name for p in (run_copy / "checkpoints").iterdir() if p.name.startswith("2.")]
    # orbax 0.12 names it 2.orbax-checkpoint-tmp; older versions add -<timestamp>
    assert len(leftovers) == 1 and leftovers[0].startswith("2.orbax-checkpoint-tmp")
    assert {p.name for p in (run_copy / "checkpoints" / leftovers[0]).iterdir()} >= {"arrays", "meta"}
    assert ck.completed_chunks(run_copy) == [0, 1]
    assert not (run_copy / "manifests" / "2.json").exists()
    with pytest.raises(ValueError, match="seed 110 is not in any completed chunk"):
        ck.load(run_copy, 110)
    ck.restore_chunk(run_copy, 0)
    tree = _chunk(learned, 0)
    tree["seeds"] = tree["seeds"] + 100
    ck.save_chunk(run_copy, 2, tree)  # a resumed sweep saves it again
    assert ck.completed_chunks(run_copy) == [0, 1, 2]


def test_encoder_round_trip(tmp_path, learned):
    run = tmp_path / "run"
    ck.write_config(run, CONFIG, {})
    shared = _encoder(None, seed=1)
    ck.save_chunk(run, 0, _chunk(learned, 0, encoder=shared))
    per_seed = _encoder(3, seed=2)
    ck.save_chunk(run, 1, _chunk(learned, 1, encoder=per_seed))
    _assert_same(ck.restore_chunk(run, 0)["encoder"], shared)
    _assert_same(ck.restore_chunk(run, 1)["encoder"], per_seed)
    _assert_same(ck.load(run, 11)["encoder"], shared)  # shared: the same for every seed
    _assert_same(ck.load(run, 15)["encoder"], jax.tree.map(lambda a: a[2], per_seed))


def _trace(batch: int, seed=0, images=7, moves=6) -> experiment.Trace:
    """A made-up exploration trace batched over `batch` seeds: the shapes of a real one."""
    rng = np.random.default_rng(seed)
    f = lambda *shape: jnp.asarray(rng.normal(size=(batch, *shape)), jnp.float32)
    return experiment.Trace(poses=f(images, 3), centre=f(images, DIM), actions=f(moves, 2), windows=f(images, 576),
                            move_from=jnp.asarray(rng.integers(0, images, (batch, moves)), jnp.int32),
                            strips=f(images, 24, 40))


def test_trace_round_trip(tmp_path, learned):
    """The exploration's trace (the repeat navigator's views) comes back exactly, per seed with
    the chunk's encoder; a chunk saved without one loads with trace None."""
    run = tmp_path / "run"
    ck.write_config(run, CONFIG, {})
    trace = _trace(3, seed=4)
    per_seed = _encoder(3, seed=5)
    ck.save_chunk(run, 1, dict(_chunk(learned, 1, encoder=per_seed), trace=trace))
    ck.save_chunk(run, 0, _chunk(learned, 0))
    _assert_same(ck.restore_chunk(run, 1)["trace"], trace)
    assert "trace" not in ck.restore_chunk(run, 0) and ck.load(run, 10)["trace"] is None
    one = ck.load(run, 14)["trace"]
    _assert_same(one, dataclasses.replace(jax.tree.map(lambda a: a[1], trace),
                                          encoder=jax.tree.map(lambda a: a[1], per_seed)))

    bad = dict(_chunk(learned, 0), seeds=learned["seeds"][:3] + 50)
    with pytest.raises(ValueError, match=r"trace'\]\.strips has 6 images, the trace's other arrays 7"):
        ck.save_chunk(run, 5, dict(bad, trace=dataclasses.replace(trace, strips=trace.strips[:, :6])))
    with pytest.raises(ValueError, match=r"trace'\]\.move_from must be int32"):
        ck.save_chunk(run, 5, dict(bad, trace=dataclasses.replace(trace, move_from=trace.move_from.astype(jnp.float32))))
    with pytest.raises(ValueError, match="move_from indexes images outside 0..6"):
        ck.save_chunk(run, 5, dict(bad, trace=dataclasses.replace(trace, move_from=trace.move_from + 7)))
    with pytest.raises(TypeError, match="must be an experiment.Trace"):
        ck.save_chunk(run, 5, dict(bad, trace={"poses": trace.poses}))
    assert ck.completed_chunks(run) == [0, 1]


def test_save_rejects_mistakes(run_copy, learned):
    with pytest.raises(ValueError, match="chunk 0 is already saved"):
        ck.save_chunk(run_copy, 0, _chunk(learned, 0))
    tree = _chunk(learned, 0)
    with pytest.raises(ValueError, match="seeds 10-12 are already saved in chunk 0"):
        ck.save_chunk(run_copy, 5, tree)
    small = dict(tree, seeds=tree["seeds"] + 50)
    small["state"] = dataclasses.replace(small["state"], assoc=jax.tree.map(lambda a: a[:, :8], small["state"].assoc))
    with pytest.raises(ValueError, match=r"state/assoc/from_slot has shape \(3, 8\).*needs shape \(3, 16\)"):
        ck.save_chunk(run_copy, 5, small)
    with pytest.raises(ValueError, match="keys"):
        ck.save_chunk(run_copy, 5, dict(tree, seeds=tree["seeds"] + 50, keys=tree["keys"][:2]))
    with pytest.raises(ValueError, match="different config"):
        ck.write_config(run_copy, CONFIG.replace({"memory.place_capacity": 32}), {})
    with pytest.raises(ValueError, match="seeds 13-15 are already saved in chunk 1"):
        ck.save_chunk(run_copy, 0, _chunk(learned, 1), overwrite=True)
    assert ck.completed_chunks(run_copy) == [0, 1]
    ck.restore_chunk(run_copy, 0)  # a refused overwrite keeps the chunk
    # overwrite replaces a chunk (typed PRNG keys are accepted too)
    typed = dict(tree, keys=jax.random.wrap_key_data(tree["keys"]))
    ck.save_chunk(run_copy, 0, typed, overwrite=True)
    _assert_same(ck.restore_chunk(run_copy, 0)["keys"], tree["keys"])


def test_no_pickle():
    source = Path(ck.__file__).read_text()
    assert "pickle" not in source.replace("nothing is pickled", "")
