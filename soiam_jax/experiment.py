"""One seed's whole experiment as a pure function of a PRNG key (paper Sec. 4.3, 5.3-5.6).

Explore (random walk or the guide, `rollout`) and learn **online** (`learn`): every move's
image, action and next image go through the two memory layers and into the associative
layer in one `lax.scan`, each image once, in the order taken (Fig. 3); then build the map
and navigate the configured tasks in closed loop with the navigator `nav.navigator` names
(`soiam_jax.navigators.registry`: its setup, goals and episodes), scored against the
simulator's ground truth (`soiam_jax.metrics`). `Config` (`soiam_jax.config`) is static
(hashable): close over it; the world is a pytree, an argument of the program (or closed
over), so every seed and every arena of one structure share one compilation
(`seed_stages`, `soiam_jax.programs`). Several training phases (Experiment 2) continue from the
previous memories: `explore` takes and returns the learner state (and, with learned
features, takes the first phase's `trace.encoder`, so that every phase learns in one
feature space). The paper's experiments as data: `soiam_jax.protocols`.

Defaults that deviate from the paper, each chosen by measurement (docs/findings.md): places
are single memory nodes (`memory.place_unit="node"`), nodes are never deleted
(`memory.et_max`), and the robot and its goal localize among nodes of map places only
(`nav.localize_on_map`); with the paper's rules every run ended without a path.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from soiam_jax import encoder as encoder_lib
from soiam_jax import assoc, batching, features, learner, localize, memory, metrics, navigate, navigators, symbols
from soiam_jax import views as views_lib
from soiam_jax.config import Config
from soiam_jax.navigators import perception
from soiam_jax.world import env, policies

Array = jax.Array

__all__ = ["Config", "Rollout", "Trace", "rollout", "learn", "explore", "evaluate", "run", "compile_run", "run_navigators",
           "load_world", "navigation_world", "learner_params", "init_state", "goal_places", "check", "seed_stages",
           "program_ident"]


def load_world(config: Config, scene: str | None = None) -> env.World:
    """The configured arena (or another, e.g. the next phase's) with its noise settings."""
    return env.load_world(scene or config.world.scene, action_seconds=config.world.action_seconds,
                          image_noise=config.world.image_noise, action_noise=config.world.action_noise,
                          blur=config.world.image_blur, texture_filter=config.world.texture_filter)


def navigation_world(world: env.World, config: Config) -> env.World:
    """The world as the robot sees it while navigating: `nav.image_noise` (when set) and
    `nav.brightness`: the robustness conditions (more noise, a lighting change)."""
    noise = world.image_noise if config.nav.image_noise < 0 else config.nav.image_noise
    return dataclasses.replace(world, image_noise=noise, brightness=world.brightness + config.nav.brightness)


def learner_params(config: Config) -> learner.LearnerParams:
    """The memory rules (`memory.rules`: SOINN's options or the paper's literal ones, Sec. 4.1)."""
    m = config.memory
    base = memory.Params.soinn() if m.rules == "soinn" else memory.Params()
    mem = dataclasses.replace(base, age_max=m.age_max, et_max=m.et_max)
    return learner.LearnerParams(places=mem, actions=mem, assoc=assoc.AssocParams(age_threshold=m.age_threshold))


def init_state(config: Config, dim: int | None = None) -> learner.LearnerState:
    """Empty memories sized by the config; `dim` is the feature dimension (default
    `config.feature_dim`)."""
    m = config.memory
    return learner.init(place_dim=config.feature_dim if dim is None else dim, action_dim=2,
                        place_capacity=m.place_capacity, action_capacity=m.action_capacity,
                        assoc_capacity=m.assoc_capacity)


@memory._pytree_dataclass
class Rollout:
    """What an exploration saw, before any learning: the images in the order they were
    taken, legs × (moves + 1) of them, with the true poses and the actions."""

    images: Array  # [L, M + 1, H, W] camera images of each leg (the first before any move)
    poses: Array  # [L, M + 1, 3] true pose of each image
    actions: Array  # [L, M, 2] the action of each move
    named: Array | None = None  # [L] int32 the word (index in `world.words`) the guide names at each leg's end; -1 none


@memory._pytree_dataclass
class Trace:
    """The exploration, for evaluation: true poses and centre features of every image, and
    the input layer those features came from."""

    poses: Array  # [N, 3] true pose of each image (N = legs × (moves + 1))
    centre: Array  # [N, D] centre-window feature of each image (the memory's input space)
    move_from: Array  # [T] index into poses of each move's first image
    actions: Array  # [T, 2]
    windows: Array  # [N, 576] raw centre window of each image (for pictures)
    strips: Array  # [N, 24, W] each image's centre rows over its whole width (`views.strip`, the view map's)
    encoder: dict | None = None  # learned encoder parameters (`memory.features="learned"`), else None
    named: Array | None = None  # [N] int32 the word the guide named at each image (a leg's last), -1 none


def rollout(world: env.World, config: Config, key: Array) -> Rollout:
    """Drive the exploration (Sec. 5.2; Experiment 4's guide with `policy="guide"`) and
    take its images. The random walk is one leg from the spawn site; the guide runs legs of
    `guide_leg_moves` moves, each from the spawn with a random heading, to the guide
    targets in turn along its route round the boxes in the way (`world.routes`), turning
    clockwise for odd-numbered targets (Table 2). Neither policy
    reads the memory, so driving first and learning after (`learn`) gives the same
    memories as interleaving the two."""
    if config.explore.policy == "random":
        legs, moves = 1, config.explore.moves
        targets, headings = jnp.zeros((1, 2), jnp.float32), jnp.zeros(1, jnp.float32)
        ways = jnp.zeros((1, 1, 2), jnp.float32)
    else:
        legs, moves = config.explore.moves // config.explore.guide_leg_moves, config.explore.guide_leg_moves
        words = config.guide_plan(world)
        order = jnp.asarray([world.words.index(w) for w in words], jnp.int32)
        plan = world.sites[order]
        targets, headings = plan[:, :2], plan[:, 2]
        ways = world.routes[order]  # [T, W, 2]: around the boxes in the way, ending at the place

    wanders = config.explore.policy == "random" and config.explore.walk == "wander"

    def leg(_, inputs):
        k, index = inputs
        k_reset, k_obs, k_moves = jax.random.split(k, 3)
        target = targets[index % targets.shape[0]]
        heading = headings[index % targets.shape[0]]
        route = ways[index % targets.shape[0]]
        clockwise = (index % targets.shape[0]) % 2 == 0  # targets 1, 3, ... (1-based) are odd
        s = env.reset(world, k_reset, random_yaw=not config.explore.guide_dock)
        # From a dock the legs' turns around would coincide: the first spin move is a random part
        # of one, so their views interleave (the turn is recorded, so odometry still knows it).
        first_spin = jax.random.uniform(jax.random.fold_in(k_reset, 1), (), minval=0.1, maxval=1.0) if config.explore.guide_dock else 1.0

        def move(carry, k):
            s, turned, blocked, way, driven = carry
            k_act, k_obs = jax.random.split(k)
            pose = env.pose(world, s)
            if wanders:
                action = policies.wander_action(k_act, blocked, config.explore.wander_steer)
            elif config.explore.policy == "random":
                action = policies.random_action(k_act, pose)
            else:
                action, way, driven = policies.guide_move(pose, way, driven, turned, route, target, heading, clockwise, first_spin,
                                                          policies.GuideSettings.of(config.explore))
            s = env.step(world, s, action)
            after = env.pose(world, s)
            if wanders:
                blocked = policies.bumped(pose, after, action, world.action_seconds)
            # Only the turn around counts: steering on the way no longer reopens it.
            circled = config.explore.policy == "guide" and config.explore.guide_turn_around
            carry = (s, turned + jnp.where(circled & (turned < 2 * jnp.pi), policies.turned(pose, after, clockwise), 0.0),
                     blocked, way, driven)
            return carry, (env.observe(world, s, k_obs), after, action)

        first = (env.observe(world, s, k_obs), env.pose(world, s))
        start = batching.like_key((s, jnp.float32(0.0), jnp.bool_(False), jnp.int32(0), jnp.bool_(False)), k_moves)
        _, (images, poses, actions) = jax.lax.scan(move, start, jax.random.split(k_moves, moves))
        return None, (jnp.concatenate([first[0][None], images]), jnp.concatenate([first[1][None], poses]), actions)

    _, (images, poses, actions) = jax.lax.scan(leg, None, (jax.random.split(key, legs), jnp.arange(legs)))
    # The guide names the place it took the robot to when the leg is over (Sec. 5.6); a walk names nothing.
    named = (order[jnp.arange(legs) % order.shape[0]] if config.explore.policy == "guide"
             else jnp.full(legs, -1, jnp.int32))
    return Rollout(images=images, poses=poses, actions=actions, named=named)


def encoder_config(config: Config) -> encoder_lib.EncoderConfig:
    """The learned encoder's settings (`memory.features="learned"`); its training views get
    the exploration's image noise."""
    return encoder_lib.EncoderConfig(steps=config.memory.encoder_steps, out_dim=config.memory.encoder_dim,
                                     noise=config.world.image_noise)


def train_encoder(config: Config, key: Array, seen: Rollout) -> dict:
    """The learned input layer (`memory.features="learned"`): an encoder trained on this exploration's own
    images, each leg a segment (a guided leg starts elsewhere than the last one ended)."""
    legs, n = seen.images.shape[:2]
    segments = jnp.repeat(jnp.arange(legs), n)
    params, _ = encoder_lib.train_encoder(key, seen.images.reshape((legs * n,) + seen.images.shape[2:]),
                                          encoder_config(config), segments)
    return params


def learn(config: Config, key: Array, state: learner.LearnerState, seen: Rollout,
          encoder: dict | None = None) -> tuple[learner.LearnerState, Trace]:
    """Learn an exploration online (Fig. 3): each image once, in the order it was taken --
    its `windows` training sub-images into the image memory, then the move's action and the
    association from the previous image (`learner.observe_next`). Features are raw windows
    or, given `encoder`, their learned features. With the guide, a move whose action is
    exactly zero (the guide has arrived and waits out its leg) is not learned: standing still is no move."""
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
                                          after, config.memory.place_unit)
            if config.explore.policy != "guide":  # only the guide stands still (random actions are never exactly 0)
                return new, None
            # The guide's zero action means its leg is over: standing still teaches nothing.
            return jax.tree.map(lambda a, b: jnp.where(jnp.any(action != 0), a, b), new, st), None

        st, _ = jax.lax.scan(move, st, (images[1:], centre[:-1], centre[1:], actions, keys[1:]))
        return st, None

    state, _ = jax.lax.scan(leg, batching.like_key(state, key),
                            (seen.images, centres, seen.actions, jax.random.split(key, legs)))
    moves = n - 1
    move_from = (jnp.arange(legs)[:, None] * n + jnp.arange(moves)[None, :]).reshape(-1)
    named = jnp.full((legs, n), -1, jnp.int32)
    if seen.named is not None:  # at a leg's last image
        named = named.at[:, -1].set(seen.named)
    trace = Trace(poses=seen.poses.reshape(-1, 3), centre=centres.reshape(legs * n, -1), move_from=move_from,
                  actions=seen.actions.reshape(-1, 2), windows=windows.reshape(legs * n, -1),
                  strips=jax.vmap(views_lib.strip)(seen.images.reshape((legs * n,) + seen.images.shape[2:])),
                  encoder=encoder, named=named.reshape(-1))
    return state, trace


