"""scripts/reproduce.py's configurations: its own settings, then the user's --set, which wins
(no compilation here; the experiments themselves are tested in test_experiments.py)."""

import importlib.util
import pathlib

import pytest

from soiam_jax import experiment

SCRIPT = pathlib.Path(__file__).resolve().parent.parent / "scripts" / "reproduce.py"


@pytest.fixture(scope="module")
def reproduce():
    spec = importlib.util.spec_from_file_location("reproduce_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_script_settings_and_the_exp4_protocol(reproduce):
    sizes = reproduce.SIZES["full"]
    configs, worlds = reproduce.build_configs(reproduce.EXPERIMENTS, sizes, quick=False)
    assert configs["exp1"].explore_moves == sizes["exp1"] and configs["exp1_40"].explore_moves == 39
    assert configs["exp2"].explore_moves == sizes["exp2"] and configs["exp3"].explore_moves == sizes["exp3"]
    assert configs["exp3"].tasks == ("ichi>ni", "san>yon", "one>two", "three>four")
    c4 = configs["exp4"]
    for field, value in experiment.EXP4_PROTOCOL.items():
        assert getattr(c4, field) == value, field
    assert set(worlds) == {"exp1", "exp2_phase1", "exp2_phase2", "exp2_open", "exp3", "exp4"}


def test_set_explore_moves_reaches_every_experiment(reproduce):
    """`--set explore_moves=N` used to be overwritten for Exp 4 by the script's own legs."""
    configs, _ = reproduce.build_configs(("exp1", "exp4"), reproduce.SIZES["quick"], quick=True,
                                         overrides=["explore_moves=160"])
    assert configs["exp1"].explore_moves == 160
    assert configs["exp4"].explore_moves == 160
    assert configs["exp4"].num_images == (160 // 32) * 33  # 5 legs of 32 moves


def test_guide_leg_moves_alone_keeps_the_number_of_legs(reproduce):
    configs, _ = reproduce.build_configs(("exp4",), reproduce.SIZES["quick"], quick=True,
                                         overrides=["guide_leg_moves=40"])
    assert configs["exp4"].explore_moves == reproduce.SIZES["quick"]["exp4_legs"] * 40


@pytest.mark.parametrize("override, message", [("explore_moves=many", "needs a int"),
                                               ("no_such_field=1", "expected key=value"),
                                               ("tasks=spawn>nowhere", "not 'spawn'")])
def test_bad_overrides_are_errors_naming_them(reproduce, override, message):
    with pytest.raises(ValueError, match=message):
        reproduce.build_configs(("exp1", "exp4"), reproduce.SIZES["quick"], quick=True, overrides=[override])
