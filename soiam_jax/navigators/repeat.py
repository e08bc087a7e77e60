"""A navigator that repeats its exploration: shift-tolerant views, heading correction, replanning.

Built from known pieces (docs/findings.md measures each):
- places that tolerate a turn: the image is matched to every stored view over horizontal
  shifts (`soiam_jax.views`, RatSLAM's view templates); the best shift is the heading offset;
- candidates: every view within `candidate_ratio` × the best distance may be where the
  robot is; it keeps the expected view while that is a candidate or still matches
  (`track_ratio` × the map's scale), else plans from all of them (`graph.plan_multi`):
  one look-alike no longer moves it;
- closed-loop execution (teach and repeat; Bearnav's heading-only correction): before it
  replays the move recorded at a view it turns by the measured offset (once per view), so
  position errors stay bounded; a move that does not lead to the expected view costs
  `failure_penalty` more when replanning;
- search: with no path from any candidate it turns on the spot and looks again, for one
  full turn; then (or at once when no stored view shows the goal) the run ends NO_PATH,
  or LOST when no stored view was within `recognise` × the map's scale (off the map);
- options (off by default): `home_search` drives back to where the legs began before
  searching, where views of other legs or phases may lead on; `distinctive` re-localizes
  only on views without a twin at another heading of their spot (`ViewMap.ambiguous`);
  `sure_arrival` does not arrive while a candidate outside the goal explains the image;
  `sequence` keeps a re-localizing robot to views one edge from its last candidates;
  `heading_gate` (legs from one dock) re-localizes only on views facing the heading reckoned
  from the last tracked view and the turns made since; `confirm_start` makes a robot that
  believes it starts at its goal back off two recorded moves first, and end LOST when the
  view there matches nothing (its start was a look-alike); `arrive_tracked` declares
  arrival only at a goal view the robot reached as its plan expected (or after a move the
  plan expected to end in the goal): a belief that jumps onto a goal view from elsewhere
  (re-localizing on a look-alike) makes it look around instead; `arrive_entered` declares
  arrival only while the belief is on the goal's spot (`goal_spot`) since a move from
  outside it that the plan expected to end there (with `belief`, also once the belief takes
  the spot while the view one recorded move before it was expected: a drive that slips
  skips a view), and a turn does not leave the spot: a look-alike spot reached by a jump and
  turned about on is no arrival; `goal_sweep` keeps to the
  recorded turns on the goal's spot even where their views are not seen, and turns the
  robot about where it stands, up to that many turns, when the move that should have
  shown a goal view did not (close to a place a few centimetres of slip change its
  close-up views and leave it facing too far off for the shift matching), before it
  re-localizes; `approach` (k ≥ 1) makes the end of the route a replay of the record: from a
  view reached by k recorded drives in a row that showed their views, with at most
  `approach_drives` recorded drives left (1: the drive onto the goal's spot and the turns
  there), the robot keeps to the plan's recorded moves whether or not it recognises their
  views, and arrives at their end. A few centimetres from a poster a view changes too much
  with slip to be recognised, while the record of the last drive stays within the success
  radius; but drives met only by the relative match can follow a route the robot is not
  on, so it is off by default (docs/findings.md); `belief` (a `belief.BeliefModel`) keeps a
  belief over the views from move to move (a histogram filter whose motion model is the
  record): the expected view is also kept to while the belief holds it likely, a robot that
  lost it plans from the likely views (an unlikely view, never at the goal, only when no
  likely one leads there), and it arrives only where `belief_arrive` of the belief is on the
  goal's views (with `belief_arrive_spot`, on the goal's spot at any heading: the place, which
  success is, rather than the heading, which the belief follows less surely), else it looks
  around; `verify_arrival` (> 0) checks an arrival whose image
  matches the goal views worse than that × the map's scale before declaring it: the robot
  turns to another recorded view of the goal's spot and arrives only if the image there
  shows that view as tracking would (within `track_ratio` × scale, or `candidate_ratio` ×
  the best match): a look-alike place seldom looks alike from a second heading;
  `verify_once` makes one check per stay on a spot: after a failed check the robot does not
  check again before it drives (a check repeated where it failed sees the same image and
  would turn the robot to and fro until its moves run out); the belief, which has seen the
  check's image, decides the next arrival there.
It reads only its camera and its view map; the goal is a set of views.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from soiam_jax import graph, views
from soiam_jax.navigators import belief as beliefs
from soiam_jax.navigators import viewmap
from soiam_jax.navigators.base import (
    LOST,
    NO_PATH,
    OUT_OF_MOVES,
    REACHED,
    RUNNING,
    Decision,
    pytree_dataclass,
)
from soiam_jax.navigators.paper import FAILED_EDGES, distrusted, empty_plan
from soiam_jax.navigators.viewmap import ViewMap

Array = jax.Array
RAD_PER_PX = views.RAD_PER_PX
TURN_RAD_PER_UNIT = viewmap.TURN_RAD_PER_UNIT
CONFIRM_MOVES = 2  # a start believed at the goal is confirmed this many recorded moves back (12 cm)
SWEEP_RAD = 0.2  # rad: the goal sweep's step, a little over the heading the shift matching absorbs (8 px)
DRIVE = 0.1  # a recorded move drives (rather than turns on the spot) when its wheels' mean speed exceeds this
UNLIKELY_START = 1e4  # a plan's cost of starting at a view outside the likely ones: any likely start comes first
CONFIRM_RATIO = 1.4  # ... where its view must lie within this × the map's scale of some view (docs/findings.md)
VERIFY_TURN = 0.3  # rad: an arrival is checked at the spot's view nearest in heading at least this far from it (past the shift matching's 8 px)


def turn_action(angle: Array, seconds: float = 0.5) -> Array:
    """The action (-u, u) that turns the robot by `angle` rad on the spot (counter-clockwise
    positive), |u| ≤ 1."""
    u = jnp.clip(angle / (TURN_RAD_PER_UNIT * seconds / 0.5), -1.0, 1.0)
    return jnp.stack([-u, u])


@pytree_dataclass()
class RepeatCarry:
    """What the repeat navigator carries from one image to the next."""

    outcome: Array  # int32 RUNNING until the run ends, then its outcome
    moves: Array  # int32 moves made
    replans: Array  # int32 times the expected view was lost
    expected: Array  # int32 the view the robot expects to see next (-1 none)
    acted_at: Array  # int32 the view the robot last acted from (-1 none)
    failed: Array  # [FAILED_EDGES, 2] int32 recent failed moves (from, to; N: none)
    first_plan: graph.Plan  # the plan made at the start
    searched: Array  # int32 search turns in a row
    candidates: Array  # [N] bool the views the robot last believed it might be at
    heading: Array  # float32 heading in the views' frame (NaN: not yet known)
    backoff: Array  # int32 recorded moves still to back off before the start is confirmed (-1: not started)
    swept: Array  # int32 turns of the goal sweep made (0: none; goal_sweep + 1: spent until the route is found again)
    entered: Array  # bool the belief is on the goal's spot, reached by a move the plan expected to end there
    streak: Array  # int32 recorded drives in a row that showed the view they were expected to
    approaching: Array  # bool on the final approach: the plan's recorded moves are kept to, seen or not
    belief: Array  # [N] float32 the filtered belief over the views (`belief`; uniform while it is off)
    action: Array  # [2] the last move's wheel command (what the belief's motion model follows)
    departed: Array  # bool a drive was made: plans no longer cross the turns between legs' start spins (`ViewMap.start_turns`)
    verified: Array  # int32 `verify_arrival`: 0 unchecked, 1 turned to the spot's check view, 2 the check view was seen, 3 it was not (`verify_once`); until a drive


@pytree_dataclass(static=("max_moves", "max_shift", "blur", "link_heading", "home_search", "distinctive", "sure_arrival", "sequence",
                          "heading_gate", "confirm_start", "arrive_tracked", "track_absolute", "goal_sweep",
                          "arrive_entered", "approach", "approach_drives", "belief_ratio", "belief_cost", "belief_arrive", "belief_arrive_spot",
                          "verify_arrival", "verify_once"))
class RepeatNavigator:
    """Teach and repeat over `view_map` to the goal views `goal` [N] bool."""

    view_map: ViewMap
    goal: Array
    max_moves: int
    max_shift: int = 8
    candidate_ratio: float = 1.25
    track_ratio: float = 0.5
    min_correction: float = 0.75 * views.RAD_PER_PX  # smaller offsets are not corrected
    failure_penalty: float = 3.0
    search_turn: float = 0.48
    recognise: float = float("inf")  # a view is a stored place only within this × the map's scale
    blur: float = 0.0  # the view map's smoothing, applied to each image too (`viewmap.smooth`)
    link_heading: bool = False  # links passed without a move carry their heading offset (`link_offset`)
    home_search: bool = False  # no path to the goal: drive back to where a leg began, and search there
    distinctive: bool = False  # not tracking a view: only views without a twin at another heading of their spot
    sure_arrival: bool = False  # not tracking a view: arrive only when no candidate outside the goal remains
    sequence: bool = False  # re-localizing: keep to views one edge from the last candidates while one matches
    heading_gate: float = 0.0  # rad; > 0: re-localize only on views that face within this of the dead-reckoned heading
    confirm_start: bool = False  # believed at the goal before moving: back off `CONFIRM_MOVES` first
    arrive_tracked: bool = False  # arrive only at a goal view reached as expected, not by a jump of the belief
    track_absolute: bool = False  # keep to the expected view only within `track_ratio` × the map's scale
    goal_sweep: int = 0  # turns (±SWEEP_RAD, ±2·SWEEP_RAD, ...) looking for a goal view the last move should have shown
    budget: Array | None = None  # int32 moves this task may take (`base.task_budget`), at most max_moves; None: max_moves
    arrive_entered: bool = False  # arrive only on a goal spot the belief entered by an expected move, not by a jump
    approach: int = 0  # > 0: after this many drives in a row met as expected, the last drive and turns to the goal are replayed unseen
    approach_drives: int = 1  # ... from where at most this many recorded drives are left
    belief: beliefs.BeliefModel | None = None  # a filtered belief over the views replaces the one-image candidates
    belief_ratio: float = 0.5  # ... the robot keeps to the expected view while its belief is at least this × the likeliest one's
    belief_cost: float = 10.0  # ... a plan may start at a less likely view at this many moves per e-fold of belief
    belief_arrive: float = 0.5  # ... arrival needs at least this share of the belief on the goal's views
    belief_arrive_spot: bool = False  # ... counted on the goal's spot (every heading there), not on the goal views alone
    belief_reach: float = 1.0  # ... an unlikely view may start a plan while its belief is within floor^this of the likeliest
    verify_arrival: float = 0.0  # > 0: an arrival whose image matches the goal worse than this × scale is checked from a second heading first
    verify_once: bool = False  # ... a check that failed is not made again before a drive: the belief, which saw it, decides

    def init(self, key: Array) -> RepeatCarry:
        """Running, nothing expected or failed yet, every view a candidate, the heading unknown."""
        del key
        n = self.goal.shape[0]
        return RepeatCarry(outcome=jnp.int32(RUNNING), moves=jnp.int32(0), replans=jnp.int32(0),
                           expected=jnp.int32(-1), acted_at=jnp.int32(-1),
                           failed=jnp.full((FAILED_EDGES, 2), n, jnp.int32), first_plan=empty_plan(n, 2),
                           searched=jnp.int32(0), candidates=jnp.ones(n, bool), heading=jnp.float32(jnp.nan),
                           backoff=jnp.int32(-1), swept=jnp.int32(0), entered=jnp.bool_(False),
                           streak=jnp.int32(0), approaching=jnp.bool_(False), belief=beliefs.uniform(n),
                           action=jnp.zeros(2, jnp.float32), departed=jnp.bool_(False), verified=jnp.int32(0))

    def decide(self, carry: RepeatCarry, image: Array):
        """Match the image to the views, keep to or re-localize on them, plan, pick the next action."""
        outcome, moves, replans, expected = carry.outcome, carry.moves, carry.replans, carry.expected
        acted_at, failed, first, searched = carry.acted_at, carry.failed, carry.first_plan, carry.searched
        last, heading, backoff = carry.candidates, carry.heading, carry.backoff
        vm = self.view_map
        n = self.goal.shape[0]
        needs_spot = self.goal_sweep > 0 or self.arrive_entered or (self.belief is not None and self.belief_arrive_spot)
        spot = goal_spot(vm, self.goal) if needs_spot else None  # the goal's views at every heading of its spot, once per image
        running = outcome == RUNNING
        size = vm.strips.shape[1]
        seen = viewmap.smooth(views.strip(image, size), self.blur)
        c0 = (seen.shape[1] - size) // 2
        window = seen[:, c0:c0 + size]
        d = views.shifted_distances(window, vm.strips, self.max_shift, vm.remove_mean)
        dmin, smin = jnp.min(d, axis=1), jnp.argmin(d, axis=1) - self.max_shift
        best = jnp.min(dmin)
        d_expected = dmin[jnp.maximum(expected, 0)]
        relative = jnp.bool_(False) if self.track_absolute else d_expected <= self.candidate_ratio * best
        tracking = (expected >= 0) & ((d_expected <= self.track_ratio * vm.scale) | relative)
        verified = carry.verified
        if self.verify_arrival > 0:  # turned to the goal spot's check view: did the image itself show it?
            failed_check = 3 if self.verify_once else 0  # `verify_once`: not checked again before a drive
            verified = jnp.where(verified == 1, jnp.where(tracking, 2, failed_check), verified)  # (the belief's say comes below)
        posterior = carry.belief
        if self.belief is not None:  # the views the moves and images so far make likely, not this image alone
            zone = goal_zone(vm, self.goal)
            posterior = beliefs.observe(self.belief, beliefs.predict(self.belief, vm, carry.belief, carry.action),
                                        dmin, vm.scale)
            likely = posterior >= self.belief_ratio * jnp.max(posterior)
            tracking = tracking | ((expected >= 0) & likely[jnp.maximum(expected, 0)])
        lost_track = running & (expected >= 0) & ~tracking & (moves > 0)
        met = tracking  # the expected view was seen (not merely assumed, below)
        blind = jnp.bool_(False)
        if self.goal_sweep > 0:  # at the goal's spot the recorded turns to the goal view are kept to, seen or not
            blind = lost_track & (spot & ~self.goal)[jnp.maximum(expected, 0)]
            tracking, lost_track = tracking | blind, lost_track & ~blind
        if self.approach > 0:  # on the final approach the record is followed, its views seen or not
            unseen = lost_track & carry.approaching
            tracking, lost_track, blind = tracking | unseen, lost_track & ~unseen, blind | unseen
        came_from = jnp.where(acted_at == expected, -1, acted_at)  # the view the failed move left (none: a turn)
        slot = jnp.where(lost_track & (came_from >= 0), replans % FAILED_EDGES, FAILED_EDGES)
        failed = failed.at[slot].set(jnp.stack([jnp.maximum(came_from, 0), expected]), mode="drop")
        replans = replans + lost_track.astype(jnp.int32)
        free = ~vm.ambiguous if self.distinctive else jnp.ones(n, bool)
        best_free = jnp.min(jnp.where(free, dmin, jnp.inf))
        near = free & (dmin <= self.candidate_ratio * best_free)
        if self.sequence:  # a two-image sequence: views one edge from where the robot may have been
            edge = jnp.isfinite(vm.the_map.cost)
            reach = last | jnp.any((edge | edge.T) & last[:, None], axis=0)
            kept = free & reach & (near | (dmin <= self.track_ratio * vm.scale))
            near = jnp.where(jnp.any(kept), kept, near)
        if self.heading_gate > 0:  # dead reckoning: a view facing elsewhere than the robot is a look-alike
            facing = vm.heading + views.heading_offset(smin)
            agrees = jnp.abs(jnp.angle(jnp.exp(1j * (facing - heading)))) <= self.heading_gate
            agrees = jnp.where(jnp.isnan(heading), free, agrees)  # the heading tells twins apart: `distinctive` is not needed
            best_agreeing = jnp.min(jnp.where(agrees, dmin, jnp.inf))
            gated = agrees & (dmin <= self.candidate_ratio * best_agreeing)
            near = jnp.where(best_agreeing <= vm.scale, gated, near)  # else the reckoning has gone wrong
        if self.belief is not None:
            near = likely
        candidates = jnp.where(tracking, jnp.arange(n) == expected, near)
        if self.sure_arrival:  # a look-alike of the goal could explain the image: plan from the others first
            elsewhere = candidates & ~self.goal
            candidates = jnp.where(jnp.any(elsewhere), elsewhere, candidates)
        trusted = distrusted(vm.the_map, failed, self.failure_penalty)
        if vm.start_turns is not None:  # the legs' start spins join only before the first drive
            # A robot that lost its route re-localizes onto the start's look-alikes more often than
            # it stands there: a hub of every leg's headings would keep it turning on the wrong spot.
            trusted = dataclasses.replace(trusted, cost=jnp.where(carry.departed & vm.start_turns, jnp.inf, trusted.cost))
        start_cost = None
        if self.belief is not None:  # not tracking: start from a likely view, an unlikely one only when no likely one leads on
            unlikely = jnp.log(jnp.max(posterior) / jnp.maximum(posterior, 1e-30))
            start_cost = jnp.where(tracking | likely, 0.0, UNLIKELY_START + self.belief_cost * unlikely)
            # An unlikely start never at the goal itself: that would be an arrival the belief does not hold.
            fallback = (unlikely <= self.belief_reach * jnp.log(1 / self.belief.floor)) & ~zone
            candidates = jnp.where(tracking, candidates, likely | fallback)
        plan = graph.plan_multi(trusted, candidates, self.goal, start_cost)
        known = best <= self.recognise * vm.scale  # else no stored view is this place: the robot is off its map
        plan = dataclasses.replace(plan, reachable=plan.reachable & known)
        first = jax.tree.map(lambda a, b: jnp.where(running & (moves == 0), a, b), plan, first)
        homing = jnp.bool_(False)
        if self.home_search:  # the goal is on the map but not reachable from here: go where the legs began
            home = graph.plan_multi(trusted, candidates, vm.home)
            homing = (~plan.reachable & known & jnp.any(self.goal) & home.reachable
                      & (first_move_of(vm, home) < home.num_nodes - 1))
            plan = jax.tree.map(lambda a, b: jnp.where(homing, a, b), home, plan)
        off_map = backing = jnp.bool_(False)
        if self.confirm_start:  # believed at the goal before any move: back off two recorded moves and return
            at_goal_now = plan.reachable & (first_move_of(vm, plan) >= plan.num_nodes - 1)
            backoff = jnp.where(running & (moves == 0), jnp.where(at_goal_now, CONFIRM_MOVES, -2), backoff)
            zone = goal_zone(vm, self.goal)
            zone = zone | jnp.any(jnp.isfinite(vm.the_map.cost) & zone[None, :], axis=1)  # one move out
            leave = graph.plan_multi(trusted, candidates & zone, ~zone)
            backing = running & (backoff > 0) & leave.reachable & (leave.num_nodes > 1)
            plan = jax.tree.map(lambda a, b: jnp.where(backing, a, b), leave, plan)
            homing = homing | backing  # not an arrival
            # Backed off: a start that was a look-alike of the goal now matches no view well.
            off_map = running & (backoff == 0) & (best > CONFIRM_RATIO * vm.scale)
            backoff = jnp.where(backoff == 0, -2, backoff)  # confirmed (or not) once
        believed_goal = (first_move_of(vm, plan) >= plan.num_nodes - 1) & ~homing & (moves > 0)
        entered = carry.entered
        if self.arrive_entered:  # on the goal's spot only by a move from outside it that the plan expected to end there
            on_spot = spot[plan.nodes[first_move_of(vm, plan)]] & plan.reachable
            came_in = (expected >= 0) & spot[jnp.maximum(expected, 0)] & (acted_at >= 0) & ~spot[jnp.maximum(acted_at, 0)]
            if self.belief is not None:  # or the belief took the spot when one recorded move before it was expected
                before = (expected >= 0) & ~spot[jnp.maximum(expected, 0)] \
                    & jnp.any((vm.the_map.support[jnp.maximum(expected, 0)] > 0) & spot)
                came_in = came_in | (before & (jnp.sum(jnp.where(spot, posterior, 0.0)) >= self.belief_arrive))
            # A turn on the spot (looking around) does not leave it.
            entered = (on_spot & ((moves == 0) | carry.entered | came_in)) | (carry.entered & ~is_drive(carry.action))
            plan = dataclasses.replace(plan, reachable=plan.reachable & ~(believed_goal & ~entered))
        if self.arrive_tracked:  # a belief that jumped onto the goal may be a look-alike: look around, not arrive
            # A move the plan expected to end in the goal may end at another goal view: no jump.
            expected_goal = (expected >= 0) & self.goal[jnp.maximum(expected, 0)]
            jumped = believed_goal & ~tracking & ~expected_goal
            plan = dataclasses.replace(plan, reachable=plan.reachable & ~jumped)
        if self.belief is not None:  # arrive only where the belief is sure of the goal; else look around
            # The belief follows headings less surely than places: on the goal's spot, turned by its
            # recorded turns, it spreads over the spot's views while the image shows the goal view.
            where = spot | zone if self.belief_arrive_spot else zone
            unsure = jnp.sum(jnp.where(where, posterior, 0.0)) < self.belief_arrive
            at_goal_plan = plan.reachable & (first_move_of(vm, plan) >= plan.num_nodes - 1) & ~homing
            plan = dataclasses.replace(plan, reachable=plan.reachable & ~(at_goal_plan & unsure))
        # A link is no move: the robot is already at the linked view, so it goes on from there.
        first_move = first_move_of(vm, plan)
        here, nxt = plan.nodes[first_move], plan.nodes[jnp.minimum(first_move + 1, n - 1)]
        here = jnp.where(plan.reachable, here, jnp.argmin(dmin))
        at_goal = plan.reachable & (first_move >= plan.num_nodes - 1) & ~homing
        offset = views.heading_offset(smin[here])
        if self.link_heading:  # the heading against the view seen, less the turns the links passed stand for
            offset = jnp.where(plan.reachable, link_offset(vm, plan, first_move, smin), offset)
        streak, approaching = carry.streak, carry.approaching
        if self.approach > 0:  # the last drive onto the goal's spot and the turns there: replay the record
            recorded = vm.the_map.action[jnp.maximum(acted_at, 0), jnp.maximum(expected, 0)]
            drove = (acted_at >= 0) & (acted_at != expected) & is_drive(recorded)
            streak = jnp.where(met, streak + drove.astype(jnp.int32), 0)  # recorded drives that showed their view
            approaching = approaching | (running & plan.reachable & ~homing & (streak >= self.approach)
                                         & (drives_left(vm, plan, first_move) <= self.approach_drives))
        correct = (jnp.abs(offset) > self.min_correction) & (acted_at != here) & ~blind  # one correction per view
        move = jnp.where(correct, turn_action(-offset), vm.the_map.action[here, jnp.maximum(nxt, 0)])
        action = jnp.where(plan.reachable, move, turn_action(jnp.float32(self.search_turn)))
        sweeping, swept = jnp.bool_(False), carry.swept
        if self.goal_sweep > 0:  # the move expected to show a goal view did not: turn about, looking for it
            sought = (expected >= 0) & self.goal[jnp.maximum(expected, 0)]
            begin = lost_track & sought & (swept == 0)
            more = running & (swept > 0) & (swept < self.goal_sweep) & ~tracking & (expected >= 0)
            k = jnp.where(begin, 1, swept + 1)
            sweeping = (begin | more) & ~at_goal
            turn = jnp.where(k % 2 == 1, 1.0, -1.0) * k * SWEEP_RAD  # to +a, -a, +2a, -2a, ... of where it began
            action = jnp.where(sweeping, turn_action(turn), action)
            swept = jnp.where(sweeping, k, jnp.where(tracking, 0, jnp.where(swept > 0, self.goal_sweep + 1, swept)))
        checking, check_view = jnp.bool_(False), jnp.int32(-1)
        if self.verify_arrival > 0:  # a doubtful arrival: turn to another view of the goal's spot and look
            check_view, check_action, has_check = verify_turn(vm, self.goal, here)
            doubtful = jnp.min(jnp.where(self.goal, dmin, jnp.inf)) > self.verify_arrival * vm.scale
            checking = running & at_goal & ~off_map & doubtful & has_check & (verified == 0)
            at_goal = at_goal & ~checking
            action = jnp.where(checking, check_action, action)
        outcome = jnp.where(running & off_map, LOST, outcome)
        outcome = jnp.where(running & at_goal & ~off_map, REACHED, outcome)
        searched = jnp.where(plan.reachable | sweeping, 0, searched + 1)
        hopeless = ~jnp.any(self.goal) | (searched * self.search_turn > 2 * jnp.pi + self.search_turn)
        outcome = jnp.where((outcome == RUNNING) & hopeless, jnp.where(known, NO_PATH, LOST), outcome)
        go = (outcome == RUNNING) & (moves < (self.max_moves if self.budget is None else self.budget))
        outcome = jnp.where((outcome == RUNNING) & ~go, OUT_OF_MOVES, outcome)
        action = jnp.where(go, action, 0.0)
        sought_view = expected
        expected = jnp.where(go & plan.reachable, jnp.where(correct, here, nxt), -1)
        acted_at = jnp.where(go, here, acted_at)
        expected = jnp.where(go & sweeping, sought_view, expected)  # still looking for it (a turn: no move failed)
        acted_at = jnp.where(go & sweeping, sought_view, acted_at)
        expected = jnp.where(go & checking, check_view, expected)
        verified = jnp.where(go & checking, 1, jnp.where(go & is_drive(action), 0, verified))
        step = go.astype(jnp.int32)
        last = jnp.where(go, candidates, last)
        if self.heading_gate > 0:  # the heading the view seen gives, then the turn of the move made
            # Only a view met where a move was expected to lead sets it: a first view may be a look-alike.
            seen_heading = jnp.where(tracking & (moves > 0), vm.heading[here] + offset, heading)
            heading = jnp.where(go, seen_heading + viewmap.action_turn(action), heading)
        backoff = jnp.where(go & (backoff > 0) & ~correct, jnp.where(backing, backoff - 1, 0), backoff)
        carry = dataclasses.replace(carry, outcome=outcome, moves=moves + step, replans=replans, expected=expected,
                                    acted_at=acted_at, failed=failed, first_plan=first, searched=searched,
                                    candidates=last, heading=heading, backoff=backoff, swept=swept,
                                    entered=jnp.where(go, entered, carry.entered),
                                    streak=jnp.where(go, streak, carry.streak),
                                    approaching=jnp.where(go, approaching, carry.approaching),
                                    belief=jnp.where(go, posterior, carry.belief), action=action,
                                    departed=carry.departed | (go & is_drive(action)), verified=verified)
        return carry, Decision(action=action, go=go, believed=here, expected=expected)

    def summary(self, carry: RepeatCarry) -> dict:
        return dict(outcome=carry.outcome, moves=carry.moves, replans=carry.replans, first_plan=carry.first_plan)


def verify_turn(view_map: ViewMap, goal: Array, here: Array):
    """The check of an arrival at view `here`: the view of the goal's spot (`goal_spot`)
    nearest in heading, by a recorded turn, among those at least `VERIFY_TURN` from it, that
    turn's action, and whether there is one."""
    m = view_map.the_map
    turn = (m.support[here] > 0) & (jnp.abs(m.action[here, :, 0] + m.action[here, :, 1]) < 1e-3)
    angle = jnp.abs(viewmap.action_turn(m.action[here]))
    usable = turn & goal_spot(view_map, goal) & (angle >= VERIFY_TURN)
    view = jnp.argmin(jnp.where(usable, angle, jnp.inf)).astype(jnp.int32)
    return view, m.action[here, view], jnp.any(usable)


