"""The view map: every exploration image a node, its recorded move an edge (teach and repeat).

The robot's own exploration is the route it can repeat: view n of a leg leads to view n + 1
by the action recorded between them (the paper's association place ∧ action → place, Sec.
4.2, kept per view instead of per memory cluster). Views are stored as strips
(`soiam_jax.views`), so a later image recognizes them at another heading. Optional
loop-closure links join views of different legs (or far apart in one leg) that match
after alignment, as RatSLAM's experience map joins experiences: a link i -> j says "the
view at i is the place of j", taken at `link_cost` and followed by turning by its shift.
`scale` is the median aligned distance between unrelated views: thresholds are fractions
of it, so they carry over to arenas with other textures.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from soiam_jax import graph, views
from soiam_jax.navigators.base import pytree_dataclass, recorded_leg_moves
from soiam_jax.world import camera

Array = jax.Array
STILL_COST = 1e-3  # two views joined by a move that stood still are one place: nearly free to pass
TURN_RAD_PER_UNIT = 2.361  # yaw turned by the action (-u, u) held 0.5 s, per unit u (measured; tests/test_repeat.py)
TURN_TOLERANCE_PX = 2.5  # a link's neighbours must match within this of the shift the recorded turns predict
SPIN_MAX = 1.2  # rad: the largest turn on the spot one move of a spot's edges stands for (u ≈ 0.5)
TWIN_RAD = 0.5  # two views of one spot that match this far from their recorded heading difference are twins


@pytree_dataclass(static=("remove_mean",))
class ViewMap:
    """Every exploration view, the moves between them and the links that join them."""

    strips: Array  # [N, size, W] each exploration image's stored view (`views.strip`)
    the_map: graph.Map  # over views: cost 1 per recorded move n -> n + 1, `link_cost` per link
    shift: Array  # [N, N] int32 shift at which view j's window matches view i's strip (links)
    scale: Array  # median aligned distance between views of different legs (or far apart)
    remove_mean: bool = False  # views compared with their mean gray level removed (`views.shifted_distances`)
    home: Array | None = None  # [N] bool views where a leg began: its first, and those turned to on the spot from it
    ambiguous: Array | None = None  # [N] bool views that match another view of their spot at another heading
    heading: Array | None = None  # [N] each view's heading from its leg's first view, by the recorded turns (odometry)
    leg_moves: Array | None = None  # int32 the longest leg's recorded moves (`base.recorded_leg_moves`)
    start_turns: Array | None = None  # [N, N] bool the turns between different legs' start spins (`join_starts`)


def smooth(strips: Array, blur: float) -> Array:
    """Strips [..., size, W] smoothed by a Gaussian of std `blur` pixels (0: unchanged)."""
    if not blur:
        return strips
    flat = strips.reshape((-1,) + strips.shape[-2:])
    return jax.vmap(lambda s: camera.blur(s, blur))(flat).reshape(strips.shape)


def aligned_distances(strips: Array, max_shift: int = 8, remove_mean: bool = False) -> tuple[Array, Array]:
    """([N, N] distance, [N, N] shift): view j's centre window against view i's strip,
    best over shifts."""
    size, c0 = strips.shape[1], (strips.shape[2] - strips.shape[1]) // 2
    windows = strips[:, :, c0:c0 + size]
    d = jax.vmap(lambda w: views.shifted_distances(w, strips, max_shift, remove_mean), out_axes=1)(windows)  # [N, N, S]
    return jnp.min(d, axis=-1), (jnp.argmin(d, axis=-1) - max_shift).astype(jnp.int32)


def build(strips: Array, move_from: Array, actions: Array, links: bool = False, link_factor: float = 0.35,
          link_cost: float = 1.0, max_shift: int = 8, blur: float = 0.0, reverse: bool = False,
          reverse_cost: float = 1.5, remove_mean: bool = False, link_turns: bool = False,
          spots: bool = False, docked: bool = False, join_starts: bool = False) -> ViewMap:
    """The view map of an exploration: `strips` [N, size, W] of its images in order, and
    its moves, image `move_from[t]` -> `move_from[t] + 1` by `actions[t]` [T, 2]. Views that
    no move reaches start a leg; a move whose action is zero (the robot stood still) is a
    link both ways at `STILL_COST`, not a move. With `reverse`, every move is also an edge back, n + 1 -> n
    by the opposite wheel speeds (a differential drive retraces its arc backwards), at
    `reverse_cost`: a route taught one way can be driven both ways. With `links`, views i, j
    of different legs (or more than a quarter of a leg apart) are linked both ways where
    their aligned distance is below `link_factor` × scale and their successors match too (a
    two-view sequence); with `link_turns`, i's next view must match j's next or previous
    view at the shift the recorded turns predict (`_turns_agree`: a look-alike at another
    heading is no link).
    `blur` smooths every strip first (`smooth`); `remove_mean` compares views with their
    mean gray level removed. With `spots`, the views a leg took while turning on the spot are
    one place seen at the headings its recorded turns give (a panorama): any two of them
    within `SPIN_MAX` are joined by one turn of their heading difference (`spot_headings`).
    Every option defaults to off (the bare map of recorded moves); the repeat navigator's map
    under a config is `repeat_spec.view_map(config, trace)`.
    With `docked`, every leg began at one pose (the dock): the views of all legs' first turns
    on the spot are one spot, their headings relative to the dock's, so legs and phases join
    there by odometry even where their images look alike at another heading. With
    `join_starts`, every leg began at one place facing anywhere (the guide's start): the legs'
    first spots are one spot too, each leg's headings turned by the offset at which its first
    spin's images align with the first leg's (`start_offsets`); a leg whose spin aligns with
    too few views stays apart. The turns between legs' start spins are marked
    (`start_turns`): the repeat navigator plans across them only before its first drive."""
    strips = smooth(strips, blur)
    n = strips.shape[0]
    idx = jnp.arange(n)
    moving = jnp.any(actions != 0, axis=1)
    moves = jnp.zeros((n, n), bool).at[move_from, move_from + 1].set(moving)
    # A move that stood still (the guide waiting) joins two views of one pose: a link both ways.
    still = jnp.zeros((n, n), bool).at[move_from, move_from + 1].set(~moving)
    still = (still | still.T) & ~moves & ~moves.T
    action = jnp.zeros((n, n, 2), jnp.float32).at[move_from, move_from + 1].set(actions)
    backs = jnp.zeros((n, n), bool)
    if reverse:
        backs = jnp.zeros((n, n), bool).at[move_from + 1, move_from].set(moving) & ~moves
        action = jnp.where(backs[..., None], -jnp.swapaxes(action, 0, 1), action)
    reached = jnp.zeros(n, bool).at[move_from + 1].set(True)
    leg = legs(move_from, n)
    leg_start = jax.lax.cummax(jnp.where(~reached, idx, 0))
    step = idx - leg_start
    leg_len = jnp.zeros(n, jnp.int32).at[leg].max(step + 1)[leg]
    dist, shift = aligned_distances(strips, max_shift, remove_mean)
    apart = (leg[None, :] != leg[:, None]) | (jnp.abs(step[None, :] - step[:, None]) > jnp.maximum(leg_len // 4, 2))
    scale = jnp.nanmedian(jnp.where(apart, dist, jnp.nan))
    spot, heading = spot_headings(move_from, actions, reached)
    home = spot == leg_start
    if docked:  # the legs' first spots are one: the dock, every heading measured from the dock's
        spot = jnp.where(home, 0, spot)
    elif join_starts:  # one place, headings unknown between legs: align each leg's spin by image
        offset, aligned = start_offsets(dist, shift, home, leg, heading, link_factor * scale)
        heading = heading + offset[leg]
        spot = jnp.where(home & aligned[leg], 0, spot)
    same_spot = (spot[:, None] == spot[None, :]) & ~jnp.eye(n, dtype=bool)
    turn = jnp.angle(jnp.exp(1j * (heading[None, :] - heading[:, None])))  # [i, j]: view j's heading minus i's
    misfit = jnp.abs(jnp.angle(jnp.exp(1j * (turn - views.heading_offset(shift)))))
    ambiguous = jnp.any(same_spot & (dist < link_factor * scale) & (misfit > TWIN_RAD), axis=1)
    cost = jnp.where(moves, 1.0, jnp.where(backs, reverse_cost, jnp.where(still, STILL_COST, jnp.inf)))
    if links:
        close = apart & (dist < link_factor * scale)
        has_next = reached[jnp.minimum(idx + 1, n - 1)] & (idx + 1 < n)
        nxt = jnp.minimum(idx + 1, n - 1)
        linked = close & close[nxt][:, nxt] & has_next[:, None] & has_next[None, :]
        if link_turns:
            linked = _turns_agree(close, shift, move_from, actions, reached, nxt)
        linked = linked | linked.T
        cost = jnp.where(linked & ~moves & ~backs & ~still, link_cost, cost)
    if spots:  # a turn on the spot between any two views of one spot (a tiny one: the same view)
        spin = same_spot & ~moves & ~backs & ~still & (jnp.abs(turn) <= SPIN_MAX)
        # Views of one spot that match where their recorded turns say are one view: the heading
        # correction turns the rest (the images measure a small turn better than odometry does).
        alike = (dist < link_factor * scale) & (misfit <= TWIN_RAD)
        # Between legs (at a dock) every join is a real turn: free links there would chain
        # views of many headings into one and leave the robot facing another way.
        tiny = spin & (leg[:, None] == leg[None, :]) & ((jnp.abs(turn) < 0.1) | alike | alike.T)
        u = turn / TURN_RAD_PER_UNIT
        action = jnp.where((spin & ~tiny)[..., None], jnp.stack([-u, u], axis=-1), action)
        cost = jnp.where(tiny, STILL_COST, jnp.where(spin, 1.0, cost))
    else:
        spin = tiny = jnp.zeros((n, n), bool)
    start_turns = None
    if join_starts and not docked:
        start_turns = spin & home[:, None] & home[None, :] & (leg[:, None] != leg[None, :])
    driven = moves | backs | (spin & ~tiny)
    the_map = graph.Map(cost=cost.astype(jnp.float32), assoc_index=jnp.where(driven, 0, -1).astype(jnp.int32),
                        support=driven.astype(jnp.int32), action=action, places=jnp.ones(n, bool))
    return ViewMap(strips=strips, the_map=the_map, shift=shift, scale=scale, remove_mean=remove_mean, home=home,
                   ambiguous=ambiguous, heading=leg_headings(move_from, actions, reached),
                   leg_moves=recorded_leg_moves(move_from, actions, n), start_turns=start_turns)


START_BINS = 32  # the heading offsets between two legs' spins are voted for in bins this fine
START_VOTES = 3  # a leg joins the first leg's start only where this many view pairs agree on its offset


def start_offsets(dist: Array, shift: Array, home: Array, leg: Array, heading: Array,
                  match: Array) -> tuple[Array, Array]:
    """([N] offset, [N] bool aligned) indexed by leg: the heading to add to each leg's
    recorded headings to express them in the first leg's frame, from its start spin's
    images. Every pair of a first-leg start view i and another leg's start view j that match
    (`dist` below `match`) votes for the offset heading[i] + their measured turn −
    heading[j]; the bin whose votes and half its neighbours' are the most wins, and the
    votes within one bin of its centre are averaged on the circle. A leg with fewer than
    `START_VOTES` of them is not aligned (offset 0). (`ViewMap.heading` keeps each leg's
    own frame.)"""
    n = dist.shape[0]
    pair = home[:, None] & home[None, :] & (leg[:, None] == 0) & (leg[None, :] > 0) & (dist < match)
    theta = heading[:, None] + views.heading_offset(shift) - heading[None, :]
    theta = jnp.angle(jnp.exp(1j * theta))
    width = 2 * jnp.pi / START_BINS
    bins = jnp.floor((theta + jnp.pi) / width).astype(jnp.int32) % START_BINS
    leg_of_j = jnp.broadcast_to(leg[None, :], (n, n)).ravel()
    key = leg_of_j * START_BINS + bins.ravel()
    votes = jax.ops.segment_sum(pair.astype(jnp.float32).ravel(), key, num_segments=n * START_BINS)
    votes = votes.reshape(n, START_BINS)
    near = votes + 0.5 * (jnp.roll(votes, 1, axis=1) + jnp.roll(votes, -1, axis=1))  # a bin and half its neighbours
    centre = (jnp.argmax(near, axis=1) + 0.5) * width - jnp.pi  # [legs]
    agree = pair & (jnp.abs(jnp.angle(jnp.exp(1j * (theta - centre[leg][None, :])))) <= width)
    unit = jax.ops.segment_sum(jnp.where(agree, jnp.exp(1j * theta), 0).ravel(), leg_of_j, num_segments=n)
    count = jax.ops.segment_sum(agree.astype(jnp.int32).ravel(), leg_of_j, num_segments=n)
    aligned = (count >= START_VOTES) | (jnp.arange(n) == 0)
    return jnp.where(aligned, jnp.angle(unit), 0.0).astype(jnp.float32), aligned


def spot_headings(move_from: Array, actions: Array, reached: Array) -> tuple[Array, Array]:
    """([N] int32 spot, [N] heading): every view's spot (the first view of its run of moves
    on the spot, within one leg) and its heading there relative to that first view, the sum
    of the recorded turns in between (`TURN_RAD_PER_UNIT` per unit of (-u, u)): odometry."""
    n = reached.shape[0]
    idx = jnp.arange(n)
    on_the_spot = jnp.abs(actions[:, 0] + actions[:, 1]) < 1e-3
    drove = jnp.zeros(n, bool).at[move_from + 1].set(~on_the_spot)
    turn = action_turn(actions)
    turned = jnp.zeros(n).at[move_from + 1].set(jnp.where(on_the_spot, turn, 0.0))
    spot = jax.lax.cummax(jnp.where(~reached | drove, idx, 0))
    total = jnp.cumsum(turned)
    return spot.astype(jnp.int32), total - total[spot]


def leg_end_spots(move_from: Array, actions: Array, n: int, facing: float = float("inf")) -> Array:
    """[N] bool: the views of the spot where each leg's record ends (its last view and the
    views turned or stood at there before it): where the guide stopped the robot and showed
    it a place. With `facing` (rad), only those whose heading there lies within it of the
    leg's last view's: the way the guide left the robot facing its place, not the turns it
    made arriving, which may face another place. Headings are the recorded turns
    (`spot_headings`): the robot's own record, no pose enters it."""
    reached = jnp.zeros(n, bool).at[move_from + 1].set(True)
    left = jnp.zeros(n, bool).at[move_from].set(True)
    spot, heading = spot_headings(move_from, actions, reached)
    last = ~left  # no recorded move leaves it: a leg's last view
    apart = jnp.abs(jnp.angle(jnp.exp(1j * (heading[:, None] - heading[None, :]))))
    return jnp.any((spot[:, None] == spot[None, :]) & last[None, :] & (apart <= facing), axis=1)


