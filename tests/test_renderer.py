"""The JAX ray-cast camera against C MuJoCo's OpenGL renderer (`mujoco.Renderer`, headless
through EGL, or OSMesa with MUJOCO_GL=osmesa), in exp1_blocks: at each place_* site facing
its block, and from the centre spawn looking in several directions.

- Segmentation: the geom seen at each pixel (Renderer's segmentation rendering) equals the
  geom our rays hit.
- Image: the Renderer runs unlit (every material emissive, lights off, no shadows or
  reflections), so a pixel is its texel, as in our camera. MuJoCo maps a 2D texture onto a
  box's -x and +y faces mirrored as seen from outside (u runs along the box's local y on the
  x faces and local x on the y faces, whatever the side); our camera shows every face
  unmirrored (see test_camera). The reference image therefore takes the -x/+y box-face
  pixels from a second Renderer whose textures are mirrored left-right. Our image must then
  correlate with it (Pearson r) overall and, at the places, on the block's pixels; the mean
  gray of every geom seen must agree. Our nearest-texel lookup against MuJoCo's filtered
  (mipmapped) textures keeps r below 1; on the walls, 128 texel rows squeezed into ~13 pixel
  rows alias into moiré (per-pixel r there is near 0), so walls count only in the whole-image
  r and their mean gray, as do blocks seen from the centre (0.49 m: r 0.6-0.86).

The backend is MUJOCO_GL, EGL when unset. It is chosen here, not at `import mujoco` (which
reads MUJOCO_GL once, and in the full suite runs long before this module), so a missing EGL
cannot break the import. EGL (or OSMesa) must load: the test fails, not skips, when it
cannot, so that CI notices (.ci/run installs libegl1 libegl-mesa0 libgl1-mesa-dri).
"""

import copy
import os

import jax
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from soiam_jax.world import camera, env

SEGMENT_MIN = 0.98  # fraction of pixels whose geom agrees; measured 1.000 at every pose
R_IMAGE_MIN = 0.85  # Pearson r, whole image; measured 0.92-0.97
R_BLOCK_MIN = 0.80  # Pearson r on the block's pixels, at the places (0.2 m); measured 0.90-0.95
MAE_MAX = 0.07  # mean |ours - reference| on [0, 1]; measured 0.025-0.045
GEOM_MEAN_MAX = 0.04  # |difference of mean gray| per geom seen (>= 20 px); measured <= 0.011
PLACES = ["camera", "coffee", "chelsea", "rocket"]  # at place_<word>, facing block_<word>
CENTRE_YAWS = [0.0, 0.25 * np.pi, 0.5 * np.pi, -0.75 * np.pi]  # walls, and blocks 0.49 m away


def _backend():
    return os.environ.get("MUJOCO_GL", "").lower().strip() or "egl"


def _use_headless_gl():
    """Make mujoco.Renderer use EGL or OSMesa per _backend(): with MUJOCO_GL unset at import,
    mujoco picked GLFW, which needs a display."""
    from mujoco.rendering.classic import gl_context

    backend = _backend()
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        return
    gl_context.GLContext = GLContext  # what mujoco.Renderer instantiates


def unlit_model(world: env.World, mirror_textures: bool = False) -> mujoco.MjModel:
    """A copy of the world's model that renders texels as they are: emissive materials, no
    lights, the robot hidden (group 5), optionally every texture mirrored left-right."""
    model = copy.deepcopy(world.model)
    model.mat_emission[:] = 1.0
    model.mat_specular[:] = 0.0
    model.mat_reflectance[:] = 0.0
    model.light_active[:] = 0
    for attr in ("ambient", "diffuse", "specular"):
        getattr(model.vis.headlight, attr)[:] = 0.0
    robot = model.body("epuck").id
    model.geom_group[model.body_rootid[model.geom_bodyid] == robot] = 5  # like bodyexclude
    if mirror_textures:
        for t in range(model.ntex):
            w, h, c, a = model.tex_width[t], model.tex_height[t], model.tex_nchannel[t], model.tex_adr[t]
            model.tex_data[a:a + w * h * c] = model.tex_data[a:a + w * h * c].reshape(h, w, c)[:, ::-1].ravel()
    return model


class Reference:
    """Two unlit Renderers: textures as they are (also for segmentation), and mirrored."""

    def __init__(self, world, size=40):
        self.model = unlit_model(world)
        self.plain = mujoco.Renderer(self.model, size, size)
        self.mirrored = mujoco.Renderer(unlit_model(world, mirror_textures=True), size, size)
        self.option = mujoco.MjvOption()
        self.option.sitegroup[:] = 0  # no place/spawn markers

    def _shot(self, renderer, data, segmentation=False):
        if segmentation:
            renderer.enable_segmentation_rendering()
        renderer.update_scene(data, camera="eye", scene_option=self.option)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                     mujoco.mjtRndFlag.mjRND_FOG, mujoco.mjtRndFlag.mjRND_HAZE, mujoco.mjtRndFlag.mjRND_SKYBOX):
            renderer.scene.flags[flag] = 0
        out = renderer.render()
        if segmentation:
            renderer.disable_segmentation_rendering()
            return np.where(out[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), out[..., 0], -1)
        return out.astype(np.float64).mean(axis=-1) / 255.0  # our textures are RGB means too

    def images(self, data, geom, points):
        """(reference gray image with every box face unmirrored, raw Renderer image, geom
        segmentation). `geom`/`points` (our hits) say which box face each pixel shows."""
        plain, mirrored = self._shot(self.plain, data), self._shot(self.mirrored, data)
        segment = self._shot(self.plain, data, segmentation=True)
        m = self.model
        g = np.maximum(geom, 0)
        rot = data.geom_xmat[g].reshape(g.shape + (3, 3))
        local = np.einsum("hwji,hwj->hwi", rot, points - data.geom_xpos[g]) / np.maximum(m.geom_size[g], 1e-9)
        axis = np.abs(local).argmax(-1)
        sign = np.sign(np.take_along_axis(local, axis[..., None], -1)[..., 0])
        box = (geom >= 0) & (m.geom_type[g] == int(mujoco.mjtGeom.mjGEOM_BOX))
        flipped = box & (((axis == 0) & (sign < 0)) | ((axis == 1) & (sign > 0)))
        return np.where(flipped, mirrored, plain), plain, segment

    def close(self):
        self.plain.close()
        self.mirrored.close()


