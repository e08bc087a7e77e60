"""Recognition or map? Experiment 4 with the camera against perfect place recognition.

Every seed explores and learns once (`protocols.EXP4`); then the same memories
and map navigate the four rooms twice with the same keys: localizing from the camera (the
paper), and from the exploration view taken nearest to the true pose
(`nav.perception="oracle"`, `navigators.perception.oracle_view`). The gap between the two is what place
recognition while navigating costs; what the oracle still misses is the map's. Prints a
table (true success, on the goal's way, path found, the random walk of the same runs, with
95 % Wilson intervals over seeds x rooms, outcomes) and a one-sided Fisher exact p of
oracle over camera.

    python scripts/ablate_recognition.py                      # 32 seeds, key 1 (the test's seeds)
    python scripts/ablate_recognition.py --seeds 256 --key 2 --json /tmp/ablation.json
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=32)
    p.add_argument("--key", type=int, default=1, help="seed keys: jax.random.split(jax.random.key(KEY), SEEDS)")
    p.add_argument("--json", type=pathlib.Path, help="also write the table as JSON here")
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error("--seeds must be at least 1")

    import jax
    import numpy as np
    from scipy.stats import fisher_exact

    from soiam_jax import experiment, navigate, protocols, stats, sweep

    camera, oracle = protocols.EXP4.config("full"), protocols.EXP4_ORACLE.config("full")
    world = experiment.load_world(camera)

    def one(key):
        k_explore, k_eval = jax.random.split(key)
        state, trace = experiment.explore(world, camera, k_explore, experiment.init_state(camera))
        return tuple(experiment.evaluate(world, c, k_eval, state, trace)["metrics"] for c in (camera, oracle))

    keys = jax.random.split(jax.random.key(args.key), args.seeds)
    fn = jax.jit(jax.vmap(one))
    t0 = time.perf_counter()
    compiled = fn.lower(keys).compile()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    metrics = jax.block_until_ready(compiled(keys))
    run_s = time.perf_counter() - t0
    rows = {}
    for label, m in zip(("camera", "oracle"), metrics):
        m = jax.tree.map(np.asarray, m)
        n = m["success"].size

        def rate(name, m=m, n=n):
            return stats.wilson(int(m[name].sum()), n)
        rows[label] = {"runs": n, **{k: rate(k) for k in ("success", "toward_goal", "path_found", "baseline_success")},
                       "successes": int(m["success"].sum()),
                       "outcomes": {navigate.OUTCOMES[i]: int((m["outcome"] == i).sum()) for i in range(1, 5)}}
    a, b, n = rows["oracle"]["successes"], rows["camera"]["successes"], rows["camera"]["runs"]
    _, p_value = fisher_exact([[a, n - a], [b, n - b]], alternative="greater")

    def cell(r):
        return f"{100 * r[0]:.1f} % [{100 * r[1]:.1f}, {100 * r[2]:.1f}]"
    print(f"Exp 4 protocol, {args.seeds} seeds x 4 rooms (key {args.key}), {jax.default_backend()}: "
          f"compile {compile_s:.0f} s, run {run_s:.1f} s")
    print("| perception | true success | on the goal's way | path found | random walk | outcomes |")
    print("|---|---|---|---|---|---|")
    for label, r in rows.items():
        print(f"| {label} | {cell(r['success'])} ({r['successes']}/{r['runs']}) | {cell(r['toward_goal'])} | "
              f"{cell(r['path_found'])} | {cell(r['baseline_success'])} | "
              + ", ".join(f"{k} {v}" for k, v in r["outcomes"].items()) + " |")
    print(f"oracle over camera: one-sided Fisher exact p = {p_value:.2g}")
    result = {"seeds": args.seeds, "key": args.key, "rows": rows, "fisher_p_oracle_over_camera": p_value,
              "compile_s": compile_s, "run_s": run_s, "device": sweep.device_info(), "versions": sweep.versions()}
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
