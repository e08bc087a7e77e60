"""Run a protocol that learns in phases (Experiment 2: `exp2`, `exp2_tour`) on many seeds.

    python scripts/phases.py                                  # exp2_tour, 32 seeds
    python scripts/phases.py --protocol exp2 --seeds 16 --out runs/exp2.json
    python scripts/phases.py --first 8 --seeds 32             # the sweep's seeds 8-39
    python scripts/phases.py --navigators repeat,paper --out results/phases.json   # both, same memories

Each seed explores the phases in turn, each continuing the last one's memories, and after
each phase navigates every task in the protocol's open arena (`experiment.run_phases`), all
seeds in one jit(vmap). Prints, per phase, true success with its 95 % Wilson interval, the
random walk's, and the outcome counts; after phase 1 of Experiment 2 the right answer is
"no_path" or "lost". Seed i's key is fold_in(key(--seed), --first + i), as in the sweep.
Each navigator of --navigators runs in its own program on the same keys, so on the same
memories and tasks (the exploration does not depend on the navigator).
"""

from __future__ import annotations

import argparse
import datetime
import json
import pathlib
import sys
import time


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--protocol", default="exp2_tour", help="a protocol with phases (default exp2_tour)")
    p.add_argument("--seeds", type=int, default=32)
    p.add_argument("--first", type=int, default=0, help="index of the first seed (default 0)")
    p.add_argument("--seed", type=int, default=0, help="base PRNG seed")
    p.add_argument("--quick", action="store_true", help="the protocol's quick settings")
    p.add_argument("--set", action="append", default=[], metavar="GROUP.FIELD=VALUE", help="override a setting")
    p.add_argument("--navigators", default=None,
                   help="comma-separated registered navigators (soiam_jax.navigators.registry) run on the same "
                        "memories (default: the protocol's)")
    p.add_argument("--out", default=None, help="write the per-phase rows as JSON here")
    argv_used = sys.argv[1:] if argv is None else argv
    args = p.parse_args(argv_used)
    import jax
    import numpy as np

    from soiam_jax import experiment, protocols, sweep

    try:
        protocol = protocols.get(args.protocol)
        if not protocol.navigate_in:
            raise ValueError(f"--protocol {protocol.name} learns in one phase: run it with scripts/sweep.py")
        if args.seeds < 1 or args.first < 0:
            raise ValueError(f"--seeds must be at least 1 and --first at least 0, got {args.seeds} and {args.first}")
        config = protocol.config("quick" if args.quick else "full", tuple(args.set))
        phases = tuple(experiment.load_world(config, scene) for scene in protocol.scenes)
        navigated = experiment.load_world(config, protocol.navigate_in)
        config.tasks_for(navigated)
        names = args.navigators.split(",") if args.navigators else [config.nav.navigator]
        configs = {name: config.replace({"nav.navigator": name}) for name in names}
    except (ValueError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2

    keys = sweep.seed_keys(args.seed, args.first + np.arange(args.seeds))
    results = {}
    for name, navigator_config in configs.items():
        rows, compiled, ran = _run(phases, protocol.scenes, navigated, navigator_config, keys)
        print(f"{protocol.name}, {name} navigator: {args.seeds} seeds (from {args.first}), compiled in {compiled:.0f} s, "
              f"ran in {ran:.0f} s on {jax.default_backend()}")
        for number, row in enumerate(rows, 1):
            print(f"  after phase {number} ({row['after']}): success {row['success']}/{row['runs']} = "
                  f"{100 * row['rate']:.1f} % [{100 * row['low']:.1f}, {100 * row['high']:.1f}], random walk "
                  f"{row['baseline_success']}, SPL {row['spl']:.2f}, outcomes {row['outcomes']}", flush=True)
        results[name] = dict(compile_s=compiled, run_s=ran, phases=rows)
        if args.out:  # after every navigator: nothing lost if stopped
            pathlib.Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            pathlib.Path(args.out).write_text(json.dumps(dict(
                protocol=protocol.name, seeds=args.seeds, first=args.first, seed=args.seed, overrides=args.set,
                quick=args.quick, command=" ".join(["python", "scripts/phases.py"] + list(argv_used)),
                tasks=list(config.eval.tasks), backend=jax.default_backend(), date=str(datetime.date.today()),
                navigators=results), indent=1))
    return 0


def _run(phases, scenes, navigated, config, keys):
    """(one row per phase, compile s, run s): every seed of `keys` in one compiled program."""
    import jax
    import numpy as np

    from soiam_jax import experiment, stats
    from soiam_jax.navigators import OUTCOMES

    def metrics(key):
        return [out["metrics"] for out in experiment.run_phases(phases, navigated, config, key)]

    t0 = time.perf_counter()
    program = jax.jit(jax.vmap(metrics)).lower(keys).compile()
    compiled = time.perf_counter() - t0
    t0 = time.perf_counter()
    outs = jax.device_get(program(keys))
    ran = time.perf_counter() - t0
    rows = []
    for scene, m in zip(scenes, outs):
        success, walk, outcome = np.asarray(m["success"]), np.asarray(m["baseline_success"]), np.asarray(m["outcome"])
        rate, low, high = stats.wilson(int(success.sum()), success.size)
        counts = {name: int((outcome == code).sum()) for code, name in enumerate(OUTCOMES) if (outcome == code).any()}
        rows.append(dict(after=scene, runs=int(success.size), success=int(success.sum()), rate=rate, low=low, high=high,
                         baseline_success=int(walk.sum()), spl=float(np.mean(m["spl"])), outcomes=counts,
                         per_task=success.sum(0).tolist()))
    return rows, compiled, ran


if __name__ == "__main__":
    sys.exit(main())
