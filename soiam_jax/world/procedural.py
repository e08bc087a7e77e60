"""A procedural arena family: from an integer key, a walled room with poster blocks.

An arena (`sample(key)`) is a room 0.8-2.0 m a side, 3-6 blocks dressed with posters
(`textures.poster`), a place facing each block from 0.12-0.2 m (the paper's blocks and
places, Sec. 5.3), up to three wall stubs or pillars, and a spawn. It keeps the scene
conventions of `scenes/` (docs/design.md, "Scenes"): the e-puck included, `place_<word>`
and `spawn_<name>` sites, walls and blocks in collision group 2. Every arena is checked
before it is returned: blocks apart by more than the robot's width, each place clear of
every wall and box, its block in plain view from it, the spawn 0.25 m from every place,
and every place reachable from the spawn on a 1 cm grid of the room shrunk by the robot's radius. A key whose first draws
fail is drawn again from the next stream of the same key, so `sample` is a function of
the key alone.

Arenas with the same number of places have one structure: the same geoms, materials and
textures in the same order (unused obstacle slots are parked outside the walls), so they
share one compiled program (`soiam_jax.programs`). Keys come from `soiam_jax.splits`;
scene names `procedural:<split>:<index>` (e.g. `procedural:test:5`) load the split's
index-th arena through `env.load_world`, written once as MJCF with its posters as PNGs.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import shutil
import tempfile

import numpy as np

from soiam_jax import splits
from soiam_jax.world import textures
from soiam_jax.world.routes import ROBOT_RADIUS  # the e-puck's bumper (scenes/epuck.xml)

ROOM = (0.8, 2.0)  # inner side lengths, m
PLACES = (3, 6)  # blocks (and places) per arena, inclusive
MAX_OBSTACLES = 3  # wall stubs or pillars; fewer are parked outside the room
WORDS = ("amber", "birch", "cedar", "delta", "ember", "flint")  # place words, unrelated to the posters
WALL_HALF = (0.01, 0.075)  # wall half thickness and half height, as in scenes/exp1_blocks.xml
BLOCK_HALF = (0.05, 0.07)
VIEW_DISTANCE = (0.12, 0.20)  # from the block's face to the robot's centre
SITE_CLEARANCE = 0.06  # a place's distance to every wall and box
GAP = 0.12  # free space between any two boxes (the robot is 0.074 m wide)
SPAWN_APART = 0.25  # the spawn's distance to every place: no task starts at its goal
GRID = 0.01  # m, the reachability grid
EPUCK = pathlib.Path(__file__).resolve().parent.parent / "scenes" / "epuck.xml"
_SALT = 0xA2E7  # keeps layout streams apart from poster streams
_TRIES = 64  # layout draws per stream before the next stream of the key


@dataclasses.dataclass(frozen=True)
class Box:
    """An axis-aligned box standing on the floor: centre (x, y), half sizes, its poster's key
    (None: plain gray)."""

    x: float
    y: float
    hx: float
    hy: float
    hz: float
    poster: int | None = None


@dataclasses.dataclass(frozen=True)
class Arena:
    """One arena of the family; `places` are (word, x, y, yaw) facing `blocks` in order."""

    key: int
    width: float  # inner size along x
    depth: float  # inner size along y
    wall_poster: int
    floor_gray: float
    blocks: tuple[Box, ...]
    places: tuple[tuple[str, float, float, float], ...]
    obstacles: tuple[Box, ...]  # MAX_OBSTACLES of them; parked ones lie outside the walls
    parked: int  # how many of `obstacles` are parked
    spawn: tuple[float, float, float]

    @property
    def split(self) -> str:
        return splits.of_arena(self.key)

    @property
    def walls(self) -> tuple[Box, ...]:
        t, h = WALL_HALF
        w, d = self.width / 2, self.depth / 2
        return (Box(0, d + t, w + 2 * t, t, h, self.wall_poster), Box(0, -d - t, w + 2 * t, t, h, self.wall_poster),
                Box(w + t, 0, t, d + 2 * t, h, self.wall_poster), Box(-w - t, 0, t, d + 2 * t, h, self.wall_poster))

    @property
    def standing(self) -> tuple[Box, ...]:
        """Every box inside the room: blocks and the obstacles not parked."""
        return self.blocks + self.obstacles[:MAX_OBSTACLES - self.parked]


def sample(key: int) -> Arena:
    """The arena of `key` (a key of either split, `soiam_jax.splits`)."""
    splits.of_arena(key)  # a key in no split is refused
    counts = np.random.default_rng([_SALT, int(key)])
    n_places = int(counts.integers(PLACES[0], PLACES[1] + 1))  # fixed by the key, whatever the draws below
    n_obstacles = int(counts.integers(0, MAX_OBSTACLES + 1))
    for stream in range(1_000):
        rng = np.random.default_rng([_SALT, int(key), stream + 1])
        for _ in range(_TRIES):
            arena = _draw(rng, int(key), n_places, n_obstacles)
            if arena is not None and not problems(arena):
                return arena
    raise RuntimeError(f"no valid arena for key {key} in 1000 streams")  # never seen; a bug if it happens


def _draw(rng: np.random.Generator, key: int, n_places: int, n_obstacles: int) -> Arena | None:
    width, depth = (float(v) for v in np.round(rng.uniform(*ROOM, 2), 3))
    pool = splits.get(splits.of_arena(key)).textures
    posters = pool.start + rng.choice(len(pool), size=PLACES[1] + 1, replace=False)
    obstacles: list[Box] = []
    for _ in range(n_obstacles):
        box = _first(lambda: _obstacle(rng, width, depth, poster=int(posters[0])), lambda b: _apart(b, obstacles))
        if box is None:
            return None
        obstacles.append(box)
    blocks, places = [], []
    for i in range(n_places):
        drawn = _first(lambda: _block(rng, width, depth, poster=int(posters[i + 1])),
                       lambda d: d is not None and _apart(d[0], blocks + obstacles)
                       and _apart_from_places(d, places))
        if drawn is None:
            return None
        blocks.append(drawn[0])
        places.append((WORDS[i],) + drawn[1])
    for k in range(MAX_OBSTACLES - n_obstacles):  # parked outside the east wall, in a row
        obstacles.append(Box(width / 2 + 0.5 + 0.2 * k, 0.0, 0.02, 0.02, 0.02, None))
    spawn_xy = rng.uniform([-width / 2 + 0.15, -depth / 2 + 0.15], [width / 2 - 0.15, depth / 2 - 0.15])
    arena = Arena(key=key, width=width, depth=depth, wall_poster=int(posters[0]),
                  floor_gray=float(np.round(rng.uniform(0.4, 0.6), 3)), blocks=tuple(blocks), places=tuple(places),
                  obstacles=tuple(obstacles), parked=MAX_OBSTACLES - n_obstacles,
                  spawn=(float(round(spawn_xy[0], 3)), float(round(spawn_xy[1], 3)), float(round(rng.uniform(-np.pi, np.pi), 4))))
    return arena


def _first(draw, ok, tries: int = 32):
    """The first of `tries` draws that is `ok`, or None."""
    for _ in range(tries):
        value = draw()
        if ok(value):
            return value
    return None


def _apart_from_places(drawn, places) -> bool:
    """A new block leaves the earlier places clear, and its place clear of the earlier
    places (two robots' widths: distinct views)."""
    box, (x, y, _) = drawn
    for _, px, py, _ in places:
        if np.hypot(box.x - px, box.y - py) < box.hx * 1.5 + SITE_CLEARANCE or np.hypot(x - px, y - py) < 0.15:
            return False
    return True


def _obstacle(rng, width, depth, poster) -> Box:
    t, h = WALL_HALF
    if rng.uniform() < 0.5:  # a wall stub, from a wall inward
        side = int(rng.integers(4))
        along_x = side < 2  # a stub from the north/south wall runs along y
        span = depth if along_x else width
        length = rng.uniform(0.15, 0.4 * span)
        half_t = rng.uniform(0.01, 0.02)
        pos = rng.uniform(-(width if along_x else depth) / 2 + 0.25, (width if along_x else depth) / 2 - 0.25)
        sign = 1 if side % 2 == 0 else -1
        centre = sign * (span / 2 - length / 2)
        if along_x:
            return Box(float(pos), float(centre), float(half_t), float(length / 2), h, poster)
        return Box(float(centre), float(pos), float(length / 2), float(half_t), h, poster)
    half = rng.uniform(0.03, 0.08, 2)  # a plain pillar
    x, y = rng.uniform([-width / 2 + 0.2, -depth / 2 + 0.2], [width / 2 - 0.2, depth / 2 - 0.2])
    return Box(float(x), float(y), float(half[0]), float(half[1]), h, None)


def _block(rng, width, depth, poster):
    """A block and the place facing it: (Box, (x, y, yaw)), or None if it does not fit."""
    half = float(np.round(rng.uniform(*BLOCK_HALF), 3))
    x, y = rng.uniform([-width / 2 + half, -depth / 2 + half], [width / 2 - half, depth / 2 - half])
    face = int(rng.integers(4))  # the face the place looks at: +x, -x, +y, -y
    normal = np.array([(1, 0), (-1, 0), (0, 1), (0, -1)][face], float)
    distance = half + rng.uniform(*VIEW_DISTANCE)
    site = np.array([x, y]) + distance * normal
    if not (abs(site[0]) < width / 2 - SITE_CLEARANCE and abs(site[1]) < depth / 2 - SITE_CLEARANCE):
        return None
    yaw = float(np.arctan2(-normal[1], -normal[0]))
    box = Box(float(round(x, 3)), float(round(y, 3)), half, half, half, poster)
    return box, (float(round(site[0], 3)), float(round(site[1], 3)), round(yaw, 4))


def _apart(box: Box, others) -> bool:
    """`box` leaves at least GAP to each of `others`."""
    return all(_box_box_gap(box, o) >= GAP for o in others)


def _box_box_gap(a: Box, b: Box) -> float:
    dx = max(abs(a.x - b.x) - a.hx - b.hx, 0.0)
    dy = max(abs(a.y - b.y) - a.hy - b.hy, 0.0)
    return float(np.hypot(dx, dy))


def clearance(arena: Arena, x, y, skip: Box | None = None) -> np.ndarray:
    """Distance from points (x, y) (arrays) to the nearest wall or standing box (but `skip`)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    d = np.minimum.reduce([arena.width / 2 - np.abs(x), arena.depth / 2 - np.abs(y)])
    for b in arena.standing:
        if b is skip:
            continue
        gap = np.hypot(np.maximum(np.abs(x - b.x) - b.hx, 0), np.maximum(np.abs(y - b.y) - b.hy, 0))
        d = np.minimum(d, gap)
    return d


def reachable(arena: Arena) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xs, ys, mask): the grid cells the robot's centre can reach from the spawn, moving
    through cells whose clearance exceeds its radius (4-neighbour flood fill)."""
    xs = np.arange(-arena.width / 2 + GRID / 2, arena.width / 2, GRID)
    ys = np.arange(-arena.depth / 2 + GRID / 2, arena.depth / 2, GRID)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    free = clearance(arena, gx, gy) > ROBOT_RADIUS + 0.005
    mask = np.zeros_like(free)
    i, j = _cell(xs, ys, arena.spawn[0], arena.spawn[1])
    if not free[i, j]:
        return xs, ys, mask
    mask[i, j] = True
    while True:
        grown = mask.copy()
        grown[1:] |= mask[:-1]
        grown[:-1] |= mask[1:]
        grown[:, 1:] |= mask[:, :-1]
        grown[:, :-1] |= mask[:, 1:]
        grown &= free
        if (grown == mask).all():
            return xs, ys, mask
        mask = grown


def _cell(xs, ys, x, y) -> tuple[int, int]:
    return int(np.argmin(np.abs(xs - x))), int(np.argmin(np.abs(ys - y)))


def problems(arena: Arena) -> list[str]:
    """What makes `arena` unusable (empty when it is valid): overlapping boxes, places too
    close to a wall or box, a block hidden from its place, a spawn near a place, places
    unreachable from the spawn."""
    out = []
    boxes = arena.standing
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            if _box_box_gap(a, b) < GAP:
                out.append(f"boxes at ({a.x}, {a.y}) and ({b.x}, {b.y}) closer than {GAP} m")
    if float(clearance(arena, arena.spawn[0], arena.spawn[1])) < 0.12:
        out.append("spawn too close to a wall or box")
    if any(np.hypot(x - arena.spawn[0], y - arena.spawn[1]) < SPAWN_APART for _, x, y, _ in arena.places):
        out.append(f"spawn within {SPAWN_APART} m of a place")
    xs, ys, mask = reachable(arena)
    for (word, x, y, _), block in zip(arena.places, arena.blocks):
        if float(clearance(arena, x, y)) < SITE_CLEARANCE:
            out.append(f"place {word} closer than {SITE_CLEARANCE} m to a wall or box")
        if not _in_view(arena, (x, y), block):
            out.append(f"block of place {word} hidden from it")
        if not mask[_cell(xs, ys, x, y)]:
            out.append(f"place {word} unreachable from the spawn")
    return out


def _in_view(arena: Arena, site, block: Box) -> bool:
    """No other box crosses the segment from the place to its block's centre."""
    t = np.linspace(0, 1, 200)
    px = site[0] + t * (block.x - site[0])
    py = site[1] + t * (block.y - site[1])
    outside_block = (np.abs(px - block.x) > block.hx) | (np.abs(py - block.y) > block.hy)
    return bool((clearance(arena, px, py, skip=block)[outside_block] > 0.005).all())


def mjcf(arena: Arena, poster_file=lambda key: f"poster_{key}.png", epuck: str | None = None) -> str:
    """The arena as MJCF text; `poster_file(key)` names each poster's PNG, relative to the file."""
    used = [arena.wall_poster] + [b.poster for b in arena.blocks]
    lines = [f'<!-- Procedural arena {arena.key} ({arena.split} split), written by soiam_jax.world.procedural:',
             f'     {arena.width} m x {arena.depth} m, {len(arena.blocks)} places, '
             f'{MAX_OBSTACLES - arena.parked} obstacles. Conventions: docs/design.md, "Scenes". -->',
             # Names are part of a compiled program's structure: the same in every arena of the family.
             '<mujoco model="procedural">', f'  <include file="{epuck or EPUCK}"/>', '  <asset>']
    slots = ["wall"] + [f"block_{i}" for i in range(len(arena.blocks))]
    for slot, key in zip(slots, used):
        lines.append(f'    <texture name="{slot}" type="2d" file="{poster_file(key)}"/>')
    g = arena.floor_gray
    lines += [f'    <material name="floor" rgba="{g} {g} {g} 1"/>',
              '    <material name="pillar" rgba="0.35 0.35 0.35 1"/>']
    for slot in slots:
        lines.append(f'    <material name="{slot}" texture="{slot}" rgba="1 1 1 1"/>')
    lines += ['  </asset>', '  <worldbody>', '    <light pos="0 0 2" dir="0 0 -1" directional="true"/>',
              f'    <geom name="floor" type="plane" size="{arena.width / 2} {arena.depth / 2} 0.01" material="floor" '
              'contype="1" conaffinity="1"/>']

    def geom(name, b: Box, material):
        return (f'    <geom name="{name}" type="box" pos="{b.x} {b.y} {b.hz}" size="{b.hx} {b.hy} {b.hz}" '
                f'material="{material}" contype="2" conaffinity="2"/>')

    for name, wall in zip(("north", "south", "east", "west"), arena.walls):
        lines.append(geom(f"wall_{name}", wall, "wall"))
    for i, b in enumerate(arena.blocks):
        lines.append(geom(f"block_{arena.places[i][0]}", b, f"block_{i}"))
    for i, b in enumerate(arena.obstacles):
        lines.append(geom(f"obstacle_{i}", b, "wall" if b.poster is not None else "pillar"))
    for word, x, y, yaw in arena.places:
        lines.append(f'    <site name="place_{word}" pos="{x} {y} 0" euler="0 0 {yaw}" size="0.01"/>')
    sx, sy, syaw = arena.spawn
    lines += [f'    <site name="spawn_start" pos="{sx} {sy} 0" euler="0 0 {syaw}" size="0.01"/>', '  </worldbody>',
              '</mujoco>', '']
    return "\n".join(lines)


def write(arena: Arena, folder: str | os.PathLike) -> pathlib.Path:
    """Write `arena.xml`, its posters (PNG) and a copy of the e-puck it includes into
    `folder` (made if missing); returns the MJCF's path. The folder holds everything the
    file names, so it loads wherever it is and whichever checkout wrote it. It is filled
    in a temporary sibling and renamed, so a reader never sees half of it."""
    folder = pathlib.Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    for key in {arena.wall_poster, *(b.poster for b in arena.blocks)}:
        (tmp / f"poster_{key}.png").write_bytes(textures.png(textures.poster(key)))
    shutil.copyfile(EPUCK, tmp / EPUCK.name)
    (tmp / "arena.xml").write_text(mjcf(arena, epuck=EPUCK.name))
    try:
        os.replace(tmp, folder)
    except OSError:  # another process wrote it first (same key, same bytes): keep theirs
        shutil.rmtree(tmp, ignore_errors=True)
        if not (folder / "arena.xml").exists():
            raise
    return folder / "arena.xml"


def _generator_hash() -> str:
    """A short hash of the generator's code (this module, the posters, the split) and of the
    e-puck it includes: a cached arena written by other code is never read back."""
    import hashlib

    here = pathlib.Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in (here / "procedural.py", here / "textures.py", here.parent / "splits.py", EPUCK):
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def parse_scene(scene: str) -> tuple[str, int]:
    """(split, key) of a scene name `procedural:<split>:<index>`; ValueError otherwise."""
    parts = str(scene).split(":")
    if len(parts) != 3 or parts[0] != "procedural" or not parts[2].isdigit():
        raise ValueError(f"procedural scene names are procedural:<split>:<index> (e.g. procedural:test:5), got {scene!r}")
    split = splits.get(parts[1])
    return split.name, split.arena_key(int(parts[2]))


def scene_file(scene: str) -> pathlib.Path:
    """The MJCF file of `procedural:<split>:<index>`, written under the cache folder
    (`soiam_jax.programs.cache_dir()/arenas`, one folder per arena and generator version)
    the first time it is asked for."""
    from soiam_jax import programs

    split, key = parse_scene(scene)
    folder = programs.cache_dir() / "arenas" / f"{split}-{key}-{_generator_hash()}"
    path = folder / "arena.xml"
    return path if path.exists() else write(sample(key), folder)