def goal_zone(view_map: ViewMap, goal: Array, hops: int = 4) -> Array:
    """[N] bool: the goal views and the views joined to them by links that cost no move
    (standing still, the same view of a spot), up to `hops` links away."""
    return _leading_to(view_map.the_map.cost < 0.01, goal, hops)


def goal_spot(view_map: ViewMap, goal: Array, hops: int = 8) -> Array:
    """[N] bool: the goal views and the views from which recorded turns on the spot (and
    links that cost no move) lead to one, up to `hops` of them: where the robot stands at
    the goal's place, turned another way."""
    m = view_map.the_map
    turn = (m.support > 0) & (jnp.abs(m.action[..., 0] + m.action[..., 1]) < 1e-3)
    return _leading_to(turn | (m.cost < 0.01), goal, hops)


def _leading_to(edge: Array, goal: Array, hops: int) -> Array:
    """[N] bool: `goal` and the views with a path of at most `hops` `edge`s [i, j] into it."""
    reached = goal
    for _ in range(hops):
        reached = reached | jnp.any(edge & reached[None, :], axis=1)
    return reached


def first_move_of(view_map: ViewMap, plan) -> Array:
    """Index in `plan.nodes` of the first view the plan leaves by a move (support > 0): the
    links before it cost no move. num_nodes - 1 when the goal is reached by links alone."""
    nodes = jnp.maximum(plan.nodes, 0)
    k = jnp.arange(nodes.shape[0])
    step = (k < plan.num_nodes - 1) & (view_map.the_map.support[nodes, jnp.roll(nodes, -1)] > 0)
    return jnp.where(jnp.any(step), jnp.argmax(step), jnp.maximum(plan.num_nodes - 1, 0)).astype(jnp.int32)


