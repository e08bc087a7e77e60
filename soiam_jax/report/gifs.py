"""One navigation episode per experiment as an animated GIF (`soiam_jax.animate`), and the
choice of which episode: a true success that moved, else the longest run."""

from __future__ import annotations


def pick_episode(metrics, task):
    """The first seed whose run of `task` really succeeded, else seed 0 (said in the caption)."""
    import numpy as np

    ok = np.flatnonzero(np.asarray(metrics["success"])[:, task])
    return (int(ok[0]), True) if ok.size else (0, False)


def pick_gif_episode(metrics, preferred: int = 0):
    """(seed, task, why) of the episode to animate: a true success that moved (the preferred
    task first), else the run with the most moves (preferred task first); said in the report."""
    import numpy as np

    success = np.asarray(metrics["success"])
    moves = np.asarray(metrics["moves"])
    order = [preferred] + [j for j in range(success.shape[1]) if j != preferred]
    for j in order:
        ok = np.flatnonzero(success[:, j] & (moves[:, j] > 0))
        if ok.size:
            return int(ok[0]), j, "the first seed whose run of this task moved and really succeeded"
    for j in order:
        if moves[:, j].max() > 0:
            s = int(np.argmax(moves[:, j]))
            return s, j, "no run of this experiment both moved and succeeded; this is the longest run of the task"
    return 0, preferred, "no run of this experiment moved at all (every run ended at step 0)"


def write_gif(out, name, world, result, metrics, tasks, preferred, goal_of, caption, notes):
    """One episode as a GIF; `goal_of(seed, task)` gives the goal (a place word or (x, y))."""
    import jax
    from soiam_jax import animate, navigate

    seed, task, why = pick_gif_episode(metrics, preferred)
    episode = jax.tree.map(lambda a: a[seed, task], result["episodes"])
    outcome = navigate.OUTCOMES[int(episode.outcome)]
    truth = "success" if bool(metrics["success"][seed, task]) else "failure"
    title = f"{caption}: {tasks[task]}, seed {seed}; outcome {outcome}, ground truth {truth}"
    path = animate.episode_gif(world, episode, out / name, title=title, goal=goal_of(seed, task))
    notes.append(f"- `{name}`: {caption}, task `{tasks[task]}`, seed {seed} ({why}); outcome `{outcome}`, "
                 f"ground truth {truth}, {int(episode.moves)} moves ({path.stat().st_size // 1024} KB).")
    return path, seed
