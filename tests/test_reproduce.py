"""The reproduction's configurations (soiam_jax.report.configs): its own settings, then the
user's --set, which wins (no compilation here; the experiments themselves are tested in
test_experiments.py); and scripts/reproduce.py as a thin command line over the package."""

import importlib.util
import json
import pathlib

import numpy as np
import pytest

from soiam_jax import protocols
from soiam_jax.report import markdown, run
from soiam_jax.report import stats as report_stats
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


def _ablation_row(variant, success, runs, interval, spl, outcomes):
    return {"variant": variant, "settings": {}, "success": success, "runs": runs, "interval": interval, "spl": spl,
            "moves": 12.0 if outcomes else float("nan"), "outcomes": outcomes}


def test_the_report_compares_the_navigators_from_ablation_json(tmp_path):
    """The navigators' section: how to produce ablation.json where there is none; else, per
    protocol, the paper's result, both navigators with their SPL, and every row's table line."""
    path = tmp_path / "ablation.json"
    assert "`python scripts/ablate_navigator.py`" in "\n".join(markdown.navigators_markdown(path))
    rows = [_ablation_row("paper navigator", 3, 8, [0.375, 0.137, 0.694], 0.25, [0, 3, 1, 0, 4]),
            _ablation_row("repeat navigator (all pieces)", 7, 8, [0.875, 0.529, 0.978], 0.81, [0, 7, 0, 0, 1]),
            _ablation_row("  without smoothing", 6, 8, [0.75, 0.409, 0.929], 0.7, [0, 6, 0, 0, 2]),
            _ablation_row("random walk, oracle stop", 1, 8, [0.125, 0.022, 0.471], float("nan"), [])]
    path.write_text(json.dumps({"seeds": 2, "seed": 0, "device": "1 x cpu (cpu)", "rows": {"exp4": rows}}))
    assert "ran on train seeds" in "\n".join(markdown.navigators_markdown(path))  # says no split: a tuning run
    path.write_text(json.dumps({"seeds": 2, "seed": 0, "device": "1 x cpu (cpu)", "rows": {"exp4": rows},
                                "split": "test"}))
    text = "\n".join(markdown.navigators_markdown(path))
    assert "### Experiment 4: rooms by name after a guided tour (`exp4`)" in text
    assert f"- the paper: {protocols.EXP4.paper['exp4']}" in text
    assert "- the paper's navigator: true success 3/8 = 37.5 % [13.7, 69.4], SPL 0.25" in text
    assert "- the repeat navigator: true success 7/8 = 87.5 % [52.9, 97.8], SPL 0.81" in text
    assert "| without smoothing (piece off/on) | 6/8 = 75.0 % | [40.9, 92.9] | 0.70 | 12.0 | 6 / 0 / 0 / 2 |" in text
    assert "| random walk, oracle stop | 1/8 = 12.5 % | [2.2, 47.1] | — | — | — |" in text


def test_task_tables_carry_spl_or_say_it_was_not_recorded():
    """A row's own SPL in its column; else — and a line under the table: the SPL over all tasks, or
    that it was not recorded."""
    rate = {"rate": 0.5, "low": 0.2, "high": 0.8, "k": 2, "n": 4}
    row = {"task": "spawn>one", "success": rate, "path_found": rate, "baseline_success": rate, "toward_goal": rate,
           "baseline_toward_goal": rate, "goal_off_map": 0, "reached_at_start": 0, "moves": {"mean": 10.0},
           "outcomes": {"reached": 2, "out_of_moves": 2}}
    assert "| `spawn>one` | 50 % [20, 80] (2/4) | 0.42 |" in markdown.task_markdown([{**row, "spl": 0.42}])
    pooled = markdown.task_markdown([row], [0.4, 0.3, 0.5])
    assert "| `spawn>one` | 50 % [20, 80] (2/4) | — |" in pooled
    assert pooled.endswith("over all tasks 0.40 [0.30, 0.50] (mean [95 % interval] over seeds).")
    assert markdown.task_markdown([row]).endswith("SPL was not recorded for this run.")


def _phases_row(after, success, runs, outcomes, spl, walk=0):
    from soiam_jax import stats

    rate, low, high = stats.wilson(success, runs)
    return {"after": after, "runs": runs, "success": success, "rate": rate, "low": low, "high": high,
            "baseline_success": walk, "spl": spl, "outcomes": outcomes, "per_task": []}