def drives_left(view_map: ViewMap, plan, first_move: Array) -> Array:
    """int32: the recorded moves from `plan.nodes[first_move]` on that drive (`is_drive`)."""
    nodes = jnp.maximum(plan.nodes, 0)
    nxt = jnp.roll(nodes, -1)
    k = jnp.arange(nodes.shape[0])
    a = view_map.the_map.action[nodes, nxt]
    step = (k >= first_move) & (k < plan.num_nodes - 1) & (view_map.the_map.support[nodes, nxt] > 0)
    return jnp.sum(step & is_drive(a)).astype(jnp.int32)


def is_drive(action: Array) -> Array:
    """bool [...]: the action [..., 2] drives (the wheels' mean speed above `DRIVE`)
    rather than turns on the spot."""
    return jnp.abs(action[..., 0] + action[..., 1]) / 2 > DRIVE


def link_offset(view_map: ViewMap, plan, first_move: Array, shift: Array) -> Array:
    """The robot's heading minus that of view `plan.nodes[first_move]`, reached from the plan's
    first view (the one the image was matched to, at `shift` [N] pixels) over the links
    before it: each link i -> j adds view j's heading minus view i's (the shift at which j's
    window matches i's strip, `ViewMap.shift`), so the correction turn faces the view the
    next recorded move starts from."""
    nodes = jnp.maximum(plan.nodes, 0)
    passed = jnp.arange(nodes.shape[0]) < first_move
    turns = views.heading_offset(view_map.shift[nodes, jnp.roll(nodes, -1)])
    return views.heading_offset(shift[nodes[0]]) - jnp.sum(jnp.where(passed, turns, 0.0))


