"""Animated GIFs of navigation episodes, and the top-down arena outline they are drawn on.

    from soiam_jax import animate
    animate.episode_gif(world, episode, "results/exp1.gif", goal="camera", title="spawn > camera")

`episode` is one (unbatched) `navigate.Episode`; slice a batched one first, e.g.
`jax.tree.map(lambda a: a[seed, task], out["episodes"])`. Each frame shows, on the left,
the arena seen from above (the MjModel's box geoms of the world body: walls, dividers,
blocks), the named places, the goal site and the true trajectory so far (with the random-walk
baseline's, dashed, when one ran, up to the robot's last move); on the right, the
robot's camera image at that step with the place it believes it is at, the place the plan
expected there and the action it then executed. matplotlib and pillow are imported only
when drawing, so `import soiam_jax` stays light.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

_BOX = 6  # mujoco.mjtGeom.mjGEOM_BOX, without importing mujoco here


def arena_boxes(model) -> list[dict]:
    """The static box geoms of an MjModel (those of the world body), as dicts with name,
    centre (x, y), half sizes (hx, hy), yaw and an RGBA colour for drawing."""
    boxes = []
    for i in range(model.ngeom):
        if int(model.geom_type[i]) != _BOX or int(model.geom_bodyid[i]) != 0:
            continue
        w, _, _, z = (float(v) for v in model.geom_quat[i])
        mat = int(model.geom_matid[i])
        rgba = tuple(float(v) for v in model.mat_rgba[mat]) if mat >= 0 else tuple(float(v) for v in model.geom_rgba[i])
        textured = mat >= 0 and int(np.max(model.mat_texid[mat])) >= 0
        name = model.geom(i).name or f"geom{i}"
        if textured or min(rgba[:3]) > 0.95:  # a photo texture: grey for walls, tan for blocks
            rgba = (0.45, 0.45, 0.45, 1.0) if name.startswith("wall") else (0.80, 0.65, 0.40, 1.0)
        boxes.append(dict(name=name, x=float(model.geom_pos[i][0]), y=float(model.geom_pos[i][1]),
                          hx=float(model.geom_size[i][0]), hy=float(model.geom_size[i][1]),
                          yaw=2.0 * math.atan2(z, w), rgba=rgba))
    return boxes


def draw_arena(world, ax, places: bool = True, label_blocks: bool = True, fontsize: float = 6):
    """The arena from above on a matplotlib axis: box geoms filled in their colour, place
    sites as small crosses with their words (sites sharing a position share one label)."""
    from matplotlib.patches import Polygon

    xs, ys = [], []
    for box in arena_boxes(world.model):
        c, s = math.cos(box["yaw"]), math.sin(box["yaw"])
        corners = [(box["x"] + c * dx - s * dy, box["y"] + s * dx + c * dy)
                   for dx, dy in ((-box["hx"], -box["hy"]), (box["hx"], -box["hy"]),
                                  (box["hx"], box["hy"]), (-box["hx"], box["hy"]))]
        xs += [p[0] for p in corners]
        ys += [p[1] for p in corners]
        ax.add_patch(Polygon(corners, closed=True, fc=box["rgba"], ec="k", lw=0.4, zorder=1))
        if label_blocks and box["name"].startswith("block_"):
            ax.text(box["x"], box["y"], box["name"][len("block_"):], ha="center", va="center",
                    fontsize=fontsize - 1, zorder=2)
    if places:
        spots = {}
        for word, (x, y, _) in world.places.items():
            spots.setdefault((round(x, 3), round(y, 3)), []).append(word)
        for (x, y), words in spots.items():
            ax.plot([x], [y], "+", c="0.3", ms=4, mew=0.8, zorder=2)
            ax.text(x, y - 0.045, "/".join(words), ha="center", va="top", fontsize=fontsize - 1.5, c="0.25", zorder=2)
    xs, ys = xs or [-0.6, 0.6], ys or [-0.6, 0.6]
    ax.set_xlim(min(xs) - 0.02, max(xs) + 0.02)
    ax.set_ylim(min(ys) - 0.02, max(ys) + 0.02)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    return ax


def _goal_xy(world, goal):
    if goal is None:
        return None
    if isinstance(goal, str):
        if goal not in world.places:
            raise ValueError(f"goal {goal!r} is not a place of this world (places: {', '.join(world.places)})")
        return world.places[goal][:2]
    g = np.asarray(goal, dtype=float).reshape(-1)
    return float(g[0]), float(g[1])


def _plan_nodes(episode, plan_nodes):
    if plan_nodes is not None:
        return [int(n) for n in np.asarray(plan_nodes).reshape(-1) if int(n) >= 0]
    plan = getattr(episode, "first_plan", None)
    if plan is None:
        return None
    nodes = np.asarray(plan.nodes).reshape(-1)
    return [int(n) for n in nodes[:int(np.asarray(plan.num_nodes))]]


def frame_indices(moves: int, max_frames: int = 21) -> list[int]:
    """Steps 0..moves, thinned evenly to at most `max_frames` (first and last kept)."""
    n = int(moves) + 1
    if n <= max_frames:
        return list(range(n))
    return sorted({int(round(v)) for v in np.linspace(0, n - 1, max_frames)})


def _outcome_name(code) -> str:
    from soiam_jax import navigate

    code = int(code)
    return navigate.OUTCOMES[code] if 0 <= code < len(navigate.OUTCOMES) else str(code)


def episode_frames(world, episode, plan_nodes=None, title: str = "", goal=None, max_frames: int = 21,
                   figsize=(6.0, 3.0), dpi: int = 80, radius: float | None = None) -> list:
    """The frames of `episode_gif` as PIL images (RGB)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle
    from PIL import Image

    poses = np.asarray(episode.poses, dtype=float)
    if poses.ndim != 2:
        raise ValueError(f"episode.poses has shape {poses.shape}: pass one episode [M+1, 3]; slice a batched one "
                         "first, e.g. jax.tree.map(lambda a: a[seed, task], episodes)")
    images = np.asarray(episode.images, dtype=float)
    baseline = np.asarray(episode.baseline_poses, dtype=float)  # NaN where no baseline ran
    has_baseline = bool(np.isfinite(baseline).all())
    believed = np.asarray(episode.believed).reshape(-1)
    expected = np.asarray(episode.expected).reshape(-1)
    actions = np.asarray(episode.actions, dtype=float)
    moves = int(np.asarray(episode.moves))
    moves = min(moves, poses.shape[0] - 1)
    outcome = _outcome_name(np.asarray(episode.outcome))
    goal_xy = _goal_xy(world, goal)
    plan = _plan_nodes(episode, plan_nodes)
    plan_text = ("plan: " + " > ".join(str(n) for n in plan[:8]) + (" ..." if len(plan) > 8 else "")) if plan else "plan: none"

    frames = []
    steps = frame_indices(moves, max_frames)
    for t in steps:
        fig = Figure(figsize=figsize, dpi=dpi)
        FigureCanvasAgg(fig)
        ax = fig.add_axes([0.01, 0.02, 0.47, 0.86])
        cam = fig.add_axes([0.52, 0.40, 0.24, 0.48])
        info = fig.add_axes([0.52, 0.0, 0.47, 0.37])
        info.axis("off")
        fig.suptitle(title or "navigation episode", fontsize=8, y=0.985)
        draw_arena(world, ax, fontsize=6)
        if goal_xy is not None:
            ax.add_patch(Circle(goal_xy, radius or 0.1, fc=(1.0, 0.85, 0.0, 0.35), ec="orange", lw=0.8, zorder=2))
            ax.plot([goal_xy[0]], [goal_xy[1]], "*", c="orange", ms=8, mec="k", mew=0.4, zorder=4)
        if has_baseline:  # the random walk from the same start, moving in step with the robot
            ax.plot(baseline[:t + 1, 0], baseline[:t + 1, 1], "--", c="tab:red", lw=0.9, zorder=3)
        ax.plot(poses[:t + 1, 0], poses[:t + 1, 1], "-", c="tab:blue", lw=1.0, zorder=3)
        ax.plot([poses[0, 0]], [poses[0, 1]], "o", c="tab:green", ms=4, zorder=4)
        x, y, yaw = poses[t]
        ax.add_patch(Circle((x, y), 0.037, fc="tab:blue", ec="k", lw=0.5, zorder=5))
        ax.plot([x, x + 0.06 * math.cos(yaw)], [y, y + 0.06 * math.sin(yaw)], "-", c="k", lw=1.0, zorder=6)
        cam.imshow(images[t], cmap="gray", vmin=0, vmax=1, interpolation="nearest")
        cam.set_xticks([])
        cam.set_yticks([])
        cam.set_title("camera (40x40)", fontsize=6.5, pad=2)
        b, e = int(believed[t]), int(expected[t])
        lines = [f"step {t} of {moves}",
                 f"believed place: {b if b >= 0 else 'off the map'}",
                 f"expected place: {e if e >= 0 else '-'}"]
        if t < moves:
            lines.append(f"next action (L, R): ({actions[t, 0]:+.2f}, {actions[t, 1]:+.2f})")
        else:
            lines.append(f"outcome: {outcome}")
        lines.append(plan_text)
        info.text(0.0, 0.95, "\n".join(lines), fontsize=6.5, va="top", ha="left", family="monospace",
                  transform=info.transAxes)
        side = fig.add_axes([0.78, 0.40, 0.21, 0.48])
        side.axis("off")
        legend = "green dot: start\nstar: goal site\n(circle: success\nradius)\nblue: true path"
        if has_baseline:
            legend += "\nred dashes: random\nwalk baseline (to\nthe robot's last\nmove)"
        side.text(0.0, 0.5, legend,
                  fontsize=5.5, va="center", ha="left", transform=side.transAxes)
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        frames.append(Image.fromarray(rgba[..., :3].copy()))
    return frames


def episode_gif(world, episode, path, plan_nodes=None, title: str = "", goal=None, max_frames: int = 21,
                frame_ms: int = 450, figsize=(6.0, 3.0), dpi: int = 80, radius: float | None = None) -> pathlib.Path:
    """Write one navigation episode as an animated GIF (at most `max_frames` frames, the
    last one held longer) and return its path.

    `goal`: a place word of `world` or an (x, y) target, drawn with a circle of `radius`
    (the success radius, default 0.1 m); `plan_nodes`: the planned place ids to print
    (default: the episode's first plan)."""
    frames = episode_frames(world, episode, plan_nodes=plan_nodes, title=title, goal=goal, max_frames=max_frames,
                            figsize=figsize, dpi=dpi, radius=radius)
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    palette = [f.convert("P", palette=1, colors=64) for f in frames]  # 1 = Image.ADAPTIVE
    durations = [frame_ms] * (len(palette) - 1) + [frame_ms * 4]
    palette[0].save(path, save_all=True, append_images=palette[1:], duration=durations, loop=0, optimize=True)
    return path