def test_the_headline_puts_both_navigators_side_by_side(tmp_path):
    """The headline's second table: per guided protocol of ablation.json, the paper's result,
    both navigators (k/n, Wilson interval, SPL) and the walk; Experiment 2's two rows from
    phases.json, after phase 1 counting the runs that end with no path or off the map."""
    ablation_path, phases_path = tmp_path / "ablation.json", tmp_path / "phases.json"
    assert "Not run" in "\n".join(markdown.navigators_headline(ablation_path, phases_path))
    rows = [_ablation_row("paper navigator", 3, 8, [0.375, 0.137, 0.694], 0.25, [0, 3, 1, 0, 4]),
            _ablation_row("repeat navigator (all pieces)", 7, 8, [0.875, 0.529, 0.978], 0.81, [0, 7, 0, 0, 1]),
            _ablation_row("random walk, oracle stop", 1, 8, [0.125, 0.022, 0.471], float("nan"), [])]
    ablation_path.write_text(json.dumps({"seeds": 2, "seed": 0, "device": "1 x cpu (cpu)",
                                         "about": {"tour": "2 seeds on a test"}, "rows": {"tour": rows}}))
    assert "`ablation.json` beside results.json ran on train seeds" in "\n".join(markdown.navigators_headline(ablation_path, phases_path))
    ablation_path.write_text(json.dumps({"seeds": 2, "seed": 0, "device": "1 x cpu (cpu)", "split": "test",
                                         "about": {"tour": "2 seeds on a test"}, "rows": {"tour": rows}}))
    phase = {"repeat": {"phases": [_phases_row("exp2_phase1", 0, 8, {"no_path": 6, "lost": 1, "out_of_moves": 1}, 0.0),
                                   _phases_row("exp2_phase2", 8, 8, {"reached": 8}, 0.9, walk=1)]},
             "paper": {"phases": [_phases_row("exp2_phase1", 0, 8, {"reached": 5, "no_path": 3}, 0.0),
                                  _phases_row("exp2_phase2", 1, 8, {"reached": 4, "lost": 4}, 0.1, walk=1)]}}
    phases_path.write_text(json.dumps({"protocol": "exp2_tour", "seeds": 4, "first": 8, "backend": "cpu",
                                       "date": "2026-12-18", "navigators": phase, "split": "test"}))
    text = "\n".join(markdown.navigators_headline(ablation_path, phases_path))
    assert ("| 1 | `tour`: spawn, facing anywhere → each block by its image | — (not one of the paper's experiments) | 3/8 = 37.5 % [13.7, 69.4], SPL 0.25 "
            "| 7/8 = 87.5 % [52.9, 97.8], SPL 0.81 | 1/8 = 12.5 % [2.2, 47.1] |") in text
    assert "| 2 | `exp2_tour`: one ↔ two after phase 1, ending with no path or off the map | no path | " \
           "3/8 = 37.5 % [13.7, 69.4]; believed reached 5, true success 0 | " \
           "7/8 = 87.5 % [52.9, 97.8]; believed reached 0, true success 0 | — |" in text
    assert "8/8 = 100.0 % [67.6, 100.0], SPL 0.90 | 1/8 |" in text
    assert "- `tour`: 2 seeds on a test" in text and "--navigators repeat,paper --seeds 4 --first 8" in text
    assert "exp4" not in text  # a protocol not in ablation.json has no row


def test_task_rows_carry_their_spl():
    """`stats.task_table` keeps each task's SPL, the mean over seeds of its column, and
    `stats.pooled` the mean over its runs."""
    m = {k: np.zeros((4, 2), bool) for k in ("success", "path_found", "baseline_success", "toward_goal",
                                              "baseline_toward_goal")}
    m.update(goal_cluster=np.zeros((4, 2), int), outcome=np.ones((4, 2), int), moves=np.full((4, 2), 9))
    m["spl"] = np.asarray([[0.8, 0.0], [0.6, 0.5], [0.0, 0.5], [1.0, 0.0]])
    rows = report_stats.task_table(m, ("a>b", "c>d"))
    assert [r["spl"] for r in rows] == pytest.approx([0.6, 0.25])
    assert report_stats.pooled(m)["spl"] == pytest.approx(0.425)  # the robustness rows' SPL
    assert report_stats.pooled(m, [1])["spl"] == pytest.approx(0.25)
    del m["spl"]
    assert "spl" not in report_stats.task_table(m, ("a>b", "c>d"))[0] and "spl" not in report_stats.pooled(m)


def _row(variant, success, runs=8):
    return _ablation_row(variant, success, runs, [success / runs, 0.0, 1.0], 0.5, [0, success, 0, 0, runs - success])


