"""The procedural arena family and the train/test split: keys reproduce their arena, the
splits never share an arena or a poster, every arena loads in MuJoCo with each block in
view of its place and every place reachable (checked on the compiled MuJoCo model, apart
from the generator's own checks), and arenas with the same number of places share one
compiled program."""

import subprocess
import sys
import pathlib

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from scipy import ndimage

from soiam_jax import splits
from soiam_jax.world import env, procedural, textures

ROOT = pathlib.Path(__file__).resolve().parent.parent
KEYS = [splits.TRAIN.arena_key(i) for i in range(20)] + [splits.TEST.arena_key(i) for i in range(20)]

ROOM_WITH_A_BOX = """<mujoco><worldbody>
  <geom type="plane" size="1 1 0.01" contype="1" conaffinity="1"/>
  <geom type="box" pos="0 1.01 0.05" size="1 0.01 0.05" contype="2" conaffinity="2"/>
  <geom type="box" pos="0 -1.01 0.05" size="1 0.01 0.05" contype="2" conaffinity="2"/>
  <geom type="box" pos="1.01 0 0.05" size="0.01 1 0.05" contype="2" conaffinity="2"/>
  <geom type="box" pos="-1.01 0 0.05" size="0.01 1 0.05" contype="2" conaffinity="2"/>
  <geom type="box" pos="0 0.1 0.05" size="0.1 0.3 0.05" contype="2" conaffinity="2"/>
</worldbody></mujoco>"""  # a 2 m room, a 0.2 m x 0.6 m box at its centre


@pytest.fixture(scope="module")
def arenas():
    return {key: procedural.sample(key) for key in KEYS}


def test_a_key_gives_the_same_arena_and_posters_every_time(arenas):
    key = KEYS[3]
    again = procedural.sample(key)
    assert again == arenas[key]
    assert procedural.mjcf(again) == procedural.mjcf(arenas[key])
    assert textures.png(textures.poster(again.wall_poster)) == textures.png(textures.poster(arenas[key].wall_poster))
    assert procedural.sample(KEYS[4]) != arenas[key]


def test_the_splits_share_no_arena_and_no_poster(arenas):
    assert not set(splits.TRAIN.arenas) & set(range(splits.TEST.arenas.start, splits.TEST.arenas.start + 10))
    assert splits.TRAIN.arenas.stop <= splits.TEST.arenas.start
    assert splits.TRAIN.textures.stop <= splits.TEST.textures.start
    for key, arena in arenas.items():
        pool = splits.get(splits.of_arena(key)).textures
        used = [arena.wall_poster] + [b.poster for b in arena.blocks]
        assert all(p in pool for p in used) and len(set(used)) == len(used)
    with pytest.raises(ValueError, match="not in the train split"):
        splits.check("train", arena=splits.TEST.arena_key(0))
    with pytest.raises(ValueError, match="not in the test split"):
        splits.check("test", seed=5)
    with pytest.raises(ValueError, match="unknown split"):
        splits.get("validation")


def test_the_family_spans_its_ranges(arenas):
    sizes = np.array([(a.width, a.depth) for a in arenas.values()])
    assert procedural.ROOM[0] <= sizes.min() and sizes.max() <= procedural.ROOM[1]
    assert sizes.max() - sizes.min() > 0.8
    counts = {len(a.places) for a in arenas.values()}
    assert counts == set(range(procedural.PLACES[0], procedural.PLACES[1] + 1))
    assert {procedural.MAX_OBSTACLES - a.parked for a in arenas.values()} == set(range(procedural.MAX_OBSTACLES + 1))
    assert all(procedural.problems(a) == [] for a in arenas.values())


def _boxes(model):
    """(x, y, hx, hy) of every wall, block and obstacle geom of a compiled model."""
    ids = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX and model.geom_contype[g] == 2]
    return [(*model.geom_pos[g][:2], *model.geom_size[g][:2]) for g in ids]


