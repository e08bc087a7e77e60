"""Words bound to places and spoken commands (paper Sec. 5.5), checked against independent
truth: four well-separated Gaussian places in 8-D, the generating place of held-out points,
and brute-force NumPy nearest nodes. Bindings must follow the places through relabelling
(merge, `finalize`), and slots whose nodes died -- or were re-used elsewhere -- must not
count.

Every memory stream has the same length so that `sj.fit` compiles once (compiles dominate
the runtime on a 2-core CPU)."""

import dataclasses

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import soiam_jax as sj
from soiam_jax import memory, symbols
from soiam_jax.memory import refresh_caches

WORDS = ("ichi", "ni", "san", "yon")
DIM, CAPACITY, STREAM = 8, 64, 600
# Longer edge / node lifetimes than the defaults: the literal step 10 otherwise splits
# these small Gaussian places into fragments (test_memory_known_data shows the effect).
PARAMS = sj.Params(age_max=100, et_max=400)
CENTRES = np.zeros((5, DIM), np.float32)
CENTRES[np.arange(4), 2 * np.arange(4)] = 1.0  # four places, pairwise sqrt(2) apart
CENTRES[4] = -1.0  # a fifth place, far from the others, learned only later


def sample(rng, place, n, sigma=0.05):
    return (CENTRES[place] + sigma * rng.standard_normal((n, DIM))).astype(np.float32)


_predict = jax.jit(lambda state, xs: sj.predict(state, xs)[1])
_clusters = jax.jit(sj.clusters)
_finalize = jax.jit(sj.finalize)


def fit(state, xs):
    assert xs.shape == (STREAM, DIM)  # one compilation of the scan
    return sj.fit(PARAMS, state, jnp.asarray(xs))[0]


def majority(labels):
    values, counts = np.unique(np.asarray(labels), return_counts=True)
    return int(values[np.argmax(counts)]), counts.max() / counts.sum()


@pytest.fixture(scope="module")
def world():
    rng = np.random.default_rng(0)
    # The robot first sees each place in turn (a few images each), then wanders at random.
    place = np.concatenate([np.repeat(np.arange(4), 5), rng.integers(0, 4, STREAM - 20)])
    xs = np.concatenate([sample(rng, p, 1) for p in place])
    state = fit(sj.init(CAPACITY, DIM), xs)
    lexicon = symbols.init(WORDS, slots_per_word=32, dim=DIM)
    for p, word in enumerate(WORDS):
        lexicon = symbols.bind(lexicon, word, state, xs[place == p][:40])  # images shown with the word
    held_out = np.concatenate([sample(rng, p, 50) for p in range(4)])  # 50 per place, in order
    return dict(rng=rng, state=state, lexicon=lexicon, held_out=held_out)


def check_words_name_their_places(lexicon, state, held_out, words=WORDS, min_share=0.9):
    """place_of(word) is the cluster sj.predict gives to held-out images of the word's
    generating place; different places, different clusters."""
    predicted = np.asarray(_predict(state, jnp.asarray(held_out))).reshape(4, 50)
    found = {}
    for p, word in enumerate(WORDS):
        if word not in words:
            continue
        cluster, ok = symbols.place_of(lexicon, word, state)
        truth, share = majority(predicted[p])
        assert bool(ok) and int(cluster) == truth, (word, int(cluster), truth)
        assert share >= min_share
        found[word] = int(cluster)
    return found


def test_words_name_the_places_of_their_images(world):
    found = check_words_name_their_places(world["lexicon"], world["state"], world["held_out"])
    assert len(set(found.values())) == 4


