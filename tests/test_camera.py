"""The JAX ray-cast camera against C MuJoCo: per-pixel depths against mujoco.mj_ray, and
the image shows the textures (a photographed block is not flat grey)."""

import pathlib

import jax
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from soiam_jax.world import camera

SCENE = pathlib.Path(__file__).resolve().parent.parent / "soiam_jax" / "scenes" / "exp1_blocks.xml"


@pytest.fixture(scope="module")
def world():
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    data = mujoco.MjData(model)
    data.qpos[:3] = [0.0, 0.0, 0.0]
    yaw = np.pi / 4  # facing block_camera at (0.35, 0.35)
    data.qpos[3:7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
    mujoco.mj_forward(model, data)
    mx = mjx.put_model(model)
    dx = jax.jit(mjx.forward)(mx, mjx.put_data(model, data))  # compiled: run eagerly it took a minute
    return model, data, mx, dx


def test_depths_match_mj_ray(world):
    model, data, mx, dx = world
    spec = camera.make_camera(model)
    depth, geom, _ = jax.jit(lambda d: camera.cast(spec, mx, d))(dx)
    depth, geom = np.asarray(depth), np.asarray(geom)
    cam = model.camera("eye").id
    origin, rot = data.cam_xpos[cam], data.cam_xmat[cam].reshape(3, 3)
    geomid = np.zeros(1, np.int32)
    expected = np.zeros(depth.shape)
    expected_geom = np.zeros(depth.shape, int)
    for i in range(depth.shape[0]):
        for j in range(depth.shape[1]):
            direction = rot @ np.asarray(spec.rays[i, j], float)
            expected[i, j] = mujoco.mj_ray(model, data, origin, direction, None, 1, model.body("epuck").id, geomid)
            expected_geom[i, j] = geomid[0]
    np.testing.assert_allclose(depth, expected, rtol=1e-4, atol=1e-5)
    np.testing.assert_array_equal(geom, expected_geom)
    names = {model.geom(g).name for g in np.unique(geom) if g >= 0}
    assert {"block_camera", "floor"} <= names  # the block ahead and the floor below it


def test_image_shows_textures_and_noise(world):
    model, data, mx, dx = world
    spec = camera.make_camera(model)
    image = np.asarray(jax.jit(lambda d: camera.render(spec, mx, d))(dx))
    assert image.shape == (40, 40) and 0 <= image.min() and image.max() <= 1
    _, geom, _ = camera.cast(spec, mx, dx)
    block = np.asarray(geom) == model.geom("block_camera").id
    assert block.sum() > 100 and image[block].std() > 0.05  # a photograph, not a flat colour
    noisy = np.asarray(camera.render(spec, mx, dx, jax.random.key(0), noise=0.05))
    assert 0.02 < np.std(noisy - image) < 0.08


def test_photos_and_digits_are_upright_and_not_mirrored():
    """Facing block "2" squarely, the rendered face correlates with the texture itself far
    better than with its mirror image or its upside-down image."""
    from PIL import Image

    model = mujoco.MjModel.from_xml_path(str(SCENE.parent / "exp2_phase2.xml"))  # east side open
    data = mujoco.MjData(model)
    data.qpos[:3] = [0.05, 0.0, 0.0]  # 0.34 m before block_two (whole face in view), facing +x
    mujoco.mj_forward(model, data)
    mx = mjx.put_model(model)
    dx = mjx.put_data(model, data)
    spec = camera.make_camera(model)
    image = np.asarray(camera.render(spec, mx, dx))
    _, geom, _ = camera.cast(spec, mx, dx)
    rows, cols = np.nonzero(np.asarray(geom) == model.geom("block_two").id)
    face = image[rows.min():rows.max() + 1, cols.min():cols.max() + 1]
    tex = np.asarray(Image.open(SCENE.parent / "textures" / "digit_2.png"), float) / 255
    small = np.asarray(Image.fromarray((tex * 255).astype(np.uint8)).resize(face.shape[::-1], Image.NEAREST), float)

    def corr(a):
        return np.corrcoef(a.ravel(), face.ravel())[0, 1]

    upright, mirrored, flipped = corr(small), corr(small[:, ::-1]), corr(small[::-1])
    assert upright > 0.3 and upright > mirrored + 0.15 and upright > flipped + 0.15


def test_mip_filter_averages_textures_over_the_pixel_footprint(world):
    """`texture_filter="mip"`: each level is the block mean of the texture (NumPy); a
    rendered photo keeps its mean gray level but loses the texel-to-texel aliasing (less
    pixel-to-pixel variation than one texel per ray); untextured pixels are unchanged."""
    model, data, mx, dx = world
    nearest, mip = camera.make_camera(model), camera.make_camera(model, texture_filter="mip")
    base = np.asarray(nearest.textures[0])
    for level in range(1, mip.textures.shape[0]):
        b = 2 ** level
        t = base.shape[-1] // b
        means = base.reshape(base.shape[0], t, b, t, b).mean(axis=(2, 4))
        np.testing.assert_allclose(np.asarray(mip.textures[level])[:, ::b, ::b], means, atol=1e-6)
    render = jax.jit(lambda spec, d: camera.render(spec, mx, d))
    sharp, smooth = (np.asarray(render(spec, dx)) for spec in (nearest, mip))
    _, geom, _ = camera.cast(nearest, mx, dx)
    geom = np.asarray(geom)
    block = geom == model.geom("block_camera").id
    assert abs(sharp[block].mean() - smooth[block].mean()) < 0.03
    inside = block[:, 1:] & block[:, :-1]
    assert np.abs(np.diff(smooth, axis=1))[inside].mean() < np.abs(np.diff(sharp, axis=1))[inside].mean()
    plain = model.geom_matid[np.maximum(geom, 0)] < 0
    np.testing.assert_array_equal(smooth[plain & (geom >= 0)], sharp[plain & (geom >= 0)])
    with pytest.raises(ValueError, match="texture_filter"):
        camera.make_camera(model, texture_filter="linear")


@pytest.mark.parametrize("sigma", [1.0, 1.1, 1.5, 2.0])
def test_blur_matches_scipy_gaussian_filter(sigma):
    """`camera.blur` against an independent reference: scipy's Gaussian filter with the
    same truncation (3 sigma) and repeated edges."""
    from scipy import ndimage

    image = np.random.default_rng(0).uniform(size=(40, 40)).astype(np.float32)
    expected = ndimage.gaussian_filter(image.astype(np.float64), sigma, mode="nearest", truncate=3.0)
    np.testing.assert_allclose(np.asarray(camera.blur(image, sigma)), expected, atol=1e-5)


def test_world_blur_smooths_every_observation():
    """`World.blur` (Config.image_blur) applies to the camera image itself, so learning,
    localization and navigation all see the same smoothed views."""
    import dataclasses
    from soiam_jax.world import env

    world = env.load_world("exp1_blocks", image_noise=0.02)
    state = env.reset(world, jax.random.key(0))
    sharp = env.observe(world, state, jax.random.key(1))
    smooth = env.observe(dataclasses.replace(world, blur=2.0), state, jax.random.key(1))
    np.testing.assert_allclose(np.asarray(smooth), np.asarray(camera.blur(sharp, 2.0)), atol=1e-6)
    assert np.abs(np.diff(np.asarray(smooth), axis=1)).mean() < 0.5 * np.abs(np.diff(np.asarray(sharp), axis=1)).mean()
