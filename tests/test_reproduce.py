"""The reproduction's configurations (soiam_jax.report.configs): its own settings, then the
user's --set, which wins (no compilation here; the experiments themselves are tested in
test_experiments.py); and scripts/reproduce.py as a thin command line over the package."""

import importlib.util
import json
import pathlib

import pytest

from soiam_jax import protocols
from soiam_jax.report import run
from soiam_jax.report.configs import build_configs
from soiam_jax.report.paper import EXPERIMENTS, SIZES

SCRIPT = pathlib.Path(__file__).resolve().parent.parent / "scripts" / "reproduce.py"


@pytest.fixture(scope="module")
def script():
    spec = importlib.util.spec_from_file_location("reproduce_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_protocol_settings_and_the_exp4_protocol():
    configs, worlds = build_configs(EXPERIMENTS, SIZES["full"], quick=False)
    assert configs["exp1"].explore.moves == protocols.EXP1.explore_moves["full"]
    assert configs["exp1_40"].explore.moves == 39  # the paper's 40 images
    assert configs["exp2"].explore.moves == protocols.EXP2.explore_moves["full"]
    assert configs["exp3"].explore.moves == protocols.EXP3.explore_moves["full"]
    assert configs["exp3"].eval.tasks == ("ichi>ni", "san>yon", "one>two", "three>four")
    flat = configs["exp4"].flat()
    for field, value in protocols.EXP4.settings.items():
        assert flat[field] == value, field
    assert set(worlds) == {"exp1", "exp2_phase1", "exp2_phase2", "exp2_open", "exp3", "exp4"}


def test_set_explore_moves_reaches_every_experiment():
    """`--set explore.moves=N` used to be overwritten for Exp 4 by the script's own legs."""
    configs, _ = build_configs(("exp1", "exp4"), SIZES["quick"], quick=True, overrides=["explore.moves=160"])
    assert configs["exp1"].explore.moves == 160
    assert configs["exp4"].explore.moves == 160
    assert configs["exp4"].num_images == (160 // 32) * 33  # 5 legs of 32 moves


def test_guide_leg_moves_alone_keeps_the_number_of_legs():
    configs, _ = build_configs(("exp4",), SIZES["quick"], quick=True, overrides=["explore.guide_leg_moves=40"])
    assert configs["exp4"].explore.moves == protocols.EXP4.guide_legs["quick"] * 40


@pytest.mark.parametrize("override, message", [("explore.moves=many", "needs a int"),
                                               ("no_such_field=1", "expected group.field=value"),
                                               ("eval.tasks=spawn>nowhere", "not 'spawn'")])
def test_bad_overrides_are_errors_naming_them(override, message):
    with pytest.raises(ValueError, match=message):
        build_configs(("exp1", "exp4"), SIZES["quick"], quick=True, overrides=[override])


def test_the_script_is_a_thin_command_line(script):
    assert script.build_configs is build_configs
    assert len(SCRIPT.read_text().splitlines()) <= 300
    args = script.parse(["--quick", "--only", "exp1,exp4", "--set", "nav.moves=30", "--no-gif"])
    assert args.quick and args.only == "exp1,exp4" and args.set == ["nav.moves=30"] and args.no_gif
    assert script.main(["--only", "exp5", "--out", "/nonexistent-unused"]) == 2


def test_report_only_needs_results_and_rewrites_the_report(script, tmp_path, capsys):
    assert script.main(["--report-only", "--out", str(tmp_path)]) == 2
    assert "--report-only needs" in capsys.readouterr().err
    saved = pathlib.Path(__file__).resolve().parent.parent / "results" / "results.json"
    if not saved.exists():
        pytest.skip("no committed results/results.json")
    (tmp_path / "results.json").write_text(saved.read_text())
    assert script.main(["--report-only", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "REPORT.md").read_text()
    assert text.startswith("# Reproduction of Tangruamsub et al.") and "## Timings" in text
    for word in ("session", "issue ", "device tool"):
        assert word not in text, word
    assert text == run.rewrite_report(tmp_path, json.loads(saved.read_text()))
