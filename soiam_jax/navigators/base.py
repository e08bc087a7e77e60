"""The interface every navigator implements, and the record it leaves (paper Sec. 4.3.2, Fig. 4).

A navigator is a pytree (its arrays are leaves, its settings static) with three pure methods:

    carry = nav.init(key)                       # before the first image
    carry, decision = nav.decide(carry, image)  # after each camera image [H, W]
    summary = nav.summary(carry)                # outcome, moves, replans, first plan

`decide` reads only the image and the navigator's own memories (what exploration learned:
`Knowledge`, or what its setup built from `Learned`), never the simulator's pose; its goal
comes from the tasks' `Goals` (`navigators.registry`). `navigate.run` drives any navigator in the
simulator in one `lax.scan`; pieces (perception, filters, execution) compose by wrapping.
"""

from __future__ import annotations

import dataclasses
import typing

import jax
import jax.numpy as jnp

from soiam_jax import graph, memory

Array = jax.Array

RUNNING, REACHED, NO_PATH, LOST, OUT_OF_MOVES = 0, 1, 2, 3, 4
OUTCOMES = ("running", "reached", "no_path", "lost", "out_of_moves")


def pytree_dataclass(static: tuple[str, ...] = ()):
    """A frozen dataclass registered as a pytree: fields named in `static` are metadata
    (hashable settings, part of the compiled program), the others leaves."""
    def wrap(cls):
        cls = dataclasses.dataclass(frozen=True)(cls)
        names = [f.name for f in dataclasses.fields(cls)]
        return jax.tree_util.register_dataclass(cls, data_fields=[n for n in names if n not in static],
                                                meta_fields=list(static))
    return wrap


@pytree_dataclass()
class Knowledge:
    """Everything a navigator may read: what the robot learned while exploring."""

    places: memory.MemoryState  # the image memory layer
    labels: Array  # [C] int32 the map place of every memory node (`memory.place_labels`)
    the_map: graph.Map  # the topological map (Sec. 4.3.1)
    among: Array | None  # [C] bool nodes localization may pick (`localize.on_map`), None: all
    encoder: dict | None  # the learned input layer, None for raw pixel windows
    leg_moves: Array | None = None  # int32 the longest leg's recorded moves (`recorded_leg_moves`)


def recorded_leg_moves(move_from: Array, actions: Array, n_views: int) -> Array:
    """int32: the moves of the exploration's longest leg up to its last move that drove or
    turned (a guide that stopped the robot at its place ended the leg's record there). A leg
    begins at a view no move reaches; move t leads from view `move_from[t]` by `actions[t]`.
    The robot's own record: no pose or site enters it."""
    reached = jnp.zeros(n_views, bool).at[move_from + 1].set(True)
    idx = jnp.arange(n_views)
    step = idx - jax.lax.cummax(jnp.where(~reached, idx, 0))  # each view's place in its leg
    moving = jnp.any(actions != 0, axis=-1)
    return jnp.max(jnp.where(moving, step[move_from] + 1, 0)).astype(jnp.int32)


def task_budget(max_moves: int, fit: bool, leg_moves: Array | None) -> Array:
    """int32 the moves one task may take: `max_moves`, or with `fit` (`nav.moves_fit`) a
    quarter more than the longest recorded leg with a tenth and 2 to spare (the guide's own
    margins, `world.routes.budgets`), at most `max_moves`."""
    if not fit or leg_moves is None:
        return jnp.int32(max_moves)
    leg = jnp.ceil(1.1 * leg_moves.astype(jnp.float32)) + 2
    return jnp.minimum(jnp.ceil(1.25 * leg), max_moves).astype(jnp.int32)


@pytree_dataclass()
class Learned:
    """What exploration left, from which a navigator sets itself up (`NavigatorSpec.setup`)."""

    state: typing.Any  # the memories (`learner.LearnerState`)
    trace: typing.Any  # the exploration's images, poses and moves (`experiment.Trace`)
    the_map: graph.Map  # the memory's topological map (Sec. 4.3.1)
    labels: Array  # [C] int32 the map place of every memory node (`memory.place_labels`)
    among: Array | None  # [C] bool nodes localization may pick (`localize.on_map`), None: all

    def knowledge(self) -> Knowledge:
        """The memory as the paper's navigator reads it."""
        return Knowledge(places=self.state.places, labels=self.labels, the_map=self.the_map, among=self.among,
                         encoder=self.trace.encoder,
                         leg_moves=recorded_leg_moves(self.trace.move_from, self.trace.actions, self.trace.poses.shape[0]))


@pytree_dataclass()
class Goals:
    """The tasks' goals as the evaluation gives them (`NavigatorSpec.goals` turns them into
    each navigator's goal masks). T tasks, P places of the world."""

    is_train: Array  # [T] bool: the goal is a training image (else a place of the world)
    index: Array  # [T] int32 that image's index in the trace, or the place's
    cluster: Array  # [T] int32 the goal's memory place (-1: off the memory's map)
    place_sets: Array  # [P, C] bool every memory place a place's word names (`experiment.goal_places`)
    named: Array  # [P, N] bool the exploration images at which the guide named each place
    at_site: Array  # [P, D] the view at each place's site (the goal image of a place)
    shown: Array  # [P, B, D] views of each place shown with its word

    @property
    def place(self) -> Array:
        """[T] int32 the goal's place (a training image's index clipped to the places)."""
        return jnp.minimum(self.index, self.at_site.shape[0] - 1)


@pytree_dataclass()
class Decision:
    """One move's decision: the action, whether to move at all, and what the robot believed."""

    action: Array  # [2] wheel speeds (0 once the run has ended)
    go: Array  # bool: execute the action (False once the run has ended)
    believed: Array  # int32 the place the robot believes it is at (-1 off the map)
    expected: Array  # int32 the place its plan expected there (-1 none)


class Navigator(typing.Protocol):
    """What `navigate.run` needs of a navigator (module doc)."""

    max_moves: int

    def init(self, key: Array) -> typing.Any: ...

    def decide(self, carry: typing.Any, image: Array) -> tuple[typing.Any, Decision]: ...

    def summary(self, carry: typing.Any) -> dict: ...
