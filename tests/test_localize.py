"""Localization against a plain NumPy reference: the nearest node, σ_r (Eq. 12 thresholds),
and the multi-hypothesis candidates the navigator plans from."""

import jax
import jax.numpy as jnp
import numpy as np

import soiam_jax as sj
from soiam_jax import localize, memory


def _learned(seed=0, n=300, dim=8):
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(6, dim)) * 3
    xs = centres[rng.integers(0, 6, n)] + rng.normal(size=(n, dim)) * 0.3
    state, _ = sj.fit(memory.Params.soinn(), memory.init(64, dim), jnp.asarray(xs, jnp.float32))
    return state, rng


def _reference_candidates(state, x, sigma, k, among=None):
    """NumPy: which of the k nearest live nodes (among `among`) lie within sigma * T_node
    (Eq. 12); a node's place is the node itself (labels = node index)."""
    w, alive = np.asarray(state.weights, np.float64), np.asarray(state.alive)
    edges = np.asarray(state.edge_age) >= 0
    live = alive if among is None else alive & among
    d = np.where(live, np.linalg.norm(w - x, axis=1), np.inf)
    passed = np.zeros(len(w), bool)
    for node in np.argsort(d, kind="stable")[:k]:
        if not np.isfinite(d[node]):
            continue
        others = np.linalg.norm(w - w[node], axis=1)
        t = others[edges[node]].max() if edges[node].any() else others[alive & (np.arange(len(w)) != node)].min()
        passed[node] = d[node] <= sigma * t
    return passed


def test_candidates_match_numpy():
    """`localize.candidates`: the places of the k nearest live nodes (optionally among a
    subset) that pass their own σ_r check, against the NumPy reference."""
    state, rng = _learned()
    labels = memory.node_labels(state)
    rejected = 0
    for i in range(60):
        x = np.asarray(state.weights)[rng.integers(0, 64)] + rng.normal(size=8) * (0.3 if i % 3 else 3.0)
        sigma = (0.5, 1.0, 3.0)[i % 3]
        among = rng.random(64) < 0.7 if i % 2 else None
        mask = localize.candidates(state, jnp.asarray(x, jnp.float32), sigma, labels, 4,
                                   None if among is None else jnp.asarray(among))
        want = _reference_candidates(state, x, sigma, 4, among)
        np.testing.assert_array_equal(np.asarray(mask), want)
        rejected += int(want.sum() < 4)
    assert rejected > 5  # some queries had hypotheses rejected by σ_r


def test_one_candidate_is_localize_s_place():
    """k = 1 is the paper's rule: `candidates` holds `localize`'s place, or nothing when the
    nearest node fails σ_r."""
    state, rng = _learned(1)
    labels = memory.node_labels(state)
    seen = {True: 0, False: 0}
    localize_, candidates = jax.jit(localize.localize), jax.jit(localize.candidates, static_argnums=4)
    for i in range(40):
        x = jnp.asarray(np.asarray(state.weights)[rng.integers(0, 64)] + rng.normal(size=8) * (0.2 if i % 2 else 4.0),
                        jnp.float32)
        place, _, ok = localize_(state, x, 1.0, labels)
        mask = np.asarray(candidates(state, x, 1.0, labels, 1))
        if bool(ok):
            assert mask.sum() == 1 and mask[int(place)]
        else:
            assert not mask.any()
        seen[bool(ok)] += 1
    assert seen[True] and seen[False]
