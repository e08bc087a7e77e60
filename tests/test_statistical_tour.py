"""Statistical tier: the Experiment 1 room after a guided tour (the main job's protocol).
Each outcome is asserted with a one-sided Fisher exact test on true successes (ground truth,
recomputed from the simulator's poses) between navigators on the same memories (`experiment.run_navigators`),
or against a pinned level."""

import numpy as np
import pytest

from ground_truth import greater, run_on_same_memories
from soiam_jax import protocols, splits, stats, sweep

pytestmark = pytest.mark.statistical


def test_tour_repeat_navigator_beats_the_papers():
    """The main job's protocol (guided training in the Experiment 1 room: a leg to every
    block, then each block by its image from the spawn, facing anywhere), 12 seeds x 4
    blocks, quick settings, with the protocol's wheel slip and start jitter, on the first 12
    seeds of the test split (held out: no setting was chosen on them). The repeat
    navigator's level is pinned: the lower end of its 95 % interval at least 0.6 (measured
    38/48, lower end 0.66, before `repeat.arrive_entered`; 234/256 = 91 % on the main job's
    64 test seeds with the belief over the views, `repeat.belief`, 220/256 before it), and
    it beats the paper's navigator on the same memories and tasks (measured 9/48 under
    slip). The random walk does not run here: the repeat navigator's pinned level is far
    above it (13/256 on the main job's test seeds), and the paper's navigator is asserted
    to beat it in Experiment 4's rooms (test_statistical_navigators)."""
    repeat = protocols.TOUR.config("quick").replace({"eval.baseline": False})
    paper = repeat.replace({"nav.navigator": "paper"})
    keys = sweep.seed_keys(0, splits.TEST.seed(0) + np.arange(12))
    m_repeat, m_paper = run_on_same_memories((repeat, paper), keys, "tour, 12 test seeds")
    successes = np.asarray(m_repeat["success"]).reshape(-1)
    assert stats.wilson(int(successes.sum()), successes.size)[1] >= 0.6, successes.mean()
    assert greater(m_repeat["success"], m_paper["success"]) < 0.01
