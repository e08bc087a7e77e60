"""Fig. 10 and 11 without a simulator: learn the two-phase ring world of Experiment 2's
logic (soiam_jax.toydata), then draw the associations and the map, with the planned path.
    python scripts/draw_map.py [--out docs]
"""

import argparse
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

import soiam_jax as sj
from soiam_jax import graph, learner
from soiam_jax.localize import localize
from soiam_jax.plot import draw_associations, draw_map
from soiam_jax.toydata import ring_places, ring_walk


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="docs", help="folder for assoc_graph.png and map.png")
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(0)
    protos = ring_places()
    params = learner.LearnerParams(places=sj.Params.soinn())
    state = learner.init(protos.shape[1], 2, place_capacity=512, action_capacity=32, assoc_capacity=512)
    learn = jax.jit(learner.observe_trajectory)
    for arc in ([0, 1, 2, 3, 4, 5, 6], [6, 7, 8, 9, 10, 11, 0]):  # phase 1, phase 2
        state, _ = learn(params, state, *map(jnp.asarray, ring_walk(rng, protos, arc, 400)))
    the_map = learner.build_map(params, state)
    cluster = [int(localize(state.places, jnp.asarray(p, jnp.float32))[0]) for p in protos]
    angle = 2 * np.pi * np.arange(len(protos)) / len(protos)
    positions = {c: (np.cos(a), np.sin(a)) for c, a in zip(cluster, angle)}  # true layout

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(5, 5))
    draw_associations(state.assoc, state.places, state.actions, ax,
                      title=f"associations q ∧ a → f ({int(state.assoc.valid.sum())}; cf. Fig. 10)")
    fig.savefig(out / "assoc_graph.png", dpi=120, bbox_inches="tight")
    fig, ax = plt.subplots(figsize=(5, 5))
    draw_map(the_map, ax, positions, title="map of the ring world after two phases (cf. Fig. 11)")
    plan = graph.plan(the_map, cluster[2], cluster[9])
    path = np.asarray(plan.nodes)[: int(plan.num_nodes)]
    ax.plot([positions[int(c)][0] for c in path], [positions[int(c)][1] for c in path], c="orange", lw=6,
            alpha=0.35, zorder=0, label="plan 2 → 9")
    ax.legend(loc="lower right", fontsize=7, frameon=False)
    fig.savefig(out / "map.png", dpi=120, bbox_inches="tight")
    print(f"plan from place 2 to place 9: clusters {path.tolist()}, actions "
          f"{np.round(np.asarray(plan.actions)[: len(path) - 1], 2).tolist()}")
    print(f"wrote {out / 'assoc_graph.png'} and {out / 'map.png'}")


if __name__ == "__main__":
    main()
