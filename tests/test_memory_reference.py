"""The JAX memory layer against the plain NumPy reference, input by input.

Both run in float64 here (`jax.enable_x64`) so that the comparison is about the rules and
not about rounding: with float32 a near-tie between two distances may resolve differently
and the two memories then drift apart legitimately. Same live slots, weights, edges with
their ages, cluster partition and per-input outcome, on random streams in 2-D and 64-D.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import soiam_jax as sj
from soiam_jax.memory import refresh_caches
from soiam_reference import ReferenceSOIAM

PARAM_SETTINGS = [
    dict(age_max=50, et_max=100),  # defaults
    dict(age_max=8, et_max=30),  # aggressive pruning: many deletions
    dict(age_max=30, et_max=60, density_guard=0.5),
    dict(age_max=20, et_max=40, literal_win_count=True, idle_et=True, neighbor_rate=10.0),
    dict(age_max=25, et_max=50, density_guard=1.0, cleanup_period=20),
]


def stream(seed, dim, n, kind):
    rng = np.random.default_rng(seed)
    if kind == "uniform":
        return rng.uniform(0, 1, (n, dim))
    centres = rng.uniform(0, 1, (5, dim))
    xs = centres[rng.integers(0, 5, n)] + 0.08 * rng.standard_normal((n, dim))
    drift = np.linspace(0, 0.3, n)[:, None]  # a slowly moving stream, as a robot sees
    return xs + drift * (kind == "drift")


def jax_view(state):
    alive = np.asarray(state.alive)
    weights = {int(i): np.asarray(state.weights[i]) for i in np.flatnonzero(alive)}
    age = np.asarray(state.edge_age)
    edges = {(int(i), int(j)): int(age[i, j]) for i, j in zip(*np.nonzero(age >= 0)) if i < j}
    labels = np.asarray(sj.clusters(state))
    parts = {frozenset(np.flatnonzero(labels == lab).tolist()) for lab in set(labels[alive].tolist())}
    return weights, edges, parts


def assert_same(state, ref, where):
    weights, edges, parts = jax_view(state)
    ref_weights = ref.live_weights()
    assert sorted(weights) == sorted(ref_weights), f"{where}: live slots differ"
    for i in weights:
        np.testing.assert_allclose(weights[i], ref_weights[i], rtol=1e-9, atol=1e-9, err_msg=f"{where}: W[{i}]")
    assert edges == ref.edge_set(), f"{where}: edges differ"
    assert parts == ref.partition(), f"{where}: clusters differ"
    np.testing.assert_array_equal(np.asarray(state.wins)[list(weights)], [ref.M[i] for i in weights])
    np.testing.assert_array_equal(np.asarray(state.et)[list(weights)], [ref.et[i] for i in weights])


def assert_caches_consistent(state):
    fresh = refresh_caches(state)
    alive = np.asarray(state.alive)
    np.testing.assert_array_equal(np.asarray(state.degree)[alive], np.asarray(fresh.degree)[alive])
    np.testing.assert_array_equal(np.asarray(state.neighbour_sum)[alive], np.asarray(fresh.neighbour_sum)[alive])
    np.testing.assert_allclose(np.asarray(state.sq_norm)[alive], np.asarray(fresh.sq_norm)[alive], rtol=1e-9)


def run_both(xs, capacity, setting, check_every):
    params = sj.Params(**setting)
    ref = ReferenceSOIAM(capacity, xs.shape[1], **setting)
    state = sj.init(capacity, xs.shape[1], dtype=jnp.float64)
    step = jax.jit(sj.step)
    outcomes = {"inserted": 0, "overflow": 0, "learned": 0, "deleted": 0}
    for t, x in enumerate(xs):
        state, info = step(params, state, x)
        outcome = ref.step(x)
        outcomes[outcome] += 1
        got = "inserted" if info.inserted else ("overflow" if info.overflow else "learned")
        assert got == outcome, f"input {t}: jax {got}, reference {outcome}"
        outcomes["deleted"] += int(info.deleted)
        if t % check_every == 0 or t == len(xs) - 1:
            assert_same(state, ref, f"after input {t}")
    assert_caches_consistent(state)
    return state, ref, outcomes


@settings(max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(["blobs", "drift", "uniform"]))
@pytest.mark.parametrize("setting", PARAM_SETTINGS, ids=lambda s: ",".join(f"{k}={v}" for k, v in s.items()))
@pytest.mark.parametrize("dim", [2, 64])
def test_step_matches_reference(dim, setting, seed, kind):
    with jax.enable_x64(True):
        xs = stream(seed, dim, 300, kind)
        _, _, outcomes = run_both(xs, capacity=96, setting=setting, check_every=25)
    assert outcomes["inserted"] > 2 and outcomes["learned"] + outcomes["overflow"] > 10


def test_reference_agreement_exercises_every_rule():
    """One long run where insertions, learning, edge ageing, node deletion and overflow all
    happen, so the agreement above is not vacuous."""
    with jax.enable_x64(True):
        xs = stream(7, 2, 600, "drift")
        state, ref, outcomes = run_both(xs, capacity=40, setting=dict(age_max=8, et_max=30), check_every=50)
    assert outcomes["overflow"] > 0 and outcomes["learned"] > 100 and outcomes["inserted"] > 40
    assert outcomes["deleted"] > 10


def test_fit_equals_step_loop():
    """`fit` (a lax.scan) gives exactly the state of calling `step` input by input."""
    xs = jnp.asarray(stream(3, 8, 200, "blobs"), jnp.float32)
    params = sj.Params(age_max=10, et_max=20)
    state = sj.init(64, 8)
    fitted, infos = sj.fit(params, state, xs)
    step = jax.jit(sj.step)
    for x in xs:
        state, _ = step(params, state, x)
    for a, b in zip(jax.tree.leaves(fitted), jax.tree.leaves(state)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_neighbour_rows_beyond_the_first_chunk(monkeypatch):
    """With CHUNK = 2 most winners have more neighbours than one chunk holds, so the loop
    over further chunks runs -- single and under vmap (the custom_vmap rule)."""
    import soiam_jax.memory as memory

    monkeypatch.setattr(memory, "CHUNK", 2)
    jax.clear_caches()  # traces made with the real CHUNK must not be reused
    setting = dict(age_max=60, et_max=200)
    with jax.enable_x64(True):
        xs = stream(11, 2, 300, "blobs")
        state, _, _ = run_both(xs, capacity=64, setting=setting, check_every=50)
        assert int(np.asarray(state.degree).max()) >= 4
        batch = jnp.asarray(np.stack([stream(s, 2, 200, "blobs") for s in (1, 2, 3)]))
        states = jax.tree.map(lambda a: jnp.broadcast_to(a, (3,) + a.shape), sj.init(64, 2, dtype=jnp.float64))
        out, _ = jax.jit(jax.vmap(sj.fit, in_axes=(None, 0, 0)))(sj.Params(**setting), states, batch)
        for i in range(3):
            ref = ReferenceSOIAM(64, 2, **setting)
            for x in np.asarray(batch[i]):
                ref.step(x)
            assert_same(jax.tree.map(lambda a: a[i], out), ref, f"vmapped memory {i}")
    jax.clear_caches()


def test_float32_is_translation_invariant():
    """Distances are expanded around the first input, so shifting all data far from 0 does
    not make float32 cancel (it did with plain ||W||^2 - 2 W.x + ||x||^2)."""
    xs = stream(5, 64, 400, "blobs").astype(np.float32)
    counts = []
    for offset in (0.0, 128.0):
        state, _ = sj.fit(sj.Params(), sj.init(128, 64), jnp.asarray(xs + offset))
        counts.append((int(state.alive.sum()), int(sj.num_clusters(state))))
    assert abs(counts[0][0] - counts[1][0]) <= 3 and abs(counts[0][1] - counts[1][1]) <= 3, counts
