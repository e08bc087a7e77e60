"""The paper's navigator in an experiment (Sec. 4.3.2, 5.5): its knowledge, goals and settings.

It reads the memory as the robot learned it (`base.Knowledge`). A goal is a set of memory
places: a goal image's nearest node and, with `nav.goal_hypotheses` > 1, its k nearest
nodes; a word every place it is bound to (`experiment.goal_places`). A goal place off the
memory's map ends the task LOST before the robot moves. Its own settings are
`Config.paper` (`config.PaperConfig`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from soiam_jax import localize
from soiam_jax.navigators.base import LOST, Goals, Knowledge, Learned, task_budget
from soiam_jax.navigators.paper import PaperNavigator, as_penalty

Array = jax.Array


def setup(config, learned: Learned) -> Knowledge:
    """The memory, its map and the input layer, as the navigator reads them."""
    return learned.knowledge()


def goals(config, knowledge: Knowledge, learned: Learned, tasks: Goals) -> Array:
    """[T, C] bool: each task's goal as memory places. A goal image (a training image or the
    view at the site) names its k nearest nodes' places and its own; a word every place it
    names."""
    k = knowledge
    goal_image = jnp.where(tasks.is_train[:, None], learned.trace.centre[tasks.index], tasks.at_site[tasks.place])
    near_goal = jax.vmap(lambda x: localize.candidates(k.places, x, config.nav.sigma, k.labels,
                                                       config.nav.goal_hypotheses, k.among))(goal_image)
    one_goal = jnp.arange(k.places.capacity)[None, :] == tasks.cluster[:, None]
    by_image = tasks.is_train | (config.nav.goal_by == "image")
    named = tasks.place_sets[tasks.place] | one_goal  # a word names all its places
    return jnp.where(by_image[:, None], near_goal | one_goal, named)


def make(config, knowledge: Knowledge, goal_mask: Array) -> PaperNavigator:
    """The paper's rule to the goal places `goal_mask` [C]."""
    return PaperNavigator(knowledge=knowledge, goal_mask=goal_mask, sigma=config.nav.sigma,
                          penalty=as_penalty(config.paper.failure_penalty), max_moves=config.nav.moves,
                          hypotheses=int(config.paper.hypotheses),
                          budget=task_budget(config.nav.moves, config.nav.moves_fit, knowledge.leg_moves))


def finish(config, episode, goal_cluster: Array):
    """A goal place off the memory's map: the robot was lost before it started."""
    return dataclasses.replace(episode, outcome=jnp.where(goal_cluster < 0, LOST, episode.outcome))
