"""The main job: many seeds of the SOIAM navigation experiment, sharded, checkpointed, resumable.

    soiam-sweep                                   # installed; or python scripts/sweep.py from a clone
    python scripts/sweep.py                       # 64 seeds of the guided tour, the repeat navigator
    python scripts/sweep.py --navigator paper     # the same with the paper's navigator
    python scripts/sweep.py --seeds 512 --chunk 128 --scene exp3_symbols --set nav.goal_by=word
    python scripts/sweep.py --protocol exp4 --seeds 256  # one of the paper's experiments (soiam_jax.protocols)
    python scripts/sweep.py --resume runs/20261214-101500   # finish an interrupted sweep
    python scripts/sweep.py --quick               # a small, fast sweep (8 seeds, short runs)

Writes results.json, results.csv, summary.png, config.json and orbax checkpoints (one per
chunk) under --out; `soiam_jax.checkpoint.load(out, seed=i)` gives one seed's memories back.
Every error in the arguments is reported in one line before anything is compiled.
"""

from __future__ import annotations

import argparse
import datetime
import os
import pathlib
import sys

DEFAULT_PROTOCOL = "tour"  # soiam_jax.protocols.tour: a guided leg to every place, then each place by image


def parse(argv):
    from soiam_jax import protocols
    from soiam_jax.navigators import registry

    single = [name for name, pr in protocols.PROTOCOLS.items() if len(pr.scenes) == 1 and not pr.navigate_in]
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=None, help="number of seeds (default 64; 8 with --quick)")
    p.add_argument("--protocol", default=None, help=f"a single-phase protocol of soiam_jax.protocols: "
                   f"{', '.join(single)} (default {DEFAULT_PROTOCOL}; the others run with scripts/phases.py)")
    p.add_argument("--navigator", default=None, choices=registry.names(),
                   help="a registered navigator (nav.navigator, soiam_jax.navigators.registry; default: the protocol's)")
    p.add_argument("--scene", default=None, help="a scene name from scenes/, procedural:<split>:<index> (soiam_jax.world.procedural) or an MJCF path (default exp1_blocks)")
    p.add_argument("--explore-steps", type=int, default=None, help="exploration moves per seed")
    p.add_argument("--tasks", default=None, help="navigation tasks per seed, 'start>goal,...' (start: spawn, a place "
                   "or train:K; goal: a place or train:K)")
    p.add_argument("--out", default=None, help="output directory (default runs/<timestamp> in the current directory)")
    p.add_argument("--resume", default=None, metavar="DIR", help="finish the sweep in DIR with its own settings")
    p.add_argument("--chunk", type=int, default=64, help="seeds per device batch (bounds memory; default 64)")
    p.add_argument("--seed", type=int, default=0, help="base PRNG seed (seed i uses fold_in(key(base), i))")
    p.add_argument("--split", default=None, choices=("train", "test"),
                   help="whose seeds (soiam_jax.splits): test, the held-out seeds every reported number uses (the "
                        "default), or train, the seeds settings are tuned on")
    p.add_argument("--noise-free", action="store_true",
                   help="no wheel slip and every task from the spawn itself (world.action_noise=0, eval.spawn_jitter=0): "
                        "the teaching's own conditions")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="any config field as group.field=value, e.g. nav.sigma=3 (soiam_jax.config)")
    p.add_argument("--quick", action="store_true", help="small and fast: 8 seeds, the protocol's quick settings")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar and one line on stdout, where the results went (errors still on stderr)")
    p.add_argument("--print-config", action="store_true",
                   help="print every config field of this run (group.field = value  # help) and exit")
    p.add_argument("--distributed", action="store_true",
                   help="multi-host: call jax.distributed.initialize() first (one process per host)")
    return p.parse_args(argv)


