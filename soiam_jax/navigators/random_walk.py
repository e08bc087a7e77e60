"""The random-walk baseline (Sec. 5.6's comparison): exploration's walk with an oracle stop.

It walks as exploration did (`walk`: "uniform" random wheel speeds, or "wander",
`policies.wander_action`) with the navigator's move budget, and stops the moment its true
position is within `radius` of the goal -- generous to the baseline, which knows nothing.
It is not a navigator (it reads the true pose), so it has its own small interface, used by
`navigate.run` beside the navigator in the same physics batch.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from soiam_jax.navigators.base import pytree_dataclass
from soiam_jax.world import policies

Array = jax.Array
WALKS = ("uniform", "wander")


@pytree_dataclass(static=("radius", "max_moves", "walk", "wander_steer", "action_seconds"))
class RandomWalkBaseline:
    """The baseline to goal position `target` (x, y); carry is (done, blocked)."""

    target: Array
    radius: float
    max_moves: int
    walk: str = "uniform"
    wander_steer: float = 0.3
    action_seconds: float = 0.5

    def __post_init__(self):
        if self.walk not in WALKS:
            raise ValueError(f"walk must be 'uniform' or 'wander', got {self.walk!r}")

    def init(self):
        return jnp.bool_(False), jnp.bool_(False)

    def act(self, carry, pose: Array, key: Array, index: Array):
        """(carry, action, stop): stop once within `radius` of the target or out of moves."""
        done, blocked = carry
        done = done | (jnp.linalg.norm(pose[:2] - self.target) <= self.radius)
        stop = done | (index >= self.max_moves)  # the navigator's move budget
        if self.walk == "wander":
            walked = policies.wander_action(key, blocked, self.wander_steer)
        else:
            walked = jax.random.uniform(key, (2,), minval=-1.0, maxval=1.0)
        return (done, blocked), jnp.where(stop, 0.0, walked), stop

    def moved(self, carry, before: Array, after: Array, action: Array):
        """The carry after the move from pose `before` to `after` (the wander's bump sense)."""
        done, blocked = carry
        if self.walk == "wander":
            blocked = policies.bumped(before, after, action, self.action_seconds)
        return done, blocked

    def success(self, carry, final: Array) -> Array:
        return carry[0] | (jnp.linalg.norm(final[:2] - self.target) <= self.radius)
