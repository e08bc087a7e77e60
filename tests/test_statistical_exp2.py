"""Statistical tier: Experiment 2's two phases, each a guided tour (`exp2_tour`), navigated
in the open room. After phase 1 the goal "two" was never seen and the start "two" lies off
the map, so no run may believe it arrived; after phases 1 + 2 the repeat navigator joins
the phases at the dock and reaches. Every metric is recomputed from the simulator's poses.
The same runs check that phase 2 continues from phase 1's memories (Sec. 5.4)."""

import jax
import numpy as np
import pytest

from ground_truth import check_outcomes_and_ground_truth, greater
from soiam_jax import experiment, navigate, protocols, sweep

pytestmark = pytest.mark.statistical


def test_exp2_tour_finds_no_path_after_phase_1_and_reaches_after_phase_2():
    """6 seeds x 2 tasks (one -> two, two -> one). Measured on the sweep's seeds 8-39 (held
    out): after phase 1, 63/64 runs end with no path or off the map (1 out of moves, none
    believing it arrived); after phases 1 + 2, 63/64 reach. On these 6 seeds: 10/12 and
    11/12."""
    protocol = protocols.get("exp2_tour")
    config = protocol.config("full")
    phases = tuple(experiment.load_world(config, scene) for scene in protocol.scenes)
    navigated = experiment.load_world(config, protocol.navigate_in)
    keys = sweep.seed_keys(0, np.arange(6))
    outs = jax.device_get(jax.jit(jax.vmap(lambda k: experiment.run_phases(phases, navigated, config, k)))(keys))
    _phase_2_continues_from_phase_1(outs)
    first, both = (check_outcomes_and_ground_truth(navigated, config, out) for out in outs)
    print(f"exp2_tour, 6 seeds: after phase 1 outcomes {np.bincount(first['outcome'].ravel(), minlength=5)}, "
          f"after phases 1 + 2 success {int(both['success'].sum())}/12, random walk {int(both['baseline_success'].sum())}")
    assert not first["success"].any()
    assert not (first["outcome"] == navigate.REACHED).any()  # nobody believes it arrived
    assert np.isin(first["outcome"], [navigate.NO_PATH, navigate.LOST]).sum() >= 10
    assert both["success"].sum() >= 11
    assert greater(both["success"], both["baseline_success"]) < 0.01


def _phase_2_continues_from_phase_1(outs):
    """Phase 1 never crosses the red wall at x = 0.2 and phase 2 never the blue one at
    x = -0.2 (the joined trace's second half is phase 2's); phase 2 keeps every node and every
    association of phase 1 (no deletion by default) and adds its own."""
    first, both = outs
    n = np.asarray(first["trace"].poses).shape[1]
    poses = np.asarray(both["trace"].poses)
    np.testing.assert_array_equal(poses[:, :n], np.asarray(first["trace"].poses))
    assert (poses[:, :n, 0] < 0.2).all() and (poses[:, n:, 0] > -0.2).all() and poses.shape[1] == 2 * n
    s1, s2 = first["state"], both["state"]
    alive1, alive2 = np.asarray(s1.places.alive), np.asarray(s2.places.alive)
    assert (alive2 >= alive1).all() and (alive2.sum(-1) > alive1.sum(-1)).all()
    valid1, valid2 = np.asarray(s1.assoc.valid), np.asarray(s2.assoc.valid)
    assert (valid2 >= valid1).all() and (valid2.sum(-1) > valid1.sum(-1)).all()
