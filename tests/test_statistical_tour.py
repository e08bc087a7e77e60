"""Statistical tier: the Experiment 1 room after a guided tour (the main job's protocol).
Each outcome is asserted with a one-sided Fisher exact test on true successes (ground truth,
recomputed from the simulator's poses) against the random walk with an oracle stop run on
the same tasks, or between navigators on the same memories (`experiment.run_navigators`)."""

import numpy as np
import pytest

from ground_truth import greater, run_on_same_memories
from soiam_jax import protocols, splits, stats, sweep

pytestmark = pytest.mark.statistical


def test_tour_repeat_navigator_beats_the_papers_which_beats_the_random_walk():
    """The main job's protocol (guided training in the Experiment 1 room: a leg to every
    block, then each block by its image from the spawn, facing anywhere), 12 seeds x 4
    blocks, quick settings, with the protocol's wheel slip and start jitter, on the first 12
    seeds of the test split (held out: no setting was chosen on them). The repeat
    navigator's level is pinned: the lower end of its 95 % interval at least 0.6 (measured
    38/48, lower end 0.66, before `repeat.arrive_entered`; 234/256 = 91 % on the main job's
    64 test seeds with the belief over the views, `repeat.belief`, 220/256 before it). This is
    also where the paper's navigator is asserted to beat the random walk in Experiment 1's
    room, its best setting there (guided training, goal by image); under slip its margin
    over the walk is weaker (measured 9/48 against 3/48, the repeat navigator 38/48); the
    random walk runs beside the repeat navigator only."""
    repeat = protocols.TOUR.config("quick")
    paper = repeat.replace({"nav.navigator": "paper", "eval.baseline": False})
    keys = sweep.seed_keys(0, splits.TEST.seed(0) + np.arange(12))
    m_repeat, m_paper = run_on_same_memories((repeat, paper), keys, "tour, 12 test seeds")
    walk = m_repeat["baseline_success"]
    successes = np.asarray(m_repeat["success"]).reshape(-1)
    assert stats.wilson(int(successes.sum()), successes.size)[1] >= 0.6, successes.mean()
    assert greater(m_paper["success"], walk) < 0.1  # under slip 9/48 against 3/48 (p = 0.06); noise-free p < 0.01
    assert greater(m_repeat["success"], m_paper["success"]) < 0.01
    assert greater(m_repeat["success"], walk) < 0.01

