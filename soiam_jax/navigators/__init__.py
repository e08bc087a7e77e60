"""Navigators behind one interface (`base.Navigator`), found by name in `registry`.

- `PaperNavigator`: the paper's rule (Sec. 4.3.2), `nav.navigator="paper"`, settings `Config.paper`.
- `RepeatNavigator`: teach and repeat over the exploration's views, `nav.navigator="repeat"`,
  settings `Config.repeat`.
- `RandomWalkBaseline`: exploration's walk with an oracle stop, the comparison of every table.
- `perception.oracle_view`: perfect place recognition, an ablation (`nav.perception="oracle"`).

`registry.register(name, NavigatorSpec(...))` adds a navigator; `make` builds the configured one.
"""

from __future__ import annotations

from soiam_jax.navigators import registry, repeat
from soiam_jax.navigators.base import (
    OUTCOMES,
    Decision,
    Goals,
    Knowledge,
    Learned,
    Navigator,
    pytree_dataclass,
)
from soiam_jax.navigators.paper import PaperNavigator, as_penalty
from soiam_jax.navigators.random_walk import RandomWalkBaseline
from soiam_jax.navigators.registry import NavigatorSpec
from soiam_jax.navigators.repeat import RepeatNavigator

__all__ = ["OUTCOMES", "Decision", "Goals", "Knowledge", "Learned", "Navigator", "NavigatorSpec", "PaperNavigator",
           "RandomWalkBaseline", "RepeatNavigator", "as_penalty", "make", "pytree_dataclass", "registry", "repeat"]


def make(config, knowledge, goal_mask) -> Navigator:
    """The navigator `config.nav.navigator` (a `Config`) over what its setup built
    (`NavigatorSpec.setup`: the paper's `Knowledge`, the repeat navigator's view map), to the
    goal `goal_mask`: memory places [C] for the paper's, views [N] for "repeat"."""
    return registry.get(config.nav.navigator).make(config, knowledge, goal_mask)
