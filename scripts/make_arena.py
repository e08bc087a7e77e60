"""Write one procedural arena as MJCF with its posters, a top-down picture and the robot's views.

    python scripts/make_arena.py --index 5                 # the train split's arena 5
    python scripts/make_arena.py --split test --index 5 --out arena_test_5

writes into `--out` (default `arena_<split>_<index>`): `arena.xml` and its posters (PNG;
the file loads in MuJoCo as any scene: `python -m mujoco.viewer --mjcf arena_train_5/arena.xml`),
`top.png` (the room from above: walls, obstacles, blocks with their posters, each place's
view direction and word, the spawn, the cells reachable from it and the guide's routes) and `views.png` (the
robot's 40x40 camera image standing at each place).
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import sys


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    from soiam_jax import splits

    p.add_argument("--split", default=splits.TUNING_DEFAULT,
                   help=f"train or test (soiam_jax.splits; default {splits.TUNING_DEFAULT})")
    p.add_argument("--index", type=int, required=True, help="the arena's index in its split (0, 1, ...)")
    p.add_argument("--out", default=None, help="output folder (default arena_<split>_<index>)")
    p.add_argument("--no-views", action="store_true", help="skip views.png (it renders with the robot's camera)")
    args = p.parse_args(argv)

    from soiam_jax.world import procedural

    try:
        split = splits.get(args.split)
        key = split.arena_key(args.index)
    except ValueError as error:
        print(f"make_arena.py: {error}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out or f"arena_{split.name}_{args.index}")
    if out.exists() and any(out.iterdir()) and not (out / "arena.xml").exists():
        print(f"make_arena.py: {out} exists and holds other files; choose another --out", file=sys.stderr)
        return 2
    if out.exists():
        shutil.rmtree(out)
    arena = procedural.sample(key)
    path = procedural.write(arena, out)
    print(f"arena {split.name} {args.index} (key {key}): {arena.width} x {arena.depth} m, "
          f"{len(arena.places)} places ({', '.join(w for w, *_ in arena.places)}), "
          f"{procedural.MAX_OBSTACLES - arena.parked} obstacles -> {path}")
    draw_top(arena, out / "top.png", path)
    print(f"  {out / 'top.png'}")
    if not args.no_views:
        draw_views(arena, path, out / "views.png")
        print(f"  {out / 'views.png'}")
    return 0


def draw_top(arena, file, mjcf=None):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from soiam_jax.world import procedural, textures

    fig, ax = plt.subplots(figsize=(6, 6 * arena.depth / arena.width + 0.4))
    xs, ys, mask = procedural.reachable(arena)
    ax.imshow(mask.T, origin="lower", extent=(xs[0], xs[-1], ys[0], ys[-1]), cmap="Greens", alpha=0.25,
              vmin=0, vmax=1.5)
    for box in arena.walls + arena.obstacles[:procedural.MAX_OBSTACLES - arena.parked]:
        ax.add_patch(plt.Rectangle((box.x - box.hx, box.y - box.hy), 2 * box.hx, 2 * box.hy, color="0.3"))
    for box, (word, x, y, yaw) in zip(arena.blocks, arena.places):
        ax.imshow(textures.poster(box.poster), cmap="gray", vmin=0, vmax=255, origin="upper",
                  extent=(box.x - box.hx, box.x + box.hx, box.y - box.hy, box.y + box.hy))
        ax.arrow(x, y, 0.06 * np.cos(yaw), 0.06 * np.sin(yaw), width=0.008, color="tab:blue")
        ax.annotate(word, (x, y), textcoords="offset points", xytext=(4, -10), fontsize=8, color="tab:blue")
    sx, sy, _ = arena.spawn
    if mjcf is not None:  # the guide's routes from the spawn (soiam_jax.world.routes)
        import mujoco

        from soiam_jax.world import routes

        for route in routes.plan(mujoco.MjModel.from_xml_path(str(mjcf)), (sx, sy), [p[1:3] for p in arena.places]):
            ax.plot([sx] + list(route[:, 0]), [sy] + list(route[:, 1]), "--", color="tab:orange", lw=1)
    ax.plot(sx, sy, "*", color="tab:red", ms=12)
    ax.annotate("spawn", (sx, sy), textcoords="offset points", xytext=(6, 4), fontsize=8, color="tab:red")
    m = procedural.WALL_HALF[0] * 2
    ax.set_xlim(-arena.width / 2 - m, arena.width / 2 + m)
    ax.set_ylim(-arena.depth / 2 - m, arena.depth / 2 + m)
    ax.set_aspect("equal")
    ax.set_title(f"arena {arena.key} ({arena.split}): {arena.width} x {arena.depth} m; green: reachable; dashed: the guide's routes", fontsize=9)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


def draw_views(arena, mjcf, file):
    import jax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from soiam_jax.world import env

    world = env.load_world(mjcf)
    look = jax.jit(jax.vmap(lambda pose: env.observe(world, env.reset_at(world, jax.random.key(0), pose),
                                                     jax.random.key(0))))
    images = np.asarray(look(world.sites))
    fig, axes = plt.subplots(1, len(world.words), figsize=(1.8 * len(world.words), 2.1))
    for ax, word, image in zip(np.atleast_1d(axes), world.words, images):
        ax.imshow(image, cmap="gray", vmin=0, vmax=1)
        ax.set_title(word, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
