"""The whole incremental learner of Fig. 2-3: two memory layers feeding the associative layer.

Each move of the robot gives (F(p1), Q(a1), F(p2)): the image feature before the move, the
action, and the image feature after it. They go to the memory layers one after another
(image, action, image), and the nearest nodes of the three then form the association
p1 ∧ a1 → p2 (Sec. 4.3). After every memory update, associations through deleted nodes are
re-pointed (`assoc.repoint`). `observe_move` is pure and can be scanned over a trajectory
and vmapped over seeds.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp

from soiam_jax import assoc as assoc_lib
from soiam_jax import graph
from soiam_jax import memory
from soiam_jax.memory import _pytree_dataclass

Array = jax.Array


@_pytree_dataclass
class LearnerParams:
    """Parameters of the image memory, the action memory and the associative layer."""

    places: memory.Params = dataclasses.field(default_factory=memory.Params)
    actions: memory.Params = dataclasses.field(default_factory=memory.Params)
    assoc: assoc_lib.AssocParams = dataclasses.field(default_factory=assoc_lib.AssocParams)


@_pytree_dataclass
class LearnerState:
    places: memory.MemoryState  # image memory (place features)
    actions: memory.MemoryState  # action memory ((L, R) commands)
    assoc: assoc_lib.AssocState


def init(place_dim: int, action_dim: int = 2, place_capacity: int = 256, action_capacity: int = 64,
         assoc_capacity: int = 1024) -> LearnerState:
    """Empty memories and association table."""
    return LearnerState(places=memory.init(place_capacity, place_dim),
                        actions=memory.init(action_capacity, action_dim),
                        assoc=assoc_lib.init(assoc_capacity))


def _learn_places(params: memory.Params, places: memory.MemoryState, table: assoc_lib.AssocState,
                  windows: Array):
    """The image memory learns every window of one image [K, D]; then the associations
    are re-pointed once, given every slot deleted on the way (a slot freed by one step and
    reused by the next counts as deleted), which costs one O(C²D) search per image, not
    per window."""
    def body(carry, x):
        mem, died = carry
        new, _ = memory.step(params, mem, x)
        return (new, died | (mem.alive & ~new.alive)), None

    (after, died), _ = jax.lax.scan(body, (places, places.alive & False), windows)  # batched like places
    table = assoc_lib.repoint_places(table, assoc_lib.repoint_map(places, after, died))
    return after, table


def learn_image(params: LearnerParams, state: LearnerState, windows: Array) -> LearnerState:
    """The image memory learns one image's windows [K, D] (e.g. the first image of a run)."""
    places, table = _learn_places(params.places, state.places, state.assoc, jnp.atleast_2d(windows))
    return LearnerState(places=places, actions=state.actions, assoc=table)


def observe_next(params: LearnerParams, state: LearnerState, before: Array, action: Array,
                 after_windows: Array, after: Array, unit: str = "cluster") -> tuple[LearnerState, assoc_lib.LearnInfo]:
    """One move of a run in which every image is learned once, when it is taken (Fig. 3):
    the action, then the new image's windows [K, D]; then the association from the
    previous image's feature `before` [D] to the new image's feature `after` [D] (the
    centre windows, Sec. 5.2), both resolved in the memory as it is now. `unit` is the
    grain of places that tells associations apart: "cluster" (the paper) or "node"."""
    actions, _ = memory.step(params.actions, state.actions, action)
    table = assoc_lib.repoint_actions(state.assoc, assoc_lib.repoint_map(state.actions, actions))
    places, table = _learn_places(params.places, state.places, table, jnp.atleast_2d(after_windows))
    q = memory.predict(places, before)[0]
    a = memory.predict(actions, action)[0]
    f = memory.predict(places, after)[0]
    table, info = assoc_lib.learn(params.assoc, table, q, a, f, memory.place_labels(places, unit), memory.clusters(actions))
    return LearnerState(places=places, actions=actions, assoc=table), info


def observe_move(params: LearnerParams, state: LearnerState, before: Array, action: Array,
                 after: Array) -> tuple[LearnerState, assoc_lib.LearnInfo]:
    """Learn one move (Fig. 3): image before, action, image after, then the association.

    `before` and `after` are one feature [D] or several windows of one image [K, D]
    (Sec. 5.2 trains on 20 sub-images per image); all windows are learned, and the first
    one (the centre window) stands for the image in the association.
    """
    before, after = jnp.atleast_2d(before), jnp.atleast_2d(after)
    places, table = _learn_places(params.places, state.places, state.assoc, before)
    actions, _ = memory.step(params.actions, state.actions, action)
    table = assoc_lib.repoint_actions(table, assoc_lib.repoint_map(state.actions, actions))
    places, table = _learn_places(params.places, places, table, after)

    q = memory.predict(places, before[0])[0]
    a = memory.predict(actions, action)[0]
    f = memory.predict(places, after[0])[0]
    table, info = assoc_lib.learn(params.assoc, table, q, a, f, memory.clusters(places), memory.clusters(actions))
    return LearnerState(places=places, actions=actions, assoc=table), info


def observe_trajectory(params: LearnerParams, state: LearnerState, before: Array, actions: Array,
                       after: Array) -> tuple[LearnerState, assoc_lib.LearnInfo]:
    """`observe_move` scanned over T moves: before [T, D], actions [T, A], after [T, D]."""
    def body(s, move):
        return observe_move(params, s, *move)
    return jax.lax.scan(body, state, (before, actions, after))


def build_map(params: LearnerParams, state: LearnerState, cost_of_support: Any = None,
              unit: str = "cluster") -> graph.Map:
    """The topological map of what has been learned so far (Sec. 4.3.1), over clusters
    (the paper) or over nodes (`unit="node"`)."""
    return graph.build_map(params.assoc, state.assoc, state.places, state.actions, cost_of_support,
                           memory.place_labels(state.places, unit))
