"""The report's figures, drawn with matplotlib's Agg canvas: image clusters and cluster
representatives (Fig. 9), associations (Fig. 10), the map (Fig. 11), action sequences to
training images (Fig. 12), rates with Wilson intervals (Exp 2-4), Exp 2's coverage and the
robustness outcomes."""

from __future__ import annotations

import math


def _fig(*size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def fig_clusters(path, places0, sizes, paper_clusters, images_label, cluster40=None):
    import numpy as np
    from soiam_jax import memory

    fig = _fig(11, 5.6)
    grid = fig.add_gridspec(2, 3, height_ratios=[1, 1.25])
    ax = fig.add_subplot(grid[0, 0])
    counts = [r["clusters"] for r in sizes] + [r["clusters"] for r in cluster40 or []]
    bins = np.histogram_bin_edges(counts + [paper_clusters], bins=min(40, max(10, len(counts))))
    ax.hist([r["clusters"] for r in sizes], bins=bins, color="tab:gray", label=f"ours, {images_label}")
    if cluster40 is not None:
        ax.hist([r["clusters"] for r in cluster40], bins=bins, color="tab:blue",
                alpha=0.6, label="ours, 40 images (800 sub-images)")
    ax.axvline(paper_clusters, c="tab:red", lw=2, label=f"paper: {paper_clusters}")
    ax.set(xlabel="image clusters", ylabel="seeds", title="image clusters per seed")
    ax.legend(fontsize=6, frameon=False)
    ax = fig.add_subplot(grid[0, 1])
    s0 = sizes[0]["sizes"]
    ax.bar(np.arange(len(s0)), s0, color="tab:gray")
    ax.set(xlabel="cluster (by size)", ylabel="nodes", title=f"seed 0: nodes per cluster ({len(s0)} clusters)")
    ax = fig.add_subplot(grid[0, 2])
    per = sizes[0].get("images_per_cluster", [])
    ax.bar(np.arange(len(per)), per, color="tab:blue")
    ax.set(xlabel="cluster (by images)", ylabel="exploration images",
           title="seed 0: images localized per cluster")
    # Cluster representatives: the prototype window (Eq. 13) of the largest clusters (Fig. 9).
    proto = np.asarray(memory.prototypes(places0))
    labels = np.asarray(memory.clusters(places0))
    ids = np.flatnonzero(proto >= 0)
    size_of = np.bincount(labels[labels >= 0], minlength=places0.capacity)[ids]
    order = np.argsort(-size_of, kind="stable")[:24]
    side = math.isqrt(places0.dim)
    windows = np.asarray(places0.weights)[proto[ids[order]]].reshape(-1, side, side)
    sub = grid[1, :].subgridspec(2, 12, wspace=0.1, hspace=0.35)
    for k in range(24):
        ax = fig.add_subplot(sub[k // 12, k % 12])
        ax.axis("off")
        if k < len(windows):
            ax.imshow(windows[k], cmap="gray", vmin=0, vmax=1)
            ax.set_title(f"{ids[order][k]} ({size_of[order][k]})", fontsize=6)
    fig.suptitle(f"Exp 1: cluster representatives of seed 0 (prototype windows of the {min(24, len(ids))} largest of "
                 f"{len(ids)} clusters; id (nodes)); cf. Fig. 9", fontsize=9)
    fig.subplots_adjust(left=0.05, right=0.98, top=0.9, bottom=0.03, hspace=0.45, wspace=0.3)
    fig.savefig(path, dpi=100)


def fig_assoc_map(path_assoc, path_map, world, state0, trace0, the_map0, unit):
    from soiam_jax import animate, plot, sweep

    fig = _fig(6, 6)
    ax = fig.add_subplot(1, 1, 1)
    plot.draw_associations(state0.assoc, state0.places, state0.actions, ax,
                           title=f"Exp 1, seed 0: {int(state0.assoc.valid.sum())} associations q ∧ a → f (cf. Fig. 10)")
    fig.savefig(path_assoc, dpi=100, bbox_inches="tight")
    fig = _fig(6.4, 6.4)
    ax = fig.add_subplot(1, 1, 1)
    animate.draw_arena(world, ax, fontsize=7)
    plot.draw_map(the_map0, ax, positions=sweep._cluster_positions(state0, trace0, unit),
                  title="Exp 1, seed 0: the map at the mean true position of each place's images (cf. Fig. 11)")
    fig.savefig(path_map, dpi=100, bbox_inches="tight")


def fig_action_sequences(path, world, episodes, trace, seed, task_ids, names):
    """Fig. 12: the executed action sequence from the 1st training image to the K-th."""
    import numpy as np
    from soiam_jax import animate, navigate

    fig = _fig(5.2 * len(task_ids), 6.2)
    for col, (j, name) in enumerate(zip(task_ids, names)):
        ax = fig.add_subplot(1, len(task_ids), col + 1)
        poses = episodes.poses[seed, j]
        moves = int(episodes.moves[seed, j])
        goal_k = int(name.split("train:")[-1])
        goal = trace.poses[seed, goal_k, :2]
        animate.draw_arena(world, ax, fontsize=6)
        ax.plot(trace.poses[seed, :, 0], trace.poses[seed, :, 1], "-", c="0.8", lw=0.6, zorder=2,
                label="exploration (training images)")
        ax.plot(poses[:moves + 1, 0], poses[:moves + 1, 1], "-o", c="tab:blue", ms=2.5, lw=1.2, zorder=4,
                label="navigation (true path)")
        ax.plot([goal[0]], [goal[1]], "*", c="orange", ms=12, mec="k", zorder=5, label=f"training image {goal_k}")
        ax.plot([trace.poses[seed, 0, 0]], [trace.poses[seed, 0, 1]], "s", c="tab:green", ms=6, zorder=5,
                label="training image 0 (start)")
        acts = episodes.actions[seed, j][:moves]
        seq = " → ".join(f"({a[0]:+.2f},{a[1]:+.2f})" for a in acts[:12]) + (" …" if moves > 12 else "")
        plan = episodes.first_plan
        nodes = plan.nodes[seed, j][:int(plan.num_nodes[seed, j])]
        outcome = navigate.OUTCOMES[int(episodes.outcome[seed, j])]
        final = poses[moves, :2]
        dist = float(np.linalg.norm(final - goal))
        ax.set_title(f"goal: training image {goal_k}; {outcome}, {moves} moves,\n"
                     f"ends {dist:.2f} m from the goal; first plan {len(nodes)} places", fontsize=8)
        ax.set_xlabel("actions (L,R): " + _wrap(seq, 60), fontsize=6.5)
        ax.legend(fontsize=5.5, loc="upper right", frameon=True)
    fig.suptitle(f"Exp 1, seed {seed}: action sequences to training images (cf. Fig. 12)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def _wrap(text, width):
    out, line = [], ""
    for part in text.split(" "):
        if len(line) + len(part) + 1 > width:
            out.append(line)
            line = part
        else:
            line = f"{line} {part}".strip()
    return "\n".join(out + [line])


def fig_rates(path, groups, title, paper_line=None, ylabel="rate"):
    """Grouped bars with Wilson intervals: groups = [(label, {series: wilson dict})]; the
    series are the first group's, and a group may leave some of them out (no bar)."""
    import numpy as np

    series = list(groups[0][1])
    fig = _fig(max(6.5, 1.5 * len(groups) + 2), 3.4)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / len(series)
    colours = ["tab:blue", "tab:orange", "0.6", "tab:green", "tab:purple"]  # red is the paper line
    for i, name in enumerate(series):
        x = np.arange(len(groups)) + (i - (len(series) - 1) / 2) * width
        missing = {"rate": np.nan, "low": np.nan, "high": np.nan}
        r = [g[1].get(name, missing) for g in groups]
        val = np.array([v["rate"] for v in r], float)
        err = np.clip(np.nan_to_num(np.array([[v["rate"] - v["low"], v["high"] - v["rate"]] for v in r], float).T), 0, 1)
        ax.bar(x, val, width, yerr=err, capsize=3, color=colours[i % len(colours)], label=name)
    if paper_line is not None:
        ax.axhline(paper_line, c="tab:red", ls="--", lw=1, label=f"paper ({100 * paper_line:.0f} %)")
    ax.set_xticks(np.arange(len(groups)))
    ax.set_xticklabels([g[0] for g in groups], fontsize=7)
    ax.set(ylim=(0, 1.05), ylabel=ylabel, title=title)
    ax.title.set_fontsize(9)
    ax.legend(fontsize=6.5, frameon=False, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def fig_exp2_coverage(path, world_open, trace1, trace2, seed):
    from soiam_jax import animate

    fig = _fig(4.6, 4.6)
    ax = fig.add_subplot(1, 1, 1)
    animate.draw_arena(world_open, ax, fontsize=7)
    ax.axvline(0.2, c="tab:red", lw=2, alpha=0.5, label="red wall (phase 1)")
    ax.axvline(-0.2, c="tab:blue", lw=2, alpha=0.5, label="blue wall (phase 2)")
    ax.plot(trace1.poses[seed, :, 0], trace1.poses[seed, :, 1], ".", c="tab:red", ms=3, label="phase 1 images")
    ax.plot(trace2.poses[seed, :, 0], trace2.poses[seed, :, 1], ".", c="tab:blue", ms=3, label="phase 2 images")
    ax.legend(fontsize=6, loc="lower center", frameon=True)
    ax.set_title(f"Exp 2, seed {seed}: where each phase took its training images", fontsize=8)
    fig.savefig(path, dpi=100, bbox_inches="tight")


def fig_outcomes(path, rows):
    import numpy as np
    from soiam_jax import navigate

    names = [n for n in navigate.OUTCOMES[1:]]
    fig = _fig(max(6.0, 1.1 * len(rows) + 2), 3.6)
    ax = fig.add_subplot(1, 1, 1)
    bottom = np.zeros(len(rows))
    colours = {"reached": "tab:green", "no_path": "tab:orange", "lost": "tab:red", "out_of_moves": "0.6"}
    for name in names:
        v = np.array([r["outcomes"].get(name, 0) / max(sum(r["outcomes"].values()), 1) for r in rows])
        ax.bar(np.arange(len(rows)), v, bottom=bottom, color=colours.get(name, "tab:purple"),
               label=f"outcome: {name}" + (" (belief)" if name == "reached" else ""))
        bottom += v
    ax.plot(np.arange(len(rows)), [r["success"]["rate"] for r in rows], "k*", ms=9, label="true success")
    ax.set_xticks(np.arange(len(rows)))
    ax.set_xticklabels([_wrap(r["condition"], 16) for r in rows], fontsize=6.5)
    ax.set(ylim=(0, 1.05), ylabel="share of runs", title="Robustness: recorded outcome of every run")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=6, frameon=False, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