def explore(world: env.World, config: Config, key: Array, state: learner.LearnerState,
            encoder: dict | None = None) -> tuple[learner.LearnerState, Trace]:
    """Explore and learn online: `rollout`, then (with `memory.features="learned"`) train the
    encoder on what was seen unless one is given (a later phase keeps the first phase's,
    so its memories stay in one feature space), then `learn`. Returns the memories and
    the trace; `trace.encoder` is the input layer used."""
    if config.memory.features == "raw" and encoder is not None:
        raise ValueError("an encoder was given but config.memory.features is 'raw'")
    made = None if encoder is None else jax.eval_shape(encoder_lib.encode, encoder, jnp.zeros(576)).shape[-1]
    if made is not None and made != config.feature_dim:
        raise ValueError(f"the encoder makes {made}-d features but config.memory.encoder_dim is {config.feature_dim}")
    if state.places.dim != config.feature_dim:
        raise ValueError(f"the memory holds {state.places.dim}-d features but config.memory.features={config.memory.features!r} "
                         f"makes {config.feature_dim}-d ones")
    k_drive, k_encoder, k_learn = jax.random.split(key, 3)
    seen = rollout(world, config, k_drive)
    if config.memory.features == "learned" and encoder is None:
        encoder = train_encoder(config, k_encoder, seen)
    return learn(config, k_learn, state, seen, encoder)


