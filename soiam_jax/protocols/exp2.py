"""Experiment 2 (Sec. 5.4, Fig. 13-14): incremental learning across two phases of one room.

Phase 1 explores the room with a red wall, phase 2 continues from phase 1's memories with a
blue one; the task one -> two is navigated in the open room after each phase (expected: no
path after phase 1, reached after phase 2).
"""

from soiam_jax.protocols.base import Protocol

EXP2 = Protocol(
    name="exp2",
    title="Experiment 2: a second phase of learning opens the way",
    section="Sec. 5.4, Fig. 13-14",
    settings={"world.scene": "exp2_phase1", "explore.policy": "random", "eval.tasks": ("one>two", "two>one")},
    explore_moves={"full": 150, "quick": 60},  # per phase
    phases=("exp2_phase1", "exp2_phase2"),
    navigate_in="exp2_open",
    paper={"exp2_phase1": "no path (Sec. 5.4)", "exp2_phase2": "reached (one run shown, Fig. 14)"},
)
