"""Navigators by name: each a `NavigatorSpec` that says how an experiment sets it up.

    spec = registry.get(config.nav.navigator)
    knowledge = spec.setup(config, learned)               # what it builds from exploration
    masks = spec.goals(config, knowledge, learned, tasks)  # [T, N] its goals for the tasks
    navigator = spec.make(config, knowledge, masks[t])     # one task's `base.Navigator`
    episode = spec.finish(config, episode, tasks.cluster[t])

`experiment.evaluate` calls only these, so a navigator is added by registering it (as
brax, gymnax and MuJoCo Playground register environments), with its settings in a config
group of its own (`spec.group`, a field of `Config` listed in `config.GROUPS`) or none.
"paper" (Sec. 4.3.2) and "repeat" (teach and repeat) are registered here; the random-walk baseline is the comparison of every task,
not a navigator.
"""

from __future__ import annotations

import dataclasses
import typing

from soiam_jax.config import GROUPS, PaperConfig, RepeatConfig
from soiam_jax.navigators import paper_spec, repeat_spec

__all__ = ["NavigatorSpec", "register", "get", "names"]


@dataclasses.dataclass(frozen=True)
class NavigatorSpec:
    """How one navigator is configured, set up, given its goals and made (module doc).

    `setup(config, learned) -> knowledge`, `goals(config, knowledge, learned, tasks) -> [T, N]
    bool`, `make(config, knowledge, goal_mask) -> Navigator` and `finish(config, episode,
    goal_cluster) -> Episode` are pure (traced inside the experiment's program); `learned` is
    a `base.Learned`, `tasks` the tasks' goals (`base.Goals`), `goal_cluster` the task's
    goal memory place (-1: off the memory's map)."""

    setup: typing.Callable
    goals: typing.Callable
    make: typing.Callable
    finish: typing.Callable | None = None  # per-episode post-processing; None: the episode as run
    group: str | None = None  # its config group (`Config.<group>`), None: no settings of its own
    settings: type | None = None  # that group's dataclass


_SPECS: dict[str, NavigatorSpec] = {}


def register(name: str, spec: NavigatorSpec) -> None:
    """Make `spec` the navigator `name` (`nav.navigator=name`); registering a name again replaces it."""
    if not isinstance(spec, NavigatorSpec):
        raise TypeError(f"navigator {name!r}: expected a NavigatorSpec, got {type(spec).__name__}")
    if spec.group is not None and GROUPS.get(spec.group) is not spec.settings:
        raise ValueError(f"navigator {name!r}: its settings must be the config group {spec.group!r} "
                         f"(config.GROUPS: {', '.join(GROUPS)})")
    _SPECS[name] = spec


def get(name: str) -> NavigatorSpec:
    """The navigator registered as `name`; ValueError listing the known ones."""
    if name not in _SPECS:
        raise ValueError(f"unknown navigator {name!r}; navigators: {', '.join(names())}")
    return _SPECS[name]


def names() -> tuple[str, ...]:
    """Every registered navigator's name, in registration order."""
    return tuple(_SPECS)


register("paper", NavigatorSpec(setup=paper_spec.setup, goals=paper_spec.goals, make=paper_spec.make,
                                 finish=paper_spec.finish, group="paper", settings=PaperConfig))
register("repeat", NavigatorSpec(setup=repeat_spec.setup, goals=repeat_spec.goals, make=repeat_spec.make,
                                 group="repeat", settings=RepeatConfig))