def _train_windows(config, key, image):
    spread = None if config.memory.window_spread < 0 else config.memory.window_spread
    return features.train_windows(key, image, config.memory.windows, spread=spread, include_centre=config.memory.train_centre)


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
    words, sites = world.words, world.sites
    p, q, b, t = len(words), config.eval.queries_per_place, 4, starts.shape[0]
    k_pose, k_yaw, k_view = jax.random.split(key, 3)
    jitter = jax.vmap(lambda pose, k, yaw: _jitter(pose, k, config.eval.start_jitter, yaw), in_axes=(0, 0, None))
    bind = jitter(jnp.repeat(sites, b, axis=0), jax.random.split(k_pose, p * b), 0.1)
    query = jitter(jnp.repeat(sites, q, axis=0), jax.random.split(jax.random.fold_in(k_pose, 1), p * q), 0.2)
    start = jitter(starts, jax.random.split(jax.random.fold_in(k_pose, 2), t), 0.1)
    spawn_yaw = jax.random.uniform(k_yaw, (t,), minval=-jnp.pi, maxval=jnp.pi)
    k_r, k_angle = jax.random.split(jax.random.fold_in(k_pose, 3))  # anywhere in the disc around the spawn
    r = config.eval.spawn_jitter * jnp.sqrt(jax.random.uniform(k_r, (t,)))
    angle = jax.random.uniform(k_angle, (t,), minval=-jnp.pi, maxval=jnp.pi)
    spawn = world.spawn_poses[0][:2] + r[:, None] * jnp.stack([jnp.cos(angle), jnp.sin(angle)], axis=1)
    start = jnp.where(from_spawn[:, None], jnp.concatenate([spawn, spawn_yaw[:, None]], 1), start)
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


