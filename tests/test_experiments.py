"""Small versions of the paper's experiments, run as CI tests (few seeds, short exploration).

They check what the pipeline must guarantee whatever the learning achieves: every task
ends with a recorded outcome; success is the simulator's ground truth (recomputed here from
the true poses); one compilation serves every seed; the same key gives the same result;
Experiment 2's second phase continues from the first one's memories; Experiment 3's
commands parse and its words name places of the map. Success against the random-walk
baseline is asserted in the two protocols where it is clearly above it (guided training in
the Experiment 1 room, 64 seeds; Experiment 4 with the paper-faithful options, 32 seeds);
elsewhere it is measured in results/REPORT.md and printed here, and the README says why it
is low.
"""


import jax
import jax.numpy as jnp
import numpy as np
import pytest

from soiam_jax import experiment, features, metrics, navigate, protocols, sweep, symbols
from soiam_jax.navigators import perception
from soiam_jax.world import env

TINY = {"explore.moves": 24, "explore.guide_leg_moves": 12, "nav.moves": 6, "eval.queries_per_place": 1}
GUIDED_TINY = {**TINY, "explore.policy": "guide"}


def _check_outcomes_and_ground_truth(world, config, out):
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
        np.testing.assert_array_equal(m["success"][:, t], final <= config.eval.success_radius)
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


@pytest.fixture(scope="module")
def exp4():
    """Experiment 4's setting in the Experiment 1 room: guided training, goals by place."""
    config = experiment.Config().replace(GUIDED_TINY)
    world, fn = experiment.compile_run(config)
    keys = jax.random.split(jax.random.key(0), 3)
    return config, world, fn, keys, fn(keys)


def test_exp4_outcomes_ground_truth_determinism_and_one_compilation(exp4):
    config, world, fn, keys, out = exp4
    m = _check_outcomes_and_ground_truth(world, config, out)
    print("exp4 tiny: success", m["success"].mean(), "baseline", m["baseline_success"].mean(),
          "outcomes", np.bincount(m["outcome"].ravel(), minlength=5))
    again = fn(keys)  # same keys, same results
    for name in ("outcome", "success", "place_nodes", "associations", "map_edges"):
        np.testing.assert_array_equal(np.asarray(again["metrics"][name]), m[name])
    fn(jax.random.split(jax.random.key(1), 3))  # other seeds: no new compilation
    assert fn._cache_size() == 1
    assert (m["place_nodes"] > 0).all() and (m["associations"] > 0).all()


def test_exp2_second_phase_continues_from_the_first():
    config = experiment.Config().replace({**TINY, "eval.tasks": ("one>two",)})
    phase1, phase2, test_world = (experiment.load_world(config, s) for s in ("exp2_phase1", "exp2_phase2", "exp2_open"))

    @jax.jit
    def both(key):
        k1, k2, k3, k4 = jax.random.split(key, 4)
        s1, t1 = experiment.explore(phase1, config, k1, experiment.init_state(config))
        after1 = experiment.evaluate(test_world, config, k3, s1, t1)["metrics"]
        s2, t2 = experiment.explore(phase2, config, k2, s1)
        after2 = experiment.evaluate(test_world, config, k4, s2, t2)["metrics"]
        return s1, s2, t1, t2, after1, after2

    s1, s2, t1, t2, after1, after2 = jax.vmap(both)(jax.random.split(jax.random.key(0), 2))
    # Phase 1 never crosses the red wall at x = 0.2, phase 2 never the blue one at x = -0.2.
    assert (np.asarray(t1.poses)[..., 0] < 0.2).all() and (np.asarray(t2.poses)[..., 0] > -0.2).all()
    # Phase 2 keeps phase 1's nodes and adds its own (no deletion by default).
    alive1, alive2 = np.asarray(s1.places.alive), np.asarray(s2.places.alive)
    assert (alive2 >= alive1).all() and (alive2.sum(-1) > alive1.sum(-1)).all()
    for m in (after1, after2):
        assert set(np.unique(np.asarray(m["outcome"]))) <= {1, 2, 3, 4}
    print("exp2 tiny: path found after phase 1", np.asarray(after1["path_found"]).ravel(),
          "after phase 2", np.asarray(after2["path_found"]).ravel())


