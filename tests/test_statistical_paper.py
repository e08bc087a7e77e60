"""Statistical tier: outcomes over many seeds, each asserted with a one-sided Fisher exact
test on true successes (ground truth, recomputed from the simulator's poses), against the
random walk with an oracle stop run on the same tasks."""

import numpy as np
import pytest

from ground_truth import greater, run_on_same_memories
from soiam_jax import experiment, sweep

pytestmark = pytest.mark.statistical


def test_exp1_guided_paper_navigator_beats_the_random_walk():
    """The paper's navigator in its best Exp 1 setting (guided training of 96 moves, goals
    by image), 64 seeds x 4 goals. 64 seeds, because at the measured rates (7.6 % against
    0.4 %, 128 seeds on one H200, results/features.json) 32 seeds leave too few successes
    for the test to be robust to float rounding."""
    config = experiment.Config().replace({"explore.policy": "guide", "explore.moves": 96})
    (m,) = run_on_same_memories((config,), sweep.seed_keys(0, np.arange(64)), "exp1 guided, 64 seeds")
    assert greater(m["success"], m["baseline_success"]) < 0.01
