"""The numbers the README and the guide quote come from the committed results they name.

Every row of the README's held-out table that names a results folder (`results/<name>/`)
must quote, in bold or plain, the success count of that folder's results.json as
`k/n = p %`; the guide's Status quotes the same counts for the current code (the table's
first two rows)."""

import json
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROW = re.compile(r"^\| (?P<what>[^|]+) \| (?P<command>[^|]+) \| (?P<result>.+) \|$", re.M)
FOLDER = re.compile(r"`(results/[\w.-]+)/")


def held_out_rows() -> list[dict]:
    text = (ROOT / "README.md").read_text()
    table = text[text.index("**Held-out numbers**"):text.index("## What it is")]
    rows = [m.groupdict() for m in ROW.finditer(table) if FOLDER.search(m.group("result"))]
    assert rows, "the README's held-out table names no results folder"
    return rows


def success_count(folder: pathlib.Path) -> tuple[int, int]:
    """(successes, runs) of a sweep's or an arenas run's results.json."""
    results = json.loads((folder / "results.json").read_text())
    summary = results["summary"]
    runs = summary["runs"] if "runs" in summary else results["seeds"] * len(results["tasks"])
    return round(summary["success"]["value"] * runs), runs


def quoted(k: int, n: int) -> str:
    return f"{k}/{n} = {100 * k / n:.1f} %"


def test_every_held_out_row_quotes_the_results_it_names():
    for row in held_out_rows():
        folder = ROOT / FOLDER.search(row["result"]).group(1)
        assert (folder / "results.json").exists(), f"{row['what']}: {folder} has no results.json"
        k, n = success_count(folder)
        assert quoted(k, n) in row["result"], (row["what"], quoted(k, n))


def test_the_guide_quotes_the_readmes_current_numbers():
    guide = (ROOT / "docs" / "guide.md").read_text()
    status = guide[guide.index("**Status** (the held-out numbers of the README"):]
    for row in held_out_rows()[:2]:
        k, n = success_count(ROOT / FOLDER.search(row["result"]).group(1))
        assert quoted(k, n) in status, (row["what"], quoted(k, n))
