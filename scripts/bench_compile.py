"""Benchmark of compiling: the main job's program and its parts, against a named baseline commit.

For every part of the main job (the tour, the repeat navigator; `--scene` for another arena)
it prints tracing, lowering and XLA-compile seconds, the program's size (StableHLO
operations and bytes) and one run, each part in a fresh process with every cache off:

    explore            exploration + online learning (the sweep's first stage)
    evaluate           the repeat navigator's evaluation with the random-walk baseline (the second stage)
    evaluate-paper     the same with the paper's navigator
    evaluate-nobase    the repeat navigator without the random-walk baseline
    map                the topological map from the memories alone
    whole              the main job as one program (what the sweep compiled before it had stages)

Then the sweep's two stages the way a second run of the same command builds them: loaded
from the export cache, the XLA executable from the persistent cache (`warm`), after a cold
build into an empty cache folder (`cold`).

The baseline (`--baseline`, default the last commit before the stages: 052b038) is checked
out into a temporary git worktree and measured in the same run: its whole program cold and
warm (XLA's persistent cache; it had no export cache) and its parts where it has them. The
ratio column is this tree's seconds over the baseline's for the same part.

    python scripts/bench_compile.py                       # 16 seeds, the tour in exp1_blocks
    python scripts/bench_compile.py --scene exp3_symbols  # 12 places instead of 4
    python scripts/bench_compile.py --parts explore,whole --no-baseline --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
PARTS = ("explore", "evaluate", "evaluate-paper", "evaluate-nobase", "map", "whole")
BASELINE = "052b038"


def _worker(part: str, seeds: int, scene: str, cache: str | None) -> dict:
    """Measure one part in this process (the library found on sys.path: this tree or the baseline's)."""
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    import jax
    import jax.numpy as jnp

    from soiam_jax import experiment, learner, protocols, sweep

    if cache:
        jax.config.update("jax_compilation_cache_dir", cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    config = protocols.get("tour").config("full", [f"world.scene={scene}"])
    world = experiment.load_world(config)
    keys = sweep.seed_keys(0, jnp.arange(seeds))
    as_argument = len(jax.tree.leaves(world)) > 1  # the world is a pytree (this tree) or a constant (older code)

    def program(fn):
        """fn(world, *rest) as a jitted function of the world (or closing over it) and the rest."""
        if as_argument:
            return jax.jit(fn), (world,)
        return jax.jit(lambda *rest: fn(world, *rest)), ()

    def explore(w, k):
        return jax.vmap(lambda key: experiment.explore_seed(w, config, key))(k)

    def evaluate(cfg):
        return lambda w, k, st, tr: jax.vmap(
            lambda key, s, t: experiment.evaluate(w, cfg, jax.random.split(key)[1], s, t)["metrics"])(k, st, tr)

    if part == "explore":
        fn, args = program(explore)
        args += (keys,)
    elif part in ("evaluate", "evaluate-paper", "evaluate-nobase", "map"):
        explored, first = program(explore)
        state, trace = jax.eval_shape(explored, *first, keys)
        cfg = {"evaluate": config, "evaluate-paper": config.replace({"nav.navigator": "paper"}),
               "evaluate-nobase": config.replace({"eval.baseline": False})}.get(part)
        if part == "map":
            params = experiment.learner_params(config)
            fn = jax.jit(jax.vmap(lambda s: learner.build_map(params, s, unit=config.memory.place_unit)))
            args = (state,)
        else:
            fn, args = program(evaluate(cfg))
            args += (keys, state, trace)
    elif part == "whole":
        fn, args = program(lambda w, k: jax.vmap(lambda key: experiment.run(w, config, key)["metrics"])(k))
        args += (keys,)
    elif part in ("stages-cold", "stages-warm"):
        return _stages(config, world, keys)
    else:
        raise ValueError(f"unknown part {part!r}")
    t0 = time.perf_counter()
    traced = fn.trace(*args)
    t1 = time.perf_counter()
    lowered = traced.lower()
    t2 = time.perf_counter()
    text = lowered.as_text()
    compiled = lowered.compile()
    t3 = time.perf_counter()
    run_s = None
    if all(isinstance(a, jax.Array) or not hasattr(a, "shape") for a in jax.tree.leaves(args)):
        jax.block_until_ready(compiled(*args))
        run_s = time.perf_counter() - t3
    ops = sum(1 for line in text.splitlines() if " = " in line and line.lstrip().startswith("%"))
    return {"trace_s": t1 - t0, "lower_s": t2 - t1, "compile_s": t3 - t2, "ops": ops, "bytes": len(text), "run_s": run_s}


def _stages(config, world, keys) -> dict:
    """The sweep's two stages as `soiam_jax.sweep` builds them (`programs.build`)."""
    import jax

    from soiam_jax import experiment, programs

    programs.enable_cache(0.0)
    explore_fn, evaluate_fn = experiment.seed_stages(config)
    raw = jax.random.key_data(keys)
    a = programs.build("sweep-explore", explore_fn, (world, raw), ident=experiment.program_ident(config))
    state, trace = a(world, raw)
    b = programs.build("sweep-evaluate", evaluate_fn, (world, raw, state, trace), ident=experiment.program_ident(config))
    return {"trace_s": a.trace_s + b.trace_s, "lower_s": 0.0, "compile_s": a.compile_s + b.compile_s,
            "ops": None, "bytes": None, "run_s": None, "how": f"{a.how}/{b.how}"}


def measure(tree: pathlib.Path, part: str, seeds: int, scene: str, cache: str | None = None) -> dict:
    """One part in a fresh process over the library in `tree`."""
    env = dict(os.environ, PYTHONPATH=str(tree), JAX_PLATFORMS=os.environ.get("JAX_PLATFORMS", ""))
    if cache:
        env["SOIAM_JAX_CACHE"] = cache
    cmd = [sys.executable, str(pathlib.Path(__file__).resolve()), "--worker", part, "--seeds", str(seeds),
           "--scene", scene] + (["--cache", str(pathlib.Path(cache) / "xla")] if cache else [])
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{part} in {tree} failed:\n{done.stderr[-3000:]}")
    row = json.loads(done.stdout.strip().splitlines()[-1])
    row["process_s"] = time.perf_counter() - t0
    return row


def worktree(ref: str) -> pathlib.Path:
    path = pathlib.Path(tempfile.mkdtemp(prefix="bench-compile-")) / "baseline"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-f", str(path), ref], check=True,
                   capture_output=True)
    return path


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=16, help="seeds per program (default 16)")
    p.add_argument("--scene", default="exp1_blocks", help="the arena of the tour (default exp1_blocks, 4 places)")
    p.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated, of {', '.join(PARTS)}")
    p.add_argument("--baseline", default=BASELINE, help=f"git ref measured as the baseline (default {BASELINE})")
    p.add_argument("--baseline-tree", default=None, help="a checkout of the baseline to measure instead of --baseline "
                   "(where there is no git history, e.g. a copy of the tree)")
    p.add_argument("--no-baseline", action="store_true", help="measure this tree only")
    p.add_argument("--no-stages", action="store_true", help="skip the sweep's stages cold and warm")
    p.add_argument("--json", default=None, help="write the rows here")
    p.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    p.add_argument("--cache", default=None, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        print(json.dumps(_worker(args.worker, args.seeds, args.scene, args.cache)))
        return 0
    parts = [s for s in args.parts.split(",") if s]
    for part in parts:
        if part not in PARTS:
            print(f"error: unknown part {part!r} (parts: {', '.join(PARTS)})", file=sys.stderr)
            return 2
    import jax

    device = f"{jax.devices()[0].device_kind} ({jax.default_backend()})"
    print(f"# bench_compile: {args.seeds} seeds, the tour in {args.scene}, {device}, jax {jax.__version__}", flush=True)
    own = args.baseline_tree is not None
    base = None if args.no_baseline else pathlib.Path(args.baseline_tree).resolve() if own else worktree(args.baseline)
    rows = []
    try:
        jobs = [(part, "this tree", ROOT) for part in parts]
        if base is not None:
            jobs += [(part, f"baseline {args.baseline}", base) for part in parts if part in ("explore", "evaluate", "whole")]
        for part, who, tree in jobs:
            row = dict(part=part, tree=who, **measure(tree, part, args.seeds, args.scene))
            rows.append(row)
            print(f"  {who:18s} {part:16s} trace {row['trace_s']:6.1f}  lower {row['lower_s']:5.1f}  "
                  f"compile {row['compile_s']:6.1f}  ops {row['ops']:>7}", flush=True)
        trees = [("this tree", ROOT, "stages")] + ([(f"baseline {args.baseline}", base, "whole")] if base else [])
        if not args.no_stages:
            for who, tree, part in trees:
                with tempfile.TemporaryDirectory() as cache:
                    for phase in ("cold", "warm"):
                        name = f"{part}-{phase}" if part == "stages" else part
                        row = dict(part=f"{part} ({phase} cache)", tree=who,
                                   **measure(tree, name, args.seeds, args.scene, cache=cache))
                        rows.append(row)
                        print(f"  {who:18s} {row['part']:16s} trace {row['trace_s']:6.1f}  compile {row['compile_s']:6.1f}",
                              flush=True)
    finally:
        if base is not None and not own:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], capture_output=True)
    print_table(rows, args.baseline)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"device": device, "seeds": args.seeds, "scene": args.scene,
                                                       "baseline": args.baseline, "rows": rows}, indent=1))
    return 0


def print_table(rows: list[dict], baseline: str) -> None:
    base = {r["part"]: r for r in rows if r["tree"] != "this tree"}
    print("\n| part | tree | trace s | lower s | compile s | total s | × baseline | ops | MB | run s |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        total = r["trace_s"] + r["lower_s"] + r["compile_s"]
        ref = base.get(r["part"]) or (base.get(r["part"].replace("stages", "whole")) if "stages" in r["part"] else None)
        ratio = f"{total / (ref['trace_s'] + ref['lower_s'] + ref['compile_s']):.2f}" if ref and r["tree"] == "this tree" else ""
        mb = f"{r['bytes'] / 1e6:.2f}" if r.get("bytes") else ""
        run = f"{r['run_s']:.1f}" if r.get("run_s") is not None else ""
        print(f"| {r['part']} | {r['tree']} | {r['trace_s']:.1f} | {r['lower_s']:.1f} | {r['compile_s']:.1f} | "
              f"{total:.1f} | {ratio} | {r['ops'] or ''} | {mb} | {run} |")


if __name__ == "__main__":
    sys.exit(main())
