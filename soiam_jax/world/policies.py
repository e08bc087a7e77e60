"""Exploration policies (paper Sec. 4.3, 5.6): the random walk of Experiments 1-3 and the
scripted "human guide" of Experiment 4. `explore` rolls a policy out in one `lax.scan` and
returns every move's triple (image before, action, image after) with the true poses.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from soiam_jax.world import env

Array = jax.Array
TURN_PER_MOVE = 2.4  # rad a full-speed spin turns in one move (4.8 rad/s x 0.5 s)
WAYPOINT_REACH = 0.06  # m: the guide passes a waypoint on its route this close (about one move)
NEAR_PLACE = 0.15  # m: this close to its place the guide turns the shorter way (a wheel slip overshot it)


def random_action(key: Array, pose: Array) -> Array:
    """The default random walk: (L, R) uniform in the continuous square [-1, 1]² (the paper's
    action space; its mean forward speed is 0, so it diffuses slowly)."""
    del pose
    return jax.random.uniform(key, (2,), minval=-1.0, maxval=1.0)


def wander_action(key: Array, blocked: Array, steer: float = 0.3) -> Array:
    """Another reading of the paper's walk "in a random direction" (Sec. 5.2; its example
    action is (1.00, 0.998), almost straight ahead): drive at full speed along a gentle
    random arc (one wheel slowed by up to `steer`), and when the last move was blocked by a
    wall or block (`bumped`) turn on the spot at 0.5-1 of full wheel speed (1.2-2.4 rad
    with 0.5 s moves) in a random direction."""
    k_steer, k_turn, k_side = jax.random.split(key, 3)
    s = jax.random.uniform(k_steer, (), minval=-steer, maxval=steer)
    drive = jnp.stack([jnp.minimum(1.0, 1.0 - s), jnp.minimum(1.0, 1.0 + s)])
    speed = jax.random.uniform(k_turn, (), minval=0.5, maxval=1.0)
    turn = spin_action(jax.random.bernoulli(k_side), 1.0) * speed
    return jnp.where(blocked, turn, drive)


def bumped(before: Array, after: Array, action: Array, seconds: float = 0.5) -> Array:
    """Whether a forward move of `seconds` was blocked: it asked to drive (mean wheel
    command > 0.5) but the robot moved less than 0.02 m/s x seconds, under a sixth of full
    speed (0.13 m/s): a touch sensor's verdict, here read from the pose."""
    moved = jnp.linalg.norm(after[:2] - before[:2])
    return (jnp.mean(action) > 0.5) & (moved < 0.02 * seconds)


def spin_action(clockwise: Array, speed: float) -> Array:
    """Turn on the spot at `speed` (a fraction of full wheel speed) in the guide's direction."""
    return speed * jnp.where(clockwise, jnp.array([1.0, -1.0]), jnp.array([-1.0, 1.0]))


def guide_action(pose: Array, target: Array, clockwise: Array, arrive: float = 0.08,
                 facing: float = 0.15, turn_per_move: float = TURN_PER_MOVE, max_spin: float = 1.0,
                 shortest: Array | bool = False) -> Array:
    """Experiment 4's guide: turn on the spot (clockwise for odd boxes, anticlockwise for
    even ones) until facing `target` (x, y), then drive to it, steering; stop within
    `arrive` metres. Uses the true pose: the guide is a person watching the robot.
    `turn_per_move` is the yaw a full-speed spin turns in one move (4.8 rad/s x 0.5 s), so
    the last turn is slowed down to land within `facing` of the target direction. Steering
    while driving corrects a little less than the heading error per move (a steer s turns
    about turn_per_move * s / (1 + |s|)): overshooting past `facing` on the far side would
    start another, almost full, turn in the guide's direction. `max_spin` caps the spin's
    wheel speed (a fraction of full speed), so that turning views lie closer together.
    With `shortest` (a waypoint on the way round a box, `routes`) it turns the shorter way."""
    delta = target - pose[:2]
    error = jnp.angle(jnp.exp(1j * (jnp.arctan2(delta[1], delta[0]) - pose[2])))
    clockwise = jnp.where(shortest, error < 0, clockwise)
    # Remaining turn in the guide's direction (clockwise = negative yaw change).
    remaining = jnp.where(clockwise, jnp.mod(-error, 2 * jnp.pi), jnp.mod(error, 2 * jnp.pi))
    speed = jnp.clip(remaining / turn_per_move, 0.05, max_spin)
    spin = spin_action(clockwise, speed)
    steer = jnp.clip(error / turn_per_move, -0.5, 0.5)
    drive = jnp.array([1.0 - steer, 1.0 + steer]) / (1.0 + jnp.abs(steer))
    action = jnp.where(jnp.abs(error) > facing, spin, drive)
    return jnp.where(jnp.linalg.norm(delta) < arrive, jnp.zeros(2), action)


