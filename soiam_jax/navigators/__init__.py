"""Navigators behind one interface (`base.Navigator`), built from a config by `make`.

- `PaperNavigator`: the paper's rule (Sec. 4.3.2), `nav.navigator="paper"`.
- `RandomWalkBaseline`: exploration's walk with an oracle stop, the comparison of every table.
- `perception.oracle_view`: perfect place recognition, an ablation (`nav.perception="oracle"`).
"""

from __future__ import annotations

from soiam_jax.config import NavConfig
from soiam_jax.navigators.base import OUTCOMES, Decision, Knowledge, Navigator, pytree_dataclass
from soiam_jax.navigators.paper import PaperNavigator, as_penalty
from soiam_jax.navigators.random_walk import RandomWalkBaseline

__all__ = ["OUTCOMES", "Decision", "Knowledge", "Navigator", "PaperNavigator", "RandomWalkBaseline", "make",
           "pytree_dataclass"]


def make(nav: NavConfig, knowledge: Knowledge, goal_mask) -> Navigator:
    """The navigator `nav.navigator` over what the robot learned, to the goal places `goal_mask`."""
    if nav.navigator == "paper":
        return PaperNavigator(knowledge=knowledge, goal_mask=goal_mask, sigma=nav.sigma,
                              penalty=as_penalty(nav.failure_penalty), max_moves=nav.moves,
                              hypotheses=int(nav.hypotheses))
    raise ValueError(f"unknown navigator {nav.navigator!r}")
