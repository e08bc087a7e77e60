"""Experiment 4 (Sec. 5.6, Table 2): a guided tour of four rooms, then each room by its name.

The guide runs one leg per numbered box, each first turning the robot once around at the
centre; words are bound to the images taken at the boxes; the robot then starts at the
centre facing anywhere and is sent to each room by name. The options beyond the paper's
rule that this reading uses (several hypotheses, a cost on failed fragments) are listed in
`settings`; docs/findings.md has their measurements.
"""

from soiam_jax.protocols.base import Protocol

ROOMS = ("one", "two", "three", "four")

EXP4 = Protocol(
    name="exp4",
    title="Experiment 4: rooms by name after a guided tour",
    section="Sec. 5.6, Table 2",
    settings={"world.scene": "exp3_symbols", "explore.policy": "guide", "explore.guide_targets": ROOMS,
              "explore.guide_leg_moves": 32, "explore.guide_turn_around": True, "explore.guide_spin": 0.2,
              "explore.moves": 128, "memory.windows": 1, "memory.train_centre": True,
              "nav.goal_by": "word", "nav.word_binding": "visit", "paper.hypotheses": 4, "nav.moves": 40,
              "paper.failure_penalty": 10.0, "eval.tasks": tuple(f"spawn>{r}" for r in ROOMS)},
    guide_legs={"full": 4, "quick": 4},
    paper={"exp4": "about 90 % (Table 2, Sec. 5.7)"},
)

# The recognition ablation: the same memories, navigated with perfect place recognition.
EXP4_ORACLE = Protocol(
    name="exp4_oracle",
    title="Experiment 4 with perfect place recognition (an ablation)",
    section="Sec. 5.6 (not in the paper)",
    settings={**EXP4.settings, "nav.perception": "oracle"},
    guide_legs=EXP4.guide_legs,
    paper={},
)
