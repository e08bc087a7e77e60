"""Experiment 3 (Sec. 5.5, Fig. 15-17): goals by word, from spoken commands."""

from soiam_jax.protocols.base import Protocol

COMMANDS = ("ichi kara ni e ite", "san kara yon e ite", "go from one to two", "go from three to four")

EXP3 = Protocol(
    name="exp3",
    title="Experiment 3: commands name the start and the goal",
    section="Sec. 5.5, Fig. 15-17",
    settings={"world.scene": "exp3_symbols", "explore.policy": "random", "nav.goal_by": "word"},
    explore_moves={"full": 200, "quick": 60},
    commands=COMMANDS,
    paper={"exp3": "reached (one run shown, Fig. 17)"},
)
