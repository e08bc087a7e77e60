"""The experiment's static configuration, in seven typed groups (docs/design.md, "Configuration").

    Config(world=WorldConfig(...), explore=ExploreConfig(...), memory=MemoryConfig(...),
           nav=NavConfig(...), paper=PaperConfig(...), repeat=RepeatConfig(...), eval=EvalConfig(...))

Each group is a frozen (hashable) dataclass validated where it is defined: `Literal` fields
accept only their listed values, counts must be at least 1, and so on, each failure a
one-line `ValueError`. `Config.with_overrides(["nav.sigma=3"])` applies the CLI's dotted
`--set` assignments with each field's type; `Config.from_dict` reads the nested form that
`dataclasses.asdict` writes and the flat form of earlier versions' `config.json`; names a
field had in another group before (`nav.max_shift`, now `repeat.max_shift`) are still taken.
Defaults are the sweep's: Experiment 1's arena, the random walk, the paper's navigator.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import inspect
import math
import re
import typing
from typing import Literal

Policy = Literal["random", "guide"]
Walk = Literal["uniform", "wander"]
TextureFilter = Literal["nearest", "mip"]
Features = Literal["raw", "learned"]
Rules = Literal["soinn", "literal"]
PlaceUnit = Literal["cluster", "node"]
GoalBy = Literal["image", "word"]
WordBinding = Literal["visit", "views"]
Perception = Literal["camera", "oracle"]


def _check(group, *, at_least_one=(), positive=(), non_negative=(), fractions=()) -> list[str]:
    """Problems of one group: `Literal` membership from the annotations, then the ranges."""
    problems = []
    hints = typing.get_type_hints(type(group))
    for f in dataclasses.fields(group):
        allowed = typing.get_args(hints[f.name]) if typing.get_origin(hints[f.name]) is Literal else ()
        if allowed and getattr(group, f.name) not in allowed:
            problems.append(f"{f.name} must be one of {', '.join(allowed)}, got {getattr(group, f.name)!r}")
    problems += [f"{n} must be at least 1, got {getattr(group, n)}" for n in at_least_one if getattr(group, n) < 1]
    problems += [f"{n} must be positive, got {getattr(group, n)}" for n in positive if not getattr(group, n) > 0]
    problems += [f"{n} must be finite and >= 0, got {getattr(group, n)}" for n in non_negative
                 if not 0 <= getattr(group, n) < math.inf]
    problems += [f"{n} is a fraction of full wheel speed in [0, 1], got {getattr(group, n)}" for n in fractions
                 if not 0.0 <= getattr(group, n) <= 1.0]
    return problems


def _tuple_of_words(group, name: str) -> None:
    """Tuples may be given as comma-separated strings (the CLI's form)."""
    value = getattr(group, name)
    words = value.split(",") if isinstance(value, str) else value
    object.__setattr__(group, name, tuple(str(v).strip() for v in words if str(v).strip()))


def _raise(problems: list[str], group: str) -> None:
    """One ValueError naming every problem by its dotted field (`nav.moves must be ...`)."""
    if problems:
        raise ValueError("; ".join(f"{group}.{p}" for p in problems))


@dataclasses.dataclass(frozen=True)
class WorldConfig:
    """The arena and its sensing noise (Sec. 5.1)."""

    scene: str = "exp1_blocks"  # a scene of scenes/ or an MJCF path
    action_seconds: float = 0.5  # one move holds the wheel speeds this long
    image_noise: float = 0.02  # std of additive noise on [0, 1] pixels
    action_noise: float = 0.0
    image_blur: float = 0.0  # Gaussian smoothing (std, pixels) of every image; 0: the paper's raw pixels
    texture_filter: TextureFilter = "nearest"  # one texel per ray, or "mip" (anti-aliased)

    def __post_init__(self):
        _raise(_check(self, positive=("action_seconds",), non_negative=("image_noise", "action_noise", "image_blur")), "world")


@dataclasses.dataclass(frozen=True)
class ExploreConfig:
    """How the robot explores (Sec. 5.2 random walk; Sec. 5.6 guide)."""

    moves: int = 60  # the paper's Experiment 1 took 40 images
    policy: Policy = "random"
    walk: Walk = "uniform"  # (L, R) uniform in [-1, 1]², or full speed on random arcs (also the baseline's walk)
    wander_steer: float = 0.3  # the wander's largest wheel slow-down on an arc
    guide_targets: tuple = ()  # guided legs visit these places in turn; () = every place
    guide_leg_moves: int = 12  # moves per guided leg, each from the spawn
    guide_leg_fit: bool = False  # legs as long as the guide's slowest leg needs, at least guide_leg_moves (`routes.leg_moves`)
    guide_arrive: float = 0.035  # a leg stops this close (m) to the place's site (> half a move)
    guide_turn_around: bool = False  # each leg first turns the robot once around at the centre (Sec. 5.6)
    guide_spin: float = 1.0  # the guide's turning speed, a fraction of full wheel speed
    guide_face_place: bool = False  # on arriving, the guide turns the robot to the place's own heading
    guide_dock: bool = False  # every leg starts at the spawn site facing its heading (a dock), then turns a random part of a spin move

    def __post_init__(self):
        _tuple_of_words(self, "guide_targets")
        problems = _check(self, at_least_one=("moves", "guide_leg_moves"), positive=("guide_arrive", "guide_spin"),
                          fractions=("wander_steer", "guide_spin"))
        if self.policy == "guide" and self.moves < self.guide_leg_moves:
            problems.append("moves must be at least guide_leg_moves with the guide policy")
        _raise(problems, "explore")


@dataclasses.dataclass(frozen=True)
class MemoryConfig:
    """The input layer and the two SOIAM memory layers (Sec. 4.1) with the associative layer."""

    features: Features = "raw"  # raw 24x24 windows (the paper) or a learned encoder
    encoder_steps: int = 500  # Adam steps of the learned encoder, on each seed's own exploration
    encoder_dim: int = 32  # its feature dimension (the memory layer's dimension follows it)
    windows: int = 20  # training sub-images per image (Sec. 5.2)
    window_spread: int = -1  # windows within this many pixels of the centre; -1: anywhere (the paper)
    train_centre: bool = False  # the first training window is the centre one (the test feature)
    rules: Rules = "soinn"  # Params.soinn() or the paper's literal rules
    place_unit: PlaceUnit = "node"  # places of the map: memory clusters (the paper) or single nodes
    age_max: int = 50
    et_max: int = 1_000_000  # no node deletion: deleting isolated nodes drops their associations
    place_capacity: int = 512
    action_capacity: int = 64
    assoc_capacity: int = 512
    age_threshold: int = 1

    def __post_init__(self):
        _raise(_check(self, at_least_one=("windows", "place_capacity", "action_capacity", "assoc_capacity",
                                          "age_max", "et_max", "encoder_steps", "encoder_dim")), "memory")

    @property
    def feature_dim(self) -> int:
        """The memory layer's input dimension: 24 × 24 raw pixels or the encoder's output."""
        return 576 if self.features == "raw" else self.encoder_dim


@dataclasses.dataclass(frozen=True)
class NavConfig:
    """Goals and closed-loop navigation (Sec. 4.3.2, 5.5), shared by every navigator; options
    other than the paper's are off. Each navigator's own settings are its group (`paper`,
    `repeat`; `soiam_jax.navigators.registry`)."""

    navigator: str = "paper"  # a registered navigator (`navigators.registry`): the paper's rule, or "repeat" (teach and repeat)
    moves: int = 20  # the most moves one task may take
    moves_fit: bool = False  # a task takes a quarter more than the longest leg the robot recorded, at most `moves` (`navigators.base.task_budget`); the protocol raises `moves` to a quarter more than a whole leg
    sigma: float = 3.0  # σ_r as a multiple of the nearest node's threshold T
    goal_by: GoalBy = "image"  # goals given as the image seen at the place, or as its word
    word_binding: WordBinding = "views"  # words bound to views shown with them, or ("visit") where the guide named the place
    perception: Perception = "camera"  # or "oracle": the exploration view nearest the true pose (ablation)
    goal_hypotheses: int = 1  # goal places: the k nearest nodes of the goal image (1 = the paper)
    localize_on_map: bool = True  # localize among nodes of map places only (not the paper)
    image_noise: float = -1.0  # image noise while navigating; negative: the same as exploring
    brightness: float = 0.0  # gray-level offset of every image while navigating (a lighting change)

    def __post_init__(self):
        problems = _check(self, at_least_one=("moves", "goal_hypotheses"), positive=("sigma",))
        if not (isinstance(self.navigator, str) and self.navigator):
            problems.append(f"navigator must be a registered navigator's name, got {self.navigator!r}")
        if not -1.0 <= self.brightness <= 1.0:
            problems.append(f"brightness must be in [-1, 1], got {self.brightness}")
        _raise(problems, "nav")


@dataclasses.dataclass(frozen=True)
class PaperConfig:
    """The paper's navigator's own options (Sec. 4.3.2, `navigators.paper`); off at the paper's values."""

    hypotheses: int = 1  # possible current places: the k nearest nodes (1 = the paper)
    failure_penalty: float = 0.0  # extra cost of a fragment seen to fail, when replanning (0: the paper)

    def __post_init__(self):
        _raise(_check(self, at_least_one=("hypotheses",), non_negative=("failure_penalty",)), "paper")


@dataclasses.dataclass(frozen=True)
class RepeatConfig:
    """The repeat navigator's pieces (`navigators.repeat`); each can be turned off to measure it."""

    max_shift: int = 8  # views match over horizontal shifts of up to this many pixels (0: the paper's window)
    correct_heading: bool = True  # turn by the matched shift before replaying a recorded move
    candidate_ratio: float = 1.25  # views within this factor of the best distance are possible places
    track_ratio: float = 0.5  # keep to the expected view while its distance is below this × the map's scale (0: only while it is a candidate)
    links: bool = False  # loop-closure links between views that match after alignment
    link_turns: bool = True  # a link's neighbouring views must match at the shift the recorded turns predict
    view_blur: float = 0.5  # Gaussian smoothing (std, pixels) of views before matching (sub-pixel tolerance)
    reverse: bool = False  # every recorded move may also be driven backwards (wheel speeds negated)
    remove_mean: bool = True  # views compared with their mean gray level removed (tolerates lighting)
    recognise: float = float("inf")  # an image is a stored place only within this × the view map's scale
    link_heading: bool = False  # the heading correction also turns by the links a plan passes without a move
    goal_accept: float = 1.0  # a goal image is on the view map only within this × its scale of some view
    goal_ratio: float = 1.0  # a goal image names every view within this × its nearest view's distance
    goal_stops: float = 0.0  # > 0: a goal image names views where the guide's legs ended when one is within this × the nearest
    goal_named: bool = False  # ... those views are the ones where the guide named a place (its legs' last images), not their spots
    goal_spot: bool = False  # a goal also names the views its spot's recorded turns lead from: arrival at the place, facing any way
    goal_unique: float = 0.0  # > 0: a goal image names the nearest end of a guide's leg, and none when another leg's end lies within this × its distance
    goal_facing: float = 0.0  # > 0 (rad): ... the leg ends are their views facing within this of the way the guide left the robot
    failure_penalty: float = 3.0  # extra cost of a recorded move seen to fail, when replanning
    home_search: bool = False  # no path to a goal on the map: drive back to where a leg began and look around
    spots: bool = True  # views taken turning on the spot are one place: any two joined by one turn (odometry)
    join_starts: bool = False  # (guided, with spots, no dock) every leg began at the spawn: its first spots are one, aligned by image
    distinctive: bool = False  # relocalize only on views with no twin at another heading of their spot
    sure_arrival: bool = False  # arrive only when no view outside the goal explains the image as well
    sequence: bool = False  # re-localize on views one edge from the last candidates while one of them matches
    heading_gate: float = 0.0  # rad; > 0 (with a docked exploration): re-localize only on views facing the dead-reckoned heading
    confirm_start: bool = False  # a robot that believes it starts at its goal backs off one recorded move and returns
    arrive_tracked: bool = False  # declare arrival only at a goal view reached as the plan expected, not by re-localizing onto it
    track_absolute: bool = False  # keep to the expected view only within track_ratio × the view map's scale (not while it is merely the best)
    goal_sweep: int = 0  # turns about the spot looking for a goal view the last move should have shown (0: none)
    arrive_entered: bool = False  # arrive only on a goal spot entered by a move the plan expected to end there, not by a jump
    approach: int = 0  # > 0: after this many recorded drives in a row met as expected, the last drive and turns to the goal are replayed unseen
    approach_drives: int = 1  # ... from where at most this many recorded drives are left to the goal
    belief: bool = False  # a belief over the views filtered over moves and images (`navigators.belief`) picks the candidates
    belief_temperature: float = 0.1  # ... an image's likelihood at a view: exp(-(d - best) / (this × the map's scale))
    belief_ratio: float = 0.5  # ... the expected view is kept to while its belief is at least this × the likeliest one's
    belief_cost: float = 10.0  # ... a plan may start at a view e times less likely for this many moves more
    belief_arrive: float = 0.5  # ... arrival needs at least this share of the belief on the goal's views
    belief_arrive_spot: bool = False  # ... counted on the goal's spot (its views at every heading, `repeat.goal_spot`), not the goal views alone
    belief_reach: float = 1.0  # ... a plan may start at an unlikely view (when no likely one leads on) while its belief is within belief_floor^this of the likeliest
    belief_drive_sigma: float = 0.2  # ... a recorded move is followed as far as its mean wheel speed is within this of the move made
    belief_turn_sigma: float = 0.2  # ... and its turn within this (rad)
    belief_unmodelled: float = 0.05  # ... weight of staying at a view whatever the move
    belief_floor: float = 1e-3  # ... share of the belief spread evenly over the views after each move
    belief_outlier: float = float("inf")  # ... an image matched worse than this × the map's scale says no more against a view
    belief_random: float = 0.0  # ... the share of images that say nothing: one image weighs against a view at most 1/this times
    verify_arrival: float = 0.0  # > 0: an arrival whose image matches the goal worse than this × the map's scale is checked from another view of the spot first
    verify_once: bool = False  # with verify_arrival: a failed check is not made again before the robot drives; the belief decides the next arrival there

    def __post_init__(self):
        problems = _check(self, positive=("candidate_ratio", "recognise", "goal_accept", "belief_temperature",
                                          "belief_ratio", "belief_drive_sigma", "belief_turn_sigma", "belief_outlier"),
                          non_negative=("failure_penalty", "view_blur", "heading_gate", "track_ratio", "goal_sweep", "approach",
                                    "approach_drives", "belief_unmodelled", "belief_floor", "goal_stops", "belief_random", "belief_reach",
                                    "goal_unique", "goal_facing", "verify_arrival"))
        if not self.goal_ratio >= 1.0:
            problems.append(f"goal_ratio must be at least 1 (the nearest view is always a goal view), got {self.goal_ratio}")
        if not 0 <= self.max_shift <= 8:
            problems.append(f"max_shift must be in 0..8 pixels, got {self.max_shift}")
        _raise(problems, "repeat")


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """The tasks and how they are scored from ground truth (soiam_jax.metrics)."""

    tasks: tuple = ()  # "start>goal": start "spawn", a place word or "train:K"; () = spawn to every place
    success_radius: float = 0.1  # a quarter of the spacing of neighbouring places
    start_jitter: float = 0.02  # m (and 0.1 rad): starts at a place or a training image are this far off it
    spawn_jitter: float = 0.0  # m: a task from the spawn starts anywhere within this of it (its heading uniform)
    queries_per_place: int = 4
    baseline: bool = True  # also run the random-walk baseline on every task

    def __post_init__(self):
        _tuple_of_words(self, "tasks")
        _raise(_check(self, at_least_one=("queries_per_place",), positive=("success_radius",),
                      non_negative=("start_jitter", "spawn_jitter")), "eval")


GROUPS = {"world": WorldConfig, "explore": ExploreConfig, "memory": MemoryConfig, "nav": NavConfig,
          "paper": PaperConfig, "repeat": RepeatConfig, "eval": EvalConfig}

# The navigators' own settings lived in `nav` before they had their groups.
_REPEAT_FIELDS = ("max_shift", "correct_heading", "candidate_ratio", "track_ratio", "links", "link_turns",
                  "view_blur", "reverse", "remove_mean", "recognise", "link_heading", "goal_accept", "goal_ratio",
                  "home_search", "spots", "distinctive", "sure_arrival", "sequence", "heading_gate",
                  "confirm_start", "arrive_tracked", "track_absolute")

# Names of earlier versions -> dotted names: the flat ones of their config.json (read by
# `Config.from_dict`) and the dotted ones of fields since moved to another group (also taken by
# `Config.replace` and `Config.with_overrides`, so earlier commands and saved runs still load).
LEGACY_NAMES = {
    **{n: f"world.{n}" for n in ("scene", "action_seconds", "image_noise", "action_noise", "image_blur",
                                 "texture_filter")},
    "explore_moves": "explore.moves",
    **{n: f"explore.{n}" for n in ("policy", "walk", "wander_steer", "guide_targets", "guide_leg_moves",
                                   "guide_arrive", "guide_turn_around", "guide_spin")},
    **{n: f"memory.{n}" for n in ("features", "encoder_steps", "encoder_dim", "windows", "window_spread",
                                  "train_centre", "rules", "place_unit", "age_max", "et_max", "place_capacity",
                                  "action_capacity", "assoc_capacity", "age_threshold")},
    "nav_moves": "nav.moves", "nav_image_noise": "nav.image_noise", "nav_brightness": "nav.brightness",
    **{n: f"nav.{n}" for n in ("sigma", "goal_by", "word_binding", "perception", "goal_hypotheses",
                               "localize_on_map")},
    **{n: f"paper.{n}" for n in ("failure_penalty", "hypotheses")},
    **{f"nav.{n}": f"paper.{n}" for n in ("failure_penalty", "hypotheses")},
    **{f"nav.{n}": f"repeat.{n}" for n in _REPEAT_FIELDS},
    "nav.repeat_penalty": "repeat.failure_penalty",
    **{n: f"eval.{n}" for n in ("tasks", "success_radius", "start_jitter", "queries_per_place", "baseline")},
}


def _parse(text: str, current):
    """`text` as the type of the field's `current` value."""
    if isinstance(current, bool):
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError("expected true or false")
        return text.lower() in ("true", "1")
    if isinstance(current, int):
        return int(text)
    if isinstance(current, float):
        value = float(text)
        if not math.isfinite(value):
            raise ValueError("not finite")
        return value
    return text


@dataclasses.dataclass(frozen=True)
class Config:
    """Everything one experiment needs; static (hashable), so it is closed over, never traced."""

    world: WorldConfig = WorldConfig()
    explore: ExploreConfig = ExploreConfig()
    memory: MemoryConfig = MemoryConfig()
    nav: NavConfig = NavConfig()
    paper: PaperConfig = PaperConfig()
    repeat: RepeatConfig = RepeatConfig()
    eval: EvalConfig = EvalConfig()

    def __post_init__(self):
        for name, kind in GROUPS.items():
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"Config.{name} must be a {kind.__name__}, got {type(getattr(self, name)).__name__}")
        from soiam_jax.navigators import registry  # imported here: the navigators' modules import this one

        if self.nav.navigator not in registry.names():
            raise ValueError(f"nav.navigator must be a registered navigator ({', '.join(registry.names())}), "
                             f"got {self.nav.navigator!r}")
        if self.repeat.join_starts and (self.explore.policy != "guide" or not self.repeat.spots or self.docked):
            raise ValueError("repeat.join_starts joins the spots where the guide's legs began facing anywhere: it "
                             "needs explore.policy='guide' and repeat.spots=True, and no explore.guide_dock (a dock "
                             "joins them already)")
        if self.repeat.heading_gate > 0 and not self.docked:
            raise ValueError("repeat.heading_gate needs legs that share one frame of headings: the guide with "
                             "explore.guide_dock=True (otherwise each leg's headings start at a random heading)")

    def replace(self, values: typing.Mapping[str, typing.Any]) -> "Config":
        """A copy with dotted fields (`{"nav.sigma": 3.0}`) replaced; each group is validated again.
        A field's dotted name of earlier versions (`nav.max_shift`) stands for its own (`moved`)."""
        groups = {name: {} for name in GROUPS}
        for path, value in values.items():
            path = moved(path)
            group, _, field = path.partition(".")
            if group not in GROUPS or field not in {f.name for f in dataclasses.fields(GROUPS[group])}:
                raise ValueError(f"unknown config field {path!r}{_suggest(path)}")
            groups[group][field] = value
        return Config(**{name: dataclasses.replace(getattr(self, name), **changes) if changes else getattr(self, name)
                         for name, changes in groups.items()})

    def with_overrides(self, assignments: typing.Iterable[str]) -> "Config":
        """`group.field=value` strings (the CLI's --set) applied with each field's type; a bad
        key or value is a one-line ValueError naming it."""
        changes = {}
        for item in assignments:
            path, sep, text = item.partition("=")
            path = moved(path.strip())
            group, _, field = path.partition(".")
            if not sep or "." not in path:
                raise ValueError(f"--set {item!r}: expected group.field=value (e.g. nav.sigma=3){_suggest(path)}")
            if group not in GROUPS:
                raise ValueError(f"--set {item!r}: no config group {group!r}{_suggest(path)} "
                                 f"(groups: {', '.join(GROUPS)}; --print-config lists every field)")
            if field not in {f.name for f in dataclasses.fields(GROUPS[group])}:
                raise ValueError(f"--set {item!r}: {group} has no field {field!r}{_suggest(path)} "
                                 f"(--print-config lists every field with its default)")
            current = getattr(getattr(self, group), field)
            try:
                changes[path] = _parse(text, current)
            except ValueError as error:
                raise ValueError(f"--set {item!r}: {path} needs a {type(current).__name__} ({error})") from None
        return self.replace(changes)

    @classmethod
    def from_dict(cls, data: typing.Mapping[str, typing.Any]) -> "Config":
        """A Config from `dataclasses.asdict` output (JSON lists become tuples), or from one
        mapping of names: the flat ones of earlier versions (`LEGACY_NAMES`) or dotted ones,
        old or new. Unknown names are a ValueError."""
        def tuples(v):
            return tuple(v) if isinstance(v, list) else v

        if any(name in GROUPS for name in data):
            unknown = sorted(set(data) - set(GROUPS))
            if unknown:
                raise ValueError(f"unknown config groups {unknown}")
            flat = {}
            for group, fields in data.items():
                if not isinstance(fields, typing.Mapping):
                    raise ValueError(f"config group {group!r} must be an object, got {type(fields).__name__}")
                flat.update({f"{group}.{k}": tuples(v) for k, v in fields.items()})
            return cls().replace(flat)
        unknown = sorted(set(data) - set(LEGACY_NAMES) - set(cls().flat()))
        if unknown:
            raise ValueError(f"unknown config fields {unknown}")
        return cls().replace({LEGACY_NAMES.get(k, k): tuples(v) for k, v in data.items()})

    def flat(self) -> dict:
        """{"group.field": value} of every field (for tables and comparisons)."""
        return {f"{g}.{f.name}": getattr(getattr(self, g), f.name) for g in GROUPS
                for f in dataclasses.fields(GROUPS[g])}

    @property
    def feature_dim(self) -> int:
        return self.memory.feature_dim

    @property
    def docked(self) -> bool:
        """Every leg starts at one pose, the dock (the guide with `explore.guide_dock`): the
        legs' recorded headings share one frame."""
        return self.explore.policy == "guide" and self.explore.guide_dock

    @property
    def num_images(self) -> int:
        """Images an exploration takes: one per move plus one at the start of each leg."""
        e = self.explore
        if e.policy == "random":
            return e.moves + 1
        return (e.moves // e.guide_leg_moves) * (e.guide_leg_moves + 1)

    def tasks_for(self, world) -> tuple:
        """The tasks as ((kind, index), (kind, index)) start/goal pairs, checked against the
        world's places. A token is "spawn" (start only), a place word, or "train:K", the
        K-th image of the exploration (the paper's Fig. 12 goals: the 40th and 100th
        training images)."""
        words = world.words
        tasks = self.eval.tasks or tuple(f"spawn>{p}" for p in words)
        return tuple(_task(task, words, self.num_images) for task in tasks)

    def guide_plan(self, world) -> tuple:
        """The guide's targets (every place by default), checked against the world's places."""
        targets = self.explore.guide_targets or world.words
        for word in targets:
            if word not in world.words:
                raise ValueError(f"guide target {word!r} is not a place (places: {', '.join(world.words)})")
        return targets


def _task(task: str, words: tuple, num_images: int) -> tuple:
    start, sep, goal = task.partition(">")
    if not sep:
        raise ValueError(f"task {task!r}: expected 'start>goal'")
    ends = []
    for token in (start.strip(), goal.strip()):
        if token == "spawn":
            ends.append(("spawn", 0))
        elif token.startswith("train:"):
            try:
                k = int(token[len("train:"):])
            except ValueError:
                k = -1
            if not 0 <= k < num_images:
                raise ValueError(f"task {task!r}: {token!r} needs 0 <= K < {num_images} "
                                 f"(the exploration takes {num_images} images)")
            ends.append(("train", k))
        elif token in words:
            ends.append(("place", words.index(token)))
        else:
            raise ValueError(f"task {task!r}: {token!r} is not 'spawn', 'train:K' or a place of "
                             f"this scene (places: {', '.join(words)})")
    if ends[1][0] == "spawn":
        raise ValueError(f"task {task!r}: the goal must be a place or a training image")
    return tuple(ends)


def moved(path: str) -> str:
    """A dotted field's name now: `nav.max_shift` -> `repeat.max_shift` (`LEGACY_NAMES`); any
    other name (flat ones included) as given."""
    return LEGACY_NAMES[path] if "." in path and path in LEGACY_NAMES else path


def _suggest(path: str) -> str:
    """' (did you mean nav.sigma?)' for a name of earlier versions or a near miss of a field's
    dotted name (a typo, or the field under another group), else ''."""
    name = path.rpartition(".")[2]
    if path in LEGACY_NAMES or name in LEGACY_NAMES:
        return f" (did you mean {LEGACY_NAMES.get(path, LEGACY_NAMES.get(name))}?)"
    dotted = [f"{g}.{f.name}" for g, kind in GROUPS.items() for f in dataclasses.fields(kind)]
    close = difflib.get_close_matches(path, dotted, n=3, cutoff=0.75)
    close = close or [d for d in dotted if d.rpartition(".")[2] == name]  # the right field in another group
    return f" (did you mean {' or '.join(close)}?)" if close else ""


@functools.cache
def field_help(kind: type) -> dict:
    """{field: its one-line comment in this module's source}: the help `describe` prints."""
    lines = inspect.getsource(kind).splitlines()
    found = (re.match(r"\s+(\w+)\s*:[^#]*#\s*(.*)$", line) for line in lines)
    return {m.group(1): m.group(2).strip() for m in found if m}


def describe(config: "Config") -> str:
    """Every field of `config` as `group.field = value  # what it does`, group by group:
    what `--print-config` shows, and the names `--set` takes."""
    out = []
    for group, kind in GROUPS.items():
        out.append(f"[{group}] {(kind.__doc__ or '').strip().splitlines()[0]}")
        helps = field_help(kind)
        for f in dataclasses.fields(kind):
            value = getattr(getattr(config, group), f.name)
            default = f.default if f.default is not dataclasses.MISSING else None
            changed = "" if value == default else f"  (default {default!r})"
            note = helps.get(f.name, "")
            out.append(f"  {group}.{f.name} = {value!r}{changed}" + (f"  # {note}" if note else ""))
    return "\n".join(out)
