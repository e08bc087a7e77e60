"""Reproduce the paper's Experiments 1-4 (Sec. 5) over many seeds, beside the paper's numbers.

    python scripts/reproduce.py                  # full: 32 test-split seeds of every experiment
    python scripts/reproduce.py --quick          # 3 seeds, short explorations: minutes on 2 CPU cores
    python scripts/reproduce.py --seeds 64 --out results/full --only exp1,exp4
    python scripts/reproduce.py --set nav.moves=30          # any config field (soiam_jax.config), every experiment

Writes into --out (default results/): REPORT.md (the paper's numbers and ours side by side,
with 95 % intervals: Wilson for rates, mean +- Student's t s.e. over seeds for counts), results.json
(every number of the report, per-seed rows, configs, versions, timings), figures (*.png) and one
navigation episode per experiment as an animated GIF.

What runs (Tangruamsub et al., IEICE 2012, Sec. 5; scenes/ holds the arenas):
  Exp 1  exp1_blocks, random walk: image clusters (also after exactly the paper's 40 images x 20
         windows = 800 sub-images), cluster representatives, associations, map, and navigation
         from the 1st training image to the 40th and the 100th (Fig. 12), plus spawn -> each block.
  Exp 2  phase 1 in exp2_phase1 (red wall), phase 2 in exp2_phase2 (blue wall) continuing from
         phase 1's memories; one -> two evaluated in exp2_open after phase 1 (expected: no path)
         and after phase 2 (expected: reached).
  Exp 3  exp3_symbols, goals by word: "ichi kara ni e ite", "san kara yon e ite" and the English
         forms, parsed with symbols.parse_command.
  Exp 4  exp3_symbols, guided exploration (one leg per numbered box, each first turning the
         robot around at the centre: soiam_jax.protocols.EXP4), spawn -> room by its name
         (Table 2: about 90 %).
  Robustness: more image noise, action noise (Exp 1 arena), a start never seen in training and
         an unreachable goal (Exp 2 after phase 1): every run ends with a recorded outcome.

Seeds are vmapped: every experiment phase is one jit(vmap) call over all seeds; seed i's key is
fold_in(fold_in(key(--seed), i), experiment), so results do not depend on which experiments run.
Tracing the vmapped navigation takes about a minute per experiment on 2 CPU cores, so each
traced program is saved with jax.export beside XLA's persistent cache (SOIAM_JAX_CACHE,
default ~/.cache/soiam_jax/xla) and reloaded while the library and the scenes are unchanged;
programs compile in a thread pool while the next one is traced. The first run after a change
of the library therefore traces and compiles everything (on 2 shared CPU cores about 5-10
minutes with --quick); a repeated run starts in seconds. --quick also sets XLA's CPU
optimisation level to 0 (unless XLA_FLAGS sets it): compiling is then about 3x faster and
running about 2.5x slower, the better trade for a few seeds. Timings are per phase, measured
with block_until_ready, compilation apart. The work is done by soiam_jax.report.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

from soiam_jax import splits
from soiam_jax.report import run
from soiam_jax.report.configs import build_configs
from soiam_jax.report.paper import EXPERIMENTS, SIZES

ROOT = pathlib.Path(__file__).resolve().parent.parent


def parse(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--quick", action="store_true",
                   help="3 seeds, short explorations, XLA CPU optimisation level 0 (compiles 3x faster)")
    p.add_argument("--seeds", type=int, default=None, help="seeds per experiment (default 32; 3 with --quick)")
    p.add_argument("--out", default=None, help="output folder (default results/)")
    p.add_argument("--only", default=",".join(EXPERIMENTS), help="comma-separated subset of exp1,exp2,exp3,exp4")
    p.add_argument("--seed", type=int, default=0, help="base PRNG seed")
    p.add_argument("--split", default=splits.REPORTING_DEFAULT, choices=tuple(splits.SPLITS),
                   help="whose seeds: test (held out, the default: the report's numbers) or train (tuning)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a config field (group.field=value, soiam_jax.config) for every experiment; it wins over this script's own settings")
    p.add_argument("--no-robustness", action="store_true", help="skip the extra noise runs of Exp 1")
    p.add_argument("--no-gif", action="store_true", help="skip the GIFs")
    p.add_argument("--threads", type=int, default=2, help="compile threads (default 2)")
    p.add_argument("--report-only", action="store_true",
                   help="rewrite REPORT.md from the results.json in --out, running nothing")
    p.add_argument("--no-export-cache", action="store_true",
                   help="always trace the programs (do not load or save them with jax.export)")
    return p.parse_args(argv)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse(argv)
    mode = "quick" if args.quick else "full"
    if args.quick and "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
        # A few seeds: compiling dominates, and XLA's CPU backend compiles about 3x faster at
        # level 0 while running about 2.5x slower. (Must be set before jax starts.)
        os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    only = [e.strip() for e in args.only.split(",") if e.strip()]
    bad = [e for e in only if e not in EXPERIMENTS]
    if bad or not only:
        print(f"error: --only takes a subset of {','.join(EXPERIMENTS)}, got {args.only!r}", file=sys.stderr)
        return 2
    sizes = dict(SIZES[mode])
    seeds = args.seeds if args.seeds is not None else sizes["seeds"]
    if seeds < 1:
        print(f"error: --seeds must be at least 1, got {seeds}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out) if args.out else ROOT / "results"
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / ".write-test").write_text("ok")
        (out / ".write-test").unlink()
    except OSError as error:
        print(f"error: --out {out} is not writable ({error})", file=sys.stderr)
        return 2

    if args.report_only:
        try:
            saved = json.loads((out / "results.json").read_text())
        except (OSError, ValueError) as error:
            print(f"error: --report-only needs {out / 'results.json'} ({error})", file=sys.stderr)
            return 2
        print(run.rewrite_report(out, saved).split("## Experiment 1")[0])
        return 0

    wall0 = time.perf_counter()
    run.setup_jax()
    try:  # errors before anything is compiled
        configs, worlds = build_configs(only, sizes, args.quick, args.set)
    except (ValueError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    results, report = run.reproduce(
        configs, worlds, only=only, mode=mode, seeds=seeds, base_seed=args.seed, out=out, threads=args.threads,
        export_cache=not args.no_export_cache, no_robustness=args.no_robustness, no_gif=args.no_gif,
        command=" ".join(["python", "scripts/reproduce.py"] + argv), wall0=wall0, split=args.split)
    print(report.split("## Experiment 1")[0])
    print(f"done in {results['timing']['total_wall_s']:.0f} s: {out / 'REPORT.md'}, {out / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
