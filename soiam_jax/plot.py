"""Pictures of a memory layer (matplotlib is imported only when drawing)."""

from __future__ import annotations

import numpy as np

from soiam_jax import memory


def draw_memory_2d(state: memory.MemoryState, ax, xs=None, title: str | None = None):
    """Nodes and edges of a 2-D memory on a matplotlib axis, nodes coloured by cluster;
    `xs` (the inputs) are drawn faintly underneath."""
    import matplotlib.pyplot as plt

    w = np.asarray(state.weights)
    alive = np.asarray(state.alive)
    labels = np.asarray(memory.clusters(state))
    age = np.asarray(state.edge_age)
    if xs is not None:
        ax.scatter(np.asarray(xs)[:, 0], np.asarray(xs)[:, 1], s=1, c="0.85", zorder=0)
    i, j = np.nonzero(np.triu(age >= 0))
    for a, b in zip(i, j):
        ax.plot(w[[a, b], 0], w[[a, b], 1], c="0.4", lw=0.6, zorder=1)
    roots, colour_index = np.unique(labels[alive], return_inverse=True)
    cmap = plt.get_cmap("tab20")
    ax.scatter(w[alive, 0], w[alive, 1], s=10, c=[cmap(k % 20) for k in colour_index], zorder=2)
    ax.set_aspect("equal")
    ax.set_title(title or f"{alive.sum()} nodes, {len(roots)} clusters", fontsize=9)
    return ax


def action_kind(action) -> str:
    """'left', 'right', 'forward' or 'backward' for an (L, R) wheel command (Fig. 11)."""
    left, right = float(action[0]), float(action[1])
    if abs(left - right) < 0.5 * max(abs(left), abs(right), 1e-6):
        return "forward" if left + right >= 0 else "backward"
    return "left" if right > left else "right"


ACTION_COLOURS = {"left": "tab:red", "right": "tab:green", "forward": "tab:blue", "backward": "0.5"}


def _circle(ids):
    angle = 2 * np.pi * np.arange(len(ids)) / max(len(ids), 1)
    return {int(i): (np.cos(a), np.sin(a)) for i, a in zip(ids, angle)}


def draw_map(the_map, ax, positions=None, title: str | None = None):
    """Fig. 11: the topological map. Nodes are image clusters labelled by id; an edge q -> f
    is coloured by its dominant action: red left turn, green right turn, blue forward.
    `positions` maps cluster id -> (x, y); default: clusters with edges on a circle."""
    cost = np.asarray(the_map.cost)
    action = np.asarray(the_map.action)
    src, dst = np.nonzero(np.isfinite(cost))
    ids = np.unique(np.concatenate([src, dst]))
    pos = _circle(ids)
    if positions:  # given positions; any other cluster goes on an inner circle
        rest = [int(i) for i in ids if int(i) not in positions]
        pos = {**{k: (0.55 * x, 0.55 * y) for k, (x, y) in _circle(rest).items()}, **positions}
    for q, f in zip(src, dst):
        (x0, y0), (x1, y1) = pos[int(q)], pos[int(f)]
        kind = action_kind(action[q, f])
        ax.annotate("", xy=(x1, y1), xytext=(x0, y0),
                    arrowprops=dict(arrowstyle="-|>", color=ACTION_COLOURS[kind], lw=1.2,
                                    shrinkA=9, shrinkB=9, connectionstyle="arc3,rad=0.15"))
    for i in ids:
        x, y = pos[int(i)]
        ax.scatter([x], [y], s=260, c="white", edgecolors="k", zorder=3)
        ax.text(x, y, str(int(i)), ha="center", va="center", fontsize=7, zorder=4)
    for kind, colour in ACTION_COLOURS.items():
        ax.plot([], [], c=colour, label=kind)
    ax.legend(loc="lower right", fontsize=7, frameon=False)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title or f"map: {len(ids)} places, {len(src)} edges", fontsize=9)
    return ax


def draw_associations(table, places, actions, ax, title: str | None = None):
    """Fig. 10: the associations q ∧ a → f. Place clusters sit on a circle, action
    clusters in the middle; each association is drawn q -> a -> f in its action's colour,
    thicker the older it is."""
    place_labels = np.asarray(memory.clusters(places))
    action_labels = np.asarray(memory.clusters(actions))
    protos = np.asarray(memory.prototypes(actions))
    valid = np.asarray(table.valid)
    q = place_labels[np.asarray(table.from_slot)[valid]]
    f = place_labels[np.asarray(table.to_slot)[valid]]
    a = action_labels[np.asarray(table.action_slot)[valid]]
    age = np.asarray(table.age)[valid]
    pos = _circle(np.unique(np.concatenate([q, f])))
    act_ids = np.unique(a)
    act_pos = {int(k): (0.0, 0.5 - i / max(len(act_ids) - 1, 1)) for i, k in enumerate(act_ids)}
    w = np.asarray(actions.weights)
    for qi, ai, fi, g in zip(q, a, f, age):
        colour = ACTION_COLOURS[action_kind(w[protos[ai]])]
        lw = 0.4 + 0.3 * min(g, 8)
        for (x0, y0), (x1, y1) in ((pos[int(qi)], act_pos[int(ai)]), (act_pos[int(ai)], pos[int(fi)])):
            ax.plot([x0, x1], [y0, y1], c=colour, lw=lw, alpha=0.35)
    for i, (x, y) in pos.items():
        ax.scatter([x], [y], s=260, c="white", edgecolors="k", zorder=3)
        ax.text(x, y, str(i), ha="center", va="center", fontsize=7, zorder=4)
    for k, (x, y) in act_pos.items():
        lr = w[protos[k]]
        ax.scatter([x], [y], s=420, marker="s", c="lightyellow", edgecolors="k", zorder=3)
        ax.text(x, y, f"a{k}\n({lr[0]:.2f},{lr[1]:.2f})", ha="center", va="center", fontsize=6, zorder=4)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title or f"{int(valid.sum())} associations", fontsize=9)
    return ax
