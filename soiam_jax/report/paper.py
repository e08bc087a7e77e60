"""The paper's numbers (Tangruamsub et al., IEICE 2012, Sec. 5) and the reproduction's settings:
which experiments, the spoken commands of Exp 3 (Sec. 5.5), the goal images of Fig. 12, the
exploration lengths and the extra noise of the robustness rows."""

EXPERIMENTS = ("exp1", "exp2", "exp3", "exp4")
COMMANDS = ("ichi kara ni e ite", "san kara yon e ite", "go from one to two", "go from three to four")
PAPER_GOAL_IMAGES = (40, 100)  # Fig. 12: the 40th and the 100th training images as goals
# `experiment.toward_goal` in words, for Exp 4's goal by room name (our reading of Table 2, which counts
# "the times that a robot goes in the correct path")
TOWARD = "at the named box or nearer it than any other place, at least half way"

# Exploration moves per experiment; the rest of Config keeps its defaults (other work tunes them).
SIZES = {
    "full": dict(seeds=32, exp1=150, exp2=150, exp3=200, exp4_legs=4),
    "quick": dict(seeds=3, exp1=100, exp2=60, exp3=60, exp4_legs=4),  # exp1 needs >= 100 moves (train:100)
}
ROBUST_NOISE = (("image noise x4", 4.0, None), ("action noise 0.2", 1.0, 0.2))  # (label, image-noise factor, action noise)

PAPER = {
    "clusters": "11 clusters (40 images x 20 sub-images = 800)",
    "fig12": "reached (one run shown, Fig. 12)",
    "exp2_phase1": "no path (Sec. 5.4)",
    "exp2_phase2": "reached (one run shown, Fig. 14)",
    "exp3": "reached (one run shown, Fig. 17)",
    "exp4": "about 90 % (Table 2, Sec. 5.7)",
    "map_s": "about 16 s to build the map (Sec. 5.7)",
    "path_s": "under 2 min to find a path (Sec. 5.7)",
}
