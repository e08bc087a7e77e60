"""Experiments 2 and 3 after a guided tour: the repeat navigator's readings of them.

The paper's Experiments 2 and 3 explore by random walk (200 and 150 moves), which reaches
few of the places the tasks start or end at; a navigator that repeats its exploration can
only go where the exploration went. These protocols keep each experiment's arenas, tasks
and goals and explore with Experiment 4's guide instead: one leg from the centre to every
place named by a task, each first turning the robot once around at the centre (32 moves a
leg). The tasks start at a place, so the navigator drives recorded moves backwards
(`repeat.reverse`) and joins legs where their views match (`repeat.links`).
"""

from soiam_jax.protocols.base import Protocol
from soiam_jax.protocols.exp3 import COMMANDS
from soiam_jax.protocols.exp4 import EXP4

GUIDE = {k: v for k, v in EXP4.settings.items() if k.startswith(("explore.", "memory."))}
REPEAT = {"nav.navigator": "repeat", "repeat.reverse": True, "repeat.links": True, "nav.moves": 40}
# Experiment 3's commands start at a place: a start believed at the goal is confirmed first, and
# arrival needs the goal reached as planned (the tour's rules, docs/findings.md).
ARRIVAL = {"repeat.confirm_start": True, "repeat.arrive_tracked": True, "repeat.arrive_entered": True}

EXP3_TOUR = Protocol(
    name="exp3_tour",
    title="Experiment 3's commands after Experiment 4's guided tour",
    section="Sec. 5.5 with Sec. 5.6's exploration",
    settings={**GUIDE, **REPEAT, "world.scene": "exp3_symbols", "nav.goal_by": "word", "nav.word_binding": "visit",
              **ARRIVAL},
    commands=COMMANDS,
    guide_legs={"full": 4, "quick": 4},
)

EXP2_TOUR = Protocol(
    name="exp2_tour",
    title="Experiment 2's two phases, each a guided tour",
    section="Sec. 5.4 with Sec. 5.6's exploration",
    settings={**GUIDE, **REPEAT, "world.scene": "exp2_phase1", "explore.guide_targets": ("one", "two"),
              "eval.tasks": ("one>two", "two>one"), "repeat.links": False, "repeat.home_search": True,
              "repeat.distinctive": True, "repeat.sure_arrival": True,
              "explore.guide_dock": True, "repeat.heading_gate": 0.8, "repeat.confirm_start": True},
    guide_legs={"full": 2, "quick": 2},
    phases=("exp2_phase1", "exp2_phase2"),
    navigate_in="exp2_open",
)
