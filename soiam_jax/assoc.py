"""Associative layer (paper Sec. 4.2-4.3): associations q ∧ a → f with an age counter.

An association links three memory-layer nodes: the from-place q and to-place f (slots of
the image memory) and the action a (a slot of the action memory). Associations are keyed
by **slots**, which are stable, and not by cluster ids, which drift as clusters merge and
split. Two associations are "the same" when their slots lie in the same clusters now, so
`learn` takes the current cluster labels of both memories.

Ages (Sec. 4.2): a new association starts at 1 and every repetition adds 1. A conflicting
association lowers the age of the old one by 1. The default conflict is the paper's literal
example: same from- and to-place, different action (a ∧ !b → c against a ∧ b → c). The
other reading, same from-place and action but a different to-place, is behind
`AssocParams.conflict_same_action`. Associations whose age is below `age_threshold` are
pruned when the map is built (`soiam_jax.graph.build_map`), not when they are created.

When the memory layer deletes a node, `repoint` moves the associations through it to the
nearest surviving node of the cluster it was in, or drops them if none survives.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax import memory
from soiam_jax.memory import _pytree_dataclass

Array = jax.Array


@_pytree_dataclass
class AssocParams:
    """Numeric parameters of the associative layer (array scalars: vmappable)."""

    age_threshold: Any = 1  # associations younger than this are pruned at map-build time
    conflict_same_action: Any = False  # False: paper's literal conflict; True: other reading

    def __post_init__(self):
        memory.cast_fields(self, dict(age_threshold=np.int32, conflict_same_action=np.bool_))


@_pytree_dataclass
class AssocState:
    """A fixed-capacity table of associations; row k is valid if `valid[k]`."""

    from_slot: Array  # [A] int32, image-memory slot of the from-place q
    action_slot: Array  # [A] int32, action-memory slot of the action a
    to_slot: Array  # [A] int32, image-memory slot of the to-place f
    age: Array  # [A] int32
    valid: Array  # [A] bool

    @property
    def capacity(self) -> int:
        return self.age.shape[-1]


@_pytree_dataclass
class LearnInfo:
    """What one `learn` did."""

    index: Array  # row of the created or reinforced association, -1 on overflow
    created: Array  # a new association was written
    overflow: Array  # it was new but the table was full: nothing written
    conflicts: Array  # number of older associations whose age was lowered


def init(capacity: int = 1024) -> AssocState:
    """An empty association table with room for `capacity` associations."""
    if int(capacity) < 1:
        raise ValueError(f"capacity must be positive, got {capacity}")
    a = int(capacity)
    minus = jnp.full((a,), -1, jnp.int32)
    return AssocState(from_slot=minus, action_slot=minus, to_slot=minus,
                      age=jnp.zeros((a,), jnp.int32), valid=jnp.zeros((a,), bool))


def labels_of(labels: Array, slots: Array) -> Array:
    """Cluster label of each slot (-1 stays -1): resolves slot-keyed associations."""
    return jnp.where(slots >= 0, labels[jnp.maximum(slots, 0)], -1)


def learn(params: AssocParams, assoc: AssocState, q: Array, a: Array, f: Array,
          place_labels: Array, action_labels: Array) -> tuple[AssocState, LearnInfo]:
    """Add or reinforce the association q ∧ a → f (slots), Sec. 4.2.

    `place_labels` / `action_labels` are `memory.clusters` of the image and action memories
    now; they decide which stored associations are the same one or conflict with it.
    """
    q_c, a_c, f_c = place_labels[q], action_labels[a], place_labels[f]
    stored_q = labels_of(place_labels, assoc.from_slot)
    stored_a = labels_of(action_labels, assoc.action_slot)
    stored_f = labels_of(place_labels, assoc.to_slot)
    live = assoc.valid & (stored_q >= 0) & (stored_a >= 0) & (stored_f >= 0)
    same = live & (stored_q == q_c) & (stored_a == a_c) & (stored_f == f_c)
    exists = jnp.any(same)
    conflict_literal = live & (stored_q == q_c) & (stored_f == f_c) & (stored_a != a_c)
    conflict_other = live & (stored_q == q_c) & (stored_a == a_c) & (stored_f != f_c)
    conflict = jnp.where(params.conflict_same_action, conflict_other, conflict_literal)

    free = jnp.argmin(assoc.valid)
    has_free = ~assoc.valid[free]
    create = ~exists & has_free
    index = jnp.where(exists, jnp.argmax(same), jnp.where(create, free, -1)).astype(jnp.int32)
    write = jnp.where(index >= 0, index, assoc.capacity)  # out of range -> dropped

    age = assoc.age - conflict.astype(jnp.int32)
    age = age.at[write].set(jnp.where(exists, age[jnp.maximum(index, 0)] + 1, 1), mode="drop")
    new = AssocState(
        from_slot=assoc.from_slot.at[write].set(jnp.where(exists, assoc.from_slot[index], q), mode="drop"),
        action_slot=assoc.action_slot.at[write].set(jnp.where(exists, assoc.action_slot[index], a), mode="drop"),
        to_slot=assoc.to_slot.at[write].set(jnp.where(exists, assoc.to_slot[index], f), mode="drop"),
        age=age,
        valid=assoc.valid.at[write].set(True, mode="drop"),
    )
    info = LearnInfo(index=index, created=create, overflow=~exists & ~has_free,
                     conflicts=jnp.sum(conflict).astype(jnp.int32))
    return new, info


def repoint_map(before: memory.MemoryState, after: memory.MemoryState, died: Array | None = None) -> Array:
    """Where each slot of `before` lives on in `after`: [C] int32.

    A slot alive in both maps to itself. A slot that died maps to the nearest node (by
    weight) that is alive in `after` and was in the same cluster in `before`, or to -1 if
    there is none. Dead-in-both slots map to -1. Call it after every memory update that
    may delete nodes (each `step`, `finalize`): a slot freed and reused in between would
    otherwise be mistaken for the old node -- or pass `died`, the slots deleted at any
    point between the two states (reused or not), to repoint once after several steps.
    """
    c = before.capacity
    died = before.alive & ~after.alive if died is None else before.alive & (died | ~after.alive)

    def nearest_survivor(_):
        labels = memory.clusters(before)
        w = before.weights
        sq = jnp.sum(jnp.square(w), axis=1)
        dist = sq[:, None] + jnp.where(after.alive, jnp.sum(jnp.square(after.weights), axis=1), 0.0)[None, :] \
            - 2.0 * w @ after.weights.T
        kept = after.alive & before.alive & ~died
        same_cluster = (labels[:, None] == labels[None, :]) & kept[None, :]
        dist = jnp.where(same_cluster, dist, jnp.inf)
        best = jnp.argmin(dist, axis=1).astype(jnp.int32)
        return jnp.where(jnp.isfinite(jnp.min(dist, axis=1)), best, -1)

    survivor = jax.lax.cond(jnp.any(died), nearest_survivor, lambda _: jnp.full((c,), -1, jnp.int32), None)
    identity = jnp.arange(c, dtype=jnp.int32)
    return jnp.where(after.alive & before.alive & ~died, identity, jnp.where(died, survivor, -1))


def repoint_places(assoc: AssocState, place_map: Array) -> AssocState:
    """`repoint` for an update of the image memory only."""
    return repoint(assoc, place_map, None)


def repoint_actions(assoc: AssocState, action_map: Array) -> AssocState:
    """`repoint` for an update of the action memory only."""
    return repoint(assoc, None, action_map)


def repoint(assoc: AssocState, place_map: Array | None, action_map: Array | None) -> AssocState:
    """Apply `repoint_map`s of the image and action memories (None: that memory did not
    change); associations with an endpoint that has no survivor are dropped."""
    def move(slots, mapping):
        if mapping is None:
            return slots
        return jnp.where(slots >= 0, mapping[jnp.maximum(slots, 0)], -1)

    q, a, f = move(assoc.from_slot, place_map), move(assoc.action_slot, action_map), move(assoc.to_slot, place_map)
    valid = assoc.valid & (q >= 0) & (a >= 0) & (f >= 0)
    return dataclasses.replace(assoc, from_slot=jnp.where(valid, q, -1), action_slot=jnp.where(valid, a, -1),
                               to_slot=jnp.where(valid, f, -1), valid=valid,
                               age=jnp.where(valid, assoc.age, 0))