def test_bind_keeps_the_first_k_distinct_nearest_slots(world):
    state, lexicon = world["state"], world["lexicon"]
    alive, weights = np.asarray(state.alive), np.asarray(state.weights)
    # 16 images of each place, interleaved: more distinct nearest nodes than K = 32.
    feats = world["held_out"].reshape(4, 50, DIM)[:, :16].transpose(1, 0, 2).reshape(64, DIM)
    d = ((feats[:, None, :] - weights[None]) ** 2).sum(-1)
    nearest = np.where(alive[None], d, np.inf).argmin(1)
    distinct = list(dict.fromkeys(nearest.tolist()))  # first occurrences, in row order
    assert len(distinct) > lexicon.slots_per_word

    rebound = symbols.bind(lexicon, "ni", state, feats)
    np.testing.assert_array_equal(np.asarray(rebound.bound[1]), distinct[:32])
    np.testing.assert_allclose(np.asarray(rebound.anchor[1]), weights[distinct[:32]])
    for i in (0, 2, 3):  # the other words keep their bindings
        np.testing.assert_array_equal(np.asarray(rebound.bound[i]), np.asarray(lexicon.bound[i]))
    # Fewer distinct slots than K: padded. Re-binding replaces the old slots.
    rebound = symbols.bind(rebound, "ni", state, np.stack([feats[0], feats[0]]))
    np.testing.assert_array_equal(np.asarray(rebound.bound[1]), [nearest[0]] + [-1] * 31)
    # Words are looked up case-insensitively; zero rows unbind.
    rebound = symbols.bind(rebound, " NI ", state, np.zeros((0, DIM), np.float32))
    assert (np.asarray(rebound.bound[1]) == -1).all()
    cluster, ok = symbols.place_of(rebound, "ni", state)
    assert int(cluster) == -1 and not bool(ok)


def test_bind_errors(world):
    state, lexicon = world["state"], world["lexicon"]
    with pytest.raises(symbols.UnknownWord, match="'go'.*'ichi', 'ni', 'san', 'yon'"):
        symbols.bind(lexicon, "go", state, world["held_out"][:3])
    with pytest.raises(KeyError):
        symbols.place_of(lexicon, "roku", state)
    bad = world["held_out"][:3].copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="row 2 is not finite"):
        symbols.bind(lexicon, "ni", state, bad)
    with pytest.raises(ValueError, match=r"shape \(N, dim\) with dim=8"):
        symbols.bind(lexicon, "ni", state, np.zeros((3, 5), np.float32))
    with pytest.raises(ValueError, match="memory is empty"):
        symbols.bind(lexicon, "ni", sj.init(CAPACITY, DIM), world["held_out"][:3])
    with pytest.raises(ValueError, match="dim=576"):
        symbols.place_of(symbols.init(WORDS), "ni", state)