def goal_places(world: env.World, config: Config, places: memory.MemoryState, views: Views, trace: Trace,
                labels: Array, among: Array | None = None) -> tuple[Array, Array]:
    """(place [P], places [P, C] bool) of every place of the world; place -1 if it is
    off the map. `places` is the goal as a set (a word names every place it is bound to).

    `nav.goal_by="image"`: the image seen at the site, localized. `"word"` (Sec. 5.5): the
    word is bound (`symbols.bind_index`) to the exploration's own images where the guide
    named the place, at the end of its leg there (`named_views`; Sec. 5.6, "binding the
    symbol to the training data during the learning phase") -- or, with
    `nav.word_binding="views"` or for a place no leg named, to views of the place shown
    with the word. No pose decides it."""
    words = world.words
    c = places.capacity
    if config.nav.goal_by == "image":
        cluster = jax.vmap(lambda x: localize.localize(places, x, config.nav.sigma, labels, among)[0])(views.goal)
        return cluster, jnp.arange(c)[None, :] == cluster[:, None]
    visited = named_views(trace, len(words))
    if config.nav.word_binding == "views":
        visited = jnp.zeros_like(visited)
    lexicon = symbols.init(words, slots_per_word=8, dim=places.dim)
    for i in range(len(words)):
        seen = jnp.where(visited[i][:, None], trace.centre, jnp.nan)  # rows that are not finite bind nothing
        shown = jnp.where(jnp.any(visited[i]), jnp.nan, views.bind[i])
        lexicon = symbols.bind_index(lexicon, i, places, jnp.concatenate([seen, shown]))
    index = jnp.arange(len(words))
    cluster = jax.vmap(lambda i: symbols.place_of_index(lexicon, i, places, labels)[0])(index)
    return cluster, jax.vmap(lambda i: symbols.places_of_index(lexicon, i, places, labels))(index)


