"""The guided tour: the main job's protocol for the repeat navigator (docs/design.md).

The guide drives one leg from the centre to every place of the arena in turn, each leg
first turning the robot once around at the centre (Experiment 4's exploration, Sec. 5.6,
applied to any arena) and ending when the robot stands at the place facing it (at least
32 moves a leg, fitted to the guide's slowest leg). The wheels slip by a relative 5 %.
Then the robot starts within 5 cm of the spawn site facing anywhere and is sent to each
place, the goal given by the image seen there (the nearest end of a leg, among the views
facing within 0.5 rad of the way the guide left the robot, and no goal where another leg's
end matches it nearly as well: two places that look alike); it keeps
a belief over its views from move to move (`navigators.belief`) and declares arrival only
at a goal view it reached as planned, on the goal's spot entered by a move the plan
expected to end there (or one recorded move early: a drive that slipped), with the belief
on the goal's spot (at any heading there); a doubtful arrival (an image that matches the
goal worse than 0.6 × the map's scale) is first checked from another view of the spot.
The paper's navigator on the same tour takes its best options (Exp 4's).
"""

from soiam_jax.protocols.base import Protocol

TOUR = Protocol(
    name="tour",
    title="Guided tour of every place, then each place by its image",
    section="Sec. 5.3 and 5.6 (a guided reading of Experiment 1)",
    settings={"world.scene": "exp1_blocks", "explore.policy": "guide", "explore.guide_leg_moves": 32, "explore.guide_leg_fit": True, "nav.moves_fit": True,
              "explore.guide_turn_around": True, "explore.guide_spin": 0.2,
              "explore.guide_face_place": True, "memory.windows": 1,
              "memory.train_centre": True, "nav.navigator": "repeat", "nav.moves": 40, "paper.hypotheses": 4,
              "paper.failure_penalty": 10.0, "repeat.arrive_tracked": True, "repeat.arrive_entered": True,
              "repeat.belief": True, "repeat.goal_unique": 1.05, "repeat.goal_facing": 0.5, "repeat.verify_arrival": 0.6,
              "repeat.belief_arrive_spot": True,
              "world.action_noise": 0.05, "eval.spawn_jitter": 0.05},  # wheel slip, and tasks not from the teaching's spot
    quick={"eval.queries_per_place": 2},
    guide_legs={"full": 0, "quick": 0},  # 0: one leg per place of the scene
)
