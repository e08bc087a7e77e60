"""Ground-truth checks shared by the experiment tests: what a run reports against what the
simulator's true poses say."""

import jax
import numpy as np
from scipy.stats import fisher_exact

from soiam_jax import experiment, features, navigate


def check_outcomes_and_ground_truth(world, config, out):
    """Every outcome recorded, and every metric of `out` (a batched run's outputs) recomputed
    from the simulator's true poses: success, the baseline's, toward_goal, start recognition,
    path length, SPL, the exploration's coverage of the goal. Returns the metrics as NumPy."""
    m = jax.tree.map(np.asarray, out["metrics"])
    assert set(np.unique(m["outcome"])) <= {navigate.REACHED, navigate.NO_PATH, navigate.LOST,
                                            navigate.OUT_OF_MOVES}
    poses = np.asarray(out["episodes"].poses)  # [S, T, M + 1, 3]
    pairs = config.tasks_for(world)
    words = tuple(world.places)
    for t, (_, (kind, index)) in enumerate(pairs):
        if kind != "place":
            continue
        goal = np.asarray(world.places[words[index]][:2])
        final = np.linalg.norm(poses[:, t, -1, :2] - goal, axis=-1)
        inside = final <= config.eval.success_radius
        declared = m["outcome"][:, t] == navigate.REACHED
        np.testing.assert_array_equal(m["success"][:, t], inside & declared)  # a success is a declared arrival
        np.testing.assert_array_equal(m["false_arrival"][:, t], declared & ~inside)
        np.testing.assert_array_equal(m["stopped_near"][:, t], inside & ~declared)
        # The exploration's closest approach to the goal site, over every exploration image's true pose.
        closest = np.linalg.norm(np.asarray(out["trace"].poses)[..., :2] - goal, axis=-1).min(-1)
        np.testing.assert_allclose(m["goal_coverage"][:, t], closest, rtol=1e-5, atol=1e-6)
        np.testing.assert_array_equal(m["goal_visited"][:, t], closest <= config.eval.success_radius)
        if config.eval.baseline:  # the baseline's success is its recorded true path's too (it stops at the goal)
            walked = np.linalg.norm(np.asarray(out["episodes"].baseline_poses)[:, t, -1, :2] - goal, axis=-1)
            np.testing.assert_array_equal(m["baseline_success"][:, t], walked <= config.eval.success_radius)
        # Ended on the goal's way (paper Table 2's reading), recomputed here run by run.
        sites = {w: np.asarray(world.places[w][:2]) for w in words}
        others = [xy for xy in sites.values() if np.linalg.norm(xy - goal) >= 1e-3]
        ends = [("toward_goal", poses)]
        if config.eval.baseline:
            ends.append(("baseline_toward_goal", np.asarray(out["episodes"].baseline_poses)))
        for name, path in ends:
            for seed in range(poses.shape[0]):
                end, start = path[seed, t, -1, :2], poses[seed, t, 0, :2]
                d = np.linalg.norm(end - goal)
                want = d <= config.eval.success_radius or (d <= 0.5 * np.linalg.norm(start - goal)
                                                      and all(d < np.linalg.norm(end - xy) for xy in others))
                assert bool(m[name][seed, t]) == want, (name, seed, t, end)
    if config.eval.baseline:  # both robots start from the same state
        np.testing.assert_array_equal(np.asarray(out["episodes"].baseline_poses)[..., 0, :], poses[..., 0, :])
    # Place recognition at the start, recomputed from the trace and the start image (raw features).
    assert out["trace"].encoder is None
    centres, shot = np.asarray(out["trace"].centre), np.asarray(out["trace"].poses)
    for seed in range(poses.shape[0]):
        for t in range(poses.shape[1]):
            x = np.asarray(features.centre_window(out["episodes"].images[seed, t, 0])).reshape(-1)
            n = np.argmin(((centres[seed] - x) ** 2).sum(-1))
            dyaw = abs(np.angle(np.exp(1j * (shot[seed, n, 2] - poses[seed, t, 0, 2]))))
            np.testing.assert_allclose(m["start_heading_error"][seed, t], dyaw, atol=1e-4)
            np.testing.assert_allclose(m["start_position_error"][seed, t],
                                       np.linalg.norm(shot[seed, n, :2] - poses[seed, t, 0, :2]), atol=1e-5)
    moved = np.linalg.norm(np.diff(poses[..., :2], axis=-2), axis=-1).sum(-1)
    np.testing.assert_allclose(m["path_length"], moved, rtol=1e-5, atol=1e-6)
    assert (m["spl"] <= 1 + 1e-6).all() and (m["spl"][~m["success"]] == 0).all()
    return m


def greater(a, b) -> float:
    """One-sided Fisher exact p that success rate a [bool array] exceeds b (same size)."""
    n = a.size
    return fisher_exact([[int(a.sum()), n - int(a.sum())], [int(b.sum()), n - int(b.sum())]],
                        alternative="greater")[1]


def run_on_same_memories(configs, keys, label):
    """Every config on the same explorations; the ground truth checked for each."""
    world = experiment.load_world(configs[0])
    outs = jax.device_get(jax.jit(jax.vmap(lambda k: experiment.run_navigators(world, configs, k)))(keys))
    ms = [check_outcomes_and_ground_truth(world, c, o) for c, o in zip(configs, outs)]
    report(label, configs, ms)
    return ms


def report(label, configs, ms):
    """One line a config: true successes, the walk's, SPL."""
    for c, m in zip(configs, ms):
        walk = f", random walk {int(m['baseline_success'].sum())}" if c.eval.baseline else ""
        print(f"{label}, {c.nav.navigator}: success {int(m['success'].sum())}/{m['success'].size}{walk}, "
              f"SPL {float(m['spl'].mean()):.2f}")


def concatenate(chunks):
    """Chunks of batched outputs (host arrays) joined along the seed axis."""
    return jax.tree.map(lambda *a: np.concatenate(a), *chunks)