def test_the_ablation_merges_only_rows_of_the_same_seeds(tmp_path, capsys, monkeypatch):
    """`ablate_navigator.py --merge` keeps the other protocols of an ablation.json, with how
    each was made, and the rows of a rerun protocol that this run does not rerun; it refuses
    one of other seeds before running anything, rows of other memories (or, for rows that do
    not record them, another random walk) after running, keeping them aside, and a run
    stopped part-way loses no earlier row."""
    from soiam_jax.report import ablation

    spec = importlib.util.spec_from_file_location("ablate_script", SCRIPT.parent / "ablate_navigator.py")
    ablate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ablate)
    paper, whole, bare = ablation.VARIANTS[0][0], ablation.VARIANTS[2][0], ablation.VARIANTS[15][0]
    exp4 = [_row(paper, 1), _row(ablation.RANDOM_WALK, 0)]
    earlier_tour = [_row(paper, 2), _row(whole, 7), _row(ablation.RANDOM_WALK, 1)]
    (tmp_path / "ablation.json").write_text(json.dumps({"seeds": 2, "seed": 0, "device": "1 x cpu (cpu)",
                                                         "about": {"exp4": "2 seeds, earlier", "tour": "tour, earlier"},
                                                         "rows": {"exp4": exp4, "tour": earlier_tour}}))
    args = ablate.argparse.Namespace(seeds=2, seed=0, protocol="tour")
    kept = ablate._kept(tmp_path / "ablation.json", args)
    assert kept["rows"] == {"exp4": exp4, "tour": earlier_tour}
    assert kept["about"] == {"exp4": "2 seeds, earlier", "tour": "tour, earlier"}
    assert ablate.main(["--protocol", "tour", "--seeds", "16", "--merge", "--out", str(tmp_path)]) == 2
    assert "holds 2 seeds from base seed 0, this run 16 from 0" in capsys.readouterr().err
    for bad in ("999", "-1", "2,2"):
        assert ablate.main(["--protocol", "tour", "--seeds", "2", "--only", bad, "--out", str(tmp_path)]) == 2
        assert "--only takes distinct row numbers" in capsys.readouterr().err

    def fake(success, walk, memories=None):
        def run(base, keys, variants):
            rows = [_row(name, success) for name, _ in variants] + [_row(ablation.RANDOM_WALK, walk)]
            return [dict(r, memories=memories) for r in rows] if memories else rows
        return run

    # Stopped after the tour, before exp4: every earlier row is still in the file.
    def stop(base, keys, variants):
        if base.world.scene == "exp3_symbols":  # exp4 is navigated in Experiment 3's arena
            raise KeyboardInterrupt
        return fake(5, 1)(base, keys, variants)
    monkeypatch.setattr(ablation, "run", stop)
    with pytest.raises(KeyboardInterrupt):
        ablate.main(["--protocol", "tour,exp4", "--seeds", "2", "--only", "0", "--merge", "--out", str(tmp_path)])
    saved = json.loads((tmp_path / "ablation.json").read_text())
    assert saved["rows"]["exp4"] == exp4 and [r["success"] for r in saved["rows"]["tour"]] == [5, 7, 1]

    # The bare navigator and the whole one rerun: the paper's row is kept, the rest replaced, in table order.
    monkeypatch.setattr(ablation, "run", fake(5, 1, {"place_nodes": [3, 4]}))
    assert ablate.main(["--protocol", "tour", "--seeds", "2", "--only", "15,2", "--merge", "--out", str(tmp_path)]) == 0
    saved = json.loads((tmp_path / "ablation.json").read_text())
    assert [(r["variant"], r["success"]) for r in saved["rows"]["tour"]] == [
        (paper, 5), (whole, 5), (bare, 5), (ablation.RANDOM_WALK, 1)]
    assert saved["rows"]["exp4"] == exp4 and saved["about"]["tour"].startswith("tour, earlier Then ")
    table = (tmp_path / "ABLATION.md").read_text()
    table = table[table.index("(`tour`)"):]  # the tour's section
    assert "| + shift matching alone" not in table
    assert table.index("| paper navigator |") < table.index("| repeat navigator (all pieces) |") < table.index(
        "| repeat navigator, no pieces") < table.index("| random walk")

    # Other memories than the kept rows': nothing merged, this run's rows kept aside.
    before = (tmp_path / "ablation.json").read_text()
    monkeypatch.setattr(ablation, "run", fake(5, 1, {"place_nodes": [3, 5]}))
    assert ablate.main(["--protocol", "tour", "--seeds", "2", "--only", "16", "--merge", "--out", str(tmp_path)]) == 1
    assert "this run's memories differ from the kept rows'" in capsys.readouterr().err
    assert (tmp_path / "ablation.json").read_text() == before
    assert json.loads((tmp_path / "ablation.tour.unmerged.json").read_text())[0]["variant"] == ablation.VARIANTS[16][0]
    # Rows that record no memories (exp4's): another random walk is refused, the same one merged.
    monkeypatch.setattr(ablation, "run", fake(5, 3))
    assert ablate.main(["--protocol", "exp4", "--seeds", "2", "--only", "16", "--merge", "--out", str(tmp_path)]) == 1
    assert "the random walk reached 3/8 against 0/8" in capsys.readouterr().err
    monkeypatch.setattr(ablation, "run", fake(5, 0))
    assert ablate.main(["--protocol", "exp4", "--seeds", "2", "--only", "16", "--merge", "--out", str(tmp_path)]) == 0
    # A run that replaces every earlier row of a protocol needs no agreement and starts its about line afresh.
    monkeypatch.setattr(ablation, "run", fake(6, 4))
    assert ablate.main(["--protocol", "exp4", "--seeds", "2", "--only", "0,16", "--merge", "--out", str(tmp_path)]) == 0
    saved = json.loads((tmp_path / "ablation.json").read_text())
    assert [r["success"] for r in saved["rows"]["exp4"]] == [6, 6, 4] and " Then " not in saved["about"]["exp4"]


