"""Statistical tier: outcomes over many seeds, each asserted with a one-sided Fisher exact
test on true successes (ground truth, recomputed from the simulator's poses), against the
random walk with an oracle stop run on the same tasks, and between navigators run on the
same memories (`experiment.run_navigators`)."""

import jax
import numpy as np
import pytest
from scipy.stats import fisher_exact

from ground_truth import check_outcomes_and_ground_truth
from soiam_jax import experiment, protocols, sweep

pytestmark = pytest.mark.statistical


def _greater(a, b) -> float:
    """One-sided Fisher exact p that success rate a [bool array] exceeds b (same size)."""
    n = a.size
    return fisher_exact([[int(a.sum()), n - int(a.sum())], [int(b.sum()), n - int(b.sum())]],
                        alternative="greater")[1]


def _run(configs, keys, label):
    """Every config on the same explorations; the ground truth checked for each."""
    world = experiment.load_world(configs[0])
    outs = jax.device_get(jax.jit(jax.vmap(lambda k: experiment.run_navigators(world, configs, k)))(keys))
    ms = [check_outcomes_and_ground_truth(world, c, o) for c, o in zip(configs, outs)]
    for c, m in zip(configs, ms):
        print(f"{label}, {c.nav.navigator}: success {int(m['success'].sum())}/{m['success'].size}, "
              f"random walk {int(m['baseline_success'].sum())}, SPL {float(m['spl'].mean()):.2f}")
    return ms


def test_exp1_guided_paper_navigator_beats_the_random_walk():
    """The paper's navigator in its best Exp 1 setting (guided training of 96 moves, goals
    by image), 64 seeds x 4 goals. 64 seeds, because at the measured rates (7.6 % against
    0.4 %, 128 seeds on one H200, results/features.json) 32 seeds leave too few successes
    for the test to be robust to float rounding."""
    config = experiment.Config().replace({"explore.policy": "guide", "explore.moves": 96})
    (m,) = _run((config,), sweep.seed_keys(0, np.arange(64)), "exp1 guided, 64 seeds")
    assert _greater(m["success"], m["baseline_success"]) < 0.01


def test_exp4_repeat_navigator_beats_the_papers_which_beats_the_random_walk():
    """Experiment 4 (Sec. 5.6), 32 seeds x 4 rooms. The paper's navigator with the options
    that follow the paper's text (measured 32/128 against the random walk's 10/128); the
    repeat navigator on the same memories (measured 128/128 on other seeds)."""
    paper = protocols.EXP4.config("full")
    repeat = paper.replace({"nav.navigator": "repeat"})
    m_paper, m_repeat = _run((paper, repeat), jax.random.split(jax.random.key(1), 32), "exp4, 32 seeds")
    assert _greater(m_paper["success"], m_paper["baseline_success"]) < 0.01
    assert _greater(m_repeat["success"], m_paper["success"]) < 0.01
    assert _greater(m_repeat["success"], m_repeat["baseline_success"]) < 0.01


def test_tour_repeat_navigator_beats_the_papers_and_the_random_walk():
    """The main job's protocol (a guided leg to every block of the Exp 1 room, then each
    block by its image from the spawn), 8 seeds x 4 blocks, quick settings."""
    repeat = protocols.TOUR.config("quick")
    paper = repeat.replace({"nav.navigator": "paper"})
    m_repeat, m_paper = _run((repeat, paper), sweep.seed_keys(0, np.arange(8)), "tour, 8 seeds")
    assert _greater(m_repeat["success"], m_paper["success"]) < 0.01
    assert _greater(m_repeat["success"], m_repeat["baseline_success"]) < 0.01
