"""Place recognition on a protocol's own exploration, per matcher, from ground truth.

    python scripts/diagnose_recognition.py                    # Exp 4, 16 seeds
    python scripts/diagnose_recognition.py --seeds 64 --out results/recognition.json

Views at the spawn (facing anywhere) and at each place's site are matched to the nearest
exploration image by the paper's raw centre window and by the shift-tolerant matcher
(`soiam_jax.views`); the table says how often the heading / position found is right
(`soiam_jax.report.recognition`). Seeds are keys fold_in(key(--seed), i), as in the sweep.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--protocol", default="exp4", help="a guided protocol of soiam_jax.protocols (default exp4)")
    p.add_argument("--seeds", type=int, default=16)
    p.add_argument("--seed", type=int, default=0, help="base PRNG seed")
    p.add_argument("--starts", type=int, default=64, help="start views per seed")
    p.add_argument("--per-box", type=int, default=16, help="views per place site and seed")
    p.add_argument("--out", default=None, help="write the rows as JSON here")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    import jax
    import numpy as np

    from soiam_jax import experiment, protocols, sweep
    from soiam_jax.report import recognition

    try:
        config = protocols.get(args.protocol).config("full")
        if args.seeds < 1:
            raise ValueError(f"--seeds must be at least 1, got {args.seeds}")
        if config.explore.policy != "guide":
            raise ValueError(f"--protocol {args.protocol} explores by random walk; the table needs guided legs")
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    world = experiment.load_world(config)
    fn = recognition.seed_program(world, config, args.starts, args.per_box)
    t0 = time.perf_counter()
    errors = jax.device_get(fn(sweep.seed_keys(args.seed, np.arange(args.seeds))))
    rows = recognition.table(errors)
    print(f"{args.protocol}, {args.seeds} seeds ({time.perf_counter() - t0:.0f} s, {jax.default_backend()}):")
    print(recognition.markdown(rows))
    if args.out:
        pathlib.Path(args.out).write_text(json.dumps(dict(protocol=args.protocol, seeds=args.seeds, seed=args.seed,
                                                          backend=jax.default_backend(), rows=rows), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
