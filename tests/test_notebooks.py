"""The notebooks in notebooks/ run headless (nbclient) against one tiny sweep.

The tiny sweep of the sweep tests (`conftest.tiny_sweep`, 4 seeds) is shared by the
three notebooks. Each notebook ends with a cell that prints one JSON line of what it found;
the tests read it back and check it against the sweep's own results.json. The kernel is
this interpreter: a kernelspec written for the test (first on JUPYTER_PATH) runs
`sys.executable -m ipykernel_launcher`, whatever other `python3` kernels are installed.
"""

import json
import math
import os
import pathlib
import sys

import pytest

from conftest import TINY_SEEDS

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("matplotlib")

ROOT = pathlib.Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
KERNEL = "soiam-jax-test"
CELL_TIMEOUT = 600


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    """The name of a kernelspec that runs this interpreter."""
    from ipykernel.kernelspec import get_kernel_dict
    from jupyter_client.kernelspec import KernelSpecManager

    path = tmp_path_factory.mktemp("jupyter")
    spec = path / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps(dict(get_kernel_dict(), display_name="soiam_jax tests")))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("JUPYTER_PATH", str(path))
        argv = KernelSpecManager().get_kernel_spec(KERNEL).argv
        assert argv[0] == sys.executable, argv
        yield KERNEL


def execute(name: str, kernel: str, **env) -> nbformat.NotebookNode:
    """Run notebooks/<name> in a fresh kernel (cwd notebooks/, `env` added to the
    environment); a cell that raises fails the test with its traceback."""
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name=kernel,
                                     resources={"metadata": {"path": str(NOTEBOOKS)}})
    client.execute(env=dict(os.environ, XLA_PYTHON_CLIENT_PREALLOCATE="false", **env))
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors, errors
    return nb


def stdout(cell) -> str:
    return "".join(o["text"] for o in cell.get("outputs", [])
                   if o.get("output_type") == "stream" and o.get("name") == "stdout")


def last_json(nb) -> dict:
    """The JSON line printed by the notebook's last cell."""
    return json.loads(stdout(nb.cells[-1]).strip().splitlines()[-1])


def images(nb) -> int:
    return sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))


def test_notebooks_are_committed_without_outputs():
    names = sorted(p.name for p in NOTEBOOKS.glob("*.ipynb"))
    assert names == ["01_load_checkpoint.ipynb", "02_step_in_your_pipeline.ipynb", "03_compare_sweeps.ipynb"]
    for name in names:
        nb = nbformat.read(NOTEBOOKS / name, as_version=4)
        nbformat.validate(nb)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, f"{name}: strip the outputs"


def test_load_checkpoint(tiny_sweep, kernel):
    nb = execute("01_load_checkpoint.ipynb", kernel, SOIAM_RUN=str(tiny_sweep), SOIAM_SEED="0")
    found = last_json(nb)
    results = json.loads((tiny_sweep / "results.json").read_text())
    row = results["per_seed"][0]
    # The memory loaded in the notebook is the one the sweep measured.
    assert found["seed"] == 0
    assert found["place_nodes"] == row["place_nodes"] > 0
    assert found["place_clusters"] == row["place_clusters"]
    assert found["tasks"] == len(results["tasks"])  # spawn to every place
    assert 0 <= found["moves"] <= results["config"]["nav"]["moves"]
    # Navigating again from the checkpoint (its trace: the repeat navigator's views), with the
    # sweep's evaluation key, ends as the sweep measured.
    assert found["navigator"] == results["config"]["nav"]["navigator"] == "repeat"
    assert found["successes"] == row["successes"] and found["baseline_successes"] == row["baseline_successes"]
    assert {k: v for k, v in found["outcomes"].items() if k != "running"} == {
        k: row[k] for k in ("reached", "no_path", "lost", "out_of_moves")}
    assert found["mean_moves"] == pytest.approx(row["moves"])
    assert found["goal_coverage"] == pytest.approx(row["goal_coverage"], abs=1e-6)
    assert found["recall_at_1"] == pytest.approx(row["recall_at_1"]) and found["paths_found"] == row["paths_found"]
    assert (found["map_precision"], found["map_recall"]) == pytest.approx((row["map_precision"], row["map_recall"]))
    assert images(nb) >= 4  # map + associations, prototypes, trajectory, camera images


def test_step_in_your_pipeline(kernel):
    nb = execute("02_step_in_your_pipeline.ipynb", kernel)
    found = last_json(nb)
    assert found["age_max"] == [10, 25, 50, 100]
    assert len(found["ari"]) == len(found["nodes"]) == len(found["clusters"]) == 4
    assert all(-1 <= a <= 1 for a in found["ari"])
    assert max(found["ari"]) > 0.4  # the SOINN options find the shapes (ARI ≈ 0.7 measured)
    assert all(0 < n <= 256 for n in found["nodes"])
    assert images(nb) >= 2


def test_compare_sweeps(tiny_sweep, kernel):
    nb = execute("03_compare_sweeps.ipynb", kernel, SOIAM_RUN_A=str(tiny_sweep), SOIAM_RUN_B=str(tiny_sweep))
    found = last_json(nb)
    summary = json.loads((tiny_sweep / "results.json").read_text())["summary"]
    assert found["seeds"] == [TINY_SEEDS, TINY_SEEDS]
    assert set(found["metrics"]) == set(summary)
    for name, (a, b) in found["metrics"].items():
        want = summary[name]["value"]
        assert (math.isnan(a) and math.isnan(b) and math.isnan(want)) or a == b == want, name
    text = "".join(stdout(c) for c in nb.cells)
    assert "same experiment settings" in text and "success" in text
    assert images(nb) >= 1