def build(args):
    """(config, seeds, out, chunk, base_seed, resume, split) from the arguments; ValueError on bad input."""
    from soiam_jax import checkpoint, experiment, protocols, splits

    if args.resume:
        out = pathlib.Path(args.resume)
        config, meta = checkpoint.read_config(out), checkpoint.read_meta(out)
        given = [flag for flag, value in (("--seeds", args.seeds), ("--scene", args.scene), ("--tasks", args.tasks),
                                          ("--protocol", args.protocol), ("--navigator", args.navigator),
                                          ("--explore-steps", args.explore_steps), ("--out", args.out),
                                          ("--split", args.split))
                 if value is not None] + (["--set"] if args.set else []) + (["--quick"] if args.quick else []) \
            + (["--noise-free"] if args.noise_free else [])
        if given:
            raise ValueError(f"--resume uses the sweep's own settings; drop {', '.join(given)}")
        return config, meta["seeds"], out, meta["chunk"], meta["base_seed"], True, meta.get("split", "train")
    flags = [f"{path}={value}" for path, value in (("world.scene", args.scene), ("explore.moves", args.explore_steps),
                                                   ("eval.tasks", args.tasks), ("nav.navigator", args.navigator))
             if value is not None]
    if args.noise_free:
        flags += ["world.action_noise=0", "eval.spawn_jitter=0"]
    protocol = protocols.get(args.protocol or DEFAULT_PROTOCOL)
    if len(protocol.scenes) > 1 or protocol.navigate_in:
        raise ValueError(f"--protocol {protocol.name} learns in {len(protocol.scenes)} phases, the sweep in one: "
                         f"run it with scripts/phases.py --protocol {protocol.name}")
    config = protocol.config("quick" if args.quick else "full", flags + list(args.set))
    if args.print_config:
        return config, None, None, None, None, False, None
    seeds = args.seeds if args.seeds is not None else (8 if args.quick else 64)
    if seeds < 1:
        raise ValueError(f"--seeds must be at least 1, got {seeds}")
    if args.chunk < 1:
        raise ValueError(f"--chunk must be at least 1, got {args.chunk}")
    out = pathlib.Path(args.out or pathlib.Path.cwd() / "runs" / datetime.datetime.now().strftime("%Y%m%d-%H%M%S"))
    experiment.check(config, experiment.load_world(config))  # scene, task and guide errors before any compilation
    from soiam_jax import sweep
    sweep.check_out_dir(out, resume=False)
    return config, seeds, out, args.chunk, args.seed, False, args.split or splits.REPORTING_DEFAULT


def main(argv=None) -> int:
    """The command line: one-line errors exit 2, an interrupt 130 (with how to resume)."""
    args = parse(sys.argv[1:] if argv is None else argv)
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    import jax

    if args.distributed:
        jax.distributed.initialize()
    from soiam_jax import programs, sweep

    programs.enable_cache()  # traced and compiled programs on disk: a second sweep of a config starts at once

    try:
        config, seeds, out, chunk, base_seed, resume, split = build(args)
    except (ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.print_config:
        from soiam_jax.config import describe

        print(describe(config))
        return 0
    say = (lambda *a, **k: None) if args.quiet else print
    say(f"sweep: {seeds} {split} seeds of {config.world.scene} ({config.explore.policy} exploration, "
        f"{config.explore.moves} moves, {config.nav.navigator} navigator), "
        f"{jax.device_count()} {jax.default_backend()} device(s) -> {out}", flush=True)
    try:
        results = sweep.run(config, seeds, out, chunk=chunk, base_seed=base_seed,
                            progress=not (args.no_progress or args.quiet), resume=resume, split=split)
    except KeyboardInterrupt:
        from soiam_jax import checkpoint

        saved = len(checkpoint.completed_chunks(out)) if (out / "config.json").exists() else 0
        command = "soiam-sweep" if os.path.basename(sys.argv[0]) == "soiam-sweep" else "python scripts/sweep.py"
        print(f"\ninterrupted: {saved} chunk(s) of seeds are saved in {out}; finish the sweep with\n"
              f"  {command} --resume {out}", file=sys.stderr)
        return 130
    t = results["timing"]
    say(results["table"])
    say(f"compile {t['compile_s']:.1f} s, run {t['run_s']:.1f} s "
        f"({seeds / max(t['run_s'], 1e-9):.2f} seeds/s)")
    print(f"results: {out / 'results.json'}, {out / 'results.csv'}; plots: {', '.join(results['plots']) or 'none'}")
    say(f"checkpoints: {out / 'checkpoints'} (soiam_jax.checkpoint.load('{out}', seed=0))")
    return 0


if __name__ == "__main__":
    sys.exit(main())
