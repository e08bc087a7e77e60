"""The guide's routes: waypoints from the spawn to every place, around walls and boxes.

Experiment 4's guide is a person who walks the robot to a place (Sec. 5.6); in a room with
stubs and pillars a person goes around them. `plan(model, start, goals)` finds, on a 1 cm
grid of the arena's floor, a shortest 8-neighbour path from `start` to each goal through
cells clear of every wall and block (collision group 2) by the robot's radius and a margin
(less margin where the room allows no more; `SLACK` more where it allows, so that the path
does not hug the margin's arcs round a corner), and pulls it taut into straight segments
(at most `WAYPOINTS`; a route that needs more is refused, never cut), each clear of the
boxes by the radius and the same margin: a robot that
repeats the route drifts a few centimetres sideways, and a segment that grazes a block's
corner leads it into the block (the last waypoint is the goal; a goal in plain view is one
segment, the guide of before). Ground truth, computed on the host when a world is loaded: for the
guide alone, never for a navigator.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

WAYPOINTS = 16  # straight segments per route at most (padded with the goal)
CELL = 0.01  # m
ROBOT_RADIUS = 0.037  # the e-puck's bumper (scenes/epuck.xml)
MARGINS = (0.035, 0.02, 0.005)  # clearance beyond the radius, tried in turn until a goal is reachable
SLACK = 0.015  # the grid path keeps this much more where it can: its chords then keep the margin over longer stretches


def obstacles(model: mujoco.MjModel) -> np.ndarray:
    """[K, 4] (x, y, half x, half y) footprints of the arena's walls and blocks: its
    collision-group-2 geoms (boxes by their rotated extent, other shapes by their bounding
    radius), robot excluded (it is not static)."""
    out = []
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != 0 or not (model.geom_contype[g] & 2 or model.geom_conaffinity[g] & 2):
            continue
        x, y = model.geom_pos[g][:2]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            rot = model.geom_quat[g]
            mat = np.zeros(9)
            mujoco.mju_quat2Mat(mat, rot)
            half = np.abs(mat.reshape(3, 3)[:2, :]) @ model.geom_size[g]
            out.append((x, y, half[0], half[1]))
        elif model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE:
            r = model.geom_rbound[g]
            out.append((x, y, r, r))
    return np.asarray(out, float).reshape(-1, 4)


def _clearance(boxes: np.ndarray, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    d = np.full(gx.shape, np.inf)
    for x, y, hx, hy in boxes:
        d = np.minimum(d, np.hypot(np.maximum(np.abs(gx - x) - hx, 0), np.maximum(np.abs(gy - y) - hy, 0)))
    return d


def _distances(free: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """Grid steps (8-neighbour, diagonal sqrt 2) from `source` to every free cell (inf if none):
    a wavefront that relaxes all cells at once until nothing changes."""
    dist = np.full(free.shape, np.inf)
    dist[source] = 0.0
    steps = [(di, dj, np.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
    while True:
        best = dist.copy()
        for di, dj, cost in steps:
            shifted = np.full(free.shape, np.inf)
            src = dist[max(-di, 0):dist.shape[0] - max(di, 0), max(-dj, 0):dist.shape[1] - max(dj, 0)]
            shifted[max(di, 0):dist.shape[0] - max(-di, 0), max(dj, 0):dist.shape[1] - max(-dj, 0)] = src + cost
            best = np.minimum(best, shifted)
        best = np.where(free, best, np.inf)
        best[source] = 0.0
        if np.array_equal(best, dist):
            return dist
        dist = best


def plan(model: mujoco.MjModel, start, goals) -> np.ndarray:
    """[G, WAYPOINTS, 2] waypoints from `start` (x, y) to each of `goals` [G, 2]; a goal the
    grid cannot reach gets the straight line (the guide of before)."""
    goals = np.asarray(goals, float).reshape(-1, 2)
    boxes = obstacles(model)
    points = np.concatenate([goals, np.asarray(start, float).reshape(1, 2)])
    lo = points.min(0) - 3.0
    hi = points.max(0) + 3.0
    if len(boxes):  # the room: what the walls enclose, or a margin around the points
        lo = np.maximum(lo, (boxes[:, :2] - boxes[:, 2:]).min(0))
        hi = np.minimum(hi, (boxes[:, :2] + boxes[:, 2:]).max(0))
    xs = np.arange(lo[0] + CELL / 2, hi[0], CELL)
    ys = np.arange(lo[1] + CELL / 2, hi[1], CELL)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    clear = _clearance(boxes, gx, gy)
    cell = lambda p: (int(np.argmin(np.abs(xs - p[0]))), int(np.argmin(np.abs(ys - p[1]))))
    routes = np.repeat(goals[:, None, :], WAYPOINTS, axis=1)
    todo = list(range(len(goals)))
    ends = [cell(p) for p in [start, *goals]]  # a route may begin and end closer to a wall
    for margin in MARGINS:
        free = _free(clear, ROBOT_RADIUS + margin, ends)
        for slack in (SLACK, 0.0):  # a path this much wider than the margin pulls taut in fewer segments
            if not todo:
                break
            dist = _distances(_free(clear, ROBOT_RADIUS + margin + slack, ends) & free, cell(start))
            for g in list(todo):
                if np.isfinite(dist[cell(goals[g])]):
                    path = _descend(dist, cell(goals[g]))[::-1]
                    routes[g] = _taut(path, xs, ys, free, goals[g])  # segments keep the margin
                    todo.remove(g)
    return routes.astype(np.float32)


def _free(clear: np.ndarray, clearance: float, ends) -> np.ndarray:
    """[X, Y] bool: the cells `clearance` m or more from every box, and the cells `ends`."""
    free = clear > clearance
    for c in ends:
        free[c] = True
    return free


def _descend(dist: np.ndarray, start: tuple[int, int]) -> list[tuple[int, int]]:
    """Cells from `start` down the distance field to its zero (the goal)."""
    path = [start]
    i, j = start
    while dist[i, j] > 0:
        best = None
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di or dj) and 0 <= a < dist.shape[0] and 0 <= b < dist.shape[1]:
                    if best is None or dist[a, b] < dist[best]:
                        best = (a, b)
        i, j = best
        path.append(best)
    return path


def _visible(free, a, b) -> bool:
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1]))) * 2 + 1
    ii = np.round(np.linspace(a[0], b[0], n)).astype(int)
    jj = np.round(np.linspace(a[1], b[1], n)).astype(int)
    return bool(free[ii, jj].all())


def _taut(path, xs, ys, free, goal) -> np.ndarray:
    """The path as at most WAYPOINTS straight segments between cells in view of each other
    (greedy: from each corner the farthest cell of the path in view), then padded with the goal."""
    corners, k = [], 0
    while k < len(path) - 1:
        far = k + 1
        for m in range(len(path) - 1, k, -1):
            if _visible(free, path[k], path[m]):
                far = m
                break
        corners.append(far)
        k = far
    if len(corners) > WAYPOINTS:  # never cut: a cut route's last segment would cross what the path went round
        raise ValueError(f"a route to {tuple(np.round(goal, 3))} needs {len(corners)} straight segments, more than "
                         f"routes.WAYPOINTS = {WAYPOINTS}")
    points = [(xs[path[c][0]], ys[path[c][1]]) for c in corners[:-1]] + [tuple(goal)]
    points += [tuple(goal)] * (WAYPOINTS - len(points))
    return np.asarray(points, float)


def length(start, route: np.ndarray) -> float:
    """Metres along `route` [W, 2] from `start` (x, y)."""
    points = np.concatenate([np.asarray(start, float).reshape(1, 2), np.asarray(route, float)])
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def leg_moves(routes, headings, start, guide, move_length: float, starts: int = 8, limit: int = 400) -> np.ndarray:
    """[P] moves the guide's leg to each place needs (`policies.guide_move`) along its
    route `routes` [P, W, 2] to face the place's heading `headings` [P], from `start` (x, y)
    at the worst of `starts` initial headings and both turning directions: a kinematic
    differential drive (a move drives `move_length` m at full speed and turns
    `policies.TURN_PER_MOVE` rad a full-speed spin), no physics. `limit` where it never
    arrives."""
    import jax.numpy as jnp

    routes = jnp.asarray(routes, jnp.float32)
    p = routes.shape[0]
    yaws = jnp.linspace(-np.pi, np.pi, starts, endpoint=False)
    place, yaw0, clockwise = (a.reshape(-1) for a in jnp.meshgrid(jnp.arange(p), yaws, jnp.array([True, False]),
                                                                  indexing="ij"))
    moves = _simulator()(routes[place], routes[place, -1], jnp.asarray(headings, jnp.float32)[place],
                       jnp.asarray(start, jnp.float32), yaw0, clockwise, guide=guide, move_length=float(move_length),
                       limit=limit)
    return np.asarray(moves).reshape(p, -1).max(axis=1)


@functools.lru_cache(maxsize=None)
def _simulator():
    import jax

    return jax.jit(_simulate, static_argnames=("guide", "move_length", "limit"))


def _simulate(route, target, heading, start, yaw0, clockwise, guide, move_length, limit):
    import jax
    import jax.numpy as jnp

    from soiam_jax.world import policies

    def one(route, target, heading, yaw0, clockwise):
        def move(carry, _):
            pose, turned, way, driven, done_at, t = carry
            action, way, driven = policies.guide_move(pose, way, driven, turned, route, target, heading, clockwise, 1.0,
                                                      guide)
            forward = move_length * (action[0] + action[1]) / 2
            turn = policies.TURN_PER_MOVE * (action[1] - action[0]) / 2
            mid = pose[2] + turn / 2
            after = jnp.stack([pose[0] + forward * jnp.cos(mid), pose[1] + forward * jnp.sin(mid),
                               jnp.angle(jnp.exp(1j * (pose[2] + turn)))])
            turned = turned + jnp.where(guide.turn_around & (turned < 2 * jnp.pi),
                                        policies.turned(pose, after, clockwise), 0.0)
            done_at = jnp.where((done_at == limit) & jnp.all(action == 0), t, done_at)
            return (after, turned, way, driven, done_at, t + 1), None

        pose = jnp.concatenate([start, yaw0[None]])
        (*_, done_at, _), _ = jax.lax.scan(move, (pose, jnp.float32(0), jnp.int32(0), jnp.bool_(False), jnp.int32(limit),
                                                      jnp.int32(0)),
                                                None, length=limit)
        return done_at

    return jax.vmap(one)(route, target, heading, yaw0, clockwise)


def budgets(leg: int, floor_leg: int, floor_nav: int) -> tuple[int, int]:
    """(guide leg moves, navigation moves) for an arena whose slowest simulated leg
    (`leg_moves`, within a move of the physics without wheel slip) takes `leg` moves: a
    tenth more and 2 to spare (wheel slip, the drive's turn rate); a navigation run may take
    a quarter more than a leg (heading corrections, a look around at the start). Never
    below the floors."""
    legs = max(floor_leg, int(np.ceil(1.1 * leg)) + 2)
    return legs, max(floor_nav, int(np.ceil(1.25 * legs)))
