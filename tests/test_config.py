"""The nested configuration and the protocols: validation, overrides, legacy files, the
experiments as data. No simulation."""

import dataclasses
import json

import pytest

from soiam_jax import checkpoint, protocols
from soiam_jax.config import GROUPS, LEGACY_NAMES, Config


def test_dotted_overrides_are_typed_and_validated_per_group():
    config = Config().with_overrides(["nav.sigma=2", "explore.policy=guide", "eval.tasks=spawn>one, one>two",
                                      "eval.baseline=false", "memory.windows=5"])
    assert config.nav.sigma == 2.0 and isinstance(config.nav.sigma, float)
    assert config.explore.policy == "guide" and config.eval.tasks == ("spawn>one", "one>two")
    assert config.eval.baseline is False and config.memory.windows == 5
    assert Config() == Config() and hash(Config()) == hash(Config())  # static: closed over by jit
    for bad, message in ((["sigma=2"], "did you mean nav.sigma"), (["nav.sigma"], "expected group.field=value"),
                         (["nav.colour=1"], "nav has no field .colour."), (["colour.red=1"], "no config group .colour."), (["nav.moves=two"], "needs a int"),
                         (["nav.sigma=inf"], "not finite"), (["eval.baseline=maybe"], "true or false"),
                         (["nav.goal_by=smell"], "nav.goal_by must be one of image, word"),
                         (["nav.moves=0"], "nav.moves must be at least 1"),
                         (["repeat.goal_ratio=0.9"], "repeat.goal_ratio must be at least 1"),
                         (["explore.policy=guide", "explore.moves=3"], "at least guide_leg_moves"),
                         (["world.image_noise=-1"], "world.image_noise must be finite and >= 0")):
        with pytest.raises(ValueError, match=message):
            Config().with_overrides(bad)


def test_every_field_has_one_legacy_name_and_round_trips_through_json():
    dotted = {f"{g}.{f.name}" for g, kind in GROUPS.items() for f in dataclasses.fields(kind)}
    new = {"nav.navigator", "explore.guide_face_place", "explore.guide_dock", "explore.guide_leg_fit",
           "nav.moves_fit", "eval.spawn_jitter", "repeat.goal_sweep", "repeat.arrive_entered",
           "repeat.approach", "repeat.approach_drives", "repeat.goal_stops", "repeat.goal_spot", "repeat.goal_named",
           "repeat.goal_unique", "repeat.join_starts", "repeat.goal_facing", "repeat.verify_arrival", "repeat.verify_once"}  # fields no earlier version had under another name
    new |= {f"repeat.{f.name}" for f in dataclasses.fields(GROUPS["repeat"]) if f.name.startswith("belief")}
    assert set(LEGACY_NAMES.values()) == dotted - new  # every field an earlier version wrote maps to one field
    config = protocols.EXP4.config("quick", ["nav.sigma=2.5"])
    assert Config.from_dict(json.loads(json.dumps(dataclasses.asdict(config)))) == config


def test_fields_moved_to_a_navigators_group_keep_their_old_names():
    """The navigators' settings lived in `nav`: their old dotted names (commands in
    docs/findings.md, saved runs' config.json) still land in `paper` and `repeat`."""
    by_set = Config().with_overrides(["nav.max_shift=3", "nav.repeat_penalty=1.5", "nav.hypotheses=4",
                                      "nav.failure_penalty=10", "nav.arrive_tracked=true"])
    assert (by_set.repeat.max_shift, by_set.repeat.failure_penalty, by_set.repeat.arrive_tracked) == (3, 1.5, True)
    assert (by_set.paper.hypotheses, by_set.paper.failure_penalty) == (4, 10.0)
    assert by_set == Config().with_overrides(["repeat.max_shift=3", "repeat.failure_penalty=1.5", "paper.hypotheses=4",
                                              "paper.failure_penalty=10", "repeat.arrive_tracked=true"])
    nested = Config.from_dict({"nav": {"max_shift": 3, "sigma": 2.0, "repeat_penalty": 1.5, "hypotheses": 4}})
    assert (nested.repeat.max_shift, nested.repeat.failure_penalty, nested.paper.hypotheses, nested.nav.sigma) == (
        3, 1.5, 4, 2.0)
    assert Config.from_dict({"hypotheses": 4, "failure_penalty": 10.0}).paper == by_set.paper  # the flat form
    assert protocols.TOUR.config("full", ["nav.max_shift=3"]).repeat.max_shift == 3
    with pytest.raises(ValueError, match="repeat.max_shift must be in 0..8"):
        Config().with_overrides(["nav.max_shift=9"])