def legs(move_from: Array, n: int) -> Array:
    """[N] int32 each view's leg: 0 for the first, one more at every view no recorded move
    reaches (where the guide began again)."""
    reached = jnp.zeros(n, bool).at[move_from + 1].set(True)
    return (jnp.cumsum(~reached) - 1).astype(jnp.int32)


def action_turn(action: Array) -> Array:
    """The yaw (rad, counter-clockwise) a wheel command (L, R) [..., 2] held 0.5 s turns: a
    differential drive turns with its wheels' speed difference (`TURN_RAD_PER_UNIT`)."""
    return TURN_RAD_PER_UNIT * (action[..., 1] - action[..., 0]) / 2


def leg_headings(move_from: Array, actions: Array, reached: Array) -> Array:
    """[N] every view's heading relative to its leg's first view: the sum of the turns its
    leg's recorded moves made before it (odometry; about 3 % off over a whole turn). Legs that
    begin at one dock share one frame."""
    n = reached.shape[0]
    total = jnp.cumsum(jnp.zeros(n).at[move_from + 1].set(action_turn(actions)))
    leg_start = jax.lax.cummax(jnp.where(~reached, jnp.arange(n), 0))
    return total - total[leg_start]


def _turns_agree(close: Array, shift: Array, move_from: Array, actions: Array, reached: Array, nxt: Array) -> Array:
    """[N, N] bool: views i, j that match (`close`) and whose neighbours match too, at the
    shift the recorded turns predict: i's next view against j's next view (the legs turned
    the same way) or against j's previous one (they turned opposite ways, as the guide's
    clockwise and counter-clockwise legs do on their rings at the centre). A look-alike at
    another heading fails the prediction."""
    n = close.shape[0]
    idx = jnp.arange(n)
    turn = jnp.zeros(n).at[move_from].set(action_turn(actions))
    prv = jnp.maximum(idx - 1, 0)
    has_next = reached[nxt] & (idx + 1 < n)
    has_prev = reached  # a view some move reaches has a previous view
    now = views.heading_offset(shift)  # [i, j]: view j's heading minus view i's

    def agree(j_side, j_turn, exists):
        predicted = now + j_turn[None, :] - turn[:, None]  # after i's move and j's move (or j's last one undone)
        miss = jnp.abs((views.heading_offset(shift[nxt][:, j_side]) - predicted + jnp.pi) % (2 * jnp.pi) - jnp.pi)
        return close[nxt][:, j_side] & (miss <= TURN_TOLERANCE_PX * views.RAD_PER_PX) & exists[None, :]

    forward = agree(nxt, turn, has_next)
    backward = agree(prv, -turn[prv], has_prev)
    return close & has_next[:, None] & (forward | backward)


def components(cost: Array) -> Array:
    """[N] int32 the weakly connected component of every view (its smallest member)."""
    n = cost.shape[0]
    adj = jnp.isfinite(cost) | jnp.isfinite(cost.T) | jnp.eye(n, dtype=bool)
    label = jnp.arange(n)

    def spread(_, lab):
        return jnp.min(jnp.where(adj, lab[None, :], n), axis=1)

    return jax.lax.fori_loop(0, n, spread, label).astype(jnp.int32)
