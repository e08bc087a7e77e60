"""Our ray-cast camera beside C MuJoCo's OpenGL renderer (`mujoco.Renderer`), at the four
places of exp1_blocks (the robot 0.2 m from a block, facing it). Writes
docs/camera_vs_renderer.png with, per place:

1. our 40x40 image (soiam_jax.world.camera.render, no noise);
2. mujoco.Renderer at 40x40, unlit (texels as they are), with box faces -x and +y taken
   from a render with mirrored textures: MuJoCo mirrors a 2D texture on those faces, our
   camera shows every face unmirrored. This is the reference tests/test_renderer.py uses;
3. mujoco.Renderer at 40x40, unlit, as it is (note the mirrored faces);
4. mujoco.Renderer at 160x160 from the same camera, with the scene's lighting, in colour.

The row titles give the segmentation agreement (fraction of pixels on the same geom) and
Pearson r of (1) against (2), over the image and over the block's pixels.

    python scripts/compare_renderer.py [--out docs/camera_vs_renderer.png] [--texture-filter mip]

Runs headless with EGL (MUJOCO_GL=egl, the default here; Debian: apt-get install libegl1
libegl-mesa0 libgl1-mesa-dri) or OSMesa (MUJOCO_GL=osmesa, libosmesa6).
"""

from __future__ import annotations

import argparse
import copy
import os
import pathlib

os.environ.setdefault("MUJOCO_GL", "egl")  # before `import mujoco`, which reads it once

import jax  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import mjx  # noqa: E402

from soiam_jax.world import camera, env  # noqa: E402

PLACES = ["camera", "coffee", "chelsea", "rocket"]
_FLAGS_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_FOG,
              mujoco.mjtRndFlag.mjRND_HAZE, mujoco.mjtRndFlag.mjRND_SKYBOX)


def unlit_model(model: mujoco.MjModel, mirror_textures: bool = False) -> mujoco.MjModel:
    """Emissive materials, no lights, the robot hidden (our rays exclude it too)."""
    model = copy.deepcopy(model)
    model.mat_emission[:] = 1.0
    model.mat_specular[:] = 0.0
    model.mat_reflectance[:] = 0.0
    model.light_active[:] = 0
    for attr in ("ambient", "diffuse", "specular"):
        getattr(model.vis.headlight, attr)[:] = 0.0
    model.geom_group[model.body_rootid[model.geom_bodyid] == model.body("epuck").id] = 5
    if mirror_textures:
        for t in range(model.ntex):
            w, h, c, a = model.tex_width[t], model.tex_height[t], model.tex_nchannel[t], model.tex_adr[t]
            model.tex_data[a:a + w * h * c] = model.tex_data[a:a + w * h * c].reshape(h, w, c)[:, ::-1].ravel()
    return model


def shot(renderer, data, option, unlit=True, segmentation=False):
    if segmentation:
        renderer.enable_segmentation_rendering()
    renderer.update_scene(data, camera="eye", scene_option=option)
    if unlit:
        for flag in _FLAGS_OFF:
            renderer.scene.flags[flag] = 0
    out = renderer.render()
    if segmentation:
        renderer.disable_segmentation_rendering()
        return np.where(out[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), out[..., 0], -1)
    return out


def mirrored_faces(model, data, geom, points):
    """Pixels on a box's -x or +y face, where MuJoCo mirrors a 2D texture."""
    g = np.maximum(geom, 0)
    rot = data.geom_xmat[g].reshape(g.shape + (3, 3))
    local = np.einsum("hwji,hwj->hwi", rot, points - data.geom_xpos[g]) / np.maximum(model.geom_size[g], 1e-9)
    axis = np.abs(local).argmax(-1)
    sign = np.sign(np.take_along_axis(local, axis[..., None], -1)[..., 0])
    box = (geom >= 0) & (model.geom_type[g] == int(mujoco.mjtGeom.mjGEOM_BOX))
    return box & (((axis == 0) & (sign < 0)) | ((axis == 1) & (sign > 0)))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="docs/camera_vs_renderer.png")
    parser.add_argument("--texture-filter", choices=camera.FILTERS, default="nearest",
                        help="our camera's texture lookup (camera.make_camera); MuJoCo's renderer mipmaps")
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    world = env.load_world("exp1_blocks", texture_filter=args.texture_filter)
    plain_model = unlit_model(world.model)
    plain, mirrored = mujoco.Renderer(plain_model, 40, 40), mujoco.Renderer(unlit_model(world.model, True), 40, 40)
    big = mujoco.Renderer(world.model, 160, 160)
    option = mujoco.MjvOption()
    option.sitegroup[:] = 0
    ours = jax.jit(lambda d: (camera.render(world.camera, world.mx, d),) + camera.cast(world.camera, world.mx, d)[1:])

    fig, axes = plt.subplots(len(PLACES), 4, figsize=(9, 2.45 * len(PLACES)))
    titles = ["ours (ray cast) 40x40", "Renderer 40x40, unlit,\nfaces unmirrored (reference)",
              "Renderer 40x40, unlit, as is", "Renderer 160x160, lit"]
    try:
        for row, word in enumerate(PLACES):
            x, y, yaw = world.places[word]
            data = mujoco.MjData(plain_model)
            data.qpos[world.root:world.root + 7] = [x, y, 0.0, np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
            mujoco.mj_forward(plain_model, data)
            image, geom, points = map(np.asarray, ours(mjx.put_data(world.model, data)))
            raw = shot(plain, data, option).mean(-1) / 255.0
            flipped = shot(mirrored, data, option).mean(-1) / 255.0
            reference = np.where(mirrored_faces(plain_model, data, geom, points), flipped, raw)
            segment = shot(plain, data, option, segmentation=True)
            context = shot(big, data, option, unlit=False)
            block = geom == world.model.geom(f"block_{word}").id
            r = np.corrcoef(image.ravel(), reference.ravel())[0, 1]
            r_block = np.corrcoef(image[block], reference[block])[0, 1]
            print(f"{word:>8}: segmentation {(segment == geom).mean():.3f}  r {r:.3f}  r_block {r_block:.3f}  "
                  f"mae {np.abs(image - reference).mean():.3f}")
            for col, picture in enumerate([image, reference, raw, context]):
                ax = axes[row, col]
                ax.imshow(picture, cmap="gray", vmin=0, vmax=1, interpolation="nearest")
                ax.set_xticks([])
                ax.set_yticks([])
                if row == 0:
                    ax.set_title(titles[col], fontsize=8)
            axes[row, 0].set_ylabel(f"place_{word}", fontsize=9)
            axes[row, 1].set_xlabel(f"segm. {(segment == geom).mean():.3f}, r {r:.2f}, block r {r_block:.2f}",
                                    fontsize=7)
    finally:
        for renderer in (plain, mirrored, big):
            renderer.close()
    fig.suptitle("exp1_blocks: JAX camera vs mujoco.Renderer (camera 'eye', 45° fovy)", fontsize=10)
    fig.tight_layout()
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
