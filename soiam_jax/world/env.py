"""An e-puck world as pure functions (gymnax/Brax style): `reset(world, key)`, `step(world,
state, action)`, `observe(world, state, key)`.

An action is the paper's (L, R) ∈ [-1, 1]² (Sec. 5.2), scaled to wheel speeds of at most
6.28 rad/s and held for `World.action_seconds` (several physics steps in one `lax.scan`);
walls stop the robot physically. Per-seed variation (spawn yaw, action noise, image noise)
comes from the key. The true pose is for evaluation only: the learner sees only images.
"""

from __future__ import annotations

import dataclasses
import pathlib

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from soiam_jax.world.mjx_import import mjx

from soiam_jax.world import camera, routes

Array = jax.Array
SCENES = pathlib.Path(__file__).resolve().parent.parent / "scenes"  # package data: soiam_jax/scenes
MAX_WHEEL_SPEED = 6.28  # rad/s, the e-puck's


@dataclasses.dataclass(frozen=True)
class World:
    """A loaded arena: the MJX model, its camera and its named places.

    A pytree: its arrays (the MJX model's, the camera's tables, the place and spawn poses)
    are leaves and the noise levels are leaves too; its structure (geom types, place words, the smoothing) is static,
    so a world can be a `jit` argument and arenas of one structure (and noise levels)
    share one compiled program. The C model and the `places`/`spawns` mappings are for the host: inside a
    traced function they are None (use `sites`, `spawn_poses` and `words`). `sites` and
    `routes` are ground truth: for the guide and the scoring, never a navigator's input."""

    model: mujoco.MjModel | None
    mx: mjx.Model
    camera: camera.CameraSpec
    places: dict | None  # word -> (x, y, yaw) of site place_<word> (host only)
    spawns: tuple | None  # (x, y, yaw) of the spawn_* sites (host only)
    root: int = 0  # qpos address of the robot's free joint
    action_seconds: float = 0.5
    action_noise: float = 0.0
    image_noise: float = 0.0
    brightness: float = 0.0  # gray-level offset added to every image (a lighting change), then clipped
    blur: float = 0.0  # std (pixels) of a Gaussian smoothing of every image; 0: the paper's raw pixels
    timestep: float = 0.005  # the physics step (the model's opt.timestep)
    words: tuple = ()  # the place words, in file order (static)
    sites: Array | None = None  # [P, 3] (x, y, yaw) of each place's site, in `words` order
    spawn_poses: Array | None = None  # [K, 3] (x, y, yaw) of each spawn site
    routes: Array | None = None  # [P, W, 2] the guide's waypoints from the first spawn to each place (`routes.plan`)

    @property
    def substeps(self) -> int:
        return max(1, int(round(self.action_seconds / self.timestep)))

    def site(self, word: str) -> Array:
        """(x, y, yaw) of place `word`'s site; works inside traced code."""
        return self.sites[self.words.index(word)]


_DATA = ("mx", "camera", "sites", "spawn_poses", "routes", "action_noise", "image_noise", "brightness")  # may vary per program call
_META = ("root", "action_seconds", "blur", "timestep", "words")  # the structure: fixed in a compiled program


def _flatten_world(world: World):
    return (tuple((jax.tree_util.GetAttrKey(n), getattr(world, n)) for n in _DATA),
            tuple(getattr(world, n) for n in _META))


def _unflatten_world(meta, data) -> World:
    return World(model=None, places=None, spawns=None, **dict(zip(_DATA, data)), **dict(zip(_META, meta)))


jax.tree_util.register_pytree_with_keys(World, _flatten_world, _unflatten_world)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class EnvState:
    data: mjx.Data
    key: Array


def _site_pose(model, site):
    x, y = model.site_pos[site][:2]
    w, _, _, z = model.site_quat[site]
    return float(x), float(y), float(2 * np.arctan2(z, w))


