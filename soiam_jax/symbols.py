"""Words bound to places, and spoken commands (paper Sec. 5.5, symbol-based recognition).

In Sec. 5.5 the blocks of the arena are named with words ("ichi", "ni", "san", "yon"), and
start and goal are then given by a sentence such as "ichi kara ni e ite" (go from number one
to number two) instead of by an image. The paper's discussion (Sec. 5.7) says how: "binding
the symbol to the training data during the learning phase", i.e. a word names the place --
the memory-layer cluster -- of the images that were seen when the word was given.

Why bindings are stored by SLOT, not by cluster label
-----------------------------------------------------
A cluster is a connected component of the memory's node graph and its label is the smallest
slot id in the component (`soiam_jax.memory.clusters`). Labels are not stable: when two
clusters merge, when a cluster splits, or when the node holding the smallest slot is deleted
(step 10, or step 11 in `finalize`), the same place gets another label. Memory slots are
stable instead: a node keeps its slot until it is deleted. So a word stores the slots of the
nodes nearest to the images shown with it, and `place_of` resolves slot -> cluster at query
time: the word names the majority cluster, now, of its bound nodes that still exist. The
associative layer keys its associations by slot for the same reason (docs/design.md).

A freed slot is re-used by the next inserted node (the lowest free slot, step 4), which may
lie in a different place. Each bound slot therefore also keeps an anchor: the weight its node
had when the word was bound. At query time a bound slot counts only if its node is alive and
is in the same cluster as the node nearest to the anchor; a slot re-used elsewhere fails
the test (its new node is in another cluster than the anchor's place), while a node that
merely drifted within its place passes it.

Host and device
---------------
The vocabulary is a tuple of Python strings held as static pytree metadata; the bindings are
arrays. Turning a word into its index happens on the host (a string cannot be traced); the
array work has jittable cores taking the index: `bind_index` and `place_of_index` (vmap the
latter over `jnp.arange(V)` for every word at once; the cluster labelling is then computed
once, as the memory state is not batched).
Because the vocabulary is static and the index is an array, one compiled `place_of_index`
serves every word. `parse_command` is plain Python.
"""

from __future__ import annotations

import dataclasses
from typing import Iterable

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax.memory import MemoryState, clusters

Array = jax.Array
_NO_SLOT = -1

# The two command forms of Sec. 5.5 (the Japanese one as printed in the paper, Fig. 17).
_JA_VERBS = ("ite", "itte", "iku")
EXPECTED_FORMS = ("'<start> kara <goal> e ite' (or 'itte' / 'iku' as the verb)",
                  "'go from <start> to <goal>' (or 'from <start> to <goal>')")


class UnknownWord(KeyError):
    """A word that is not in the vocabulary. `word` is the word, `known` the sorted
    vocabulary; the message names both."""

    def __init__(self, word: str, known: Iterable[str], context: str = ""):
        self.word = word
        self.known = tuple(sorted(known))
        where = f" in {context}" if context else ""
        listing = ", ".join(repr(w) for w in self.known) if self.known else "(none)"
        self.message = f"unknown word {word!r}{where}; known words: {listing}"
        super().__init__(self.message)

    def __str__(self) -> str:  # KeyError's own __str__ would show the repr of the message
        return self.message


@dataclasses.dataclass(frozen=True)
class Lexicon:
    """A fixed vocabulary and, per word, the memory slots it is bound to (Sec. 5.5).

    `words` (static metadata, part of the pytree structure): V unique lowercase words.
    `bound` [V, K] int32: the bound slots of each word in binding order, -1 padding.
    `anchor` [V, K, D]: the weight of each bound node when it was bound (zeros for padding),
    used to tell a surviving node from a re-used slot (module docstring).
    """

    words: tuple[str, ...]
    bound: Array
    anchor: Array

    @property
    def num_words(self) -> int:
        return len(self.words)

    @property
    def slots_per_word(self) -> int:
        return self.bound.shape[-1]

    @property
    def dim(self) -> int:
        return self.anchor.shape[-1]

    def index(self, word: str) -> int:
        """Index of `word` in the vocabulary (case and surrounding blanks ignored);
        raises `UnknownWord` naming the word and the vocabulary."""
        if not isinstance(word, str):
            raise TypeError(f"a word must be a str, got {type(word).__name__}: {word!r}")
        try:
            return self.words.index(word.strip().lower())
        except ValueError:
            raise UnknownWord(word, self.words) from None


