"""Small versions of the paper's experiments, run as CI tests (few seeds, short exploration).

They check what the pipeline must guarantee whatever the learning achieves: Experiment 2's
second phase continues from the first one's memories; the wander walk is also the
baseline's walk; Experiment 3's commands parse. The whole pipeline's checks (every task ends
with a recorded outcome, success is the simulator's ground truth, one compilation serves
every seed, Exp 3's words name places of the map, the recognition oracle) run on the
statistical tier's Experiment 4 programs; the same key giving the same result is checked by
test_learned_features and by test_sweep's killed and resumed sweep. Success against the random-walk
baseline is asserted in the statistical tier, in the two protocols where it is clearly above
it (guided training in the Experiment 1 room, the main job's tour, 12 seeds; Experiment 4
with the paper-faithful options, 32 seeds); elsewhere it is measured in results/REPORT.md
and printed here, and the README says why it is low.
"""


import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax import experiment, metrics, navigate, navigators, sweep, symbols
from soiam_jax.navigators.paper import empty_plan
from soiam_jax.world import env

TINY = {"explore.moves": 24, "explore.guide_leg_moves": 12, "nav.moves": 6, "eval.queries_per_place": 1}


COMMANDS = ("ichi kara ni e ite", "san kara yon e ite", "go from one to two", "go from three to four")
WORDS = ("one", "two", "three", "four", "ichi", "ni", "san", "yon")


def _tasks(commands):
    return tuple("{}>{}".format(*symbols.parse_command(c, WORDS)) for c in commands)


def test_exp2_second_phase_continues_from_the_first():
    config = experiment.Config().replace({**TINY, "eval.tasks": ("one>two",)})
    phase1, phase2 = (experiment.load_world(config, s) for s in ("exp2_phase1", "exp2_phase2"))

    @jax.jit
    def both(key):
        k1, k2 = jax.random.split(key)
        s1, t1 = experiment.explore(phase1, config, k1, experiment.init_state(config))
        s2, t2 = experiment.explore(phase2, config, k2, s1)
        return s1, s2, t1, t2

    s1, s2, t1, t2 = jax.vmap(both)(jax.random.split(jax.random.key(0), 2))
    # Phase 1 never crosses the red wall at x = 0.2, phase 2 never the blue one at x = -0.2.
    assert (np.asarray(t1.poses)[..., 0] < 0.2).all() and (np.asarray(t2.poses)[..., 0] > -0.2).all()
    # The default exploration is the uniform random walk, not the wander (test_policies).
    actions = np.asarray(t1.actions)
    assert config.explore.walk == "uniform" and (actions.max(-1) < 0.999).any() and actions.mean() < 0.5
    # Phase 2 keeps phase 1's nodes and adds its own (no deletion by default).
    alive1, alive2 = np.asarray(s1.places.alive), np.asarray(s2.places.alive)
    assert (alive2 >= alive1).all() and (alive2.sum(-1) > alive1.sum(-1)).all()
    # Its associations too: every association of phase 1 is still there.
    valid1, valid2 = np.asarray(s1.assoc.valid), np.asarray(s2.assoc.valid)
    assert (valid2 >= valid1).all() and (valid2.sum(-1) > valid1.sum(-1)).all()


def test_exp3_commands_parse_into_tasks():
    """Experiment 3's commands, Japanese and English, parse into start>goal tasks over the
    scene's words (their runs: the statistical tier, on Exp 4's tour)."""
    assert _tasks(COMMANDS) == ("ichi>ni", "san>yon", "one>two", "three>four")


class _StandStill:
    """A navigator that never moves: `navigate.run` then steps only the baseline beside it."""

    max_moves = 40

    def init(self, key):
        return ()

    def decide(self, carry, image):
        del image
        return carry, navigators.Decision(action=jnp.zeros(2), go=jnp.bool_(False), believed=jnp.int32(-1),
                                          expected=jnp.int32(-1))

    def summary(self, carry):
        return dict(outcome=jnp.int32(navigate.OUT_OF_MOVES), moves=jnp.int32(0), replans=jnp.int32(0),
                    first_plan=empty_plan(4, 2))


def test_wander_walk_is_also_the_baseline_walk():
    """`explore.walk="wander"` gives the random-walk baseline of every task
    (`experiment.baseline_for`, what `evaluate` runs) the same walk: at full speed on arcs,
    with 40 moves and the oracle stop, it reaches the blocks' places 0.3 m from the centre in
    about a third of the runs (measured 7/32 here, 2/32 with the uniform walk;
    10/32 through `evaluate` after 200-move explorations with the Exp 4 options). 8 seeds x 4
    places from the spawn facing anywhere, in `navigate.run` beside a robot that stands
    still; a broken pass-through would give the uniform walk."""
    config = experiment.Config().replace({"explore.walk": "wander", "nav.moves": 40})
    world = experiment.load_world(config)
    targets = jnp.asarray([world.places[w][:2] for w in world.places], jnp.float32)
    assert experiment.baseline_for(world, config, targets[0]).walk == "wander"

    @jax.jit
    def walk(key):
        def one(target, k):
            baseline = experiment.baseline_for(world, config, target)
            return navigate.run(world, _StandStill(), env.reset(world, k), k, baseline=baseline)
        return jax.vmap(one)(targets, jax.random.split(key, len(targets)))

    episodes = jax.vmap(walk)(sweep.seed_keys(0, np.arange(8)))
    success = np.asarray(episodes.baseline_success)
    walked = np.linalg.norm(np.asarray(episodes.baseline_poses)[..., -1, :2] - np.asarray(targets), axis=-1)
    np.testing.assert_array_equal(success, walked <= config.eval.success_radius)  # the oracle stop, from true poses
    print("wander baseline, 8 seeds x 4 places:", int(success.sum()), "of", success.size)
    assert success.sum() >= 4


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
