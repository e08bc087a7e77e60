"""The navigators and each piece of the repeat navigator, on the same explorations and tasks.

Every variant is a set of `nav` overrides on a protocol's config; all of them navigate the
same memories with the same task keys (`experiment.run_navigators`), so differences are
the navigators'. The random walk with an oracle stop is the paper navigator's baseline of
the same tasks. Rates are pooled over seeds × tasks with Wilson intervals.
"""

from __future__ import annotations

import jax
import numpy as np

from soiam_jax import experiment, stats

VARIANTS = (
    ("paper navigator", {"nav.navigator": "paper"}),
    ("paper navigator, perfect recognition (oracle)", {"nav.navigator": "paper", "nav.perception": "oracle"}),
    ("repeat navigator (all pieces)", {"nav.navigator": "repeat"}),
    ("  without heading correction", {"nav.navigator": "repeat", "nav.correct_heading": False}),
    ("  without shift matching (the paper's window)", {"nav.navigator": "repeat", "nav.max_shift": 0}),
    ("  without smoothing", {"nav.navigator": "repeat", "nav.view_blur": 0.0}),
    ("  without mean removal (lighting-sensitive)", {"nav.navigator": "repeat", "nav.remove_mean": False}),
    ("  without candidates (nearest view only)", {"nav.navigator": "repeat", "nav.candidate_ratio": 1.0}),
    ("  without spots (views turned on the spot as separate places)", {"nav.navigator": "repeat", "nav.spots": False}),
    ("  with loop-closure links", {"nav.navigator": "repeat", "nav.links": True}),
    ("  with links and reverse moves", {"nav.navigator": "repeat", "nav.links": True, "nav.reverse": True}),
    ("repeat navigator, image noise 0.08 while navigating", {"nav.navigator": "repeat", "nav.image_noise": 0.08}),
    ("repeat navigator, brightness +0.15 while navigating", {"nav.navigator": "repeat", "nav.brightness": 0.15}),
)


def configs(base: experiment.Config, variants=VARIANTS) -> tuple:
    return tuple(base.replace(settings) for _, settings in variants)


def run(base: experiment.Config, keys: jax.Array, variants=VARIANTS) -> list[dict]:
    """One row per variant (and the random walk): success, SPL, outcomes, over `keys`."""
    cs = configs(base, variants)
    world = experiment.load_world(base)
    def metrics(k):  # only the metrics leave the program: no episode images kept per variant
        return tuple(out["metrics"] for out in experiment.run_navigators(world, cs, k))

    outs = jax.device_get(jax.jit(jax.vmap(metrics))(keys))
    rows = []
    for (name, settings), m in zip(variants, outs):
        success = np.asarray(m["success"])
        rows.append(dict(variant=name, settings=settings, success=int(success.sum()), runs=int(success.size),
                         interval=stats.wilson(int(success.sum()), int(success.size)),
                         spl=float(np.mean(m["spl"])), moves=float(np.mean(m["moves"])),
                         outcomes=np.bincount(np.asarray(m["outcome"]).ravel(), minlength=5).tolist()))
    base_success = np.asarray(outs[0]["baseline_success"])
    rows.append(dict(variant="random walk, oracle stop", settings={}, success=int(base_success.sum()),
                     runs=int(base_success.size), interval=stats.wilson(int(base_success.sum()), int(base_success.size)),
                     spl=float("nan"), moves=float("nan"), outcomes=[]))
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ["| navigator | true success | 95 % interval | SPL | moves | outcomes (reached / no path / lost / out of moves) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        value, low, high = r["interval"]
        outcomes = " / ".join(str(n) for n in r["outcomes"][1:]) if r["outcomes"] else "—"
        spl = "—" if np.isnan(r["spl"]) else f"{r['spl']:.2f}"
        moves = "—" if np.isnan(r["moves"]) else f"{r['moves']:.1f}"
        lines.append(f"| {r['variant'].strip()}{' (piece off/on)' if r['variant'].startswith('  ') else ''} | "
                     f"{r['success']}/{r['runs']} = {100 * value:.1f} % | [{100 * low:.1f}, {100 * high:.1f}] | "
                     f"{spl} | {moves} | {outcomes} |")
    return "\n".join(lines)
