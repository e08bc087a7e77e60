"""Statistical tier: Experiment 4. Outcomes over many seeds, each asserted with a one-sided
Fisher exact test on true successes (ground truth, recomputed from the simulator's poses),
against the random walk with an oracle stop run on the same tasks, and between navigators
run on the same memories (`experiment.run_navigators`)."""

import jax
import pytest

from ground_truth import greater, run_on_same_memories
from soiam_jax import protocols

pytestmark = pytest.mark.statistical


def test_exp4_repeat_navigator_beats_the_papers_which_beats_the_random_walk():
    """Experiment 4 (Sec. 5.6), 32 seeds x 4 rooms. The paper's navigator with the options
    that follow the paper's text (measured 25/128 on the seeds of results/ABLATION.md against
    the random walk's 12/128); the repeat navigator on the same memories and tasks (measured
    127/128). The random walk runs beside the paper's navigator only: it does not depend on
    the navigator."""
    paper = protocols.EXP4.config("full")
    repeat = paper.replace({"nav.navigator": "repeat", "eval.baseline": False})
    m_paper, m_repeat = run_on_same_memories((paper, repeat), jax.random.split(jax.random.key(1), 32), "exp4, 32 seeds")
    walk = m_paper["baseline_success"]
    assert greater(m_paper["success"], walk) < 0.01
    assert greater(m_repeat["success"], m_paper["success"]) < 0.01
    assert greater(m_repeat["success"], walk) < 0.01