def goal_views(view_map: ViewMap, window: Array, max_shift: int = 8, ratio: float = 1.0,
               accept: float = 0.75, blur: float = 0.0, prefer: Array | None = None,
               prefer_factor: float = 0.0) -> Array:
    """[N] bool: the stored views within `ratio` × the nearest aligned distance of a goal
    image's centre `window`; none when even the nearest is farther than `accept` × the map's
    scale (the goal is off the map) or the window is not finite. With `prefer` [N] bool and
    `prefer_factor` > 0, the preferred views alone are searched when the nearest of them lies
    within `prefer_factor` × the nearest view's distance."""
    d = goal_distances(view_map, window, max_shift, blur)
    best = jnp.min(d)
    among = jnp.ones_like(d, bool)
    if prefer is not None and prefer_factor > 0:
        best_preferred = jnp.min(jnp.where(prefer, d, jnp.inf))
        among = jnp.where(best_preferred <= prefer_factor * best, prefer, among)
        best = jnp.min(jnp.where(among, d, jnp.inf))
    return jnp.all(jnp.isfinite(window)) & (jnp.min(d) <= accept * view_map.scale) & among & (d <= ratio * best)


def goal_distances(view_map: ViewMap, window: Array, max_shift: int = 8, blur: float = 0.0) -> Array:
    """[N] a goal image's centre `window` against every stored view: the best aligned
    distance over shifts of up to `max_shift` pixels, after the view map's smoothing."""
    size = view_map.strips.shape[1]
    window = viewmap.smooth(window.reshape(size, size), blur)
    return jnp.min(views.shifted_distances(window, view_map.strips, max_shift, view_map.remove_mean), axis=1)


def unique_goal_views(view_map: ViewMap, window: Array, leg: Array, ends: Array, unique: float,
                      max_shift: int = 8, ratio: float = 1.0, accept: float = 0.75, blur: float = 0.0) -> Array:
    """[N] bool: the views of the leg end nearest to a goal image's centre `window` (`ends`
    [N] bool: the spots where the guide's legs ended; `leg` [N] int32: each view's leg)
    within `ratio` × its distance. None (the goal is not told apart) when the end of another
    leg lies within `unique` × that distance: two places that look alike from their sites,
    where a guess would be a confident arrival at the wrong one. None, too, when even the
    nearest end is farther than `accept` × the map's scale or the window is not finite."""
    d = goal_distances(view_map, window, max_shift, blur)
    n = d.shape[0]
    per_leg = jax.ops.segment_min(jnp.where(ends, d, jnp.inf), leg, num_segments=n)
    nearest = jnp.argmin(per_leg)
    best = per_leg[nearest]
    second = jnp.min(jnp.where(jnp.arange(n) == nearest, jnp.inf, per_leg))
    told_apart = second > unique * best
    return (jnp.all(jnp.isfinite(window)) & (best <= accept * view_map.scale) & told_apart
            & ends & (leg == nearest) & (d <= ratio * best))
