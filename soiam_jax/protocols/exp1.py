"""Experiment 1 (Sec. 5.3, Fig. 12): random walk in the photo-block room, goals by training image."""

from soiam_jax.protocols.base import Protocol

PAPER_GOAL_IMAGES = (40, 100)  # Fig. 12: the 40th and the 100th training images as goals
TRAIN_GOALS = tuple(f"train:0>train:{k}" for k in PAPER_GOAL_IMAGES)

EXP1 = Protocol(
    name="exp1",
    title="Experiment 1: random walk among photo blocks, goals by image",
    section="Sec. 5.3, Fig. 10-12",
    settings={"world.scene": "exp1_blocks", "explore.policy": "random"},
    explore_moves={"full": 150, "quick": 100},  # train:100 needs at least 100 moves
    # Beyond the paper's Fig. 12 (full runs): from the spawn site to each block, goal by image.
    tasks={"full": TRAIN_GOALS + ("spawn>*",), "quick": TRAIN_GOALS},
    paper={"clusters": "11 clusters (40 images x 20 sub-images = 800)",
           "fig12": "reached (one run shown, Fig. 12)",
           "map_s": "about 16 s to build the map (Sec. 5.7)",
           "path_s": "under 2 min to find a path (Sec. 5.7)"},
)
PAPER_IMAGES = 40  # the paper's cluster count is after 40 images: 39 moves