def test_every_arena_loads_with_its_blocks_in_view_and_its_places_reachable(arenas, tmp_path):
    """Checked on the MuJoCo model itself: a ray from each place at the camera's height
    along its heading hits that place's block first, and a flood fill of the room's free
    cells (from the model's boxes, scipy's labelling) joins the spawn to every place."""
    for key, arena in arenas.items():
        path = procedural.write(arena, tmp_path / str(key))
        model = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        robot = model.body("epuck").id
        places = {model.site(i).name[6:]: i for i in range(model.nsite) if model.site(i).name.startswith("place_")}
        assert list(places) == [w for w, *_ in arena.places]
        step = 0.01
        xs = np.arange(-arena.width / 2 + step / 2, arena.width / 2, step)
        ys = np.arange(-arena.depth / 2 + step / 2, arena.depth / 2, step)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        near = np.full(gx.shape, np.inf)
        for x, y, hx, hy in _boxes(model):
            near = np.minimum(near, np.hypot(np.maximum(np.abs(gx - x) - hx, 0), np.maximum(np.abs(gy - y) - hy, 0)))
        labels, _ = ndimage.label(near > procedural.ROBOT_RADIUS + 0.005)
        cell = lambda x, y: labels[int(np.argmin(np.abs(xs - x))), int(np.argmin(np.abs(ys - y)))]
        spawn = model.site("spawn_start").pos
        assert cell(*spawn[:2]) > 0, key
        for word, site in places.items():
            x, y = model.site_pos[site][:2]
            w, _, _, z = model.site_quat[site]
            yaw = 2 * np.arctan2(z, w)
            hit = np.zeros(1, np.int32)
            distance = mujoco.mj_ray(model, data, np.array([x, y, 0.028]), np.array([np.cos(yaw), np.sin(yaw), 0.0]),
                                     None, 1, robot, hit)
            assert model.geom(hit[0]).name == f"block_{word}", (key, word)
            assert 0.1 < distance < 0.25, (key, word, distance)
            assert cell(x, y) == cell(*spawn[:2]), (key, word)


def test_arenas_with_as_many_places_share_one_compiled_program(arenas, tmp_path):
    by_count = {}
    for key, arena in arenas.items():
        by_count.setdefault(len(arena.places), []).append(key)
    first, second = next(keys[:2] for keys in by_count.values() if len(keys) >= 2)
    worlds = [env.load_world(procedural.write(arenas[k], tmp_path / str(k))) for k in (first, second)]
    assert jax.tree.structure(worlds[0]) == jax.tree.structure(worlds[1])
    traces = []

    def look(world, key):
        traces.append(1)
        return env.observe(world, env.reset_at(world, key, world.sites[0]), key)

    program = jax.jit(look)
    images = [program(w, jax.random.key(0)) for w in worlds]
    assert len(traces) == 1 and program._cache_size() == 1
    assert not np.array_equal(np.asarray(images[0]), np.asarray(images[1]))
    # Many arenas in one program: the worlds stacked (`family.stack`) and vmapped, each its own arena.
    from soiam_jax import family

    both = jax.jit(jax.vmap(look, in_axes=(0, None)))(family.stack(worlds), jax.random.key(0))
    np.testing.assert_allclose(np.asarray(both), np.stack([np.asarray(i) for i in images]), atol=1e-5)
    other = next(keys[0] for n, keys in by_count.items() if n != len(arenas[first].places))
    with pytest.raises(ValueError, match="another structure"):
        family.stack([worlds[0], env.load_world(procedural.write(arenas[other], tmp_path / str(other)))])


def test_scene_names_load_a_splits_arena_from_the_cache_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("SOIAM_JAX_CACHE", str(tmp_path))
    world = env.load_world("procedural:test:2")
    arena = procedural.sample(splits.TEST.arena_key(2))
    assert world.words == tuple(w for w, *_ in arena.places)
    np.testing.assert_allclose(np.asarray(world.sites), [p[1:] for p in arena.places], atol=1e-5)
    assert len(list((tmp_path / "arenas").glob(f"test-{arena.key}-*/arena.xml"))) == 1
    for bad in ("procedural:test", "procedural:dev:1", "procedural:test:x"):
        with pytest.raises(ValueError):
            env.load_world(bad)


