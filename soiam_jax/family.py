"""Many arenas of the procedural family in one compiled program: `vmap` over worlds and seeds.

Arenas with as many places share one structure (`soiam_jax.world.procedural`): their MJX
models, cameras, sites and routes differ only in array values, so a batch of them stacks
into one `env.World` whose leaves gain a leading axis (the way MJX domain randomisation
batches model fields per world) and one program runs them all. The number of places
cannot vary inside a program (it sets the tasks, the guide's legs and every array over
places), so arenas are bucketed by it (`buckets`). Budgets are one per program: the
largest any arena of the bucket needs (`config`).
"""

from __future__ import annotations

import collections

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax import experiment, splits
from soiam_jax.config import Config
from soiam_jax.world import env, procedural

__all__ = ["scene", "buckets", "config", "stack", "stages", "final_views"]


def scene(split: str, index: int) -> str:
    """The scene name of the split's `index`-th procedural arena."""
    splits.get(split).arena_key(index)  # an index outside the split is refused here
    return f"procedural:{split}:{index}"


def buckets(split: str, indices) -> dict[int, list[int]]:
    """{places: [arena index, ...]}: the split's arenas `indices` grouped by their number of
    places (one compiled program each), in index order."""
    out = collections.defaultdict(list)
    for i in indices:
        out[len(procedural.sample(splits.get(split).arena_key(int(i))).places)].append(int(i))
    return dict(sorted(out.items()))


def config(protocol, scenes: list[str], mode: str = "full", overrides=()) -> Config:
    """The protocol's config for a batch of arenas of one structure: each arena's fitted
    budgets (`protocols.base.fit_budgets`), the largest of them set for all (what the user
    set stays as set). `world.scene` is the first arena's: programs are keyed without it
    (`experiment.program_ident`)."""
    overrides = list(overrides)
    fitted = [protocol.config(mode, [f"world.scene={s}"] + overrides) for s in scenes]
    legs = max(c.explore.guide_leg_moves for c in fitted)
    moves = max(c.nav.moves for c in fitted)
    chosen = {o.partition("=")[0].strip() for o in overrides}
    budgets = [f"explore.guide_leg_moves={legs}"] * ("explore.guide_leg_moves" not in chosen) \
        + [f"nav.moves={moves}"] * ("nav.moves" not in chosen)
    return protocol.config(mode, [f"world.scene={scenes[0]}"] + budgets + overrides)


def stack(worlds: list[env.World]) -> env.World:
    """One world whose leaves have a leading axis over `worlds` (arenas of one structure);
    ValueError naming the first arena whose structure differs."""
    first = jax.tree_util.tree_structure(worlds[0])
    for i, w in enumerate(worlds[1:], 1):
        if jax.tree_util.tree_structure(w) != first:
            raise ValueError(f"arena {i} of the batch has another structure than arena 0 (places, geoms or "
                             "settings differ): bucket arenas by their number of places (`family.buckets`)")
    return jax.tree.map(lambda *leaves: jnp.stack([jnp.asarray(a) for a in leaves]), *worlds)


def stages(config: Config):
    """`experiment.seed_stages` over a batch of (arena, seed) pairs: `explore(worlds, keys)`
    and `evaluate(worlds, keys, state, trace)`, `worlds` a stacked world (`stack`) with one
    arena per key (raw key data [B, 2])."""
    def explore_batch(worlds, keys):
        return jax.vmap(lambda w, k: experiment.explore_seed(w, config, jax.random.wrap_key_data(k)))(worlds, keys)

    def evaluate_batch(worlds, keys, state, trace):
        def one(w, k, st, tr):
            out = experiment.evaluate(w, config, jax.random.split(jax.random.wrap_key_data(k))[1], st, tr)
            return out["metrics"]
        return jax.vmap(one)(worlds, keys, state, trace)

    return jax.jit(explore_batch), jax.jit(evaluate_batch)


def final_views(config: Config):
    """`final(worlds, keys, state, trace) -> (last [B, T, H, W], goal [B, T, H, W], pose [B, T, 3])`:
    every task's last camera image and the image at its goal place's site (as `stages`'
    evaluation navigates them), and where the robot ended: the failure gallery's pictures."""
    def final_batch(worlds, keys, state, trace):
        def one(w, k, st, tr):
            k = jax.random.split(jax.random.wrap_key_data(k))[1]
            episodes = experiment.evaluate(w, config, k, st, tr)["episodes"]
            take = jax.vmap(lambda a, m: a[m])
            goal_index = jnp.asarray([g[1] for _, g in config.tasks_for(w)], jnp.int32)
            sites = w.sites[jnp.minimum(goal_index, len(w.words) - 1)]
            seen = experiment.navigation_world(w, config)
            goal = jax.vmap(lambda pose: env.observe(seen, env.reset_at(seen, k, pose), k))(sites)
            return take(episodes.images, episodes.moves), goal, take(episodes.poses, episodes.moves)
        return jax.vmap(one)(worlds, keys, state, trace)

    return jax.jit(final_batch)


def pairs(arenas: int, seeds: int) -> tuple[np.ndarray, np.ndarray]:
    """(arena slot [A·S], seed index [A·S]): every arena with each of `seeds` seeds, arena-major."""
    return np.repeat(np.arange(arenas), seeds), np.tile(np.arange(seeds), arenas)
