"""Navigators behind one interface (`base.Navigator`), built from a config by `make`.

- `PaperNavigator`: the paper's rule (Sec. 4.3.2), `nav.navigator="paper"`.
- `RepeatNavigator`: teach and repeat over the exploration's views, `nav.navigator="repeat"`.
- `RandomWalkBaseline`: exploration's walk with an oracle stop, the comparison of every table.
- `perception.oracle_view`: perfect place recognition, an ablation (`nav.perception="oracle"`).
"""

from __future__ import annotations

from soiam_jax.config import NavConfig
from soiam_jax.navigators import repeat
from soiam_jax.navigators.base import (
    OUTCOMES,
    Decision,
    Knowledge,
    Navigator,
    pytree_dataclass,
)
from soiam_jax.navigators.paper import PaperNavigator, as_penalty
from soiam_jax.navigators.random_walk import RandomWalkBaseline
from soiam_jax.navigators.repeat import RepeatNavigator

__all__ = ["OUTCOMES", "Decision", "Knowledge", "Navigator", "PaperNavigator", "RandomWalkBaseline", "RepeatNavigator", "make",
           "pytree_dataclass"]


def make(nav: NavConfig, knowledge: Knowledge, goal_mask) -> Navigator:
    """The navigator `nav.navigator` over what the robot learned, to the goal `goal_mask`:
    memory places [C] for the paper's, views [N] of `knowledge.view_map` for "repeat"."""
    if nav.navigator == "paper":
        return PaperNavigator(knowledge=knowledge, goal_mask=goal_mask, sigma=nav.sigma,
                              penalty=as_penalty(nav.failure_penalty), max_moves=nav.moves,
                              hypotheses=int(nav.hypotheses))
    if nav.navigator == "repeat":
        return RepeatNavigator(view_map=knowledge.view_map, goal=goal_mask, max_moves=nav.moves,
                               max_shift=nav.max_shift, candidate_ratio=nav.candidate_ratio,
                               track_ratio=nav.track_ratio, failure_penalty=nav.repeat_penalty, blur=nav.view_blur,
                               recognise=nav.recognise, link_heading=nav.link_heading, home_search=nav.home_search,
                               distinctive=nav.distinctive, sure_arrival=nav.sure_arrival,
                               sequence=nav.sequence, heading_gate=nav.heading_gate,
                               confirm_start=nav.confirm_start, arrive_tracked=nav.arrive_tracked, track_absolute=nav.track_absolute,
                               min_correction=float(repeat.RAD_PER_PX * 0.75) if nav.correct_heading else float("inf"))
    raise ValueError(f"unknown navigator {nav.navigator!r}")
