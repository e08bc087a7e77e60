"""The paper's results (Tangruamsub et al., IEICE 2012, Sec. 5) and the reproduction's settings:
which experiments, the seeds per mode, the extra noise of the robustness rows. The commands of
Exp 3 (Sec. 5.5), the goal images of Fig. 12 and the paper's reference results are the
protocols' (`soiam_jax.protocols`), where each experiment is declared."""

from soiam_jax import protocols
from soiam_jax.protocols.exp1 import PAPER_GOAL_IMAGES  # noqa: F401  (Fig. 12: the 40th and 100th training images)
from soiam_jax.protocols.exp3 import COMMANDS  # noqa: F401

EXPERIMENTS = ("exp1", "exp2", "exp3", "exp4")
# `experiment.toward_goal` in words, for Exp 4's goal by room name (our reading of Table 2, which counts
# "the times that a robot goes in the correct path")
TOWARD = "at the named box or nearer it than any other place, at least half way"

# Seeds per experiment; the explorations' lengths are the protocols' (`Protocol.explore_moves`, `guide_legs`).
SIZES = {"full": dict(seeds=32), "quick": dict(seeds=3)}
ROBUST_NOISE = (("image noise x4", 4.0, None), ("action noise 0.2", 1.0, 0.2))  # (label, image-noise factor, action noise)

# The paper's results in words, keyed as the report uses them ("fig12", "exp4", "map_s", ...).
PAPER = {k: v for name in EXPERIMENTS for k, v in protocols.get(name).paper.items()}
