"""One seed's whole experiment as a pure function of a PRNG key (paper Sec. 4.3, 5.3-5.6).

Explore (random walk or the guide, `rollout`) and learn **online** (`learn`): every move's
image, action and next image go through the two memory layers and into the associative
layer in one `lax.scan`, each image once, in the order taken (Fig. 3); then build the map and navigate the configured tasks in closed
loop, scored against the simulator's ground truth. `Config` is static (hashable): close
over it and the world, then `jax.jit(jax.vmap(...))` over keys; every seed shares one
compilation. Several training phases (Experiment 2) continue from the previous memories:
`explore` takes and returns the learner state (and, with learned features, takes the first
phase's `trace.encoder`, so that every phase learns in one feature space).

Defaults that deviate from the paper (measured on exp1_blocks, guide, 96 moves, 8 seeds,
spawn>place; random-walk baseline ~3%): places are single nodes (`place_unit="node"`), no
node deletion (`et_max`), and robot and goal localize among nodes of map places only
(`localize_on_map`, see `soiam_jax.navigate`); with the paper's rules every run ended
NO_PATH (0/32). `hypotheses` / `goal_hypotheses` > 1 (multi-hypothesis localization) are
available but did not help there: a goal set of the 3 nearest nodes of the goal image holds
generic centre views, so runs "arrived" at the start. Also tried in session 3 (same setting,
8 seeds x 4 goals, true successes): growing the robot's and the goal's places by their
nodes' memory-edge neighbours (1 or 2 hops) found more paths (69 % -> 88 %) but reached 0/32
against 1/32; 1024 memory slots 0/32 (the memory still fills); 5 windows per image 3/32;
windows within 4 px of the centre plus the centre one 3/32; keeping to the plan for 3 or 20
moves after a mismatch, re-joining it further along, 1/32 and 2/32 against 3/32 (random
walk 1/32 in each). Most runs end `no_path` once the robot localizes on a chain of
associations (one guided leg's) that does not lead to the goal.

Session 4, the Exp 4 protocol (exp3_symbols, guide to one..four, goal by word, 8 seeds x 4
rooms, CPU, key 0, the seeds the options were chosen on; success / random walk): 96 moves in
legs of 24 as before 1/32 (no_path 30/32).
The options below follow the paper's text more closely; together they reach 4/32 (5/32
with learned features) against 3/32 for the random walk. On 32 other seeds (key 1, x 4
rooms): 32/128 = 25 % [18, 33] against the random walk's 10/128, and 1/128 for the old
protocol; with learned features + mip 28/128. On the sweep's seeds 0-31 (README command):
23/128 = 18 % against 12/128. They stay off by default (the recorded
results used the old ones):
`guide_turn_around` + `guide_spin=0.2` (each leg first turns the robot once around at the
centre, 0.48 rad a move, legs of 32 moves): the legs' chains now meet on the ring of centre
views (path found 9 % -> 34 %), 0/32. `word_binding="visit"`: the site views had bound
"one" and "three" to a centre view of the ring; bound to the images taken at the box, the
goal nodes are the right ones. `windows=1` + `train_centre`, `hypotheses=4`,
`nav_moves=40`, `failure_penalty=10` (a fragment seen to fail costs 10 more when
replanning, breaking the two-place loops seen in the episodes): 4/32; with
`features=learned` and `texture_filter="mip"` 5/32 (path found 100 %). The remaining failures are `out_of_moves` at
the centre: each leg's ring view at a heading is a different node (raw pixels decorrelate
within ~0.03 rad of yaw, measured), so the robot turns from ring to ring without finding
the one leg whose chain leads to the goal. `texture_filter="mip"` (anti-aliased camera)
does not change that decorrelation (distance of centre windows at 0.01 rad: 3.1 vs 3.5,
of unrelated views 8.7). Tried on top of the 4/32 setting and reverted: localizing with the
best of 13 sideways-shifted test windows (up to 12 px, a pixel ≈ 0.02 rad of yaw) 2/32
(with `hypotheses=4`); every leg starting at the spawn's heading (the legs' rings then
coincide) 0/32 with the shifted windows and 1/32 with `hypotheses=4`, 12-14 of 32 runs
`lost`: one ring every 0.48 rad leaves most test headings off the map.

Session 5, two more options, both off by default (CPU, key 0, 8 seeds, unless stated):
`walk="wander"` (the paper's walk "in a random direction": full speed on random arcs,
turning away when blocked; `policies.wander_action`) reaches the places that the uniform
walk never came near (exp1_blocks, 200 moves: closest approach to the sites 0.03-0.11 m
against 0.09-0.28 m, median over seeds), but navigation barely gains: with the Exp 4
options above, 3/32 against 0/32, while the wander baseline, which uses the same walk,
reaches 10/32 (uniform 1/32). In Exp 2 (150 moves a phase) phase 2 comes within 0.04 m of
place two's site, yet the goal view's nearest node after phase 2 is 8.6-9.0 away, as far
as an unrelated view (8.7): passing a place is not seeing it from the site's heading.
Exp 3 (words bound by visit, the Exp 4 options, 300 moves): 0/32 with either walk (wander
baseline 7/32, uniform 0/32); with the wander 27 of 32 runs end `lost`, the start view at
the named site off every map place.
`image_blur=2` (Gaussian smoothing; views then decorrelate about twice as slowly with yaw)
on the Exp 4 protocol: 6/32 against 4/32 on key 0, but on the 32 key-1 seeds 26/128
against 32/128 without it (random walk 10/128): no gain.

Session 6, the arena's textures (scene copies, not a Config option; Exp 4 protocol, CPU, key 0,
8 seeds x 4 rooms, measured once; the random walk 3/32 in each): plain grey walls instead of
the brick photo gave 4/32, every photo blurred (Gaussian, 8 texels) 6/32, against 4/32 with
the committed scenes. Views at 24 random poses within 0.25 m of the centre (noise-free,
medians): turned by 0.1 rad, the centre windows lie at 0.93 of the unrelated-view distance
(0.74 plain walls, 0.75 blurred) but the best of all 289 windows of the turned view at 0.37
(0.27, 0.18), so the paper's random training windows could in principle absorb that much
yaw. Giving them room did not help: 20 windows an image with 2048 memory slots (1730 nodes)
3/32, 17 runs `no_path`. Finer turns at the centre, so that every leg's ring holds a view
within half a turn step of any test heading (`guide_spin=0.1`, legs of 40, 160 moves,
`nav_moves=60`; and 0.05, legs of 64, 256 moves, 80), were worse: 1/32 and 0/32 against the
random walk's 4/32 with the same move budgets, 9 and 12 runs believing they had arrived
elsewhere. The failing runs turn on the spot (14 rad in 40 moves, 0.09 m net) with 39 % of
their believed nodes on the goal's leg (8 seeds, key 0). A guess: every learned turn is the
same 0.48 rad, so turning by them never changes the robot's heading offset to a leg's ring,
and it never lines up with the view where that leg left for its box. Turn-around speeds drawn
from 0.2 × (1 ± 0.5) (tried and reverted) gave 8/32 against 4/32 on key 0, but 28/128 on the
32 key-1 seeds against 32/128 without (random walk 10/128): no gain, so the guess is not
the main cause.

Session 7, the Exp 4 protocol on the key-1 seeds (32 seeds x 4 rooms, CPU; 32/128 against the
random walk's 10/128, the session-4 number again): the start view's nearest exploration image
(`start_heading_error`) faces within 0.15 rad of the true heading in 72 % of the runs (16
seeds), a quarter turn off in 23 %, a half turn off in 5 %, so most runs start correctly
recognized and still fail. Of the map's edges between two centre views (8 seeds, key 0), 96 %
of those within one leg join views a turn step apart or less, but of those between two legs,
the links the planner needs to change rings, only 51 % do; 15 % join views a quarter turn
apart and 14 % a half turn (the eight blocks stand every 45° on one circle, so such views
show the same layout with other textures; moving the blocks, below, did not help).
Following such a link, the robot believes it faces another way and turns back and forth.
Tried and reverted, key 1: planning from the likeliest hypothesis first (the r-th nearest
charged 100 r before its first fragment, as start costs of the multi-source Dijkstra)
27/128; scene copies with a different photo on each wall 32/128, and those walls with the
blocks at irregular bearings and radii 24/128, although there the start view is recognized
right in 83 % (a quarter turn off in 6 %). The paper's Table 2 counts "the times that a
robot goes in the correct path": read as ending on the goal's way (`toward_goal`, measured
before it counted every success in), 33/128, barely above the 32/128 successes, because
failing runs stay at the centre.

Session 8, recognition or map (`perception="oracle"`, an ablation: while navigating, the test
window is that of the exploration image taken nearest to the true pose, `navigate.oracle_view`;
the memories and the map are the camera's; `scripts/ablate_recognition.py`): on 256 seeds x 4
rooms (key 2, one H200) 373/1024 = 36.4 % [33.5, 39.4] against 192/1024 = 18.8 % with the
camera (random walk 86/1024; oracle outcomes reached 375, no_path 109, out_of_moves 540); on
the key-1 seeds (CPU) 58/128 against 32/128. Perfect recognition while navigating doubles
success and still stays far below the paper's 90 %: most of the gap is the map learned from
the camera (each leg's ring of centre views is its own chain, joined to the others only where
a view merged into another leg's node, often an alias). Tried on 128 seeds x 4 rooms (key 2,
H200; the protocol 103/512 = 20.1 %, random walk 38/512), not adopted: the whole 40x40 image as
the feature, for training and test, 109/512 (32x32: 101/512; 40x40 with `image_blur=1`:
112/512); confirming an arrival also when the view lies within 1, 2 or 3 T of the expected
node (though another node is nearer) 94, 85 and 73/512.

Metrics (all from ground truth, never from the robot's belief):
- `success`: the robot ends within `success_radius` of the goal place's site. 0.1 m is a
  quarter of the spacing of neighbouring places in the arenas (≥ 0.4 m), so a success can
  never be standing at another place, and it is wider than the 0.02 m start jitter.
- `toward_goal` (and `baseline_toward_goal`): the run ended on the goal's way, a success or
  nearer the goal than any other place and at most half the start's distance from it;
  the paper's Table 2 counted "the times that a robot goes in the correct path", which we
  read so; looser than `success`.
- `start_heading_error` / `start_position_error`: the exploration image nearest to the
  start view in feature space, against the true start pose (|Δyaw| in rad, distance in m):
  place recognition where every task begins (Exp 4: the centre, facing anywhere).
- `spl`: success × ℓ / max(p, ℓ) (Anderson et al. 2018); ℓ the straight-line distance from
  the start to the goal site (the arenas are open rooms: a lower bound of the geodesic), p
  the path driven, summed per move as chords.
- `recall_at_1`: views of each place (site pose jittered, with image noise) whose localized
  cluster contains that place, i.e. holds the nearest node of an exploration image taken
  within `success_radius` of the site facing its block (±0.5 rad).
- `map_precision` / `map_recall`: map edges against the one-move transitions that
  exploration really made between clusters (each move's before/after images resolved in
  the final memory).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing

import jax
import jax.numpy as jnp

from soiam_jax import encoder as encoder_lib
from soiam_jax import features, learner, localize, memory, navigate, symbols
from soiam_jax.world import env, policies

Array = jax.Array
POLICIES = ("random", "guide")
WALKS = ("uniform", "wander")
RULES = ("soinn", "literal")
GOALS_BY = ("image", "word")
FEATURES = ("raw", "learned")
BINDINGS = ("visit", "views")
PERCEPTIONS = ("camera", "oracle")
UNITS = ("cluster", "node")


@dataclasses.dataclass(frozen=True)
class Config:
    """Everything one experiment needs; static. `tasks` are "start>goal" with start a place
    word or "spawn" (the scene's first spawn site, random heading); empty means spawn to
    every place. Tuples given as strings are split on commas (see `with_overrides`)."""

    scene: str = "exp1_blocks"
    explore_moves: int = 60  # the paper's Experiment 1 took 40 images
    policy: str = "random"  # "random" (Sec. 5.2) or "guide" (Experiment 4)
    walk: str = "uniform"  # the random walk: (L, R) uniform in [-1, 1]², or "wander": full speed ahead on
    # random arcs, turning away when blocked (policies.wander_action); also the baseline's walk
    # (with policy="guide" it sets the baseline's walk only)
    wander_steer: float = 0.3  # the wander's largest wheel slow-down on an arc (0: straight lines)
    guide_targets: tuple = ()  # guide legs visit these places in turn; () = every place
    guide_leg_moves: int = 12  # moves per guided leg, each from the centre
    guide_arrive: float = 0.035  # the guide stops a leg this close (m) to the place's site (> half a move:
    # it cannot step over); 0.08 left legs ~5 cm short, and their views missed the goal image's node
    guide_turn_around: bool = False  # each leg first turns the robot once around at the centre (Sec. 5.6)
    guide_spin: float = 1.0  # the guide's turning speed, a fraction of full wheel speed (1: 2.4 rad a move)
    windows: int = 20  # training sub-images per image (Sec. 5.2)
    window_spread: int = -1  # windows within this many pixels of the centre; -1: anywhere (the paper)
    train_centre: bool = False  # the first training window is the centre one (the test feature)
    action_seconds: float = 0.5
    image_noise: float = 0.02  # std of additive noise on [0, 1] pixels (Sec. 5.1)
    action_noise: float = 0.0
    image_blur: float = 0.0  # Gaussian smoothing (std, pixels) of every image; 0: the paper's raw pixels
    texture_filter: str = "nearest"  # the camera's texture lookup: one texel per ray, or "mip" (anti-aliased)
    features: str = "raw"  # input layer: raw 24x24 windows (the paper) or a learned encoder (issue 7)
    encoder_steps: int = 500  # Adam steps of the learned encoder, trained on each seed's own exploration
    encoder_dim: int = 32  # its feature dimension (the memory layer's dimension follows it)
    nav_image_noise: float = -1.0  # image noise while navigating; negative: the same as exploring
    nav_brightness: float = 0.0  # gray-level offset of every image while navigating (a lighting change)
    rules: str = "soinn"  # memory rules: "soinn" (Params.soinn()) or "literal" (the paper's)
    place_unit: str = "node"  # places of the map: memory clusters (the paper) or single nodes; with
    # the SOINN rules the views chain into one giant cluster, so cluster places cannot tell places apart
    age_max: int = 50
    et_max: int = 1_000_000  # no node deletion: deleting isolated nodes drops their associations
    place_capacity: int = 512
    action_capacity: int = 64
    assoc_capacity: int = 512
    age_threshold: int = 1
    tasks: tuple = ()
    goal_by: str = "image"  # goals given as the image seen at the place, or as its word
    word_binding: str = "views"  # words bound to views of the place shown with them, or "visit": to the
    # exploration's own images taken at the place (the paper's Exp 4 reading; see goal_places)
    nav_moves: int = 20
    perception: str = "camera"  # what navigation localizes from: the camera, or "oracle" (an ablation, not
    # the paper): the exploration view nearest to the true pose (navigate.oracle_view), perfect recognition
    sigma: float = 3.0  # σ_r as a multiple of the nearest node's threshold T
    failure_penalty: float = 0.0  # extra cost of a fragment the robot saw fail, when replanning (0: the paper)
    hypotheses: int = 1  # possible current places: the k nearest nodes (1 = the paper)
    goal_hypotheses: int = 1  # goal places: the k nearest nodes of the goal image (1 = the paper)
    localize_on_map: bool = True  # localize (robot and goal) among nodes of map places only (not the paper)
    success_radius: float = 0.1
    start_jitter: float = 0.02
    queries_per_place: int = 4
    baseline: bool = True  # also run the random-walk baseline on every task

    def __post_init__(self):
        for name in ("guide_targets", "tasks"):
            value = getattr(self, name)
            if isinstance(value, str):
                object.__setattr__(self, name, tuple(v.strip() for v in value.split(",") if v.strip()))
            else:
                object.__setattr__(self, name, tuple(value))
        problems = []
        for name, allowed in (("policy", POLICIES), ("rules", RULES), ("goal_by", GOALS_BY), ("place_unit", UNITS),
                              ("features", FEATURES), ("word_binding", BINDINGS), ("walk", WALKS),
                              ("texture_filter", ("nearest", "mip")), ("perception", PERCEPTIONS)):
            if getattr(self, name) not in allowed:
                problems.append(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        for name in ("explore_moves", "guide_leg_moves", "windows", "place_capacity", "action_capacity",
                     "assoc_capacity", "nav_moves", "queries_per_place", "age_max", "et_max",
                     "hypotheses", "goal_hypotheses", "encoder_steps", "encoder_dim"):
            if getattr(self, name) < 1:
                problems.append(f"{name} must be at least 1, got {getattr(self, name)}")
        for name in ("action_seconds", "sigma", "success_radius", "guide_arrive", "guide_spin"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} must be positive, got {getattr(self, name)}")
        for name in ("image_noise", "action_noise", "start_jitter", "failure_penalty", "image_blur"):
            if not 0 <= getattr(self, name) < math.inf:
                problems.append(f"{name} must be finite and >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.wander_steer <= 1.0:
            problems.append(f"wander_steer is a fraction of full wheel speed in [0, 1], got {self.wander_steer}")
        if self.guide_spin > 1.0:
            problems.append(f"guide_spin is a fraction of full wheel speed, at most 1, got {self.guide_spin}")
        if not -1.0 <= self.nav_brightness <= 1.0:
            problems.append(f"nav_brightness must be in [-1, 1], got {self.nav_brightness}")
        if self.policy == "guide" and self.explore_moves < self.guide_leg_moves:
            problems.append("explore_moves must be at least guide_leg_moves with the guide policy")
        if problems:
            raise ValueError("; ".join(problems))

    def with_overrides(self, assignments: typing.Iterable[str]) -> "Config":
        """`key=value` strings (the sweep's --set) applied with each field's type; a bad
        key or value is a ValueError naming it."""
        fields = {f.name: f for f in dataclasses.fields(self)}
        changes = {}
        for item in assignments:
            key, sep, text = item.partition("=")
            key = key.strip()
            if not sep or key not in fields:
                raise ValueError(f"--set {item!r}: expected key=value with key one of {', '.join(fields)}")
            current = getattr(self, key)
            try:
                if isinstance(current, bool):
                    if text.lower() not in ("true", "false", "1", "0"):
                        raise ValueError("expected true or false")
                    value = text.lower() in ("true", "1")
                elif isinstance(current, int):
                    value = int(text)
                elif isinstance(current, float):
                    value = float(text)
                    if not math.isfinite(value):
                        raise ValueError("not finite")
                else:
                    value = text
            except ValueError as error:
                raise ValueError(f"--set {item!r}: {key} needs a {type(current).__name__} ({error})") from None
            changes[key] = value
        return dataclasses.replace(self, **changes)

    @property
    def encoder(self) -> encoder_lib.EncoderConfig:
        """The learned encoder's settings (`features="learned"`); its training views get the
        exploration's image noise."""
        return encoder_lib.EncoderConfig(steps=self.encoder_steps, out_dim=self.encoder_dim, noise=self.image_noise)

    @property
    def feature_dim(self) -> int:
        """The memory layer's input dimension: 24 × 24 raw pixels or the encoder's output."""
        return 576 if self.features == "raw" else self.encoder_dim

    @property
    def num_images(self) -> int:
        """Images an exploration takes: one per move plus one at the start of each leg."""
        if self.policy == "random":
            return self.explore_moves + 1
        return (self.explore_moves // self.guide_leg_moves) * (self.guide_leg_moves + 1)

    def tasks_for(self, world: env.World) -> tuple:
        """The tasks as ((kind, index), (kind, index)) start/goal pairs, checked against the
        world's places. A token is "spawn" (start only), a place word, or "train:K", the
        K-th image of the exploration (the paper's Fig. 12 goals: the 40th and 100th
        training images)."""
        words = tuple(world.places)
        tasks = self.tasks or tuple(f"spawn>{p}" for p in words)
        pairs = []
        for task in tasks:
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
                    if not 0 <= k < self.num_images:
                        raise ValueError(f"task {task!r}: {token!r} needs 0 <= K < {self.num_images} "
                                         f"(the exploration takes {self.num_images} images)")
                    ends.append(("train", k))
                elif token in words:
                    ends.append(("place", words.index(token)))
                else:
                    raise ValueError(f"task {task!r}: {token!r} is not 'spawn', 'train:K' or a place of "
                                     f"this scene (places: {', '.join(words)})")
            if ends[1][0] == "spawn":
                raise ValueError(f"task {task!r}: the goal must be a place or a training image")
            pairs.append(tuple(ends))
        return tuple(pairs)

    def guide_plan(self, world: env.World) -> tuple:
        targets = self.guide_targets or tuple(world.places)
        for word in targets:
            if word not in world.places:
                raise ValueError(f"guide target {word!r} is not a place (places: {', '.join(world.places)})")
        return targets


# Experiment 4 (Sec. 5.6) with the options that follow the paper's text (session 4, README
# "Honest status"): each guided leg first turns the robot once around at the centre, words
# are bound to the images taken at the boxes, failed fragments cost more when replanning.
# Used by scripts/reproduce.py and pinned by tests/test_experiments.py.
EXP4_PROTOCOL = types.MappingProxyType(dict(
    scene="exp3_symbols", policy="guide", guide_targets=("one", "two", "three", "four"), goal_by="word",
    tasks=("spawn>one", "spawn>two", "spawn>three", "spawn>four"), explore_moves=128, guide_leg_moves=32,
    guide_turn_around=True, guide_spin=0.2, word_binding="visit", windows=1, train_centre=True, hypotheses=4,
    nav_moves=40, failure_penalty=10.0))


def load_world(config: Config, scene: str | None = None) -> env.World:
    """The configured arena (or another, e.g. the next phase's) with its noise settings."""
    return env.load_world(scene or config.scene, action_seconds=config.action_seconds,
                          image_noise=config.image_noise, action_noise=config.action_noise,
                          blur=config.image_blur, texture_filter=config.texture_filter)


def navigation_world(world: env.World, config: Config) -> env.World:
    """The world as the robot sees it while navigating: `nav_image_noise` (when set) and
    `nav_brightness`, the robustness conditions of issues 5 and 7."""
    noise = world.image_noise if config.nav_image_noise < 0 else config.nav_image_noise
    return dataclasses.replace(world, image_noise=noise, brightness=world.brightness + config.nav_brightness)


def learner_params(config: Config) -> learner.LearnerParams:
    base = memory.Params.soinn() if config.rules == "soinn" else memory.Params()
    mem = dataclasses.replace(base, age_max=config.age_max, et_max=config.et_max)
    from soiam_jax import assoc
    return learner.LearnerParams(places=mem, actions=mem, assoc=assoc.AssocParams(age_threshold=config.age_threshold))


def init_state(config: Config, dim: int | None = None) -> learner.LearnerState:
    """Empty memories sized by the config; `dim` is the feature dimension (default
    `config.feature_dim`)."""
    return learner.init(place_dim=config.feature_dim if dim is None else dim, action_dim=2, place_capacity=config.place_capacity,
                        action_capacity=config.action_capacity, assoc_capacity=config.assoc_capacity)


@memory._pytree_dataclass
class Rollout:
    """What an exploration saw, before any learning: the images in the order they were
    taken, legs × (moves + 1) of them, with the true poses and the actions."""

    images: Array  # [L, M + 1, H, W] camera images of each leg (the first before any move)
    poses: Array  # [L, M + 1, 3] true pose of each image
    actions: Array  # [L, M, 2] the action of each move


@memory._pytree_dataclass
class Trace:
    """The exploration, for evaluation: true poses and centre features of every image, and
    the input layer those features came from."""

    poses: Array  # [N, 3] true pose of each image (N = legs × (moves + 1))
    centre: Array  # [N, D] centre-window feature of each image (the memory's input space)
    move_from: Array  # [T] index into poses of each move's first image
    actions: Array  # [T, 2]
    windows: Array  # [N, 576] raw centre window of each image (for pictures)
    encoder: dict | None = None  # learned encoder parameters (`features="learned"`), else None


def rollout(world: env.World, config: Config, key: Array) -> Rollout:
    """Drive the exploration (Sec. 5.2; Experiment 4's guide with `policy="guide"`) and
    take its images. The random walk is one leg from the spawn site; the guide runs legs of
    `guide_leg_moves` moves, each from the centre with a random heading, to the guide
    targets in turn, turning clockwise for odd-numbered targets (Table 2). Neither policy
    reads the memory, so driving first and learning after (`learn`) gives the same
    memories as interleaving the two."""
    if config.policy == "random":
        legs, moves = 1, config.explore_moves
        targets = jnp.zeros((1, 2), jnp.float32)
    else:
        legs, moves = config.explore_moves // config.guide_leg_moves, config.guide_leg_moves
        words = config.guide_plan(world)
        targets = jnp.asarray([world.places[w][:2] for w in words], jnp.float32)

    wanders = config.policy == "random" and config.walk == "wander"

    def leg(_, inputs):
        k, index = inputs
        k_reset, k_obs, k_moves = jax.random.split(k, 3)
        target = targets[index % targets.shape[0]]
        clockwise = (index % targets.shape[0]) % 2 == 0  # targets 1, 3, ... (1-based) are odd
        s = env.reset(world, k_reset)

        def move(carry, k):
            s, turned, blocked = carry
            k_act, k_obs = jax.random.split(k)
            pose = env.pose(world, s)
            if wanders:
                action = policies.wander_action(k_act, blocked, config.wander_steer)
            elif config.policy == "random":
                action = policies.random_action(k_act, pose)
            else:
                action = policies.guide_action(pose, target, clockwise, arrive=config.guide_arrive,
                                               max_spin=config.guide_spin)
                circling = config.guide_turn_around & (turned < 2 * jnp.pi)
                action = jnp.where(circling, policies.spin_action(clockwise, config.guide_spin), action)
            s = env.step(world, s, action)
            after = env.pose(world, s)
            if wanders:
                blocked = policies.bumped(pose, after, action, world.action_seconds)
            carry = (s, turned + policies.turned(pose, after, clockwise), blocked)
            return carry, (env.observe(world, s, k_obs), after, action)

        first = (env.observe(world, s, k_obs), env.pose(world, s))
        _, (images, poses, actions) = jax.lax.scan(move, (s, jnp.float32(0.0), jnp.bool_(False)),
                                                jax.random.split(k_moves, moves))
        return None, (jnp.concatenate([first[0][None], images]), jnp.concatenate([first[1][None], poses]), actions)

    _, (images, poses, actions) = jax.lax.scan(leg, None, (jax.random.split(key, legs), jnp.arange(legs)))
    return Rollout(images=images, poses=poses, actions=actions)


def train_encoder(config: Config, key: Array, seen: Rollout) -> dict:
    """The learned input layer (issue 7): an encoder trained on this exploration's own
    images, each leg a segment (a guided leg starts elsewhere than the last one ended)."""
    legs, n = seen.images.shape[:2]
    segments = jnp.repeat(jnp.arange(legs), n)
    params, _ = encoder_lib.train_encoder(key, seen.images.reshape((legs * n,) + seen.images.shape[2:]),
                                          config.encoder, segments)
    return params


def learn(config: Config, key: Array, state: learner.LearnerState, seen: Rollout,
          encoder: dict | None = None) -> tuple[learner.LearnerState, Trace]:
    """Learn an exploration online (Fig. 3): each image once, in the order it was taken --
    its `windows` training sub-images into the image memory, then the move's action and the
    association from the previous image (`learner.observe_next`). Features are raw windows
    or, given `encoder`, their learned features. With the guide, a move whose action is
    exactly zero (the guide has arrived and waits out its leg) is not learned: standing still is no move
    (session 4; results recorded before it learned those frames too)."""
    params = learner_params(config)
    legs, n = seen.images.shape[:2]
    featurize = functools.partial(encoder_lib.place_features, encoder)

    windows = jax.vmap(jax.vmap(features.centre_window))(seen.images)  # [L, M + 1, 576], the test windows
    centres = featurize(windows)  # each image's feature, computed once

    def leg(st, inputs):
        images, centre, actions, k = inputs
        keys = jax.random.split(k, n)
        st = learner.learn_image(params, st, featurize(_train_windows(config, keys[0], images[0])))

        def move(st, inputs):
            image, before, after, action, k_win = inputs
            new, _ = learner.observe_next(params, st, before, action, featurize(_train_windows(config, k_win, image)),
                                          after, config.place_unit)
            if config.policy != "guide":  # only the guide stands still (random actions are never exactly 0)
                return new, None
            # The guide's zero action means its leg is over: standing still teaches nothing.
            return jax.tree.map(lambda a, b: jnp.where(jnp.any(action != 0), a, b), new, st), None

        st, _ = jax.lax.scan(move, st, (images[1:], centre[:-1], centre[1:], actions, keys[1:]))
        return st, None

    state, _ = jax.lax.scan(leg, state, (seen.images, centres, seen.actions, jax.random.split(key, legs)))
    moves = n - 1
    move_from = (jnp.arange(legs)[:, None] * n + jnp.arange(moves)[None, :]).reshape(-1)
    trace = Trace(poses=seen.poses.reshape(-1, 3), centre=centres.reshape(legs * n, -1), move_from=move_from,
                  actions=seen.actions.reshape(-1, 2), windows=windows.reshape(legs * n, -1), encoder=encoder)
    return state, trace


def explore(world: env.World, config: Config, key: Array, state: learner.LearnerState,
            encoder: dict | None = None) -> tuple[learner.LearnerState, Trace]:
    """Explore and learn online: `rollout`, then (with `features="learned"`) train the
    encoder on what was seen unless one is given (a later phase keeps the first phase's,
    so its memories stay in one feature space), then `learn`. Returns the memories and
    the trace; `trace.encoder` is the input layer used."""
    if config.features == "raw" and encoder is not None:
        raise ValueError("an encoder was given but config.features is 'raw'")
    made = None if encoder is None else jax.eval_shape(encoder_lib.encode, encoder, jnp.zeros(576)).shape[-1]
    if made is not None and made != config.feature_dim:
        raise ValueError(f"the encoder makes {made}-d features but config.encoder_dim is {config.feature_dim}")
    if state.places.dim != config.feature_dim:
        raise ValueError(f"the memory holds {state.places.dim}-d features but config.features={config.features!r} "
                         f"makes {config.feature_dim}-d ones")
    k_drive, k_encoder, k_learn = jax.random.split(key, 3)
    seen = rollout(world, config, k_drive)
    if config.features == "learned" and encoder is None:
        encoder = train_encoder(config, k_encoder, seen)
    return learn(config, k_learn, state, seen, encoder)


def _train_windows(config, key, image):
    spread = None if config.window_spread < 0 else config.window_spread
    return features.train_windows(key, image, config.windows, spread=spread, include_centre=config.train_centre)


def _jitter(pose, key, xy, yaw):
    noise = jax.random.uniform(key, (3,), minval=-1.0, maxval=1.0) * jnp.array([xy, xy, yaw])
    return jnp.asarray(pose, jnp.float32) + noise


@memory._pytree_dataclass
class Views:
    """Every camera view and start pose the evaluation needs, rendered in one batch (one
    physics `forward` in the program instead of one per use, which keeps compiling short)."""

    goal: Array  # [P, D] centre window at each place's site
    bind: Array  # [P, B, D] jittered views of each place, shown with its word
    query: Array  # [P, Q, D] jittered views of each place, for recall@1
    query_place: Array  # [P, Q] int32 the place each query shows
    starts: env.EnvState  # [T] start state of every task


def _views(world: env.World, config: Config, key: Array, starts: Array, from_spawn: Array,
           encoder: dict | None = None) -> Views:
    words = tuple(world.places)
    p, q, b, t = len(words), config.queries_per_place, 4, starts.shape[0]
    sites = jnp.asarray([world.places[w] for w in words], jnp.float32)
    k_pose, k_yaw, k_view = jax.random.split(key, 3)
    jitter = jax.vmap(lambda pose, k, yaw: _jitter(pose, k, config.start_jitter, yaw), in_axes=(0, 0, None))
    bind = jitter(jnp.repeat(sites, b, axis=0), jax.random.split(k_pose, p * b), 0.1)
    query = jitter(jnp.repeat(sites, q, axis=0), jax.random.split(jax.random.fold_in(k_pose, 1), p * q), 0.2)
    start = jitter(starts, jax.random.split(jax.random.fold_in(k_pose, 2), t), 0.1)
    spawn_yaw = jax.random.uniform(k_yaw, (t,), minval=-jnp.pi, maxval=jnp.pi)
    spawn = jnp.asarray(world.spawns[0], jnp.float32)
    start = jnp.where(from_spawn[:, None], jnp.concatenate([jnp.broadcast_to(spawn[:2], (t, 2)), spawn_yaw[:, None]], 1),
                      start)
    poses = jnp.concatenate([sites, bind, query, start])
    k_state, k_obs = jax.random.split(k_view)
    states = jax.vmap(lambda k, pose: env.reset_at(world, k, pose))(jax.random.split(k_state, poses.shape[0]), poses)
    windows = jax.vmap(lambda s, k: features.centre_window(env.observe(world, s, k)))(
        states, jax.random.split(k_obs, poses.shape[0]))
    windows = encoder_lib.place_features(encoder, windows)
    return Views(goal=windows[:p], bind=windows[p:p + p * b].reshape(p, b, -1),
                 query=windows[p + p * b:p + p * b + p * q].reshape(p, q, -1),
                 query_place=jnp.repeat(jnp.arange(p), q).reshape(p, q),
                 starts=jax.tree.map(lambda a: a[p + p * b + p * q:], states))


def _at_place(world: env.World, config: Config, trace: Trace) -> Array:
    """[P, N] bool: exploration image n was taken at place p -- within `success_radius` of
    its site, facing its block (±0.5 rad)."""
    sites = jnp.asarray([world.places[w] for w in world.places], jnp.float32)
    near = jnp.linalg.norm(trace.poses[None, :, :2] - sites[:, None, :2], axis=-1) <= config.success_radius
    facing = jnp.abs(jnp.angle(jnp.exp(1j * (trace.poses[None, :, 2] - sites[:, None, 2])))) <= 0.5
    return near & facing


def goal_places(world: env.World, config: Config, places: memory.MemoryState, views: Views, trace: Trace,
                among: Array | None = None) -> tuple[Array, Array]:
    """(cluster [P], places [P, C] bool) of every place of the world; cluster -1 if it is
    off the map. `places` is the goal as a set (a word names every place it is bound to).

    `goal_by="image"`: the image seen at the site, localized. `"word"` (Sec. 5.5): the word
    is bound (`symbols.bind_index`) to the exploration's own images taken at the place --
    the teacher names the place when the robot is there, as the guide does on arriving at
    each box (Sec. 5.6, "binding the symbol to the training data during the learning
    phase") -- or, with `word_binding="views"` or for a place the exploration never
    reached, to views of the place shown with the word."""
    words = tuple(world.places)
    labels = memory.place_labels(places, config.place_unit)
    c = places.capacity
    if config.goal_by == "image":
        cluster = jax.vmap(lambda x: localize.localize(places, x, config.sigma, labels, among)[0])(views.goal)
        return cluster, jnp.arange(c)[None, :] == cluster[:, None]
    visited = _at_place(world, config, trace)
    if config.word_binding == "views":
        visited = jnp.zeros_like(visited)
    lexicon = symbols.init(words, slots_per_word=8, dim=places.dim)
    for i in range(len(words)):
        seen = jnp.where(visited[i][:, None], trace.centre, jnp.nan)  # rows that are not finite bind nothing
        shown = jnp.where(jnp.any(visited[i]), jnp.nan, views.bind[i])
        lexicon = symbols.bind_index(lexicon, i, places, jnp.concatenate([seen, shown]))
    index = jnp.arange(len(words))
    cluster = jax.vmap(lambda i: symbols.place_of_index(lexicon, i, places, labels)[0])(index)
    return cluster, jax.vmap(lambda i: symbols.places_of_index(lexicon, i, places, labels))(index)


def _recall_at_1(world, config, places, trace, views):
    words = tuple(world.places)
    labels = memory.place_labels(places, config.place_unit)
    explored = labels[memory.predict(places, trace.centre)[0]]  # [N] place of every exploration image
    c = places.capacity
    contains = jnp.zeros((len(words), c + 1), bool).at[
        jnp.arange(len(words))[:, None], jnp.where(_at_place(world, config, trace), explored[None, :], c)].set(True)[:, :c]
    cluster, _, ok = jax.vmap(lambda x: localize.localize(places, x, config.sigma, labels))(
        views.query.reshape(-1, places.dim))
    hits = ok & contains[views.query_place.reshape(-1), jnp.maximum(cluster, 0)]
    return jnp.mean(hits.astype(jnp.float32))


def _map_quality(the_map, places, trace, unit):
    labels = memory.place_labels(places, unit)[memory.predict(places, trace.centre)[0]]
    src, dst = labels[trace.move_from], labels[trace.move_from + 1]
    c = places.capacity
    truth = jnp.zeros((c, c), bool).at[jnp.where(src != dst, src, c), dst].set(True, mode="drop")
    edges = jnp.isfinite(the_map.cost)
    both = jnp.sum(edges & truth)
    precision = jnp.where(jnp.any(edges), both / jnp.maximum(jnp.sum(edges), 1), jnp.nan)
    recall = jnp.where(jnp.any(truth), both / jnp.maximum(jnp.sum(truth), 1), jnp.nan)
    return precision.astype(jnp.float32), recall.astype(jnp.float32)


def toward_goal(final: Array, start: Array, target: Array, sites: Array, radius: float | Array) -> Array:
    """Whether a run ended on the goal's way (the paper's Table 2 reading, "the times that a
    robot goes in the correct path", Sec. 5.6), from ground truth: the final position (x, y)
    is within `radius` of the goal `target` (a success), or at most half the start's
    distance from it and nearer to it than to any other place's site of `sites` [P, 2]
    (sites within 1 mm of the goal, its own and its other words', do not count as others).
    Looser than `success`. NaN positions (no baseline) give False."""
    d_goal = jnp.linalg.norm(final - target)
    others = jnp.linalg.norm(sites - final[None, :], axis=-1)
    same_site = jnp.linalg.norm(sites - target[None, :], axis=-1) < 1e-3
    nearest_other = jnp.min(jnp.where(same_site, jnp.inf, others))
    return (d_goal <= radius) | ((d_goal <= 0.5 * jnp.linalg.norm(start - target)) & (d_goal < nearest_other))


def evaluate(world: env.World, config: Config, key: Array, state: learner.LearnerState, trace: Trace) -> dict:
    """Build the map, navigate every task in closed loop, and score it all (module doc).
    `world` is the arena navigated, seen through `navigation_world`; features go through
    the trace's input layer (`trace.encoder`)."""
    world = navigation_world(world, config)
    params = learner_params(config)
    the_map = learner.build_map(params, state, unit=config.place_unit)
    k_views, k_tasks = jax.random.split(key)
    words = tuple(world.places)
    pairs = config.tasks_for(world)
    sites = jnp.asarray([world.places[w] for w in words], jnp.float32)
    start_kind = [s[0] for s, _ in pairs]
    start_index = jnp.asarray([s[1] for s, _ in pairs], jnp.int32)
    start_poses = jnp.where(jnp.asarray([k == "train" for k in start_kind])[:, None], trace.poses[start_index],
                            sites[jnp.minimum(start_index, len(words) - 1)])
    from_spawn = jnp.asarray([k == "spawn" for k in start_kind])
    goal_is_train = jnp.asarray([g[0] == "train" for _, g in pairs])
    goal_index = jnp.asarray([g[1] for _, g in pairs], jnp.int32)
    views = _views(world, config, k_views, start_poses, from_spawn, trace.encoder)
    labels = memory.place_labels(state.places, config.place_unit)
    among = localize.on_map(the_map.cost, labels) if config.localize_on_map else None
    clusters_of_place, places_of_place = goal_places(world, config, state.places, views, trace, among)
    train_goal = jax.vmap(lambda x: localize.localize(state.places, x, config.sigma, labels, among)[0])(
        trace.centre[goal_index])
    goals = jnp.where(goal_is_train, train_goal, clusters_of_place[jnp.minimum(goal_index, len(words) - 1)])
    targets = jnp.where(goal_is_train[:, None], trace.poses[goal_index, :2],
                        sites[jnp.minimum(goal_index, len(words) - 1), :2])
    # The goal as a set of places: the k nearest nodes of the goal image (k = 1: its place).
    goal_image = jnp.where(goal_is_train[:, None], trace.centre[goal_index],
                           views.goal[jnp.minimum(goal_index, len(words) - 1)])
    near_goal = jax.vmap(lambda x: localize.candidates(state.places, x, config.sigma, labels,
                                                       config.goal_hypotheses, among))(goal_image)
    one_goal = jnp.arange(state.places.capacity)[None, :] == goals[:, None]
    by_image = goal_is_train | (config.goal_by == "image")
    named = places_of_place[jnp.minimum(goal_index, len(words) - 1)] | one_goal  # a word names all its places
    goal_masks = jnp.where(by_image[:, None], near_goal | one_goal, named)

    def task(start, goal, goal_mask, target, k):
        result = navigate.run(world, state.places, the_map, start, goal, k, config.nav_moves, config.sigma,
                              baseline_target=target if config.baseline else None, radius=config.success_radius,
                              labels=labels, goal_mask=goal_mask, hypotheses=config.hypotheses,
                              among=among, encoder=trace.encoder, failure_penalty=config.failure_penalty,
                              walk=config.walk, wander_steer=config.wander_steer,
                              oracle=(trace.poses, trace.windows) if config.perception == "oracle" else None)
        episode, base_success = result if config.baseline else (result, jnp.bool_(False))
        episode = dataclasses.replace(episode, outcome=jnp.where(goal < 0, navigate.LOST, episode.outcome))
        final = episode.poses[-1]
        success = jnp.linalg.norm(final[:2] - target) <= config.success_radius
        driven = jnp.sum(jnp.linalg.norm(jnp.diff(episode.poses[:, :2], axis=0), axis=-1))
        shortest = jnp.linalg.norm(episode.poses[0, :2] - target)
        spl = jnp.where(success, shortest / jnp.maximum(jnp.maximum(driven, shortest), 1e-6), 0.0)
        toward = toward_goal(final[:2], episode.poses[0, :2], target, sites[:, :2], config.success_radius)
        base_toward = toward_goal(episode.baseline_poses[-1, :2], episode.poses[0, :2], target, sites[:, :2],
                                  config.success_radius)
        # Place recognition at the start, from ground truth: where was the exploration image
        # nearest (in feature space) to the start view taken, against where the robot is?
        start_feature = encoder_lib.place_features(trace.encoder, features.centre_window(episode.images[0]))
        nearest = jnp.argmin(jnp.sum(jnp.square(trace.centre - start_feature), axis=-1))
        heading_error = jnp.abs(jnp.angle(jnp.exp(1j * (trace.poses[nearest, 2] - episode.poses[0, 2]))))
        position_error = jnp.linalg.norm(trace.poses[nearest, :2] - episode.poses[0, :2])
        return episode, dict(success=success, spl=spl, outcome=episode.outcome, moves=episode.moves,
                             replans=episode.replans, path_found=episode.first_plan.reachable,
                             plan_fragments=episode.first_plan.num_fragments, goal_cluster=goal,
                             path_length=driven, baseline_success=base_success, toward_goal=toward,
                             baseline_toward_goal=config.baseline & base_toward,
                             start_heading_error=heading_error, start_position_error=position_error)

    episodes, per_task = jax.vmap(task)(views.starts, goals, goal_masks, targets,
                                                  jax.random.split(k_tasks, len(pairs)))
    precision, recall = _map_quality(the_map, state.places, trace, config.place_unit)
    metrics = dict(
        per_task,
        place_clusters=memory.num_clusters(state.places), action_clusters=memory.num_clusters(state.actions),
        place_nodes=jnp.sum(state.places.alive), associations=jnp.sum(state.assoc.valid),
        map_edges=jnp.sum(jnp.isfinite(the_map.cost)),
        recall_at_1=_recall_at_1(world, config, state.places, trace, views),
        map_precision=precision, map_recall=recall,
        place_of_goal=clusters_of_place,
    )
    return dict(map=the_map, episodes=episodes, metrics=metrics)


def run(world: env.World, config: Config, key: Array, state: learner.LearnerState | None = None) -> dict:
    """Explore + learn from `state` (empty memories if None), then evaluate. One seed."""
    k_explore, k_eval = jax.random.split(key)
    state = init_state(config) if state is None else state
    state, trace = explore(world, config, k_explore, state)
    out = evaluate(world, config, k_eval, state, trace)
    return dict(out, state=state, trace=trace, encoder=trace.encoder)


def compile_run(config: Config, world: env.World | None = None):
    """(world, jitted seeds -> results): `fn(keys [S])` runs S seeds as one `jit(vmap)`."""
    world = world or load_world(config)
    config.tasks_for(world)  # fail on bad tasks before compiling
    if config.policy == "guide":
        config.guide_plan(world)
    return world, jax.jit(jax.vmap(lambda k: run(world, config, k)))