jax.tree_util.register_dataclass(Lexicon, data_fields=["bound", "anchor"], meta_fields=["words"])


def _check_words(words) -> tuple[str, ...]:
    """The vocabulary as a tuple, or ValueError naming the first bad word."""
    if isinstance(words, str):
        raise ValueError(f"words must be a sequence of words, not one string: {words!r}")
    words = tuple(words)
    if not words:
        raise ValueError("words must name at least one word")
    seen = set()
    for w in words:
        if not isinstance(w, str):
            raise ValueError(f"every word must be a str, got {type(w).__name__}: {w!r}")
        if not w:
            raise ValueError("empty word '' in the vocabulary")
        if len(w.split()) != 1 or w.split()[0] != w:
            raise ValueError(f"word {w!r} must be a single token without spaces")
        if w != w.lower():
            raise ValueError(f"word {w!r} must be lowercase (commands are matched lowercased), "
                             f"e.g. {w.lower()!r}")
        if w in seen:
            raise ValueError(f"word {w!r} appears more than once in the vocabulary")
        seen.add(w)
    return words


def init(words: Iterable[str], slots_per_word: int = 32, dim: int = 576,
         dtype=jnp.float32) -> Lexicon:
    """A vocabulary with no bindings yet (Sec. 5.5: the places are named by words).

    `words`: unique, non-empty, lowercase single tokens (ValueError naming a bad one).
    `slots_per_word` K: most memory slots one word is bound to. `dim` must equal the
    memory's feature dimension (the default is the memory's default, 576 = 24 x 24); it
    sizes the anchors [V, K, dim] kept with the bound slots.
    """
    words = _check_words(words)
    k, d = int(slots_per_word), int(dim)
    if k < 1:
        raise ValueError(f"slots_per_word must be at least 1, got {slots_per_word}")
    if d < 1:
        raise ValueError(f"dim must be positive, got {dim}")
    v = len(words)
    return Lexicon(words=words, bound=jnp.full((v, k), _NO_SLOT, jnp.int32),
                   anchor=jnp.zeros((v, k, d), dtype))


def _check_state(lexicon: Lexicon, state: MemoryState, what: str) -> None:
    if state.dim != lexicon.dim:
        raise ValueError(f"{what}: the lexicon was made for dim={lexicon.dim} but the memory has "
                         f"dim={state.dim}; create it with symbols.init(..., dim={state.dim})")


def _nearest_live(state: MemoryState, xs: Array) -> Array:
    """Slot of the nearest live node to each row of xs [N, D] ([N] int32); -1 for a row
    that is not finite or when the memory is empty. One [N, C] product, no [N, C, D]."""
    w = state.weights
    xs = jnp.asarray(xs, w.dtype)
    finite = jnp.all(jnp.isfinite(xs), axis=1)
    xs = jnp.where(finite[:, None], xs, 0.0)
    sq = (jnp.sum(jnp.square(xs), axis=1)[:, None] - 2.0 * xs @ w.T
          + jnp.sum(jnp.square(w), axis=1)[None, :])
    sq = jnp.where(state.alive[None, :], sq, jnp.inf)
    node = jnp.argmin(sq, axis=1).astype(jnp.int32)
    return jnp.where(finite & jnp.any(state.alive), node, _NO_SLOT)


def bind_index(lexicon: Lexicon, index, state: MemoryState, features: Array) -> Lexicon:
    """`bind` for the word with index `index` (an int or int32 array): pure, jittable.

    The nearest live node of every row of `features` [N, dim] is found; the first K
    distinct ones, in row order, become the word's bound slots (replacing the old ones),
    padded with -1. Rows that are not finite bind nothing; an index out of range changes
    nothing.
    """
    features = jnp.asarray(features)
    if features.ndim == 1:
        features = features[None, :]
    if features.ndim != 2 or features.shape[1] != state.dim:
        raise ValueError(f"bind expects features of shape (N, dim) with dim={state.dim}, "
                         f"got shape {features.shape}")
    _check_state(lexicon, state, "bind")
    c, k, n = state.capacity, lexicon.slots_per_word, features.shape[0]
    slot = _nearest_live(state, features)  # [N]
    position = jnp.arange(n, dtype=jnp.int32)
    # First occurrence of each slot: O(N + C), not an N x N comparison.
    first = jnp.full((c,), n, jnp.int32).at[jnp.where(slot >= 0, slot, c)].min(position, mode="drop")
    is_first = (slot >= 0) & (first[jnp.maximum(slot, 0)] == position)
    rank = jnp.where(is_first, jnp.cumsum(is_first) - 1, k)  # rank >= k is dropped
    row = jnp.full((k,), _NO_SLOT, jnp.int32).at[rank].set(slot, mode="drop")
    anchors = jnp.where((row >= 0)[:, None], state.weights[jnp.maximum(row, 0)], 0.0)
    index = jnp.asarray(index, jnp.int32)
    v = lexicon.num_words
    index = jnp.where((index >= 0) & (index < v), index, v)  # out of range: no write (no wrap-around)
    return dataclasses.replace(
        lexicon, bound=lexicon.bound.at[index].set(row, mode="drop"),
        anchor=lexicon.anchor.at[index].set(anchors.astype(lexicon.anchor.dtype), mode="drop"))