def pose_data(world, model, where, yaw):
    """C MjData of `model` with the robot at place `where` (or "centre", the spawn), facing `yaw`."""
    x, y, _ = world.spawns[0] if where == "centre" else world.places[where]
    data = mujoco.MjData(model)
    data.qpos[world.root:world.root + 7] = [x, y, 0.0, np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    mujoco.mj_forward(model, data)
    return data


@pytest.fixture(scope="module")
def setup():
    world = env.load_world("exp1_blocks")
    try:
        _use_headless_gl()
        reference = Reference(world)
    except Exception as error:  # noqa: BLE001 - any GL failure means the same thing here
        pytest.fail(
            f"mujoco.Renderer could not start headless (MUJOCO_GL={_backend()!r}): "
            f"{type(error).__name__}: {error}. Install EGL and Mesa (Debian: apt-get install libegl1 "
            "libegl-mesa0 libgl1-mesa-dri), or libosmesa6 with MUJOCO_GL=osmesa; .ci/run does.",
            pytrace=False)
    yield world, reference
    reference.close()


def _r(a, b):
    return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])


def test_camera_matches_mujoco_renderer(setup):
    world, reference = setup
    m = world.model
    ours = jax.jit(lambda d: (camera.render(world.camera, world.mx, d),) + camera.cast(world.camera, world.mx, d)[1:])
    poses = [(word, world.places[word][2]) for word in PLACES] + [("centre", yaw) for yaw in CENTRE_YAWS]
    rows, failures = [], []
    for where, yaw in poses:
        data = pose_data(world, reference.model, where, yaw)
        image, geom, points = map(np.asarray, ours(mjx.put_data(m, data)))
        ref, raw, segment = reference.images(data, geom, points)
        seen = [g for g in np.unique(geom) if (geom == g).sum() >= 20]
        row = dict(pose=f"{where}@{np.degrees(yaw):.0f}", segment=float((segment == geom).mean()),
                   r=_r(image, ref), r_raw=_r(image, raw), mae=float(np.abs(image - ref).mean()),
                   geom_mean=max(abs(image[geom == g].mean() - ref[geom == g].mean()) for g in seen),
                   r_block=np.nan)
        ok = (row["segment"] >= SEGMENT_MIN and row["r"] >= R_IMAGE_MIN and row["mae"] <= MAE_MAX
              and row["geom_mean"] <= GEOM_MEAN_MAX)
        if where != "centre":
            block = geom == m.geom(f"block_{where}").id
            row["r_block"] = _r(image[block], ref[block])
            ok = ok and block.sum() > 400 and row["r_block"] >= R_BLOCK_MIN
        rows.append(row)
        if not ok:
            failures.append(row["pose"])
    table = "\n".join("{pose:>12}: segment {segment:.3f}  r {r:.3f}  r_block {r_block:.3f}  mae {mae:.3f}  "
                      "geom_mean {geom_mean:.3f}  (r vs raw Renderer {r_raw:.3f})".format(**row) for row in rows)
    assert not failures, (
        f"camera disagrees with mujoco.Renderer at {failures} (need segment >= {SEGMENT_MIN}, r >= {R_IMAGE_MIN}, "
        f"r_block >= {R_BLOCK_MIN}, mae <= {MAE_MAX}, geom_mean <= {GEOM_MEAN_MAX}):\n{table}")
    print("\n" + table)


def test_mip_filtered_camera_is_closer_to_mujoco_renderer(setup):
    """MuJoCo's renderer mipmaps its textures; our `texture_filter="mip"` camera, which
    averages each pixel's texture footprint, must agree with it better than one texel per
    ray does: lower mean |difference| at every pose, higher correlation on average
    (measured: r 0.92-0.95 -> 0.95-0.99 at the places, `scripts/compare_renderer.py`)."""
    world, reference = setup
    m = world.model
    mip = env.load_world("exp1_blocks", texture_filter="mip").camera
    render = jax.jit(lambda spec, d: camera.render(spec, world.mx, d))
    cast = jax.jit(lambda d: camera.cast(world.camera, world.mx, d)[1:])
    poses = [(word, world.places[word][2]) for word in PLACES] + [("centre", yaw) for yaw in CENTRE_YAWS]
    r_gain = []
    for where, yaw in poses:
        data = pose_data(world, reference.model, where, yaw)
        d = mjx.put_data(m, data)
        geom, points = map(np.asarray, cast(d))
        ref = reference.images(data, geom, points)[0]
        sharp, smooth = np.asarray(render(world.camera, d)), np.asarray(render(mip, d))
        assert np.abs(smooth - ref).mean() < np.abs(sharp - ref).mean(), (where, yaw)
        r_gain.append(_r(smooth, ref) - _r(sharp, ref))
    assert np.mean(r_gain) > 0.01, r_gain