def test_exp3_commands_parse_and_words_name_map_places():
    words = ("one", "two", "three", "four", "ichi", "ni", "san", "yon")
    tasks = []
    for command in ("ichi kara ni e ite", "san kara yon e ite", "go from one to two", "go from three to four"):
        start, goal = symbols.parse_command(command, words)
        tasks.append(f"{start}>{goal}")
    assert tasks == ["ichi>ni", "san>yon", "one>two", "three>four"]
    config = experiment.Config().replace({**GUIDED_TINY, "world.scene": "exp3_symbols", "nav.goal_by": "word",
                                          "eval.tasks": tuple(tasks),
                                          "explore.guide_targets": ("one", "two", "three", "four")})
    world, fn = experiment.compile_run(config)
    out = fn(jax.random.split(jax.random.key(0), 2))
    m = _check_outcomes_and_ground_truth(world, config, out)
    names = tuple(world.places)
    goal = np.asarray(m["place_of_goal"])  # [S, P] the place each word names now
    # Every word was bound to views of its block and names a place of the memory now.
    assert (goal[:, [names.index(w) for w in words]] >= 0).all()
    print("exp3 tiny: success", m["success"].mean(), "outcomes", np.bincount(m["outcome"].ravel(), minlength=5))


def _fisher_against_baseline(config, keys, label):
    """Run `config` on `keys`; the one-sided Fisher exact p that its true successes beat
    the random-walk baseline of the same runs."""
    from scipy.stats import fisher_exact

    world, fn = experiment.compile_run(config)
    m = _check_outcomes_and_ground_truth(world, config, fn(keys))
    ours, base, n = int(m["success"].sum()), int(m["baseline_success"].sum()), m["success"].size
    _, p = fisher_exact([[ours, n - ours], [base, n - base]], alternative="greater")
    print(f"{label}: success {ours}/{n}, random walk {base}/{n}, Fisher p = {p:.2g}")
    return p


@pytest.mark.statistical
def test_exp1_guided_navigator_beats_the_random_walk():
    """Success on Exp. 1 well above a random-walk baseline measured in the same test, in
    the best-scoring protocol (guided training of 96 moves, goals by image):
    64 seeds x 4 goals, a one-sided Fisher exact test on the true successes (ground truth)
    against the baseline run by `evaluate` on the same tasks. 64 seeds, because at the
    measured rates (7.6 % against 0.4 %, 128 seeds on one H200, results/features.json)
    32 seeds leave too few successes for the test to be robust to float rounding."""
    config = experiment.Config().replace({"explore.policy": "guide", "explore.moves": 96})
    p = _fisher_against_baseline(config, sweep.seed_keys(0, np.arange(64)), "exp1 guided, 64 seeds")  # compare_features' first 64
    assert p < 0.01


@pytest.mark.statistical
def test_exp4_paper_protocol_beats_the_random_walk():
    """Experiment 4 (Sec. 5.6) with the options that follow the paper's text (each leg turns
    the robot around first, words bound at the boxes, failed fragments distrusted; README):
    start at the centre facing a random way, goal by room name, 32 seeds x 4 rooms, true
    successes against the random walk of the same runs, one-sided Fisher exact test.
    Measured: 32/128 against 10/128, p = 1.5e-4 (the old protocol: 1/128)."""
    config = protocols.EXP4.config("full")
    p = _fisher_against_baseline(config, jax.random.split(jax.random.key(1), 32), "exp4 protocol, 32 seeds")
    assert p < 0.01


