"""Statistical tier: the Experiment 1 room after a guided tour (the main job's protocol).
Each outcome is asserted with a one-sided Fisher exact test on true successes (ground truth,
recomputed from the simulator's poses) against the random walk with an oracle stop run on
the same tasks, or between navigators on the same memories (`experiment.run_navigators`)."""

import numpy as np
import pytest

from ground_truth import greater, run_on_same_memories
from soiam_jax import protocols, sweep

pytestmark = pytest.mark.statistical


def test_tour_repeat_navigator_beats_the_papers_which_beats_the_random_walk():
    """The main job's protocol (guided training in the Experiment 1 room: a leg to every
    block, then each block by its image from the spawn, facing anywhere), 12 seeds x 4
    blocks, quick settings. This is also where the paper's navigator is asserted to beat the
    random walk in Experiment 1's room, its best setting there (guided training, goal by
    image). Measured on the first 16 seeds: the repeat navigator 61/64, the paper's
    navigator 16/64, the random walk 1/64; the random walk runs beside the repeat navigator
    only."""
    repeat = protocols.TOUR.config("quick")
    paper = repeat.replace({"nav.navigator": "paper", "eval.baseline": False})
    m_repeat, m_paper = run_on_same_memories((repeat, paper), sweep.seed_keys(0, np.arange(12)), "tour, 12 seeds")
    walk = m_repeat["baseline_success"]
    assert greater(m_paper["success"], walk) < 0.01
    assert greater(m_repeat["success"], m_paper["success"]) < 0.01
    assert greater(m_repeat["success"], walk) < 0.01

