"""A protocol: one of the paper's experiments as data (scenes, phases, exploration, tasks, settings).

`Protocol.config(mode, overrides)` gives the experiment's `Config`: the protocol's dotted
`settings` over the defaults, its exploration size for the mode ("full" or "quick"), its
tasks (commands parsed into tasks, a goal `*` expanded to every place of the scene), then
the user's `--set` overrides, which win. Guided protocols size their exploration in legs,
so overriding `explore.guide_leg_moves` keeps the number of legs; overriding
`explore.moves` sets it outright.
"""

from __future__ import annotations

import dataclasses
import types
import typing

import numpy as np

from soiam_jax.config import Config, moved

WHEEL_RADIUS = 0.02  # m, the e-puck's (scenes/epuck.xml)

MODES = ("full", "quick")


def _frozen(mapping) -> types.MappingProxyType:
    return types.MappingProxyType(dict(mapping))


@dataclasses.dataclass(frozen=True)
class Protocol:
    """One experiment of the paper (Sec. 5), declared."""

    name: str  # "exp4"
    title: str  # one line for tables and reports
    section: str  # where the paper describes it
    settings: typing.Mapping[str, typing.Any]  # dotted Config fields over the defaults
    quick: typing.Mapping[str, typing.Any] = dataclasses.field(default_factory=dict)  # ... and over those in quick mode
    explore_moves: typing.Mapping[str, int] = dataclasses.field(default_factory=dict)  # mode -> moves (random walk) ...
    guide_legs: typing.Mapping[str, int] = dataclasses.field(default_factory=dict)  # ... or mode -> legs (guide; 0: one per target)
    tasks: typing.Mapping[str, tuple] = dataclasses.field(default_factory=dict)  # mode -> "start>goal" tasks; goal "*": every place
    commands: tuple = ()  # spoken commands parsed into tasks (`symbols.parse_command`, Sec. 5.5)
    phases: tuple = ()  # scenes explored in turn, each continuing the last's memories (default: settings' scene)
    navigate_in: str | None = None  # the arena navigated after each phase (default: the phase's own)
    paper: typing.Mapping[str, str] = dataclasses.field(default_factory=dict)  # the paper's reference results, in words

    def __post_init__(self):
        for name in ("settings", "quick", "explore_moves", "guide_legs", "tasks", "paper"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        Config().replace({**self.settings, **self.quick})  # a bad setting fails where the protocol is declared

    @property
    def scenes(self) -> tuple:
        """The scenes explored, in order."""
        return self.phases or (self.settings.get("world.scene", Config().world.scene),)

    def config(self, mode: str = "full", overrides: typing.Iterable[str] = ()) -> Config:
        """The experiment's Config for `mode`, with the user's `--set` overrides applied last."""
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        overrides = tuple(overrides)
        values = {**self.settings, **(self.quick if mode == "quick" else {})}
        if mode in self.explore_moves:
            values["explore.moves"] = self.explore_moves[mode]
        tasks = self._tasks(mode)
        if tasks:
            values["eval.tasks"] = tasks
        chosen = {moved(o.partition("=")[0].strip()) for o in overrides}  # the fields the user set
        by_legs = mode in self.guide_legs and "explore.moves" not in chosen
        if by_legs:  # the moves follow from the legs below: none yet, so a longer leg passes the checks
            values["explore.moves"] = 10 ** 6
        config = Config().replace(values).with_overrides(overrides)
        config = fit_budgets(config, legs="explore.guide_leg_moves" not in chosen and "explore.moves" not in chosen,
                             nav="nav.moves" not in chosen)  # what the user set stays as set
        if by_legs:
            legs = self.guide_legs[mode] or len(config.explore.guide_targets or self._places(config.world.scene))
            config = config.replace({"explore.moves": legs * config.explore.guide_leg_moves})
        return config

    @staticmethod
    def _places(scene: str) -> tuple:
        """The scene's place words; a scene that breaks the conventions raises their error."""
        from soiam_jax.world import env

        places = env.place_names(scene)
        if not places:
            env.load_world(scene)  # names every problem of the scene (no places among them)
        return places

    def _tasks(self, mode: str) -> tuple:
        tasks = tuple(self.tasks.get(mode, ()))
        if not (self.commands or any(t.partition(">")[2].strip() == "*" for t in tasks)):
            return tasks
        from soiam_jax import symbols
        from soiam_jax.world import env

        places = env.place_names(self.scenes[0])
        out = []
        for task in tasks:
            start, _, goal = task.partition(">")
            out += [f"{start.strip()}>{p}" for p in places] if goal.strip() == "*" else [task]
        for command in self.commands:
            start, goal = symbols.parse_command(command, places)
            out.append(f"{start}>{goal}")
        return tuple(out)


def fit_budgets(config: Config, legs: bool = True, nav: bool = True) -> Config:
    """`config` with `explore.guide_leg_moves` (if `legs`) raised to what the scene's slowest
    guided leg needs (`routes.leg_moves`: the guide's own moves along its route, the turn
    around and the facing turn included; `routes.budgets`) where `explore.guide_leg_fit`
    asks for it, and `nav.moves` (if `nav`, with `nav.moves_fit`) to a quarter more than
    such a leg: the most a task may take. Never lowered. Host-side, from the scene's MuJoCo
    model (the guide's knowledge); a navigator's own budget comes from the legs it recorded
    (`navigators.base.task_budget`). A scene without places is left to the scene checks."""
    fit_legs, fit_nav = legs and config.explore.guide_leg_fit, nav and config.nav.moves_fit
    if not (fit_legs or fit_nav):
        return config
    from soiam_jax.world import env, policies, routes

    model = env.load_model(config.world.scene)
    names = [model.site(i).name for i in range(model.nsite)]
    places = np.asarray([env._site_pose(model, i) for i, n in enumerate(names) if n.startswith("place_")])
    spawns = [env._site_pose(model, i)[:2] for i, n in enumerate(names) if n.startswith("spawn_")] or [np.zeros(2)]
    if not len(places):
        return config
    move = env.MAX_WHEEL_SPEED * WHEEL_RADIUS * config.world.action_seconds
    ways = routes.plan(model, spawns[0], places[:, :2])
    slowest = int(routes.leg_moves(ways, places[:, 2], spawns[0], policies.GuideSettings.of(config.explore), move).max())
    leg_moves, nav_moves = routes.budgets(slowest, config.explore.guide_leg_moves, config.nav.moves)
    changes = {}
    if fit_legs and leg_moves > config.explore.guide_leg_moves:
        changes["explore.guide_leg_moves"] = leg_moves
    if fit_nav and nav_moves > config.nav.moves:
        changes["nav.moves"] = nav_moves
    return config.replace(changes) if changes else config
