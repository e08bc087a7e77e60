"""The main job, from a clone: `python scripts/sweep.py --help` (the same as the installed
`soiam-sweep`; the code is `soiam_jax.cli.sweep`)."""

import sys

from soiam_jax.cli.sweep import build, main, parse  # noqa: F401  (tests call main(argv))

if __name__ == "__main__":
    sys.exit(main())
