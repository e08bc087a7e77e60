"""scripts/arenas.py's results and `--resume`: a stopped run goes on with its own arguments
and keeps its finished buckets; what cannot be resumed is refused with one line (exit 2),
before anything is compiled."""

import importlib.util
import json
import pathlib

import pytest

SCRIPT = pathlib.Path(__file__).resolve().parent.parent / "scripts" / "arenas.py"


@pytest.fixture(scope="module")
def arenas():
    spec = importlib.util.spec_from_file_location("arenas_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def stopped_run(arenas, out: pathlib.Path, complete=False, **changes) -> pathlib.Path:
    """results.json as `arenas.write` leaves it after the 3-place bucket of a 2-arena run."""
    out.mkdir()
    args = arenas.parse(["--split", "train", "--arenas", "2", "--first", "2", "--seeds", "1", "--chunk", "1"])
    row = {"index": 2, "key": 7, "places": ["a", "b", "c"], "success": [[1, 0, 1]], "false_arrival": [[0, 1, 0]],
           "stopped_near": [[0, 0, 0]], "spl": [[0.9, 0.0, 0.8]], "outcome": [[1, 1, 1]]}
    timing = [{"places": 3, "arenas": 1, "pairs": 1}]
    arenas.write(out, "train", "tour", args, [], [row], timing, complete=complete)
    saved = json.loads((out / "results.json").read_text())
    saved.update(changes)
    (out / "results.json").write_text(json.dumps(saved))
    return out


def test_resume_goes_on_with_the_stopped_runs_arguments_and_buckets(arenas, tmp_path):
    out = stopped_run(arenas, tmp_path / "run")
    args, rows, timing = arenas.resumed(arenas.parse(["--resume", str(out)]))
    assert (args.split, args.arenas, args.first, args.seeds, args.chunk, args.out) == ("train", 2, 2, 1, 1, str(out))
    assert [r["index"] for r in rows] == [2] and [t["places"] for t in timing] == [3]
    summary = json.loads((out / "results.json").read_text())["summary"]
    assert summary["success"]["value"] == pytest.approx(2 / 3) and summary["false_arrival"]["value"] == pytest.approx(1 / 3)
    assert not (out / "results.json.partial").exists()  # written whole, then moved into place


@pytest.mark.parametrize("case, message", [
    ("missing", "does not exist"),
    ("truncated", "damaged"),
    ("complete", "is complete"),
    ("other_seeds", "drop seeds"),
    ("unfinished_bucket", "unfinished bucket"),
])
def test_resume_refuses_what_it_cannot_go_on_from(arenas, tmp_path, case, message):
    out = tmp_path / "run"
    argv = ["--resume", str(out)]
    if case == "truncated":
        stopped_run(arenas, out)
        text = (out / "results.json").read_text()
        (out / "results.json").write_text(text[:len(text) // 2])
    elif case == "complete":
        stopped_run(arenas, out, complete=True)
    elif case == "other_seeds":
        stopped_run(arenas, out)
        argv += ["--seeds", "3"]
    elif case == "unfinished_bucket":
        stopped_run(arenas, out, timing=[])
    with pytest.raises(ValueError, match=message):
        arenas.resumed(arenas.parse(argv))
    assert arenas.main(argv) == 2
