"""A belief over the view map's views, carried from move to move (a histogram filter).

Re-localizing on every view within a ratio of the best match lets one look-alike move the
robot across the room. The belief instead keeps the evidence of earlier moves: after a
move, the probability at each view flows along the recorded moves from it, weighted by how
closely each recorded action resembles the move the robot made (the motion model: the
exploration's own record, the paper's place ∧ action → place association, Sec. 4.2); then
the image reweighs every view by its match, exp(-(d - best) / (temperature · scale)) (the
observation model, in units of the view map's scale so that it carries across arenas). A
look-alike elsewhere must explain a run of images and moves, not one image.
(The discrete Bayes filter of Thrun, Burgard and Fox, Probabilistic Robotics, ch. 4;
RatSLAM's pose cells do the same over a grid.) It reads the camera and the view map only.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from soiam_jax.navigators import viewmap
from soiam_jax.navigators.base import pytree_dataclass
from soiam_jax.navigators.viewmap import ViewMap

Array = jax.Array


@pytree_dataclass()
class BeliefModel:
    """The filter's settings (`config.RepeatConfig.belief_*`)."""

    temperature: float = 0.1  # observation: a view d × scale worse than the best is exp(-d / temperature) as likely
    drive_sigma: float = 0.2  # motion: a recorded move is followed as far as its mean wheel speed is within this
    turn_sigma: float = 0.2  # ... and its turn within this (rad)
    unmodelled: float = 0.05  # motion: weight of staying at a view whatever the move (slip, a blocked wheel)
    floor: float = 1e-3  # a share of the belief spread evenly over all views after each move (recovery)
    outlier: float = float("inf")  # × scale: an image this far from a view says no more against it than this
    random: float = 0.0  # the share of images that say nothing of where the robot is (slip, a close-up seen a few cm off)


def uniform(n: int) -> Array:
    """[N] the belief before the first image: every view as likely."""
    return jnp.full(n, 1.0 / n, jnp.float32)


def resemblance(model: BeliefModel, action: Array, recorded: Array) -> Array:
    """[...] how closely wheel commands `recorded` [..., 2] resemble `action` [2]: a
    Gaussian in their mean speed and their turn (`viewmap.action_turn`)."""
    forward = (recorded[..., 0] + recorded[..., 1]) / 2 - (action[0] + action[1]) / 2
    turn = jnp.angle(jnp.exp(1j * (viewmap.action_turn(recorded) - viewmap.action_turn(action))))
    return jnp.exp(-0.5 * ((forward / model.drive_sigma) ** 2 + (turn / model.turn_sigma) ** 2))


def predict(model: BeliefModel, view_map: ViewMap, belief: Array, action: Array) -> Array:
    """[N] the belief after the move `action` [2]: first shared over the links (a link
    joins two views of one place, passed without a move, as the plans pass them: each view
    takes the largest share of the views linked to it), then moved along every recorded
    move (an edge with an action) as far as its action resembles the one made, or kept where
    it was (a turn within the views' shift tolerance; `unmodelled`). Not normalized: a view
    whose record explains the move keeps more of its share than one whose record does not."""
    cost, driven = view_map.the_map.cost, view_map.the_map.assoc_index >= 0
    n = belief.shape[0]
    link = jnp.isfinite(cost) & ~driven & ~jnp.eye(n, dtype=bool)
    spread = belief
    for _ in range(2):  # two links at most (a still view, then a loop closure); a view keeps the best share
        spread = jnp.maximum(spread, jnp.max(jnp.where(link, spread[:, None], 0.0), axis=0))
    weight = jnp.where(driven, resemblance(model, action, view_map.the_map.action), 0.0)
    weight = weight / jnp.maximum(1.0, jnp.sum(weight, axis=1, keepdims=True))  # a view explains a move once
    stay = resemblance(model, action, jnp.zeros(2)) + model.unmodelled
    return spread @ weight + stay * spread


def observe(model: BeliefModel, prior: Array, distance: Array, scale: Array) -> Array:
    """[N] the normalized belief after an image whose best aligned distance to each view
    is `distance` [N]: the prior, a `floor` of it spread evenly, times the image's likelihood.
    A view matched worse than `outlier` × scale counts as matched at that distance (a view the
    robot stands at but sees a few centimetres or degrees off is no less likely than an
    unrelated one). `random` adds a uniform part to the likelihood (the random measurements
    of a sensor model, Probabilistic Robotics §6.3): an image that fits some view far better
    than the one the robot is at weighs against the latter at most 1/`random` times, so the
    record of the moves carries the belief through a few images that match nothing."""
    prior = prior / jnp.maximum(jnp.sum(prior), 1e-30)
    prior = (1 - model.floor) * prior + model.floor / prior.shape[0]
    distance = jnp.minimum(distance, model.outlier * scale)
    likelihood = jnp.exp(-(distance - jnp.min(distance)) / (model.temperature * scale)) + model.random
    posterior = prior * likelihood
    return posterior / jnp.maximum(jnp.sum(posterior), 1e-30)