def scene_path(scene: str | pathlib.Path) -> pathlib.Path:
    """The MJCF file of a scene name (a file in scenes/, or `procedural:<split>:<index>`, an
    arena of `soiam_jax.world.procedural` written on first use) or path; ValueError if missing."""
    if str(scene).startswith("procedural:"):
        from soiam_jax.world import procedural

        return procedural.scene_file(str(scene))
    path = pathlib.Path(scene)
    if not path.suffix:
        path = SCENES / f"{scene}.xml"
    if not path.exists():
        known = sorted(p.stem for p in SCENES.glob("*.xml") if p.stem != "epuck")
        raise ValueError(f"scene {scene!r} not found (looked for {path}); scenes: {', '.join(known)}")
    return path


def load_model(scene: str | pathlib.Path) -> mujoco.MjModel:
    """The MuJoCo model of a scene; ValueError naming the file, in one line, when MuJoCo
    cannot load it (a parse error, a missing texture or mesh file)."""
    path = scene_path(scene)
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as error:
        raise ValueError(f"scene {path}: MuJoCo cannot load it: {' '.join(str(error).split())}") from None


def place_poses(scene: str | pathlib.Path | mujoco.MjModel) -> dict[str, tuple[float, float, float]]:
    """word -> (x, y, yaw) of a scene's `place_<word>` sites, in file order, without
    building the MJX model."""
    model = scene if isinstance(scene, mujoco.MjModel) else load_model(scene)
    return {model.site(i).name[len("place_"):]: _site_pose(model, i)
            for i in range(model.nsite) if model.site(i).name.startswith("place_")}


def place_names(scene: str | pathlib.Path) -> tuple[str, ...]:
    """The place words of a scene (its `place_<word>` sites, in file order)."""
    return tuple(place_poses(scene))


def load_world(scene: str | pathlib.Path, **options) -> World:
    """Load an arena by name (a file in scenes/) or path, checking the scene conventions (docs/design.md):
    an `epuck` body with an `eye` camera, at least one `place_<word>` site. Errors name the
    file and the problem. `options` are `World` fields, and `texture_filter` for the camera
    (`camera.make_camera`)."""
    path = scene_path(scene)
    model = load_model(path)
    names = [model.site(i).name for i in range(model.nsite)]
    problems = []
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "epuck") < 0:
        problems.append("no body named 'epuck' (include scenes/epuck.xml)")
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "eye") < 0:
        problems.append("no camera named 'eye'")
    if not any(n.startswith("place_") for n in names):
        problems.append("no place_<word> sites")
    if model.nmat == 0:
        problems.append("no <material> (mjx.ray needs one)")
    if problems:
        raise ValueError(f"scene {path}: " + "; ".join(problems))
    places = place_poses(model)
    spawns = tuple(_site_pose(model, i) for i, n in enumerate(names) if n.startswith("spawn_"))
    root = int(model.jnt_qposadr[model.joint("epuck_root").id])
    spec = camera.make_camera(model, texture_filter=options.pop("texture_filter", "nearest"))
    spawns = spawns or ((0.0, 0.0, 0.0),)
    guide = routes.plan(model, spawns[0][:2], [places[w][:2] for w in places])
    return World(model=model, mx=_shareable(model, mjx.put_model(model)), camera=spec, places=places, spawns=spawns, root=root,
                 timestep=float(model.opt.timestep), words=tuple(places),
                 sites=jnp.asarray([places[w] for w in places], jnp.float32),
                 spawn_poses=jnp.asarray(spawns, jnp.float32), routes=jnp.asarray(guide), **options)