_bind_index_jit = jax.jit(bind_index)


def bind(lexicon: Lexicon, word: str, state: MemoryState, features: Array) -> Lexicon:
    """Bind `word` to the place of the images `features` [N, dim] shown with it (Sec. 5.5:
    "binding the symbol to the training data during the learning phase", Sec. 5.7).

    Learn the images first (`sj.fit`), then bind: the word stores the slots of their
    nearest nodes, up to K (the first K distinct ones), replacing any earlier binding of
    the word; zero rows unbind it. The word is looked up on the host (`UnknownWord` if it
    is not in the vocabulary); a non-finite row, or an empty memory, is a ValueError here
    (`bind_index` under jit skips such rows instead).
    """
    index = lexicon.index(word)
    if not isinstance(state.alive, jax.core.Tracer) and not bool(jnp.any(state.alive)):
        raise ValueError(f"bind {word!r}: the memory is empty; learn the place's images "
                         "(sj.fit) before naming it")
    if isinstance(features, jax.core.Tracer):
        return bind_index(lexicon, index, state, features)
    rows = np.asarray(features)
    rows = rows.reshape(1, -1) if rows.ndim == 1 else rows
    if rows.ndim != 2 or rows.shape[1] != state.dim:
        raise ValueError(f"bind expects features of shape (N, dim) with dim={state.dim}, "
                         f"got shape {np.shape(features)}")
    bad = ~np.isfinite(rows).all(axis=1)
    if bad.any():
        raise ValueError(f"bind {word!r}: feature row {int(np.argmax(bad))} is not finite")
    # Pad to a power of two with non-finite rows (which bind nothing), so that binding
    # words with different numbers of images compiles once per size bucket, not per N.
    bucket = max(64, 1 << max(len(rows) - 1, 0).bit_length())
    padded = np.full((bucket, state.dim), np.nan, rows.dtype if rows.dtype.kind == "f" else np.float32)
    padded[:len(rows)] = rows
    return _bind_index_jit(lexicon, index, state, padded)


def _live_slots(bound: Array, anchor: Array, state: MemoryState, labels: Array) -> tuple[Array, Array]:
    """(live [K] bool, slot [K]) of one word's bound slots: a slot counts while its node is
    alive and in the same place as the node nearest to the slot's anchor now (a slot re-used
    by a node elsewhere does not)."""
    c = state.capacity
    slot = jnp.clip(bound, 0, c - 1)
    near = _nearest_live(state, anchor)
    live = (bound >= 0) & (bound < c) & state.alive[slot] & (near >= 0) & (labels[slot] == labels[jnp.maximum(near, 0)])
    return live, slot


def _resolve(bound: Array, anchor: Array, state: MemoryState, labels: Array) -> tuple[Array, Array]:
    """Majority current cluster of one word's bound slots [K] (see `place_of_index`)."""
    c = state.capacity
    live, slot = _live_slots(bound, anchor, state, labels)
    votes = jnp.zeros((c + 1,), jnp.int32).at[jnp.where(live, labels[slot], c)].add(1)[:c]
    ok = jnp.any(live)
    cluster = jnp.where(ok, jnp.argmax(votes), _NO_SLOT).astype(jnp.int32)  # argmax: smallest on ties
    return cluster, ok


