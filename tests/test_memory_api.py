"""The memory layer's contract: shapes, bad input, overflow, vmap/scan without
recompilation, clusters, prototypes, predict and finalize, checked against independent
truth (scipy's connected components, brute-force NumPy)."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

import soiam_jax as sj
from soiam_jax.toydata import soinn_2d


@pytest.fixture(scope="module")
def learned():
    xs, _ = soinn_2d(0, 3000)
    state, infos = sj.fit(sj.Params.soinn(), sj.init(256, 2), jnp.asarray(xs))
    return state, xs


def components(state):
    alive = np.asarray(state.alive)
    adj = np.asarray(state.edge_age)[np.ix_(alive, alive)] >= 0
    _, comp = connected_components(adj, directed=False)
    return np.flatnonzero(alive), comp


def test_init_shapes_and_bad_arguments():
    s = sj.init(32, 5)
    assert s.weights.shape == (32, 5) and s.edge_age.shape == (32, 32) and s.weights.dtype == jnp.float32
    assert (np.asarray(s.edge_age) == -1).all() and not np.asarray(s.alive).any()
    with pytest.raises(ValueError, match="capacity"):
        sj.init(1, 5)


def test_wrong_dimension_is_a_clear_error():
    s = sj.init(16, 3)
    with pytest.raises(ValueError, match=r"dim=3, got shape \(4,\)"):
        sj.step(sj.Params(), s, jnp.zeros(4))
    with pytest.raises(ValueError, match="dim=3"):
        jax.jit(sj.step)(sj.Params(), s, jnp.zeros(4))
    with pytest.raises(ValueError, match=r"\(T, dim\)"):
        sj.fit(sj.Params(), s, jnp.zeros(3))


def test_non_finite_input_is_rejected_and_state_unchanged():
    s, _ = sj.fit(sj.Params(), sj.init(16, 2), jnp.asarray(np.random.default_rng(0).random((20, 2)), jnp.float32))
    for bad in (jnp.array([jnp.nan, 0.0]), jnp.array([0.0, jnp.inf])):
        s2, info = jax.jit(sj.step)(sj.Params(), s, bad)
        assert bool(info.rejected) and not bool(info.inserted) and int(info.winner) == -1
        for a, b in zip(jax.tree.leaves(s), jax.tree.leaves(s2)):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_fit_names_the_first_bad_row_eagerly_and_skips_it_under_jit():
    xs = np.random.default_rng(0).random((10, 2)).astype(np.float32)
    xs[6, 1] = np.nan
    xs[8, 0] = np.inf
    with pytest.raises(ValueError, match="row 6 is not finite"):
        sj.fit(sj.Params(), sj.init(16, 2), xs)
    _, infos = jax.jit(sj.fit)(sj.Params(), sj.init(16, 2), jnp.asarray(xs))
    np.testing.assert_array_equal(np.flatnonzero(np.asarray(infos.rejected)), [6, 8])


def test_full_memory_counts_overflow_and_updates_winner():
    xs = jnp.asarray(np.random.default_rng(1).uniform(0, 100, (200, 2)), jnp.float32)  # far apart
    state, infos = sj.fit(sj.Params(et_max=10_000), sj.init(8, 2), xs)
    assert int(state.alive.sum()) == 8
    assert int(infos.overflow.sum()) > 10
    over = np.flatnonzero(np.asarray(infos.overflow))
    assert not np.asarray(infos.inserted)[over].any()
    # An overflowing input is learned by its winner: the winner's count keeps growing.
    assert int(state.wins.sum()) == 8 + int((~np.asarray(infos.inserted)).sum())


def test_huge_finite_input_is_rejected():
    s, _ = sj.fit(sj.Params(), sj.init(8, 2), jnp.asarray(np.random.default_rng(0).random((20, 2)), jnp.float32))
    s2, info = sj.step(sj.Params(), s, jnp.array([3e19, 0.0]))
    assert bool(info.rejected)
    np.testing.assert_array_equal(np.asarray(s.edge_age), np.asarray(s2.edge_age))


def test_params_casts_and_validates():
    p = sj.Params(age_max=jnp.asarray(20), et_max=jnp.array(30.0), density_guard=1)
    assert p.age_max.dtype == np.int32 and p.et_max.dtype == np.int32 and p.density_guard.dtype == np.float32
    with pytest.raises(ValueError, match="whole number"):
        sj.Params(age_max=50.7)


def test_first_two_inputs_become_nodes():
    s, infos = sj.fit(sj.Params(), sj.init(8, 2), jnp.array([[0.0, 0.0], [1.0, 1.0]]))
    np.testing.assert_array_equal(np.asarray(infos.inserted), [True, True])
    np.testing.assert_array_equal(np.asarray(s.weights[:2]), [[0, 0], [1, 1]])
    assert int(sj.num_clusters(s)) == 2


def test_clusters_are_connected_components(learned):
    state, _ = learned
    slots, comp = components(state)
    labels = np.asarray(sj.clusters(state))
    assert (labels[~np.asarray(state.alive)] == -1).all()
    # Same partition, and each label is the smallest slot of its component.
    for c in np.unique(comp):
        members = slots[comp == c]
        assert (labels[members] == members.min()).all()
    assert int(sj.num_clusters(state)) == len(np.unique(comp))


def test_prototypes_follow_eq13(learned):
    state, _ = learned
    w, labels, protos = np.asarray(state.weights), np.asarray(sj.clusters(state)), np.asarray(sj.prototypes(state))
    roots = np.unique(labels[labels >= 0])
    assert set(np.flatnonzero(protos >= 0)) == set(roots)
    for r in roots:
        members = np.flatnonzero(labels == r)
        mean = w[members].mean(axis=0)
        expected = members[np.argmin(np.linalg.norm(w[members] - mean, axis=1))]
        assert protos[r] == expected


def test_predict_is_brute_force_nearest(learned):
    state, xs = learned
    node, cluster, dist = sj.predict(state, jnp.asarray(xs[:50]))
    alive = np.flatnonzero(np.asarray(state.alive))
    d = np.linalg.norm(xs[:50, None] - np.asarray(state.weights)[alive][None], axis=-1)
    np.testing.assert_array_equal(np.asarray(node), alive[d.argmin(1)])
    np.testing.assert_allclose(np.asarray(dist), d.min(1), rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(np.asarray(cluster), np.asarray(sj.clusters(state))[np.asarray(node)])


def test_finalize_caps_clusters_without_splitting(learned):
    state, _ = learned
    limit = 5
    labels_before = np.asarray(sj.clusters(state))
    out = sj.finalize(sj.Params(node_limit=limit), state, jax.random.key(0))
    alive = np.asarray(out.alive)
    assert not (alive & ~np.asarray(state.alive)).any()  # only deletions
    slots, comp = components(out)
    # Every old cluster survives as exactly one connected cluster of min(size, limit) nodes.
    before = {r: np.sum(labels_before == r) for r in np.unique(labels_before[labels_before >= 0])}
    kept = {r: alive[labels_before == r].sum() for r in before}
    assert all(kept[r] == min(n, limit) for r, n in before.items())
    assert len(np.unique(comp)) == len(before)
    for r in before:
        assert len(np.unique(comp[np.isin(slots, np.flatnonzero(alive & (labels_before == r)))])) == 1
    # Deterministic per key, different across keys.
    again = sj.finalize(sj.Params(node_limit=limit), state, jax.random.key(0))
    np.testing.assert_array_equal(alive, np.asarray(again.alive))
    other = sj.finalize(sj.Params(node_limit=limit), state, jax.random.key(1))
    assert (np.asarray(other.alive) != alive).any()
    # Caches were refreshed, so learning can continue from the finalized state.
    fresh = sj.memory.refresh_caches(out)
    np.testing.assert_array_equal(np.asarray(out.degree)[alive], np.asarray(fresh.degree)[alive])
    np.testing.assert_array_equal(np.asarray(out.neighbour_sum)[alive], np.asarray(fresh.neighbour_sum)[alive])


def _batched(tree, n):
    return jax.tree.map(lambda a: jnp.broadcast_to(a, (n,) + a.shape), tree)


def test_vmap_over_seeds_matches_single_runs_and_never_recompiles():
    rng = np.random.default_rng(0)
    xs = jnp.asarray(rng.random((4, 150, 3)), jnp.float32)
    params = sj.Params(age_max=10, et_max=20)

    @jax.jit
    @chex.assert_max_traces(n=1)
    def run(params, states, xs):
        return jax.vmap(sj.fit, in_axes=(None, 0, 0))(params, states, xs)

    states = _batched(sj.init(32, 3), 4)
    out, _ = run(params, states, xs)
    out2, _ = run(sj.Params(age_max=12, et_max=25), states, xs + 0.5)  # new values: no retrace
    for i in range(4):
        single, _ = sj.fit(params, sj.init(32, 3), xs[i])
        assert_same_memory(single, jax.tree.map(lambda a: a[i], out))


def assert_same_memory(a, b):
    """Same nodes, edges and counts exactly; weights to float rounding (a batched program
    may fuse multiply-adds differently from the single one)."""
    for name in ("alive", "wins", "et", "edge_age", "degree", "neighbour_sum", "steps"):
        np.testing.assert_array_equal(np.asarray(getattr(a, name)), np.asarray(getattr(b, name)), err_msg=name)
    np.testing.assert_allclose(np.asarray(a.weights), np.asarray(b.weights), rtol=1e-5, atol=1e-6)


def test_vmap_step_over_hyper_parameters():
    xs = jnp.asarray(np.random.default_rng(2).random((200, 2)), jnp.float32)
    ages = [5, 20, 80]
    batch = jax.tree.map(lambda *v: jnp.stack(v), *[sj.Params(age_max=a, et_max=30) for a in ages])

    @jax.jit
    @chex.assert_max_traces(n=1)
    def sweep(batch, xs):
        def one(p):
            return jax.lax.scan(lambda s, x: sj.step(p, s, x), sj.init(64, 2), xs)[0]
        return jax.vmap(one)(batch)

    out = sweep(batch, xs)
    sweep(jax.tree.map(lambda *v: jnp.stack(v), *[sj.Params(age_max=a + 1, et_max=31) for a in ages]), xs)
    step_vmapped = jax.jit(jax.vmap(sj.step, in_axes=(0, 0, 0)))
    states = _batched(sj.init(64, 2), 3)
    for x in xs:
        states, _ = step_vmapped(batch, states, jnp.broadcast_to(x, (3, 2)))
    for i, a in enumerate(ages):
        single, _ = sj.fit(sj.Params(age_max=a, et_max=30), sj.init(64, 2), xs)
        assert_same_memory(single, jax.tree.map(lambda a: a[i], out))
        assert_same_memory(single, jax.tree.map(lambda a: a[i], states))


def test_same_seed_same_result():
    xs = jnp.asarray(np.random.default_rng(5).random((300, 4)), jnp.float32)
    a, _ = sj.fit(sj.Params(), sj.init(64, 4), xs)
    b, _ = sj.fit(sj.Params(), sj.init(64, 4), xs)
    for u, v in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(u), np.asarray(v))


def test_import_is_light():
    import subprocess
    import sys
    code = "import sys, soiam_jax; assert 'mujoco' not in sys.modules and 'mujoco.mjx' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