def test_a_binding_follows_its_place_through_a_merge(world):
    """More learning: a corridor of images between places 0 and 1 joins their clusters, so
    both words now name the merged cluster -- resolved at query time from the slots."""
    state, lexicon, rng = world["state"], world["lexicon"], world["rng"]
    before = check_words_name_their_places(lexicon, state, world["held_out"])
    corridor = np.linspace(0, 1, STREAM // 2)[:, None] * (CENTRES[1] - CENTRES[0]) + CENTRES[0]
    corridor = (corridor + 0.02 * rng.standard_normal(corridor.shape)).astype(np.float32)
    merged = fit(state, np.concatenate([corridor, corridor[::-1]]))
    after = check_words_name_their_places(lexicon, merged, world["held_out"])
    assert after["ichi"] == after["ni"]  # one place now
    assert after != before  # a label moved: the stored slots were re-resolved
    assert len({after["ichi"], after["san"], after["yon"]}) == 3


def test_a_binding_survives_finalize(world):
    """Step 11 keeps 3 random nodes per cluster; labels (smallest slot ids) change, the
    words still name the places of their images."""
    state, lexicon = world["state"], world["lexicon"]
    before = check_words_name_their_places(lexicon, state, world["held_out"])
    for seed in range(10):
        small = _finalize(sj.Params(node_limit=3), state, jax.random.key(seed))
        if all(_clusters(small)[before[w]] != before[w] for w in WORDS):
            break  # every old label is gone: each place was relabelled
    else:
        pytest.fail("no key relabelled every place")
    assert int(small.alive.sum()) < int(state.alive.sum())
    after = check_words_name_their_places(lexicon, small, world["held_out"], min_share=0.75)
    assert all(after[w] != before[w] for w in WORDS)


def delete_cluster(state, label):
    """Remove every node of one cluster, as step 10 / step 11 remove nodes."""
    dead = np.asarray(_clusters(state) == label)
    edge_age = jnp.where(dead[:, None] | dead[None, :], -1, state.edge_age)
    return refresh_caches(dataclasses.replace(state, alive=state.alive & ~dead, edge_age=edge_age))


def test_a_word_whose_nodes_died_names_nothing_even_when_its_slots_are_reused(world):
    state, lexicon, rng = world["state"], world["lexicon"], world["rng"]
    before = check_words_name_their_places(lexicon, state, world["held_out"])
    gone = delete_cluster(state, before["ichi"])
    cluster, ok = symbols.place_of(lexicon, "ichi", gone)
    assert int(cluster) == -1 and not bool(ok)
    check_words_name_their_places(lexicon, gone, world["held_out"], words=WORDS[1:])

    # A new place is learned: its nodes take the freed slots (lowest free slot, step 4).
    elsewhere = fit(gone, sample(rng, 4, STREAM))
    slots = np.asarray(lexicon.bound[0])
    slots = slots[slots >= 0]
    reused = slots[np.asarray(elsewhere.alive)[slots]]
    new_place = majority(_predict(elsewhere, jnp.asarray(sample(rng, 4, 200))))[0]
    assert len(reused) > 0 and (np.asarray(_clusters(elsewhere))[reused] == new_place).any()
    # Liveness alone would now send "ichi" to the new place; the anchors reject the slots.
    cluster, ok = symbols.place_of(lexicon, "ichi", elsewhere)
    assert int(cluster) == -1 and not bool(ok)
    check_words_name_their_places(lexicon, elsewhere, world["held_out"], words=WORDS[1:])


def test_ties_go_to_the_smallest_label(world):
    state = world["state"]
    labels = np.asarray(_clusters(state))
    sizes = np.bincount(labels[labels >= 0], minlength=CAPACITY)
    a, b = np.flatnonzero(sizes >= 2)[:2]  # two cluster labels, a < b
    two_each = [*np.flatnonzero(labels == b)[:2], *np.flatnonzero(labels == a)[:2]]  # b first
    weights = np.asarray(state.weights)[two_each]  # each row binds exactly its own node
    lexicon = symbols.bind(world["lexicon"], "san", state, weights)
    np.testing.assert_array_equal(np.asarray(lexicon.bound[2, :4]), two_each)
    cluster, ok = symbols.place_of(lexicon, "san", state)
    assert bool(ok) and int(cluster) == a


def test_one_compilation_serves_every_word(world):
    state, lexicon = world["state"], world["lexicon"]
    chex.clear_trace_counter()
    resolve = jax.jit(chex.assert_max_traces(symbols.place_of_index, n=1))
    for word in WORDS:
        cluster, ok = resolve(lexicon, jnp.int32(lexicon.index(word)), state)
        expected = symbols.place_of(lexicon, word, state)
        assert int(cluster) == int(expected[0]) and bool(ok)
    for index in (-1, len(WORDS)):  # out of range: not ok
        cluster, ok = resolve(lexicon, jnp.int32(index), state)
        assert int(cluster) == -1 and not bool(ok)
    # The vocabulary is static pytree metadata; the bindings are the leaves.
    leaves, treedef = jax.tree.flatten(lexicon)
    assert len(leaves) == 2 and jax.tree.unflatten(treedef, leaves).words == WORDS


@pytest.mark.parametrize("text, expected", [
    ("ichi kara ni e ite", ("ichi", "ni")),
    ("san kara yon e ite", ("san", "yon")),
    ("  Ichi   KARA ni e Itte ", ("ichi", "ni")),
    ("yon kara ichi e iku.", ("yon", "ichi")),
    ("go from one to two", ("one", "two")),
    ("Go From Three  to four!", ("three", "four")),
    ("from two to two", ("two", "two")),
])
def test_parse_command_accepts_both_forms(text, expected):
    known = ["ichi", "ni", "san", "yon", "one", "two", "three", "four"]
    assert symbols.parse_command(text, known) == expected


def test_parse_command_takes_a_lexicon():
    lexicon = symbols.init(WORDS, slots_per_word=2, dim=DIM)
    assert symbols.parse_command("ni kara san e ite", lexicon) == ("ni", "san")


@pytest.mark.parametrize("text", [
    "", "ichi ni", "ichi kara ni ite", "ichi kara ni e", "ichi kara ni e hashitte",
    "ichi kara ni e ite kudasai", "ichi ni e ite", "go to one from two", "go from one two",
    "walk from one to two", "from one to", "ichi e ni kara ite",
])
def test_malformed_commands_name_the_accepted_forms(text):
    with pytest.raises(ValueError) as caught:
        symbols.parse_command(text, ["ichi", "ni", "one", "two"])
    message = str(caught.value)
    assert repr(text) in message
    assert "kara <goal> e ite" in message and "go from <start> to <goal>" in message


@pytest.mark.parametrize("text, word", [
    ("roku kara ni e ite", "roku"), ("ichi kara go e ite", "go"), ("go from one to five", "five"),
])
def test_unknown_words_are_named_with_the_known_ones(text, word):
    known = ("yon", "ichi", "ni", "san", "one")
    with pytest.raises(symbols.UnknownWord) as caught:
        symbols.parse_command(text, known)
    assert isinstance(caught.value, KeyError)
    message = str(caught.value)
    assert f"unknown word {word!r}" in message
    assert "known words: 'ichi', 'ni', 'one', 'san', 'yon'" in message  # sorted
    assert caught.value.word == word and caught.value.known == tuple(sorted(known))


@pytest.mark.parametrize("words, bad", [
    (("one", "two", "one"), "'one'"), (("one", ""), "''"), (("one", "Two"), "'Two'"),
    (("one", "number two"), "'number two'"), (("one", " two"), "' two'"), (("one", 2), "2"),
    ("one", "'one'"), ((), "at least one"),
])
def test_invalid_vocabularies_name_the_bad_word(words, bad):
    with pytest.raises(ValueError) as caught:
        symbols.init(words)
    assert bad in str(caught.value)


def test_invalid_sizes():
    with pytest.raises(ValueError, match="slots_per_word"):
        symbols.init(WORDS, slots_per_word=0)
    with pytest.raises(ValueError, match="dim"):
        symbols.init(WORDS, dim=0)
    lexicon = symbols.init(WORDS, slots_per_word=5, dim=DIM)
    assert lexicon.bound.shape == (4, 5) and lexicon.anchor.shape == (4, 5, DIM)
    assert lexicon.num_words == 4 and lexicon.slots_per_word == 5 and lexicon.dim == DIM


def test_places_of_names_every_bound_node(world):
    """With single-node places a word names all the nodes it was bound to; checked against
    the slots `bind` stored (the nearest node of each shown image, NumPy)."""
    state, lexicon = world["state"], world["lexicon"]
    labels = memory.node_labels(state)
    alive = np.asarray(state.alive)
    for i, word in enumerate(WORDS):
        mask = np.asarray(symbols.places_of_index(lexicon, i, state, labels))
        bound = np.asarray(lexicon.bound[i])
        expected = np.zeros(state.capacity, bool)
        expected[bound[(bound >= 0) & alive[np.maximum(bound, 0)]]] = True
        np.testing.assert_array_equal(mask, expected)
        assert mask.sum() >= 2  # several nodes per place: the set is more than the majority node
        node, _ = symbols.place_of_index(lexicon, i, state, labels)
        assert mask[int(node)]
    assert not np.asarray(symbols.places_of_index(lexicon, len(WORDS), state, labels)).any()  # out of range