def named_views(trace: Trace, places: int) -> Array:
    """[P, N] bool: the exploration images at which the guide named each place (the last
    image of each leg to it; none after a random walk)."""
    if trace.named is None:
        return jnp.zeros((places, trace.poses.shape[0]), bool)
    return trace.named[None, :] == jnp.arange(places)[:, None]


def baseline_for(world: env.World, config: Config, target: Array) -> navigators.RandomWalkBaseline:
    """The random-walk baseline of a task to `target` (x, y): exploration's walk
    (`explore.walk`) with the navigator's move budget and the oracle stop at the success radius."""
    return navigators.RandomWalkBaseline(target=target, radius=config.eval.success_radius, max_moves=config.nav.moves,
                                         walk=config.explore.walk, wander_steer=config.explore.wander_steer,
                                         action_seconds=world.action_seconds)


def evaluate(world: env.World, config: Config, key: Array, state: learner.LearnerState, trace: Trace) -> dict:
    """Build the map, navigate every task in closed loop, and score it all from ground truth
    (`soiam_jax.metrics`). `world` is the arena navigated, seen through `navigation_world`;
    features go through the trace's input layer (`trace.encoder`). Returns the map, the
    episodes, the metrics and each task's goal mask as the navigator was given it."""
    world = navigation_world(world, config)
    params = learner_params(config)
    unit, sigma, radius = config.memory.place_unit, config.nav.sigma, config.eval.success_radius
    the_map = learner.build_map(params, state, unit=unit)
    k_views, k_tasks = jax.random.split(key)
    words, sites = world.words, world.sites
    pairs = config.tasks_for(world)
    start_kind = [s[0] for s, _ in pairs]
    start_index = jnp.asarray([s[1] for s, _ in pairs], jnp.int32)
    start_poses = jnp.where(jnp.asarray([k == "train" for k in start_kind])[:, None], trace.poses[start_index],
                            sites[jnp.minimum(start_index, len(words) - 1)])
    from_spawn = jnp.asarray([k == "spawn" for k in start_kind])
    goal_is_train = jnp.asarray([g[0] == "train" for _, g in pairs])
    goal_index = jnp.asarray([g[1] for _, g in pairs], jnp.int32)
    views = _views(world, config, k_views, start_poses, from_spawn, trace.encoder)
    labels = memory.place_labels(state.places, unit)  # the memory's own: no pose reaches a decision
    lab = metrics.labels(state.places, unit, trace.centre, trace.poses, sites, radius)  # for scoring alone
    among = localize.on_map(the_map.cost, labels) if config.nav.localize_on_map else None
    clusters_of_place, places_of_place = goal_places(world, config, state.places, views, trace, labels, among)
    train_goal = jax.vmap(lambda x: localize.localize(state.places, x, sigma, labels, among)[0])(
        trace.centre[goal_index])
    goals = jnp.where(goal_is_train, train_goal, clusters_of_place[jnp.minimum(goal_index, len(words) - 1)])
    targets = jnp.where(goal_is_train[:, None], trace.poses[goal_index, :2],
                        sites[jnp.minimum(goal_index, len(words) - 1), :2])
    spec = navigators.registry.get(config.nav.navigator)
    learned = navigators.Learned(state=state, trace=trace, the_map=the_map, labels=labels, among=among)
    knowledge = spec.setup(config, learned)
    goal_masks = spec.goals(config, knowledge, learned, navigators.Goals(
        is_train=goal_is_train, index=goal_index, cluster=goals, place_sets=places_of_place,
        named=named_views(trace, len(words)), at_site=views.goal, shown=views.bind))
    perceive = None
    if config.nav.perception == "oracle":
        perceive = functools.partial(perception.oracle_view, shot_poses=trace.poses, shot_windows=trace.windows)

    def task(start, goal, goal_mask, target, k):
        navigator = spec.make(config, knowledge, goal_mask)
        baseline = baseline_for(world, config, target) if config.eval.baseline else None
        episode = navigate.run(world, navigator, start, k, baseline=baseline, perceive=perceive)
        if spec.finish is not None:
            episode = spec.finish(config, episode, goal)
        declared = episode.outcome == navigate.REACHED
        arrival = metrics.arrival_scores(declared, episode.poses, target, radius)
        success, spl, driven = metrics.path_scores(episode.poses, target, radius, declared)
        toward = metrics.toward_goal(episode.poses[-1, :2], episode.poses[0, :2], target, sites[:, :2], radius)
        base_toward = metrics.toward_goal(episode.baseline_poses[-1, :2], episode.poses[0, :2], target,
                                          sites[:, :2], radius)
        start_feature = encoder_lib.place_features(trace.encoder, features.centre_window(episode.images[0]))
        heading_error, position_error = metrics.start_recognition(start_feature, episode.poses[0], trace.centre,
                                                                  trace.poses)
        closest, visited = metrics.coverage(trace.poses, target, radius)
        return episode, dict(success=success, spl=spl, outcome=episode.outcome, moves=episode.moves,
                             stopped_near=arrival["stopped_near"], false_arrival=arrival["false_arrival"],
                             replans=episode.replans, path_found=episode.first_plan.reachable,
                             plan_fragments=episode.first_plan.num_fragments, goal_cluster=goal,
                             path_length=driven, baseline_success=episode.baseline_success, toward_goal=toward,
                             baseline_toward_goal=config.eval.baseline & base_toward,
                             start_heading_error=heading_error, start_position_error=position_error,
                             goal_coverage=closest, goal_visited=visited)

    episodes, per_task = jax.vmap(task)(views.starts, goals, goal_masks, targets,
                                        jax.random.split(k_tasks, len(pairs)))
    precision, recall = metrics.map_quality(the_map, lab, trace.move_from)
    scores = dict(
        per_task,
        place_clusters=memory.num_clusters(state.places), action_clusters=memory.num_clusters(state.actions),
        place_nodes=jnp.sum(state.places.alive), associations=jnp.sum(state.assoc.valid),
        map_edges=jnp.sum(jnp.isfinite(the_map.cost)),
        recall_at_1=metrics.recall_at_1(state.places, sigma, lab, views.query, views.query_place),
        map_precision=precision, map_recall=recall,
        place_of_goal=clusters_of_place,
    )
    return dict(map=the_map, episodes=episodes, metrics=scores, goals=goal_masks)


