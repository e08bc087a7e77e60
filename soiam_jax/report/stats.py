"""The numbers of the report, from the batched metrics of `experiment.evaluate`: Wilson
intervals for rates and mean +- Student's t s.e. over seeds for counts (`soiam_jax.stats`), per task
and pooled, outcome counts (`navigate.OUTCOMES`), image-cluster sizes (Sec. 5.3), how far the
exploration reached and where the start view was recognized (Exp 4, Sec. 5.6)."""

from __future__ import annotations

import math


def to_host(tree):
    import jax
    import numpy as np

    return jax.tree.map(np.asarray, tree)


def wilson(successes, trials):
    from soiam_jax import stats

    rate, low, high = stats.wilson(int(successes), int(trials))
    return {"rate": rate, "low": low, "high": high, "k": int(successes), "n": int(trials)}


def mean_ci(values):
    import numpy as np
    from soiam_jax import stats

    mean, low, high = stats.mean_interval(values)
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return {"mean": mean, "low": low, "high": high, "min": float(v.min()) if v.size else math.nan,
            "median": float(np.median(v)) if v.size else math.nan,
            "max": float(v.max()) if v.size else math.nan, "n": int(v.size)}


def outcome_counts(outcome):
    import numpy as np
    from soiam_jax import navigate

    counts = np.bincount(np.asarray(outcome).ravel().astype(int), minlength=len(navigate.OUTCOMES))
    return {name: int(counts[i]) for i, name in enumerate(navigate.OUTCOMES) if i > 0 or counts[i]}


def task_table(metrics, tasks):
    """Per task: success, path found and random-walk success (Wilson), outcome counts."""
    rows = []
    for j, task in enumerate(tasks):
        n = metrics["success"].shape[0]
        rows.append({"task": task,
                     "success": wilson(metrics["success"][:, j].sum(), n),
                     "path_found": wilson(metrics["path_found"][:, j].sum(), n),
                     "baseline_success": wilson(metrics["baseline_success"][:, j].sum(), n),
                     "toward_goal": wilson(metrics["toward_goal"][:, j].sum(), n),
                     "baseline_toward_goal": wilson(metrics["baseline_toward_goal"][:, j].sum(), n),
                     "goal_off_map": int((metrics["goal_cluster"][:, j] < 0).sum()),
                     "reached_at_start": int(((metrics["outcome"][:, j] == 1) & (metrics["moves"][:, j] == 0)).sum()),
                     "reached_at_start_true": int(((metrics["outcome"][:, j] == 1) & (metrics["moves"][:, j] == 0)
                                                   & metrics["success"][:, j]).sum()),
                     "moves": mean_ci(metrics["moves"][:, j]),
                     **({"spl": float(metrics["spl"][:, j].mean())} if "spl" in metrics else {}),
                     "outcomes": outcome_counts(metrics["outcome"][:, j])})
    return rows


def pooled(metrics, columns=None):
    import numpy as np

    cols = slice(None) if columns is None else list(columns)
    s, p, b, w, bw = (np.asarray(metrics[k])[:, cols] for k in ("success", "path_found", "baseline_success",
                                                                "toward_goal", "baseline_toward_goal"))
    return {"success": wilson(s.sum(), s.size), "path_found": wilson(p.sum(), p.size),
            "baseline_success": wilson(b.sum(), b.size), "toward_goal": wilson(w.sum(), w.size),
            "baseline_toward_goal": wilson(bw.sum(), bw.size),
            "outcomes": outcome_counts(np.asarray(metrics["outcome"])[:, cols]),
            **({"spl": float(np.asarray(metrics["spl"])[:, cols].mean())} if "spl" in metrics else {})}


def start_recognition(metrics, tolerance: float = 0.15):
    """Where the exploration image nearest to each start view was taken, against the true
    start heading (`start_heading_error`): within `tolerance` rad, about a quarter turn off,
    about a half turn off, or elsewhere (Wilson rates over seeds × tasks)."""
    import numpy as np

    e = np.asarray(metrics["start_heading_error"], float).ravel()
    n = e.size
    quarter = np.abs(e - np.pi / 2) < tolerance
    half = e > np.pi - tolerance
    right = e < tolerance
    return {"tolerance": tolerance, "right": wilson(right.sum(), n), "quarter_turn": wilson(quarter.sum(), n),
            "half_turn": wilson(half.sum(), n), "other": wilson((~(right | quarter | half)).sum(), n),
            "position_error_m": mean_ci(metrics["start_position_error"])}


def extent(trace_poses):
    """Per seed: the farthest true distance (m) of an exploration image from the first one."""
    import numpy as np

    p = np.asarray(trace_poses)[..., :2]
    return mean_ci(np.linalg.norm(p - p[:, :1], axis=-1).max(axis=1))


def memory_stats(metrics):
    return {k: mean_ci(metrics[k]) for k in ("place_clusters", "place_nodes", "action_clusters", "associations",
                                             "map_edges", "recall_at_1", "map_precision", "map_recall")}


def cluster_sizes(places_batched, trace_centre=None):
    """Per seed: cluster sizes in nodes (and in exploration images, if the centres are given)."""
    import jax
    import numpy as np
    from soiam_jax import memory

    labels = np.asarray(jax.vmap(memory.clusters)(places_batched))
    alive = np.asarray(places_batched.alive)
    out = []
    for s in range(labels.shape[0]):
        ids, sizes = np.unique(labels[s][alive[s]], return_counts=True)
        row = {"clusters": int(ids.size), "nodes": int(alive[s].sum()),
               "singletons": int((sizes == 1).sum()), "largest": int(sizes.max()) if sizes.size else 0,
               "sizes": sorted((int(v) for v in sizes), reverse=True)}
        out.append(row)
    if trace_centre is not None:
        node = np.asarray(jax.vmap(lambda st, x: memory.predict(st, x)[0])(places_batched, trace_centre))
        for s, row in enumerate(out):
            per = np.bincount(labels[s][node[s]][labels[s][node[s]] >= 0])
            per = per[per > 0]
            row["images_per_cluster"] = sorted((int(v) for v in per), reverse=True)
            row["clusters_holding_images"] = int(per.size)
    return out


def size_summary(rows):
    import numpy as np

    return {"clusters": mean_ci([r["clusters"] for r in rows]), "nodes": mean_ci([r["nodes"] for r in rows]),
            "singletons": mean_ci([r["singletons"] for r in rows]),
            "largest_share": mean_ci([r["largest"] / max(r["nodes"], 1) for r in rows]),
            "clusters_holding_images": mean_ci([r.get("clusters_holding_images", np.nan) for r in rows]),
            "largest_image_share": mean_ci([r["images_per_cluster"][0] / max(sum(r["images_per_cluster"]), 1)
                                            if r.get("images_per_cluster") else np.nan for r in rows])}