def _shareable(model: mujoco.MjModel, mx: mjx.Model) -> mjx.Model:
    """`mx` with host arrays that MJX keeps static set to zeros: the texels (the camera
    samples its own tables, `camera.make_camera`), in a model without heightfields the
    heightfield bounds (geom radii), and the sites' same-frame shortcut flags. Otherwise
    arenas of one structure with other posters, box sizes or site positions would trace to
    other programs."""
    mx = mx.replace(tex_data=np.zeros_like(np.asarray(mx.tex_data)))
    # A site that happens to sit on its body's frame is flagged so (a shortcut of the site
    # kinematics); without the flag its pose is computed in full, to the same value.
    mx = mx.replace(site_sameframe=np.zeros_like(np.asarray(mx.site_sameframe)))
    impl = getattr(mx, "_impl", None)
    if model.nhfield == 0 and impl is not None and hasattr(impl, "geom_rbound_hfield"):
        mx = mx.replace(_impl=impl.replace(geom_rbound_hfield=np.zeros_like(impl.geom_rbound_hfield)))
    return mx


def _with_pose(world: World, data: mjx.Data, x, y, yaw) -> mjx.Data:
    r = world.root
    qpos = data.qpos.at[r:r + 3].set(jnp.stack([x, y, 0.0]))
    qpos = qpos.at[r + 3:r + 7].set(jnp.stack([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)]))
    # Positions only: the camera needs the bodies' and the eye's frames, and a step recomputes
    # everything else from qpos and qvel (the full forward pass here only cost compile time).
    data = mjx.kinematics(world.mx, data.replace(qpos=qpos, qvel=jnp.zeros_like(data.qvel)))
    return mjx.camlight(world.mx, data)


def reset(world: World, key: Array, spawn: int | Array = 0, random_yaw: bool = True) -> EnvState:
    """The robot at spawn site `spawn`, facing a random direction (or the site's yaw)."""
    key, k_yaw = jax.random.split(key)
    x, y, yaw = world.spawn_poses[spawn]
    yaw = jnp.where(random_yaw, jax.random.uniform(k_yaw, (), minval=-jnp.pi, maxval=jnp.pi), yaw)
    return EnvState(data=_with_pose(world, mjx.make_data(world.mx), x, y, yaw), key=key)


def reset_at(world: World, key: Array, pose: Array) -> EnvState:
    """The robot standing still at `pose` (x, y, yaw): starts at places, views of places."""
    pose = jnp.asarray(pose, jnp.float32)
    return EnvState(data=_with_pose(world, mjx.make_data(world.mx), pose[0], pose[1], pose[2]), key=key)


def step(world: World, state: EnvState, action: Array) -> EnvState:
    """Hold the wheel command (L, R) ∈ [-1, 1]² for action_seconds, each wheel's speed off
    by a relative `action_noise` (wheel slip: a Gaussian factor 1 + action_noise·N(0, 1), so
    the error grows with the distance driven and a wheel told to stand still does)."""
    key, k_noise = jax.random.split(state.key)
    action = jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)
    action = jnp.clip(action * (1.0 + world.action_noise * jax.random.normal(k_noise, (2,))), -1.0, 1.0)
    data = state.data.replace(ctrl=action * MAX_WHEEL_SPEED)
    data, _ = jax.lax.scan(lambda d, _: (mjx.step(world.mx, d), None), data, None, length=world.substeps)
    return EnvState(data=data, key=key)


def observe(world: World, state: EnvState, key: Array) -> Array:
    """The camera image [40, 40] in [0, 1] with the world's image noise, smoothing (`blur`)
    and brightness offset."""
    image = camera.render(world.camera, world.mx, state.data, key, world.image_noise)
    if world.blur > 0:
        image = camera.blur(image, world.blur)
    if isinstance(world.brightness, (int, float)) and world.brightness == 0:
        return image
    return jnp.clip(image + world.brightness, 0.0, 1.0)


def pose(world: World, state: EnvState) -> Array:
    """Ground-truth (x, y, yaw) of the robot, for evaluation only."""
    q = state.data.qpos[world.root:world.root + 7]
    return jnp.stack([q[0], q[1], 2 * jnp.arctan2(q[6], q[3])])