def test_wander_walk_is_also_the_baseline_walk():
    """`explore.walk="wander"` explores with the wander and gives the random-walk baseline
    of `evaluate` the same walk: at full speed on arcs, with 40 moves and the oracle stop, it
    reaches the blocks' places 0.3 m from the centre in about a third of the runs (measured
    10/32 here, and 10/32 after 200-move explorations with the Exp 4 options, where the
    uniform walk's baseline reached 1/32). 8 seeds x 4 places; a broken pass-through would give the uniform walk."""
    config = experiment.Config().replace({"explore.walk": "wander", "explore.moves": 8, "nav.moves": 40,
                                          "eval.queries_per_place": 1})
    world, fn = experiment.compile_run(config)
    out = fn(sweep.seed_keys(0, np.arange(8)))
    m = _check_outcomes_and_ground_truth(world, config, out)
    print("wander baseline, 8 seeds x 4 places:", int(m["baseline_success"].sum()), "of", m["baseline_success"].size)
    assert m["baseline_success"].sum() >= 4


def test_toward_goal_on_the_symbols_arena():
    """`toward_goal` against hand-worked points of exp3_symbols: goal "one" at (0.25, 0),
    "camera" at 45° (0.177, 0.177), "ichi" on one's own site; the start at the centre,
    success radius 0.1; and a start 0.06 from the goal, where only a success counts."""
    world = env.load_world("exp3_symbols")
    sites = jnp.asarray([world.places[w][:2] for w in world.places], jnp.float32)
    goal, start = jnp.asarray(world.places["one"][:2]), jnp.zeros(2)
    cases = {(0.20, 0.00): True,    # 0.05 from the goal, nothing nearer (ichi is one's own site)
             (0.10, 0.00): False,   # 0.15 from the goal: not half way
             (0.20, 0.10): False,   # 0.11 from the goal but 0.08 from camera
             (0.20, -0.05): True,   # 0.07 from the goal, rocket 0.13
             (0.30, 0.00): True}    # past the site (a block stands there in the arena)
    for (x, y), want in cases.items():
        got = metrics.toward_goal(jnp.asarray([x, y]), start, goal, sites, 0.1)
        assert bool(got) == want, (x, y)
    near = jnp.asarray([0.19, 0.0])  # a start 0.06 from the goal: half way is 0.03, inside the radius
    assert bool(metrics.toward_goal(jnp.asarray([0.30, 0.05]), near, goal, sites, 0.1))  # 0.07 away: a success
    assert not bool(metrics.toward_goal(jnp.asarray([0.36, 0.0]), near, goal, sites, 0.1))  # 0.11 away
    assert not bool(metrics.toward_goal(jnp.full(2, jnp.nan), start, goal, sites, 0.1))  # no baseline ran


def test_oracle_perception_sees_the_exploration_view_nearest_the_true_pose():
    """`nav.perception="oracle"` (the recognition ablation of Exp 4): before every move the
    navigator's test window is the centre window of the exploration image taken nearest to
    its true pose (metres + ORACLE_YAW_M × |Δyaw|), recomputed here in NumPy from the
    episode's true poses and the trace; the ground-truth metrics hold as with the camera."""
    config = experiment.Config().replace({**GUIDED_TINY, "nav.perception": "oracle"})
    world, fn = experiment.compile_run(config)
    out = fn(jax.random.split(jax.random.key(0), 2))
    m = _check_outcomes_and_ground_truth(world, config, out)
    shots = np.asarray(out["trace"].poses, np.float64)  # [S, N, 3]
    windows = np.asarray(out["trace"].windows)  # [S, N, 576]
    poses = np.asarray(out["episodes"].poses, np.float64)  # [S, T, M + 1, 3]
    seen = np.asarray(jax.vmap(jax.vmap(jax.vmap(features.centre_window)))(out["episodes"].images))
    seen = seen.reshape(seen.shape[:3] + (-1,))
    for s, t, k in np.ndindex(poses.shape[:3]):
        pose = poses[s, t, k]
        cost = (np.linalg.norm(shots[s, :, :2] - pose[:2], axis=-1)
                + perception.ORACLE_YAW_M * np.abs(np.angle(np.exp(1j * (shots[s, :, 2] - pose[2])))))
        shown = np.flatnonzero((windows[s] == seen[s, t, k]).all(-1))  # the shots this view is a copy of
        assert shown.size and cost[shown].min() <= cost.min() + 1e-5, (s, t, k)
    print("oracle tiny: success", m["success"].mean(), "outcomes", np.bincount(m["outcome"].ravel(), minlength=5))
