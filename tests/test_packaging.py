"""The package installs like a library: a wheel built from the sources holds the scenes
(arenas, robot, textures) and the `soiam-sweep` command, and a plain (non-editable)
install of it loads an arena with no clone of the repository in sight; installed into a
fresh virtual environment, its `soiam-sweep` gives the tiny sweep's rows."""

import configparser
import csv
import os
import pathlib
import shutil
import subprocess
import sys
import venv
import zipfile

import pytest

from conftest import TINY, TINY_SEEDS, sweep_env

ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """A wheel built from a copy of the sources (no build artefacts left in the clone)."""
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "soiam_jax", src / "soiam_jax", ignore=shutil.ignore_patterns("__pycache__"))
    out = tmp_path_factory.mktemp("dist")
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                           "-w", str(out), str(src)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    (path,) = out.glob("soiam_jax-*.whl")
    return path


def test_the_wheel_holds_every_scene_and_the_sweep_command(wheel):
    from soiam_jax.world import env

    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = sorted(p.relative_to(ROOT).as_posix() for p in env.SCENES.rglob("*") if p.is_file())
    assert len(shipped) > 10 and all(p.startswith("soiam_jax/scenes/") for p in shipped)
    assert [p for p in shipped if p not in names] == []
    (entry,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    points = configparser.ConfigParser()
    points.read_string(zipfile.ZipFile(wheel).read(entry).decode())
    assert points["console_scripts"]["soiam-sweep"] == "soiam_jax.cli.sweep:main"


def test_a_plain_install_loads_an_arena_and_answers_help(wheel, tmp_path):
    """Installed into a folder of its own (`pip install --target`) and run from elsewhere:
    the package found there, not the clone, loads Experiment 1's room and a procedural
    arena, and the sweep's command line answers --help."""
    target = tmp_path / "site"
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target),
                           str(wheel)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from soiam_jax.world import env; "
            "import soiam_jax.cli.sweep as cli; "
            "assert env.__file__.startswith(sys.argv[1]) and cli.__file__.startswith(sys.argv[1]), env.__file__; "
            "w = env.load_world('exp1_blocks'); p = env.load_world('procedural:train:0'); "
            "print(len(w.places), len(p.places))")
    env_vars = dict(os.environ, JAX_PLATFORMS="cpu")
    ran = subprocess.run([sys.executable, "-c", code, str(target)], capture_output=True, text=True,
                         cwd=tmp_path, env=env_vars, timeout=300)
    assert ran.returncode == 0, ran.stderr[-3000:]
    places, procedural = map(int, ran.stdout.split()[-2:])
    assert places == 4 and 3 <= procedural <= 6
    helped = subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, sys.argv[1]); "
                             "from soiam_jax.cli.sweep import main; main(['--help'])", str(target)],
                            capture_output=True, text=True, cwd=tmp_path, env=env_vars, timeout=300)
    assert helped.returncode == 0 and "--print-config" in helped.stdout, helped.stderr[-2000:]


def test_a_fresh_environment_with_the_wheel_runs_the_tiny_sweep_as_the_clone_does(wheel, tiny_sweep, sweep_cache,
                                                                                tmp_path):
    """A new virtual environment outside the checkout, the wheel installed into it (its
    dependencies are this environment's packages, reached by a path file: no editable
    soiam_jax among them), and its own `soiam-sweep` run from elsewhere: the rows equal the
    clone's tiny sweep, row by row."""
    fresh = tmp_path / "venv"
    venv.create(fresh, with_pip=False)
    python = fresh / "bin" / "python"
    (site,) = (fresh / "lib").glob("python*/site-packages")
    (site / "dependencies.pth").write_text("\n".join(p for p in sys.path if p.endswith("site-packages")) + "\n")
    done = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q",
                           str(wheel)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    where = subprocess.run([str(python), "-c", "import soiam_jax; print(soiam_jax.__file__)"], capture_output=True,
                           text=True, cwd=tmp_path, timeout=120)
    assert where.stdout.strip().startswith(str(site)), where.stdout + where.stderr
    out = tmp_path / "run"
    ran = subprocess.run([str(fresh / "bin" / "soiam-sweep"), *TINY, "--seeds", str(TINY_SEEDS), "--chunk", "1",
                          "--out", str(out)], capture_output=True, text=True, cwd=tmp_path,
                         env=sweep_env(sweep_cache), timeout=900)
    assert ran.returncode == 0, ran.stderr[-3000:]

    def rows(run):
        with open(run / "results.csv") as f:
            return [{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(f)]

    assert rows(out) == rows(tiny_sweep) and len(rows(out)) == TINY_SEEDS
