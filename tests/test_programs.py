"""Programs built once: arenas as arguments share one compiled program, the exported cache
gives back the program it saved (or traces again when the entry is damaged), and the main
job's program does not grow with the number of places."""

import pathlib
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from soiam_jax import experiment, programs, protocols
from soiam_jax.world import env

SCENES = pathlib.Path(__file__).resolve().parent.parent / "soiam_jax" / "scenes"


def _moved_blocks(tmp_path) -> pathlib.Path:
    """Experiment 1's room with its blocks and places moved: another arena of the same structure."""
    text = (SCENES / "exp1_blocks.xml").read_text()
    for a, b in (("0.35 0.35 0.06", "0.30 0.40 0.06"), ("-0.35 -0.35 0.06", "-0.25 -0.40 0.06"),
                 ("0.21 0.21 0", "0.18 0.26 0"), ("-0.21 -0.21 0", "-0.15 -0.26 0")):
        assert a in text
        text = text.replace(a, b)
    (tmp_path / "moved.xml").write_text(text)
    shutil.copy(SCENES / "epuck.xml", tmp_path / "epuck.xml")
    (tmp_path / "textures").symlink_to(SCENES / "textures")
    return tmp_path / "moved.xml"


def test_arenas_of_one_structure_share_one_compiled_program(tmp_path):
    """One trace, one compile, two arenas: the world is an argument, and the program really
    reads it (the places, and what the camera sees after a step, differ)."""
    first = env.load_world("exp1_blocks")
    second = env.load_world(_moved_blocks(tmp_path))
    assert jax.tree.structure(first) == jax.tree.structure(second)
    traces = []

    def look(world, key):
        traces.append(1)
        facing_a_block = jnp.array([0.0, 0.0, 0.785])  # from the centre towards the block that moved
        state = env.step(world, env.reset_at(world, key, facing_a_block), jnp.array([0.2, 0.2]))
        return env.observe(world, state, key), world.sites

    program = jax.jit(look)
    key = jax.random.key(0)
    image_a, sites_a = program(first, key)
    image_b, sites_b = program(second, key)
    assert len(traces) == 1 and program._cache_size() == 1
    np.testing.assert_allclose(sites_b[0, :2], [0.18, 0.26], atol=1e-6)
    np.testing.assert_allclose(sites_a[0, :2], [0.21, 0.21], atol=1e-6)
    assert not np.array_equal(np.asarray(image_a), np.asarray(image_b))
    # The host-only parts are gone inside the program, so nothing there can read them by mistake.
    inside = jax.tree.unflatten(jax.tree.structure(first), jax.tree.leaves(first))
    assert inside.model is None and inside.places is None and inside.words == first.words


def test_exported_programs_are_loaded_again_and_damaged_entries_retraced(tmp_path, monkeypatch):
    monkeypatch.setenv(programs.CACHE_ENV, str(tmp_path))
    world = env.load_world("exp1_blocks")

    def spawn_view(w, keys):
        def one(k):
            key = jax.random.wrap_key_data(k)
            return env.observe(w, env.reset(w, key), key)
        return jax.vmap(one)(keys), w.sites

    keys = jax.random.key_data(jax.random.split(jax.random.key(3), 2))
    first = programs.build("test-view", spawn_view, (world, keys), ident="a")
    again = programs.build("test-view", spawn_view, (world, keys), ident="a")
    other = programs.build("test-view", spawn_view, (world, keys), ident="b")
    assert (first.how, again.how, other.how) == ("traced", "loaded", "traced")
    direct = jax.jit(spawn_view)(world, keys)
    for a, b in zip(jax.tree.leaves(first(world, keys)), jax.tree.leaves(direct)):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(jax.tree.leaves(again(world, keys)), jax.tree.leaves(direct)):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="another structure"):
        again(env.load_world("exp2_open"), keys)
    for blob in (tmp_path / "programs").glob("test-view-*.stablehlo"):
        blob.write_bytes(blob.read_bytes()[:100])  # truncated on disk
    damaged = programs.build("test-view", spawn_view, (world, keys), ident="a")
    assert damaged.how == "traced"
    for a, b in zip(jax.tree.leaves(damaged(world, keys)), jax.tree.leaves(direct)):
        np.testing.assert_array_equal(a, b)


def test_the_main_jobs_program_does_not_grow_with_the_number_of_places():
    """One seed's exploration and evaluation lowered for Experiment 1's room (4 places) and
    Experiment 3's (12 places, three times the exploration): within 2 % of each other in
    operations, so no loop over places, tasks or legs is unrolled into the program (the
    sweep's stages are these, vmapped over seeds)."""
    sizes = {}
    for scene in ("exp1_blocks", "exp3_symbols"):
        config = protocols.get("tour").config("quick", [f"world.scene={scene}", "explore.guide_leg_moves=4",
                                                         "nav.moves=3"])
        world = experiment.load_world(config)
        key = jax.random.key(0)

        def explore(w, k, config=config):
            return experiment.explore_seed(w, config, k)

        def evaluate(w, k, state, trace, config=config):
            return experiment.evaluate(w, config, k, state, trace)["metrics"]

        state, trace = jax.eval_shape(explore, world, key)
        sizes[scene] = (programs.count_ops(jax.jit(explore).lower(world, key)),
                        programs.count_ops(jax.jit(evaluate).lower(world, key, state, trace)))
    (e4, v4), (e12, v12) = sizes["exp1_blocks"], sizes["exp3_symbols"]
    assert e4 > 5000 and v4 > 5000, sizes  # the physics and the camera are in both
    assert abs(e12 - e4) <= 0.02 * e4 and abs(v12 - v4) <= 0.02 * v4, sizes
