"""`memory.features="learned"`: each seed trains its own encoder on its exploration and the
memory layer learns in the encoder's feature space; the encoder is checkpointed with the
memories and comes back exactly from `soiam_jax.checkpoint.load`; navigation traces in that
space."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import soiam_jax as sj
from soiam_jax import checkpoint, encoder, experiment, learner, sweep

CONFIG = experiment.Config().replace({
    "memory.features": "learned", "memory.encoder_steps": 30, "memory.encoder_dim": 16, "explore.moves": 10,
    "nav.moves": 4, "eval.queries_per_place": 1, "memory.place_capacity": 96, "memory.assoc_capacity": 96,
    "eval.tasks": ("spawn>camera", "spawn>rocket")})


def _explore(world, key):
    """A seed's exploration and map, as `experiment.run` makes them, without navigating."""
    state, trace = experiment.explore_seed(world, CONFIG, key)
    the_map = learner.build_map(experiment.learner_params(CONFIG), state, unit=CONFIG.memory.place_unit)
    return dict(state=state, trace=trace, encoder=trace.encoder, map=the_map)


@pytest.fixture(scope="module")
def learned_run():
    world = experiment.load_world(CONFIG)
    fn = jax.jit(jax.vmap(lambda k: _explore(world, k)))
    keys = sweep.seed_keys(0, np.arange(2))
    return world, fn, keys, fn(keys)


def test_memory_lives_in_the_encoders_space(learned_run):
    _, _, _, out = learned_run
    state, trace, enc = out["state"], out["trace"], out["encoder"]
    assert state.places.weights.shape[-1] == CONFIG.feature_dim == 16
    # the trace's features are the encoder applied to the raw centre windows, per seed
    for s in range(2):
        one = jax.tree.map(lambda a: a[s], enc)
        np.testing.assert_allclose(np.asarray(trace.centre[s]), np.asarray(encoder.encode(one, trace.windows[s])),
                                   atol=1e-5)
    # every node is a running mean of unit features, so it lies inside the unit ball
    norms = np.linalg.norm(np.asarray(state.places.weights), axis=-1)[np.asarray(state.places.alive)]
    assert norms.size > 0 and norms.max() <= 1 + 1e-4
    # each seed has its own encoder
    assert not np.allclose(np.asarray(enc["w0"][0]), np.asarray(enc["w0"][1]))


def test_navigation_reads_the_encoders_space(learned_run):
    """Navigation on learned features traces with the encoder's memories, its outputs of the
    right shapes (`evaluate` on one seed's exploration, traced, not compiled: a feature size
    that does not fit fails here; navigation itself is the raw features' code, run with them
    in the other tests)."""
    world, _, keys, out = learned_run
    one = jax.tree.map(lambda a: a[0], {k: out[k] for k in ("state", "trace")})
    shapes = jax.eval_shape(lambda k, s, t: experiment.evaluate(world, CONFIG, k, s, t), keys[0], one["state"],
                            one["trace"])
    tasks = len(CONFIG.eval.tasks)
    assert shapes["metrics"]["outcome"].shape == (tasks,) and shapes["metrics"]["success"].dtype == jnp.bool_
    assert shapes["map"].cost.shape[-1] == CONFIG.memory.place_capacity


def test_same_key_same_encoder_one_compilation(learned_run):
    _, fn, keys, out = learned_run
    again = fn(keys)
    for a, b in zip(jax.tree.leaves(out["encoder"]), jax.tree.leaves(again["encoder"])):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    np.testing.assert_array_equal(np.asarray(out["state"].places.weights), np.asarray(again["state"].places.weights))
    fn(sweep.seed_keys(0, np.arange(2, 4)))  # other seeds: no new compilation
    assert fn._cache_size() == 1


def test_encoder_checkpoint_round_trip_and_reuse(learned_run, tmp_path):
    _, _, _, out = learned_run
    run = tmp_path / "run"
    checkpoint.write_config(run, CONFIG, {"seeds": 2, "chunk": 2, "base_seed": 0})
    host = jax.tree.map(np.asarray, {k: out[k] for k in ("state", "map", "encoder", "trace")})
    sweep.save_chunk(run, 0, host, np.arange(2), base_seed=0)
    loaded = checkpoint.load(run, 1)
    assert loaded["config"] == CONFIG
    for name, value in host["encoder"].items():
        np.testing.assert_array_equal(np.asarray(loaded["encoder"][name]), value[1])
        # the trace comes back with the seed's own encoder, the one its centre features came from
        np.testing.assert_array_equal(np.asarray(loaded["trace"].encoder[name]), value[1])
    np.testing.assert_array_equal(np.asarray(loaded["trace"].centre), host["trace"].centre[1])
    np.testing.assert_array_equal(np.asarray(loaded["state"].places.weights), host["state"].places.weights[1])
    # the restored encoder and memory keep learning together: a feature of a window goes in
    window = np.asarray(out["trace"].windows[1, 0])
    feature = encoder.place_features(loaded["encoder"], window)
    params = experiment.learner_params(CONFIG).places
    assert feature.shape == (16,)
    after, info = sj.step(params, loaded["state"].places, feature)
    # accepted, and its winner is the restored memory's nearest node in the encoder's space
    weights = np.asarray(loaded["state"].places.weights)[np.asarray(loaded["state"].places.alive)]
    nearest = np.linalg.norm(weights - np.asarray(feature), axis=1).min()
    assert not bool(info.rejected) and int(info.winner) >= 0
    np.testing.assert_allclose(float(info.dist), nearest, rtol=1e-4, atol=1e-5)


def test_raw_config_rejects_an_encoder():
    config = experiment.Config().replace({"explore.moves": 2})
    with pytest.raises(ValueError, match="features is 'raw'"):
        experiment.explore(experiment.load_world(config), config, jax.random.key(0), experiment.init_state(config),
                           encoder={"w0": jnp.zeros((576, 4))})
    with pytest.raises(ValueError, match="features must be one of raw, learned"):
        experiment.Config().replace({"memory.features": "cnn"})
