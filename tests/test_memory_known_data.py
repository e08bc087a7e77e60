"""Behaviour on data with known clusters: the 2-D SOINN set and scikit-learn's digits.
The thresholds sit below the figures measured for the README, with margin."""

import jax.numpy as jnp
import numpy as np
import pytest

import soiam_jax as sj
from soiam_jax.evaluation import nearest_node_recognition, summary
from soiam_jax.toydata import soinn_2d


@pytest.fixture(scope="module")
def two_d():
    xs, labels = soinn_2d(0, 6000, noise=0.05)
    return xs, labels, jnp.asarray(np.tile(xs, (2, 1)))  # two passes, as in the README


def test_soinn_options_find_the_five_shapes(two_d):
    xs, labels, stream = two_d
    state, _ = sj.fit(sj.Params.soinn(), sj.init(512, 2), stream)
    s = summary(state, jnp.asarray(xs), labels)
    assert s["ari"] > 0.85
    assert 5 <= s["clusters_3plus"] <= 7 and s["clusters"] < 25, s
    # Each of the five largest clusters is dominated by one true shape, all five differ.
    predicted = np.asarray(sj.predict(state, jnp.asarray(xs))[1])
    big = np.argsort(np.bincount(predicted[labels >= 0]))[::-1][:5]
    owners = {int(np.bincount(labels[(predicted == c) & (labels >= 0)]).argmax()) for c in big}
    assert owners == {0, 1, 2, 3, 4}


def test_literal_rules_fragment_into_small_clusters(two_d):
    """The paper's literal step 10 deletes every leaf older than et_max, so young nodes form
    many small clusters: clustering is much worse than with the SOINN options."""
    xs, labels, stream = two_d
    state, _ = sj.fit(sj.Params(), sj.init(512, 2), stream)
    s = summary(state, jnp.asarray(xs), labels)
    assert s["clusters"] > 30 and 0.3 < s["ari"] < 0.8, s


def test_digits_nearest_node_recognition():
    from sklearn.datasets import load_digits

    x, y = load_digits(return_X_y=True)
    x = (x / 16.0).astype(np.float32)
    rng = np.random.default_rng(0)
    order = rng.permutation(len(x))
    train, test = order[: len(x) // 2], order[len(x) // 2:]
    stream = np.concatenate([x[train][rng.permutation(len(train))] for _ in range(3)])  # 3 shuffled passes
    state, infos = sj.fit(sj.Params(), sj.init(512, 64), jnp.asarray(stream))
    assert int(infos.overflow.sum()) == 0
    assert 100 < int(state.alive.sum()) < 512
    assert nearest_node_recognition(state, x[train], y[train], x[test], y[test]) > 0.93
