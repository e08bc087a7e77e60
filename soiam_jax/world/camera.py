"""The robot's camera (paper Sec. 5.1-5.2): 40x40 grayscale images by ray casting in JAX.

One ray per pixel through the pinhole of a model camera (`eye` on the e-puck), cast with
`mjx.ray` against every geom except the robot's own bodies. A hit takes the gray level of
its geom's material: the material's texture sampled at the hit point (boxes: the face that
was hit, photos upright on vertical faces; planes: across the plane), else the material's
colour. The paper's sensor noise is additive Gaussian noise on [0, 1] intensities. Pure and
vmappable over worlds and poses; the lookup tables are built once from the C model.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from soiam_jax.world.mjx_import import mjx


Array = jax.Array
_RGB_ROLE = 1  # mjTEXROLE_RGB
_BOX, _PLANE = int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_PLANE)


@dataclasses.dataclass(frozen=True)
class CameraSpec:
    """Static tables for rendering one model: pixel rays and per-geom appearance."""

    rays: Array  # [H, W, 3] ray directions in the camera frame (unit length)
    textures: Array  # [L, T + 1, S, S] gray textures in [0, 1], level l box-filtered over 2^l texels; the
    # last texture is a dummy
    geom_texture: Array  # [ngeom] int32 index into textures, -1 for none
    geom_gray: Array  # [ngeom] gray level of untextured geoms
    background: Array  # [] gray level where a ray hits nothing
    camera: int  # camera id (static)
    exclude: tuple  # body ids the rays ignore, the robot's (static)
    texture_filter: str = "nearest"  # "nearest": one texel per ray; "mip": filtered over the pixel's footprint


FILTERS = ("nearest", "mip")
jax.tree_util.register_dataclass(
    CameraSpec, data_fields=["rays", "textures", "geom_texture", "geom_gray", "background"],
    meta_fields=["camera", "exclude", "texture_filter"])


def make_camera(model: mujoco.MjModel, camera: str = "eye", size: int = 40,
                exclude_root: str = "epuck", background: float = 0.0, texture_filter: str = "nearest") -> CameraSpec:
    """Rays of a `size` x `size` pinhole image for `camera` (its fovy), and the gray
    appearance of every geom, from the C model. Bodies under `exclude_root` are invisible.
    `texture_filter="mip"` averages textures over each pixel's footprint (trilinear
    mip-mapping, as OpenGL cameras do); "nearest" takes the texel the ray hits."""
    if texture_filter not in FILTERS:
        raise ValueError(f"texture_filter must be one of {', '.join(FILTERS)}, got {texture_filter!r}")
    cam = model.camera(camera).id
    half = np.tan(np.deg2rad(model.cam_fovy[cam]) / 2)
    centres = (np.arange(size) + 0.5) / size * 2 - 1
    u, v = np.meshgrid(centres * half, -centres * half)  # u right, v up; row 0 is the top
    rays = np.stack([u, v, -np.ones_like(u)], axis=-1)  # MuJoCo cameras look along -z
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)

    root = model.body(exclude_root).id
    exclude = [b for b in range(model.nbody) if _is_under(model, b, root)]
    if model.ntex:
        side = int(max(model.tex_width.max(), model.tex_height.max()))
        textures = np.zeros((model.ntex + 1, side, side), np.float32)
        for t in range(model.ntex):
            w, h, c = model.tex_width[t], model.tex_height[t], model.tex_nchannel[t]
            data = model.tex_data[model.tex_adr[t]: model.tex_adr[t] + w * h * c].reshape(h, w, c)
            gray = data[..., :3].mean(axis=-1) / 255.0  # tex_data rows are the PNG's, top first
            textures[t] = np.pad(gray, ((0, side - h), (0, side - w)), mode="edge")  # same-size stack
    else:
        textures = np.zeros((1, 1, 1), np.float32)
    textures = _mip_levels(textures) if texture_filter == "mip" else textures[None]
    mat = model.geom_matid
    tex = np.where(mat >= 0, model.mat_texid[np.maximum(mat, 0), _RGB_ROLE], -1) if model.nmat else -np.ones_like(mat)
    rgba = np.where((mat >= 0)[:, None], model.mat_rgba[np.maximum(mat, 0)] if model.nmat else model.geom_rgba,
                    model.geom_rgba)
    gray = rgba[:, :3] @ np.array([0.299, 0.587, 0.114])
    return CameraSpec(rays=jnp.asarray(rays, jnp.float32), textures=jnp.asarray(textures),
                      geom_texture=jnp.asarray(tex, jnp.int32), geom_gray=jnp.asarray(gray, jnp.float32),
                      background=jnp.float32(background), camera=int(cam), exclude=tuple(exclude),
                      texture_filter=texture_filter)


def _mip_levels(textures: np.ndarray) -> np.ndarray:
    """[L, T, S, S]: level l averages each 2^l x 2^l block of texels (kept at S x S, each
    block repeated), down to 4 x 4 blocks. A pixel that covers many texels takes the level
    that matches its footprint: a camera integrates the light over a pixel, while one
    texel per ray aliases (tiny pose changes would flip the pixels of a photo texture)."""
    side = textures.shape[-1]
    levels = [textures]
    block = 2
    while block <= side // 4 and side % block == 0:
        t = textures.reshape(textures.shape[0], side // block, block, side // block, block).mean(axis=(2, 4))
        levels.append(np.repeat(np.repeat(t, block, axis=1), block, axis=2))
        block *= 2
    return np.stack(levels).astype(np.float32)


def _footprint(u: Array, v: Array, geom: Array, side: int) -> Array:
    """Texels [H, W] one pixel spans: the largest texture-coordinate step to a neighbouring
    pixel on the same geom (what a GPU's derivatives give), 1 where there is none."""
    def steps(a, axis):
        d = jnp.abs(jnp.diff(a, axis=axis))
        same = jnp.diff(geom, axis=axis) == 0
        d = jnp.where(same, d, 0.0)
        pad = [(0, 0), (0, 0)]
        pad[axis] = (1, 0)
        before = jnp.pad(d, pad)
        pad[axis] = (0, 1)
        return jnp.maximum(before, jnp.pad(d, pad))
    du = jnp.maximum(steps(u, 0), steps(u, 1))
    dv = jnp.maximum(steps(v, 0), steps(v, 1))
    return jnp.maximum(jnp.maximum(du, dv) * side, 1.0)


def _sample(levels: Array, tex: Array, u: Array, v: Array, footprint: Array) -> Array:
    """Trilinear lookup: bilinear within the two mip levels around log2(footprint), blended."""
    side = levels.shape[-1]
    level = jnp.clip(jnp.log2(footprint), 0.0, levels.shape[0] - 1.0)
    low = jnp.floor(level).astype(jnp.int32)
    high = jnp.minimum(low + 1, levels.shape[0] - 1)
    x = jnp.clip(u * side - 0.5, 0.0, side - 1.0)
    y = jnp.clip((1 - v) * side - 0.5, 0.0, side - 1.0)  # row 0 = top of the PNG
    x0, y0 = jnp.floor(x).astype(jnp.int32), jnp.floor(y).astype(jnp.int32)
    x1, y1 = jnp.minimum(x0 + 1, side - 1), jnp.minimum(y0 + 1, side - 1)
    fx, fy = x - x0, y - y0

    def bilinear(l):
        at = lambda r, c: levels[l, tex, r, c]
        return (at(y0, x0) * (1 - fx) * (1 - fy) + at(y0, x1) * fx * (1 - fy)
                + at(y1, x0) * (1 - fx) * fy + at(y1, x1) * fx * fy)

    w = level - low
    return bilinear(low) * (1 - w) + bilinear(high) * w


def _is_under(model, body, root):
    while body != 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return root == 0


def cast(spec: CameraSpec, mx: mjx.Model, data: mjx.Data):
    """Depth [H, W] along each ray (-1 where nothing is hit) and the geom hit [H, W]."""
    origin = data.cam_xpos[spec.camera]
    directions = spec.rays @ data.cam_xmat[spec.camera].T  # camera frame -> world
    def one(direction):
        return mjx.ray(mx, data, origin, direction, bodyexclude=spec.exclude)

    flat = directions.reshape(-1, 3)
    depth, geom = jax.vmap(one)(flat)
    shape = spec.rays.shape[:2]
    return depth.reshape(shape), geom.reshape(shape), (origin + flat * depth[:, None]).reshape(shape + (3,))


def _texture_uv(mx: mjx.Model, data: mjx.Data, geom: Array, point: Array):
    """(u, v) in [0, 1] of a hit point on a box face or a plane; v = 1 is the top."""
    local = data.geom_xmat[geom].T @ (point - data.geom_xpos[geom])
    size = jnp.maximum(jnp.asarray(mx.geom_size)[geom], 1e-9)
    rel = local / size
    axis = jnp.argmax(jnp.abs(rel))
    sign = jnp.sign(rel[axis])
    # Vertical faces: horizontal tangent (not mirrored, seen from outside) and z up.
    u_x = jnp.where(axis == 0, sign * rel[1], jnp.where(axis == 1, -sign * rel[0], rel[0]))
    v_x = jnp.where(axis == 2, rel[1], rel[2])
    is_plane = jnp.asarray(mx.geom_type)[geom] == _PLANE
    u = jnp.where(is_plane, rel[0], u_x)
    v = jnp.where(is_plane, rel[1], v_x)
    return (jnp.clip(u, -1, 1) + 1) / 2, (jnp.clip(v, -1, 1) + 1) / 2


def render(spec: CameraSpec, mx: mjx.Model, data: mjx.Data, key: Array | None = None,
           noise: float | Array = 0.0) -> Array:
    """Grayscale image [H, W] in [0, 1] seen by the camera, with additive Gaussian noise of
    standard deviation `noise` (drawn with `key`), clipped to [0, 1]."""
    depth, geom, points = cast(spec, mx, data)
    hit = geom >= 0
    g = jnp.maximum(geom, 0)
    u, v = jax.vmap(jax.vmap(lambda gi, p: _texture_uv(mx, data, gi, p)))(g, points)
    tex = spec.geom_texture[g]
    side = spec.textures.shape[-1]
    tex = jnp.where(tex >= 0, tex, spec.textures.shape[1] - 1)
    if spec.texture_filter == "mip":
        sampled = _sample(spec.textures, tex, u, v, _footprint(u, v, jnp.where(hit, geom, -1), side))
    else:
        col = jnp.clip((u * side).astype(jnp.int32), 0, side - 1)
        row = jnp.clip(((1 - v) * side).astype(jnp.int32), 0, side - 1)  # row 0 = top of the PNG
        sampled = spec.textures[0, tex, row, col]
    gray = jnp.where(spec.geom_texture[g] >= 0, sampled, spec.geom_gray[g])
    image = jnp.where(hit, gray, spec.background)
    if key is not None:
        image = image + noise * jax.random.normal(key, image.shape)
    return jnp.clip(image, 0.0, 1.0)


def blur(image: Array, sigma: float) -> Array:
    """Gaussian smoothing of an image [H, W] with std `sigma` pixels (static), edges
    repeated: a low-pass input layer, so that a view changes gradually with the robot's
    yaw (raw texels decorrelate within ~1.5 px, i.e. 0.03 rad at 45 degrees over 40 px)."""
    radius = max(1, int(3 * sigma + 0.5))  # scipy.ndimage's truncation at 3 sigma
    x = np.arange(-radius, radius + 1, dtype=np.float32)
    g = np.exp(-x ** 2 / (2 * sigma ** 2))
    g = jnp.asarray(g / g.sum(), image.dtype)
    padded = jnp.pad(image, radius, mode="edge")
    conv = functools.partial(jnp.convolve, mode="valid", precision=jax.lax.Precision.HIGHEST)  # no TF32 on GPUs
    rows = jax.vmap(lambda r: conv(r, g))(padded)
    return jax.vmap(lambda c: conv(c, g), in_axes=1, out_axes=1)(rows)
