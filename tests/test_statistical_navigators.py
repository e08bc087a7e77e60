"""Statistical tier: outcomes over many seeds, each asserted with a one-sided Fisher exact
test on true successes (ground truth, recomputed from the simulator's poses), against the
random walk with an oracle stop run on the same tasks, and between navigators run on the
same memories (`experiment.run_navigators`)."""

import jax
import numpy as np
import pytest

from ground_truth import greater, run_on_same_memories
from soiam_jax import protocols, sweep

pytestmark = pytest.mark.statistical


def test_exp4_repeat_navigator_beats_the_papers_which_beats_the_random_walk():
    """Experiment 4 (Sec. 5.6), 32 seeds x 4 rooms. The paper's navigator with the options
    that follow the paper's text (measured 25/128 against the random walk's 12/128); the
    repeat navigator on the same memories (measured 127/128)."""
    paper = protocols.EXP4.config("full")
    repeat = paper.replace({"nav.navigator": "repeat"})
    m_paper, m_repeat = run_on_same_memories((paper, repeat), jax.random.split(jax.random.key(1), 32), "exp4, 32 seeds")
    np.testing.assert_array_equal(m_paper["baseline_success"], m_repeat["baseline_success"])  # the same tasks
    assert greater(m_paper["success"], m_paper["baseline_success"]) < 0.01
    assert greater(m_repeat["success"], m_paper["success"]) < 0.01
    assert greater(m_repeat["success"], m_repeat["baseline_success"]) < 0.01


def test_exp3_commands_after_the_tour_reach_their_places():
    """Experiment 3's four commands after Exp 4's guided tour (`exp3_tour`: start at a place,
    goal by word), 8 seeds x 4 commands: the repeat navigator drives its recorded moves
    backwards and across links (measured 204/256 on 64 seeds; the paper's navigator 0/64 and
    the random walk 4/256)."""
    commands = protocols.EXP3_TOUR.config("full")
    (m,) = run_on_same_memories((commands,), sweep.seed_keys(0, np.arange(8)), "exp3_tour, 8 seeds")
    assert greater(m["success"], m["baseline_success"]) < 0.01
    assert m["success"].mean() >= 0.6


def test_tour_repeat_navigator_beats_the_papers_and_the_random_walk():
    """The main job's protocol (a guided leg to every block of the Exp 1 room, then each
    block by its image from the spawn), 6 seeds x 4 blocks, quick settings (measured on the
    first 8 seeds: 28/32 against the paper's navigator's 9/32 and the random walk's 1/32)."""
    repeat = protocols.TOUR.config("quick")
    paper = repeat.replace({"nav.navigator": "paper"})
    m_repeat, m_paper = run_on_same_memories((repeat, paper), sweep.seed_keys(0, np.arange(6)), "tour, 6 seeds")
    assert greater(m_repeat["success"], m_paper["success"]) < 0.01
    assert greater(m_repeat["success"], m_repeat["baseline_success"]) < 0.01
