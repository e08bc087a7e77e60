"""Small versions of the paper's experiments, run as CI tests (few seeds, short exploration).

They check what the pipeline must guarantee whatever the learning achieves: the wander walk
is also the baseline's walk; Experiment 3's commands parse. (That Experiment 2's second phase
continues from the first one's memories is checked on the statistical tier's `exp2_tour`
runs.) The whole pipeline's checks (every task ends
with a recorded outcome, success is the simulator's ground truth, one compilation serves
every seed, Exp 3's words name places of the map) run on the statistical tier's Experiment 4
programs, the recognition oracle in this file's wander program; the same key giving the same result is checked by
test_learned_features and by test_sweep's killed and resumed sweep. Success against the random-walk
baseline is asserted in the statistical tier, in the two protocols where it is clearly above
it (guided training in the Experiment 1 room, the main job's tour, 12 seeds; Experiment 4
with the paper-faithful options, 32 seeds); elsewhere it is measured in results/REPORT.md
and printed here, and the README says why it is low.
"""


import functools

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax import experiment, metrics, navigate, navigators, sweep, symbols
from soiam_jax.navigators import perception
from soiam_jax.navigators.paper import empty_plan
from soiam_jax.world import env



COMMANDS = ("ichi kara ni e ite", "san kara yon e ite", "go from one to two", "go from three to four")
WORDS = ("one", "two", "three", "four", "ichi", "ni", "san", "yon")


def _tasks(commands):
    return tuple("{}>{}".format(*symbols.parse_command(c, WORDS)) for c in commands)


def test_exp3_commands_parse_into_tasks():
    """Experiment 3's commands, Japanese and English, parse into start>goal tasks over the
    scene's words (their runs: the statistical tier, on Exp 4's tour)."""
    assert _tasks(COMMANDS) == ("ichi>ni", "san>yon", "one>two", "three>four")


class _Drive:
    """A navigator that drives one arc forever and records nothing: `navigate.run` steps the
    baseline beside it, and its episode keeps the views it was shown."""

    max_moves = 40

    def init(self, key):
        return ()

    def decide(self, carry, image):
        del image
        return carry, navigators.Decision(action=jnp.asarray([0.45, 0.3]), go=jnp.bool_(True),
                                          believed=jnp.int32(-1), expected=jnp.int32(-1))

    def summary(self, carry):
        return dict(outcome=jnp.int32(navigate.OUT_OF_MOVES), moves=jnp.int32(0), replans=jnp.int32(0),
                    first_plan=empty_plan(4, 2))


def test_wander_walk_is_also_the_baseline_walk_and_the_oracle_shows_the_nearest_shot():
    """`explore.walk="wander"` gives the random-walk baseline of every task
    (`experiment.baseline_for`, what `evaluate` runs) the same walk: at full speed on arcs,
    with 40 moves and the oracle stop, it reaches the blocks' places 0.3 m from the centre in
    about a third of the runs (measured 7/32 here, 2/32 with the uniform walk;
    10/32 through `evaluate` after 200-move explorations with the Exp 4 options). 8 seeds x 4
    places from the spawn facing anywhere, in `navigate.run` beside a robot that drives an
    arc; a broken pass-through would give the uniform walk.

    The driving robot sees through `perception.oracle_view` (`nav.perception="oracle"`, the
    recognition ablation) over 48 made-up shots: before every move its centre window is the
    window of the shot nearest its true pose (metres + ORACLE_YAW_M × |Δyaw|), recomputed
    here in NumPy, and the rest of the image is the camera's."""
    config = experiment.Config().replace({"explore.walk": "wander", "nav.moves": 40})
    world = experiment.load_world(config)
    targets = jnp.asarray([world.places[w][:2] for w in world.places], jnp.float32)
    assert experiment.baseline_for(world, config, targets[0]).walk == "wander"
    rng = np.random.default_rng(0)
    shots = np.concatenate([rng.uniform(-0.35, 0.35, (48, 2)), rng.uniform(-np.pi, np.pi, (48, 1))], 1)
    windows = rng.uniform(0, 1, (48, 24 * 24)).astype(np.float32)
    oracle = functools.partial(perception.oracle_view, shot_poses=jnp.asarray(shots, jnp.float32),
                               shot_windows=jnp.asarray(windows))

    @jax.jit
    def walk(key):
        def one(target, k):
            baseline = experiment.baseline_for(world, config, target)
            return navigate.run(world, _Drive(), env.reset(world, k), k, baseline=baseline, perceive=oracle)
        return jax.vmap(one)(targets, jax.random.split(key, len(targets)))

    episodes = jax.vmap(walk)(sweep.seed_keys(0, np.arange(8)))
    success = np.asarray(episodes.baseline_success)
    walked = np.linalg.norm(np.asarray(episodes.baseline_poses)[..., -1, :2] - np.asarray(targets), axis=-1)
    np.testing.assert_array_equal(success, walked <= config.eval.success_radius)  # the oracle stop, from true poses
    print("wander baseline, 8 seeds x 4 places:", int(success.sum()), "of", success.size)
    assert success.sum() >= 4

    poses = np.asarray(episodes.poses, np.float64).reshape(-1, 3)  # every pose the driving robot saw from
    seen = np.asarray(episodes.images).reshape(len(poses), 40, 40)
    cost = (np.linalg.norm(shots[None, :, :2] - poses[:, None, :2], axis=-1)
            + perception.ORACLE_YAW_M * np.abs(np.angle(np.exp(1j * (shots[None, :, 2] - poses[:, None, 2])))))
    np.testing.assert_array_equal(seen[:, 8:32, 8:32].reshape(len(poses), -1), windows[cost.argmin(1)])
    assert np.ptp(poses[:, :2], axis=0).min() > 0.05  # it drove: the shots shown changed
    assert len(np.unique(cost.argmin(1))) > 3
    assert seen[:, :8].std() > 0.01  # outside the window: the camera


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


def test_success_needs_a_declared_arrival_inside_the_radius():
    """Declared and inside: a success; inside without declaring: stopped near; declared
    outside: a false arrival. SPL counts successes alone."""
    goal = jnp.asarray([0.5, 0.0])
    ends = {"inside": jnp.asarray([0.45, 0.0]), "outside": jnp.asarray([0.2, 0.0])}
    for end, last in ends.items():
        poses = jnp.asarray([[0.0, 0.0, 0.0], [last[0], last[1], 0.0]])
        for declared in (True, False):
            got = {k: bool(v) for k, v in metrics.arrival_scores(jnp.bool_(declared), poses, goal, 0.1).items()}
            want = dict(success=declared and end == "inside", stopped_near=not declared and end == "inside",
                        false_arrival=declared and end == "outside")
            assert got == want, (end, declared)
            success, spl, _ = metrics.path_scores(poses, goal, 0.1, jnp.bool_(declared))
            assert bool(success) == want["success"] and (float(spl) > 0) == want["success"]