def run(world: env.World, config: Config, key: Array, state: learner.LearnerState | None = None) -> dict:
    """Explore + learn from `state` (empty memories if None), then evaluate. One seed."""
    k_explore, k_eval = jax.random.split(key)
    state = init_state(config) if state is None else state
    state, trace = explore(world, config, k_explore, state)
    out = evaluate(world, config, k_eval, state, trace)
    return dict(out, state=state, trace=trace, encoder=trace.encoder)


def run_navigators(world: env.World, configs: tuple[Config, ...], key: Array) -> tuple[dict, ...]:
    """Explore + learn once (with `configs[0]`), then evaluate every config on the same
    memories and the same task keys: navigators and their pieces compared on equal terms.
    The configs may differ only in `nav`, `eval` and the navigators' own groups (`paper`,
    `repeat`). One seed; returns each config's `evaluate` output with the shared `trace`."""
    state, trace = explore_seed(world, configs[0], key)
    return evaluate_navigators(world, configs[0], configs, key, state, trace)


def explore_seed(world: env.World, config: Config, key: Array) -> tuple[learner.LearnerState, Trace]:
    """The exploration `run_navigators` makes from a seed's `key`, from empty memories."""
    return explore(world, config, jax.random.split(key)[0], init_state(config))


def evaluate_navigators(world: env.World, explored: Config, configs: tuple[Config, ...], key: Array,
                        state: learner.LearnerState, trace: Trace) -> tuple[dict, ...]:
    """`run_navigators`' evaluations of `configs` on an exploration made with config
    `explored` from the same `key` (`explore_seed`): compiled apart, one exploration
    program serves several evaluation programs."""
    for c in configs:
        if (c.world, c.explore, c.memory) != (explored.world, explored.explore, explored.memory):
            raise ValueError("run_navigators compares navigation on one exploration: configs may differ "
                             "only in their nav, eval and navigators' own groups (paper, repeat)")
    k_eval = jax.random.split(key)[1]
    return tuple(dict(evaluate(world, c, k_eval, state, trace), trace=trace) for c in configs)