def face_action(pose: Array, yaw: Array, turn_per_move: float = TURN_PER_MOVE, within: float = 0.03) -> Array:
    """On the spot, the shorter way, toward heading `yaw`; zero once within `within` rad.
    The last turns slow down (0.3 of full speed at most) so that they land on it."""
    error = jnp.angle(jnp.exp(1j * (yaw - pose[2])))
    u = jnp.clip(0.5 * error / turn_per_move, -0.3, 0.3)
    return jnp.where(jnp.abs(error) > within, jnp.stack([-u, u]), jnp.zeros(2))


def turned(before: Array, after: Array, clockwise: Array) -> Array:
    """Yaw turned from pose `before` to `after` in the guide's direction (rad, signed)."""
    change = jnp.angle(jnp.exp(1j * (after[2] - before[2])))
    return jnp.where(clockwise, -change, change)


def explore(world: env.World, state: env.EnvState, key: Array, moves: int, policy):
    """Roll out `policy(key, pose) -> action` for `moves` moves. Returns the final state and
    a dict of [moves, ...] arrays: before/after images, actions, poses before/after."""
    def body(carry, k):
        s, image = carry
        k_act, k_obs = jax.random.split(k)
        pose = env.pose(world, s)
        action = policy(k_act, pose)
        s = env.step(world, s, action)
        after = env.observe(world, s, k_obs)
        out = dict(before=image, action=action, after=after, pose_before=pose, pose_after=env.pose(world, s))
        return (s, after), out

    key, k0 = jax.random.split(key)
    (state, _), trace = jax.lax.scan(body, (state, env.observe(world, state, k0)), jax.random.split(key, moves))
    return state, trace


@dataclasses.dataclass(frozen=True)
class GuideSettings:
    """The guide's static settings (`config.ExploreConfig`'s guide fields)."""

    arrive: float = 0.035  # a leg's place is reached this close (m)
    spin: float = 1.0  # the turns' wheel speed at most (a fraction of full speed)
    face_place: bool = False  # arrived: turn to the place's own heading
    turn_around: bool = False  # first turn once around on the spot
    dock: bool = False  # the turn around ends on the heading it began with (legs from one dock)

    @classmethod
    def of(cls, explore) -> "GuideSettings":
        return cls(arrive=explore.guide_arrive, spin=explore.guide_spin, face_place=explore.guide_face_place,
                   turn_around=explore.guide_turn_around, dock=explore.guide_dock)


def guide_move(pose: Array, way: Array, driven: Array, turned: Array, route: Array, target: Array, heading: Array,
               clockwise: Array, first_spin: Array | float, guide: GuideSettings) -> tuple[Array, Array, Array]:
    """(action, waypoint index, driven): one move of the guide's leg (Sec. 5.6) along `route`
    [W, 2] to `target` (x, y), after `turned` rad of its turn around: turn once around first
    (the first spin move at `first_spin` of the speed), then head for waypoint `way` (the
    first one on that is not within `WAYPOINT_REACH`) turning in the guide's direction only
    to face it the first time, the shorter way once it has `driven` toward it, for waypoints
    before the place, and within `NEAR_PLACE` of it (a wheel slip made it miss), and on
    arriving face the place's `heading` (with `face_place`); zero once it is there."""
    # Past every waypoint within reach at once: stopping at one a few centimetres past the last would end the leg.
    index = jnp.arange(route.shape[0])
    ahead = (index >= way) & ((jnp.linalg.norm(route - pose[:2], axis=1) >= WAYPOINT_REACH) | (index == route.shape[0] - 1))
    way = jnp.argmax(ahead).astype(jnp.int32)
    action = guide_action(pose, route[way], clockwise, arrive=guide.arrive, max_spin=guide.spin,
                          shortest=jnp.any(route[way] != target) | driven | (jnp.linalg.norm(target - pose[:2]) < NEAR_PLACE))
    if guide.face_place:
        arrived = jnp.linalg.norm(target - pose[:2]) < guide.arrive
        action = jnp.where(arrived, face_action(pose, heading), action)
    circling = guide.turn_around & (turned < 2 * jnp.pi)
    speed = guide.spin * jnp.where(turned == 0, first_spin, 1.0)
    if guide.dock:  # the last spin move lands on the dock's heading
        speed = jnp.clip((2 * jnp.pi - turned) / TURN_PER_MOVE, 0.02, speed)
    action = jnp.where(circling, spin_action(clockwise, speed), action)
    return action, way, driven | (action[0] + action[1] > 0.5)