def test_a_written_arena_loads_from_wherever_its_folder_is_moved(arenas, tmp_path):
    """The folder holds everything its MJCF names (posters and the e-puck it includes), so a
    cache folder written by another checkout, or moved, loads the same model."""
    key = KEYS[0]
    path = procedural.write(arenas[key], tmp_path / "a")
    moved = tmp_path / "elsewhere" / "b"
    moved.parent.mkdir()
    path.parent.rename(moved)
    model = mujoco.MjModel.from_xml_path(str(moved / "arena.xml"))
    assert model.body("epuck").id > 0
    assert '<include file="epuck.xml"/>' in (moved / "arena.xml").read_text()


def test_make_arena_writes_the_scene_and_its_picture(tmp_path):
    out = tmp_path / "a"
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "make_arena.py"), "--index", "1", "--out", str(out),
                           "--no-views"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (out / "arena.xml").exists() and (out / "top.png").stat().st_size > 10_000
    assert mujoco.MjModel.from_xml_path(str(out / "arena.xml")).ngeom > 10
    bad = subprocess.run([sys.executable, str(ROOT / "scripts" / "make_arena.py"), "--split", "dev", "--index", "1"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and "unknown split" in bad.stderr


def test_the_guides_routes_go_round_every_box_and_end_at_the_place(arenas, tmp_path):
    """Every segment of every route (from the spawn) keeps the robot's radius from every box
    of the MuJoCo model and ends at its place; in Experiment 1's open room a route is the
    straight line to the place (the guide of before)."""
    from soiam_jax.world import routes

    for key, arena in list(arenas.items())[::4]:
        model = mujoco.MjModel.from_xml_path(str(procedural.write(arena, tmp_path / str(key))))
        boxes = np.asarray(_boxes(model))
        goals = np.asarray([p[1:3] for p in arena.places])
        for goal, route in zip(goals, routes.plan(model, arena.spawn[:2], goals)):
            np.testing.assert_allclose(route[-1], goal, atol=1e-5)
            points = np.concatenate([np.asarray(arena.spawn[:2])[None], route])
            t = np.linspace(0, 1, 50)[:, None]
            for a, b in zip(points[:-1], points[1:]):
                p = a + t * (b - a)
                gap = np.min([np.hypot(np.maximum(np.abs(p[:, 0] - x) - hx, 0), np.maximum(np.abs(p[:, 1] - y) - hy, 0))
                              for x, y, hx, hy in boxes], axis=0)
                assert gap.min() > procedural.ROBOT_RADIUS, (key, a, b)
    world = env.load_world("exp1_blocks")
    np.testing.assert_array_equal(np.asarray(world.routes), np.repeat(np.asarray(world.sites)[:, None, :2], routes.WAYPOINTS, 1))


def test_a_route_round_a_box_keeps_its_margin_not_just_the_robots_radius():
    """A box stands between the start and the goal in an open room. The grid path keeps the
    robot's radius and the first margin from it, and so does every straight segment of the
    route pulled taut from it (within a grid cell): a repeat that drifts a few centimetres
    sideways does not meet the box's corner. Segments cut within the smallest margin of the
    corner before."""
    from soiam_jax.world import routes

    model = mujoco.MjModel.from_xml_string(ROOM_WITH_A_BOX)
    start, goal = np.array([-0.5, 0.1]), np.array([0.5, 0.1])
    route = routes.plan(model, start, goal[None])[0]
    np.testing.assert_allclose(route[-1], goal, atol=1e-5)
    points = np.concatenate([start[None], route])
    t = np.linspace(0, 1, 200)[:, None]
    gaps = [np.hypot(np.maximum(np.abs(p[:, 0]) - 0.1, 0), np.maximum(np.abs(p[:, 1] - 0.1) - 0.3, 0)).min()
            for p in (a + t * (b - a) for a, b in zip(points[:-1], points[1:]))]
    assert min(gaps) >= routes.ROBOT_RADIUS + routes.MARGINS[0] - 1.5 * routes.CELL, min(gaps)


def test_the_tours_budgets_cover_the_guides_slowest_leg_and_grow_with_the_arena():
    """A leg ends when the guide is there: the tour's leg budget covers the slowest leg of
    the guide's own moves (`routes.leg_moves`, turn around and facing turn included), and a
    navigation run gets a quarter more; both grow with the arena and never go below the
    protocol's 32 and 40."""
    from soiam_jax import protocols
    from soiam_jax.world import policies, routes

    def slowest(config):
        world = env.load_world(config.world.scene)
        move = env.MAX_WHEEL_SPEED * 0.02 * config.world.action_seconds
        return int(routes.leg_moves(np.asarray(world.routes), np.asarray(world.sites[:, 2]),
                                    np.asarray(world.spawn_poses[0][:2]), policies.GuideSettings.of(config.explore),
                                    move).max())

    room = protocols.get("tour").config("full", [])
    assert room.explore.guide_leg_moves > slowest(room) and room.nav.moves >= 1.25 * room.explore.guide_leg_moves
    assert room.explore.guide_leg_moves >= 32 and room.nav.moves >= 40
    sizes = {i: procedural.sample(splits.TRAIN.arena_key(i)) for i in range(12)}
    big = max(sizes, key=lambda i: sizes[i].width * sizes[i].depth)
    large = protocols.get("tour").config("full", [f"world.scene=procedural:train:{big}"])
    assert large.explore.guide_leg_moves > max(room.explore.guide_leg_moves, slowest(large))
    assert large.nav.moves > room.nav.moves
    assert large.explore.moves == len(sizes[big].places) * large.explore.guide_leg_moves
    fixed = protocols.get("tour").config("full", ["explore.guide_leg_moves=20", "nav.moves=30"])
    assert (fixed.explore.guide_leg_moves, fixed.nav.moves) == (20, 30)  # what the user sets stays as set


def test_a_route_that_needs_more_segments_than_it_may_hold_is_refused_not_cut(monkeypatch):
    """A route cut to fewer segments would end in a straight line through what its path went
    round: plan() refuses it (the box between start and goal needs two segments at least)."""
    from soiam_jax.world import routes

    model = mujoco.MjModel.from_xml_string(ROOM_WITH_A_BOX)
    start, goal = np.array([-0.5, 0.1]), np.array([0.5, 0.1])
    assert routes.plan(model, start, goal[None]).shape == (1, routes.WAYPOINTS, 2)
    monkeypatch.setattr(routes, "WAYPOINTS", 1)
    with pytest.raises(ValueError, match="straight segments"):
        routes.plan(model, start, goal[None])


def test_the_guide_passes_every_waypoint_within_reach_at_once():
    """Two waypoints a few centimetres apart (a route's corners round a box): standing within
    reach of both, the guide heads for the one after them; it stops only at the place."""
    from soiam_jax.world import policies

    route = jnp.array([[0.0, 0.0], [0.02, 0.01], [0.5, 0.3], [1.0, 0.0]])
    pose = jnp.array([0.01, 0.0, jnp.arctan2(0.3, 0.49)])
    action, way, _ = policies.guide_move(pose, jnp.int32(0), jnp.bool_(True), jnp.float32(7.0), route, route[-1],
                                         jnp.float32(0.0), jnp.bool_(False), 1.0, policies.GuideSettings())
    assert int(way) == 2
    assert float(action[0] + action[1]) > 1.0  # driving toward the third waypoint, not standing still


def test_a_simulated_leg_is_no_faster_than_its_route_allows():
    """`routes.leg_moves`, the budget's measure, against the kinematics: a leg takes at
    least its turn around plus its route's length at one full-speed move per move. Train
    arena 73's routes wind round several blocks (up to 12 segments); a leg that stopped at
    its first corners would take 23 moves for routes of 1.2-1.5 m."""
    from soiam_jax import protocols
    from soiam_jax.world import policies, routes

    config = protocols.get("tour").config("full", ["world.scene=procedural:train:73"])
    world = env.load_world(config.world.scene)
    move = env.MAX_WHEEL_SPEED * 0.02 * config.world.action_seconds
    guide = policies.GuideSettings.of(config.explore)
    start = np.asarray(world.spawn_poses[0][:2])
    ways = np.asarray(world.routes)
    legs = routes.leg_moves(ways, np.asarray(world.sites[:, 2]), start, guide, move)
    around = 2 * np.pi / (policies.TURN_PER_MOVE * guide.spin)
    lengths = np.asarray([routes.length(start, w) for w in ways])
    assert lengths.max() > 1.0
    assert np.all(legs >= around + lengths / move), (legs, around + lengths / move)
    assert config.explore.guide_leg_moves > legs.max()
