"""Command lines installed with the package (`[project.scripts]` in pyproject.toml):
`soiam-sweep` is `python scripts/sweep.py` (`soiam_jax.cli.sweep`)."""