def join_traces(first: Trace, second: Trace) -> Trace:
    """One exploration trace out of two phases' (the second's move indices shifted): what a
    navigator that reads the whole exploration saw after both."""
    joined = jax.tree.map(lambda a, b: jnp.concatenate([a, b], axis=0),
                          dataclasses.replace(first, encoder=None), dataclasses.replace(second, encoder=None))
    return dataclasses.replace(joined, encoder=first.encoder, move_from=jnp.concatenate(
        [first.move_from, second.move_from + first.poses.shape[0]]))


def run_phases(phases: tuple[env.World, ...], navigated: env.World, config: Config, key: Array) -> tuple[dict, ...]:
    """Explore the `phases` in turn, each continuing the last one's memories (Experiment 2,
    Sec. 5.4), and after each phase evaluate in the arena `navigated` with everything seen
    so far (the traces joined). One seed; returns one `evaluate` output per phase, with the
    memories (`state`) and the joined `trace` after that phase."""
    state, trace, outs = init_state(config), None, []
    keys = jax.random.split(key, 2 * len(phases))
    for i, world in enumerate(phases):
        state, seen = explore(world, config, keys[2 * i], state, None if trace is None else trace.encoder)
        trace = seen if trace is None else join_traces(trace, seen)
        outs.append(dict(evaluate(navigated, config, keys[2 * i + 1], state, trace), state=state, trace=trace))
    return tuple(outs)


def compile_run(config: Config, world: env.World | None = None):
    """(world, jitted (world, keys [S]) -> results): `run` over S seeds as one `jit(vmap)`,
    the world an argument (arenas of one structure share the compiled program)."""
    world = world or load_world(config)
    check(config, world)
    return world, jax.jit(jax.vmap(lambda w, k: run(w, config, k), in_axes=(None, 0)))


def check(config: Config, world: env.World) -> None:
    """Fail on an unknown navigator, or tasks or guide targets the world does not have, before
    anything compiles."""
    navigators.registry.get(config.nav.navigator)
    config.tasks_for(world)
    if config.explore.policy == "guide":
        config.guide_plan(world)
    elif config.nav.goal_by == "word" and config.nav.word_binding == "visit":
        raise ValueError("nav.word_binding='visit' binds a word where the guide names its place: it needs "
                         "explore.policy='guide' (a random walk names nothing; use nav.word_binding='views')")


def program_ident(config: Config) -> str:
    """What the sweep's programs close over, for `programs.build`: the config without its
    scene's name (the arena is the program's `world` argument, its structure in the key)."""
    return repr(config.replace({"world.scene": "<world argument>"}))


def seed_stages(config: Config):
    """`run` over a batch of seeds as two stages, the world an argument and the keys raw
    (`jax.random.key_data`, [S, 2]) so that both export (`soiam_jax.programs`):
    `explore(world, keys) -> (state, trace)` and `evaluate(world, keys, state, trace) ->
    {"metrics", "map"}`, split where the exploration ends, with `run`'s keys."""
    def explore_batch(world, keys):
        return jax.vmap(lambda k: explore_seed(world, config, jax.random.wrap_key_data(k)))(keys)

    def evaluate_batch(world, keys, state, trace):
        def one(k, st, tr):
            out = evaluate(world, config, jax.random.split(jax.random.wrap_key_data(k))[1], st, tr)
            return {"metrics": out["metrics"], "map": out["map"]}
        return jax.vmap(one)(keys, state, trace)

    return explore_batch, evaluate_batch