def test_an_ablation_table_shows_pieces_off_and_pieces_alone_apart():
    """Rows in any order come out in table order: the paper's, the whole navigator and its
    pieces off, the perturbed runs, the bare navigator and its pieces alone, the random walk."""
    from soiam_jax.report import ablation

    names = [name for name, _ in ablation.VARIANTS] + [ablation.RANDOM_WALK]
    shuffled = [_row(name, 1) for name in reversed(names)]
    order = [r["variant"] for r in ablation.ordered(shuffled)]
    assert order[0].startswith("paper navigator") and order[-1] == ablation.RANDOM_WALK
    sections = [ablation._section(name) for name in order]
    assert sections == sorted(sections)
    assert order.index("repeat navigator (all pieces)") < order.index("  without tracking beyond the candidates")
    table = ablation.markdown(shuffled)
    assert "| + shift matching alone (on the bare navigator) |" in table
    assert "| without heading correction (piece off/on) |" in table
    for name in ("exp4", "tour"):  # every row is a valid config of the protocols it runs on
        assert len(ablation.configs(protocols.get(name).config("full", []))) == len(ablation.VARIANTS)
    bare = dict(ablation.VARIANTS)[ablation.VARIANTS[15][0]]
    for name in ("exp4", "tour", "exp3_tour", "exp2_tour"):  # the bare navigator has every piece off everywhere
        r = protocols.get(name).config("full", []).replace(bare).repeat
        assert (r.max_shift, r.correct_heading, r.candidate_ratio, r.track_ratio, r.view_blur) == (
            0, False, 1.0, 0.0, 0.0), name
        assert not any((r.remove_mean, r.spots, r.links, r.reverse, r.link_heading, r.home_search,
                        r.distinctive, r.sure_arrival, r.sequence, r.confirm_start, r.arrive_tracked,
                        r.arrive_entered, r.track_absolute, r.belief)), name
        assert r.failure_penalty == 0.0 and r.heading_gate == 0.0 and r.goal_sweep == 0 and r.approach == 0, name
    for name, settings in ablation.VARIANTS[16:]:  # each piece alone differs from the bare navigator in its piece
        changed = {k for k in settings if settings[k] != bare.get(k)}
        assert 1 <= len(changed) <= 2 and "nav.navigator" not in changed, name


def test_the_headline_says_not_run_for_a_navigator_missing_from_phases_json(tmp_path):
    """A phases.json of the repeat navigator alone: the paper's cells say "not run"."""
    phase = {"repeat": {"phases": [_phases_row("exp2_phase1", 0, 4, {"no_path": 4}, 0.0),
                                   _phases_row("exp2_phase2", 4, 4, {"reached": 4}, 0.9)]}}
    (tmp_path / "phases.json").write_text(json.dumps({"protocol": "exp2_tour", "seeds": 2, "first": 0, "backend": "cpu",
                                                      "navigators": phase, "split": "test"}))
    text = "\n".join(markdown.navigators_headline(tmp_path / "ablation.json", tmp_path / "phases.json"))
    assert "| no path | not run | 4/4 = 100.0 %" in text and "| reached (one run, Fig. 14) | not run | 4/4" in text


def test_the_report_says_whose_seeds_it_ran(script):
    """The report's header names the split and its seed range (the test split's unless
    told), and a run saved before the split as the train seeds it was; --split takes only
    the declared splits."""
    from soiam_jax import splits

    assert markdown._seeds_of({"seeds": 32, "split": "test", "first_seed": splits.TEST.seed(0)}) == \
        f"the test split's seeds {splits.TEST.seed(0)}-{splits.TEST.seed(31)} (held out: no setting was chosen on them)"
    assert "tuned on" in markdown._seeds_of({"seeds": 4, "split": "train", "first_seed": 0})
    assert "train seeds" in markdown._seeds_of({"seeds": 32})
    assert script.parse([]).split == "test"
    with pytest.raises(SystemExit):
        script.parse(["--split", "validation"])