def test_a_run_written_by_the_previous_version_still_loads(tmp_path):
    """config.json of the flat form (every field at the top level) reads into the nested form;
    an unknown field is a clear CheckpointError."""
    flat = {"scene": "exp3_symbols", "explore_moves": 128, "policy": "guide", "guide_targets": ["one", "two"],
            "nav_moves": 40, "sigma": 3.0, "tasks": ["spawn>one"], "nav_image_noise": -1.0, "place_capacity": 16}
    (tmp_path / "config.json").write_text(json.dumps({"format": checkpoint.FORMAT, "config": flat, "extra": {}}))
    config = checkpoint.read_config(tmp_path)
    assert config.world.scene == "exp3_symbols" and config.explore.moves == 128 and config.nav.moves == 40
    assert config.explore.guide_targets == ("one", "two") and config.memory.place_capacity == 16
    (tmp_path / "config.json").write_text(json.dumps({"format": checkpoint.FORMAT, "config": {"warp": 9},
                                                      "extra": {}}))
    with pytest.raises(checkpoint.CheckpointError, match="unknown config fields.*another version"):
        checkpoint.read_config(tmp_path)


def test_protocols_declare_the_papers_experiments():
    exp1 = protocols.EXP1.config("full")
    assert exp1.world.scene == "exp1_blocks" and exp1.explore.moves == 150
    assert exp1.eval.tasks == ("train:0>train:40", "train:0>train:100", "spawn>camera", "spawn>coffee",
                               "spawn>chelsea", "spawn>rocket")  # the goal '*': every place of the scene
    assert protocols.EXP1.config("quick").eval.tasks == ("train:0>train:40", "train:0>train:100")
    assert protocols.EXP2.scenes == ("exp2_phase1", "exp2_phase2") and protocols.EXP2.navigate_in == "exp2_open"
    assert protocols.EXP3.config("quick").eval.tasks == ("ichi>ni", "san>yon", "one>two", "three>four")
    exp4 = protocols.EXP4.config("full")
    assert (exp4.explore.moves, exp4.explore.guide_leg_moves, exp4.nav.goal_by) == (128, 32, "word")
    # Guided protocols count legs: a shorter leg keeps four legs, an explicit move count wins.
    assert protocols.EXP4.config("full", ["explore.guide_leg_moves=16"]).explore.moves == 64
    assert protocols.EXP4.config("full", ["explore.moves=96"]).explore.moves == 96
    oracle = protocols.get("exp4_oracle").config("full")
    assert oracle.nav.perception == "oracle" and oracle.replace({"nav.perception": "camera"}) == exp4
    with pytest.raises(ValueError, match="unknown protocol 'exp9'; protocols: tour, exp1, exp2"):
        protocols.get("exp9")
    with pytest.raises(ValueError, match="unknown config field 'nav.speed'"):
        protocols.Protocol(name="x", title="x", section="x", settings={"nav.speed": 2})


def test_joined_starts_need_the_guides_legs_and_their_spots_and_no_dock():
    """The legs' start spins are joined only where a guide began every leg at one place
    facing anywhere; a dock already joins them in its own frame."""
    tour = protocols.get("tour").config("full")
    assert tour.replace({"repeat.join_starts": True}).repeat.join_starts
    for bad in ({"explore.policy": "random"}, {"repeat.spots": False}, {"explore.guide_dock": True}):
        with pytest.raises(ValueError, match="repeat.join_starts"):
            tour.replace({"repeat.join_starts": True, **bad})


def test_the_heading_gate_needs_a_docked_exploration():
    """Dead-reckoned headings compare views of different legs only when every leg began at
    one dock: without it the config is refused, with it (exp2_tour) it is taken."""
    with pytest.raises(ValueError, match="repeat.heading_gate needs legs that share one frame"):
        Config().replace({"repeat.heading_gate": 0.8})
    config = protocols.get("exp2_tour").config("full")
    assert config.explore.guide_dock and config.repeat.heading_gate == 0.8 and config.repeat.confirm_start
    with pytest.raises(ValueError, match="explore.guide_dock=True"):
        config.replace({"explore.guide_dock": False})
