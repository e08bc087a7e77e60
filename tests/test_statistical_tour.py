"""Statistical tier: the Experiment 1 room after a guided tour (the main job's protocol) and
Experiment 3's commands after Experiment 4's tour. Each outcome is asserted with a one-sided
Fisher exact test on true successes (ground truth, recomputed from the simulator's poses)
against the random walk with an oracle stop run on the same tasks, or between navigators on
the same memories (`experiment.run_navigators`)."""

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


def test_exp3_commands_after_the_tour_reach_their_places():
    """Experiment 3's four commands after Exp 4's guided tour (`exp3_tour`: start at a place,
    goal by word), 8 seeds x 4 commands: the repeat navigator drives its recorded moves
    backwards and across links (measured 62/64 on the first 16 seeds; the paper's navigator
    0/64, the random walk 0/64)."""
    commands = protocols.EXP3_TOUR.config("full")
    (m,) = run_on_same_memories((commands,), sweep.seed_keys(0, np.arange(8)), "exp3_tour, 8 seeds")
    assert greater(m["success"], m["baseline_success"]) < 0.01
    assert m["success"].mean() >= 0.85
