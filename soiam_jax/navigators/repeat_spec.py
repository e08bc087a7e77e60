"""The repeat navigator in an experiment: its view map, goals as views, and settings.

It reads the exploration's own views (`viewmap.ViewMap`, built under `Config.repeat`, a
`config.RepeatConfig`), not the memory. A goal image names its nearest views
(`repeat.goal_views`), or with `repeat.goal_unique` the nearest end of a guide's leg when
no other leg's end matches nearly as well (`repeat.unique_goal_views`; with
`repeat.goal_facing`, of the ends' views facing the way the guide left the robot); a word bound by
visit the views where the guide named its place, else the views nearest to the views
shown with it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from soiam_jax.navigators import belief, repeat, viewmap
from soiam_jax.navigators.base import Goals, Learned, task_budget
from soiam_jax.navigators.repeat import RepeatNavigator

Array = jax.Array


def setup(config, learned: Learned) -> viewmap.ViewMap:
    """The view map of the exploration (`view_map`); the views are raw pixels."""
    if config.memory.features != "raw":
        raise ValueError("the repeat navigator matches raw views: it needs memory.features='raw'")
    return view_map(config, learned.trace)


def view_map(config, trace) -> viewmap.ViewMap:
    """The view map of an exploration `trace` under `config.repeat` (its pieces: shift
    matching, smoothing, mean removal, spots, links, reverse moves; `config.docked`)."""
    r = config.repeat
    return viewmap.build(trace.strips, trace.move_from, trace.actions, links=r.links, max_shift=r.max_shift,
                         blur=r.view_blur, reverse=r.reverse, remove_mean=r.remove_mean,
                         link_turns=r.link_turns, spots=r.spots, docked=config.docked,
                         join_starts=r.join_starts)


def goals(config, view_map: viewmap.ViewMap, learned: Learned, tasks: Goals) -> Array:
    """[T, N] bool: each task's goal as views of the view map (module doc)."""
    r = config.repeat

    def nearest(windows, prefer=None):  # [B, 576] -> [N] bool, the views nearest to any finite window
        return jnp.any(jax.vmap(lambda w: repeat.goal_views(view_map, w, r.max_shift, ratio=r.goal_ratio,
                                                            accept=r.goal_accept, blur=r.view_blur, prefer=prefer,
                                                            prefer_factor=r.goal_stops))(windows),
                       axis=0)

    place = tasks.place
    train = jax.vmap(lambda k: nearest(learned.trace.windows[k][None]))(tasks.index)
    if config.nav.goal_by == "image":
        trace = learned.trace
        n = trace.strips.shape[0]
        if r.goal_unique > 0:  # the nearest leg end, told apart from every other leg's
            facing = r.goal_facing if r.goal_facing > 0 else float("inf")  # the ends' views facing the way the guide left the robot
            leg, ends = viewmap.legs(trace.move_from, n), viewmap.leg_end_spots(trace.move_from, trace.actions, n, facing)
            by_place = jax.vmap(lambda i: repeat.unique_goal_views(
                view_map, tasks.at_site[i], leg, ends, r.goal_unique, r.max_shift, ratio=r.goal_ratio,
                accept=r.goal_accept, blur=r.view_blur))(place)
        else:
            stops = None
            if r.goal_stops and r.goal_named and trace.named is not None:  # where the guide named a place
                stops = trace.named >= 0
            elif r.goal_stops:
                stops = viewmap.leg_end_spots(trace.move_from, trace.actions, n)
            by_place = jax.vmap(lambda i: nearest(tasks.at_site[i][None], stops))(place)
    else:
        shown = jax.vmap(lambda i: nearest(tasks.shown[i]))(place)
        visited = tasks.named[place] if config.nav.word_binding == "visit" else jnp.zeros_like(shown)
        by_place = jnp.where(jnp.any(visited, axis=1, keepdims=True), visited, shown)
    masks = jnp.where(tasks.is_train[:, None], train, by_place)
    if r.goal_spot:  # the place, not the heading: the views the recorded turns on the goal's spot lead from
        masks = jax.vmap(lambda g: repeat.goal_spot(view_map, g))(masks)
    return masks


def make(config, view_map: viewmap.ViewMap, goal_mask: Array) -> RepeatNavigator:
    """Teach and repeat over `view_map` to the goal views `goal_mask` [N]."""
    r = config.repeat
    return RepeatNavigator(view_map=view_map, goal=goal_mask, max_moves=config.nav.moves,
                           max_shift=r.max_shift, candidate_ratio=r.candidate_ratio,
                           track_ratio=r.track_ratio, failure_penalty=r.failure_penalty, blur=r.view_blur,
                           recognise=r.recognise, link_heading=r.link_heading, home_search=r.home_search,
                           distinctive=r.distinctive, sure_arrival=r.sure_arrival,
                           sequence=r.sequence, heading_gate=r.heading_gate,
                           confirm_start=r.confirm_start, arrive_tracked=r.arrive_tracked,
                           track_absolute=r.track_absolute, goal_sweep=r.goal_sweep, arrive_entered=r.arrive_entered,
                           approach=r.approach, approach_drives=r.approach_drives,
                           belief=belief_model(r) if r.belief else None, belief_ratio=r.belief_ratio, belief_cost=r.belief_cost, belief_arrive=r.belief_arrive, belief_arrive_spot=r.belief_arrive_spot, belief_reach=r.belief_reach,
                           verify_arrival=r.verify_arrival, verify_once=r.verify_once,
                           min_correction=float(repeat.RAD_PER_PX * 0.75) if r.correct_heading else float("inf"),
                           budget=task_budget(config.nav.moves, config.nav.moves_fit, view_map.leg_moves))


def belief_model(r) -> belief.BeliefModel:
    """The belief filter's settings from `config.repeat`."""
    return belief.BeliefModel(temperature=r.belief_temperature, drive_sigma=r.belief_drive_sigma,
                              turn_sigma=r.belief_turn_sigma, unmodelled=r.belief_unmodelled, floor=r.belief_floor,
                              outlier=r.belief_outlier, random=r.belief_random)