def place_of_index(lexicon: Lexicon, index, state: MemoryState, labels: Array | None = None) -> tuple[Array, Array]:
    """The current place (cluster label) of the word with index `index`: pure, jittable,
    one compilation for all words (the index is an array, the vocabulary static).

    Sec. 5.5 resolved at query time: among the word's bound slots that still hold their
    node -- alive, and in the same cluster as the node nearest to the slot's anchor (a
    slot re-used by a node elsewhere does not count) -- the most frequent current cluster
    label; ties go to the smallest label. Returns (cluster int32, ok bool); (-1, False)
    when no bound slot counts (never bound, or all its nodes deleted) or the index is out
    of range.
    """
    _check_state(lexicon, state, "place_of")
    index = jnp.asarray(index, jnp.int32)
    in_range = (index >= 0) & (index < lexicon.num_words)
    i = jnp.clip(index, 0, lexicon.num_words - 1)
    labels = clusters(state) if labels is None else labels  # e.g. memory.node_labels for node places
    cluster, ok = _resolve(lexicon.bound[i], lexicon.anchor[i], state, labels)
    ok = ok & in_range
    return jnp.where(ok, cluster, _NO_SLOT).astype(jnp.int32), ok


def places_of_index(lexicon: Lexicon, index, state: MemoryState, labels: Array | None = None) -> Array:
    """Every current place [C] bool that the word with index `index` names: the places of
    its bound slots that still hold their node (as in `place_of_index`). With places that
    are single nodes a word is bound to several views of its place, and arriving at any
    of them is arriving at the place; `place_of_index` returns the majority one."""
    _check_state(lexicon, state, "places_of")
    index = jnp.asarray(index, jnp.int32)
    in_range = (index >= 0) & (index < lexicon.num_words)
    i = jnp.clip(index, 0, lexicon.num_words - 1)
    c = state.capacity
    labels = clusters(state) if labels is None else labels
    live, slot = _live_slots(lexicon.bound[i], lexicon.anchor[i], state, labels)
    live = live & in_range
    return jnp.zeros((c,), bool).at[jnp.where(live, labels[slot], c)].set(True, mode="drop")


_place_of_index_jit = jax.jit(place_of_index)


def place_of(lexicon: Lexicon, word: str, state: MemoryState) -> tuple[Array, Array]:
    """The memory-layer place a word names now (Sec. 5.5): `place_of_index` after a host
    look-up of the word (`UnknownWord` if it is not in the vocabulary)."""
    return _place_of_index_jit(lexicon, lexicon.index(word), state)


def _vocabulary(known_words) -> tuple[str, ...]:
    if isinstance(known_words, Lexicon):
        return known_words.words
    if isinstance(known_words, str):
        raise TypeError(f"known_words must be a Lexicon or an iterable of words, not one string: "
                        f"{known_words!r}")
    return tuple(str(w).strip().lower() for w in known_words)


def parse_command(text: str, known_words) -> tuple[str, str]:
    """(start word, goal word) of a spoken navigation command (Sec. 5.5, Fig. 17).

    Two forms, matched case-insensitively with any spacing (a final '.', '!' or '?' is
    ignored):
      Japanese word order, as in the paper: "ichi kara ni e ite" -- "<start> kara <goal>
      e ite" (from <start> to <goal> go); "itte" and "iku" are accepted as the verb.
      English: "go from one to two", or "from one to two".
    `known_words` is a Lexicon or an iterable of words. A sentence of neither form is a
    ValueError showing both forms; a start or goal outside the vocabulary is an
    `UnknownWord` (a KeyError) naming it and listing the known words, sorted.
    """
    if not isinstance(text, str):
        raise TypeError(f"a command must be a str, got {type(text).__name__}: {text!r}")
    known = _vocabulary(known_words)
    tokens = text.strip().rstrip(".!?").lower().split()
    if len(tokens) == 5 and tokens[1] == "kara" and tokens[3] == "e" and tokens[4] in _JA_VERBS:
        start, goal = tokens[0], tokens[2]
    elif len(tokens) == 5 and tokens[:2] == ["go", "from"] and tokens[3] == "to":
        start, goal = tokens[2], tokens[4]
    elif len(tokens) == 4 and tokens[0] == "from" and tokens[2] == "to":
        start, goal = tokens[1], tokens[3]
    else:
        raise ValueError(f"cannot parse the command {text!r}: expected {EXPECTED_FORMS[0]} "
                         f"or {EXPECTED_FORMS[1]}")
    for word in (start, goal):
        if word not in known:
            raise UnknownWord(word, known, context=f"command {text!r}")
    return start, goal
