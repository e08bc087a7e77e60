"""Scan carries that start batched: a shorter trace of every vmapped experiment program."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def like_key(tree, key: jax.Array):
    """`tree` with the same values, batched wherever `key` is (under `vmap`).

    Under `vmap`, a scan whose carry starts unbatched and turns batched in its body is
    batched again, body and nested scans (MJX's physics among them) included, once per
    carry that turns. Starting the carry batched traces each body once: about an eighth
    less tracing per experiment program (docs/findings.md). `where(p, x, x)` is `x`
    bit for bit, and XLA removes it."""
    data = jax.random.key_data(key) if jnp.issubdtype(key.dtype, jax.dtypes.prng_key) else key
    same = jnp.ravel(data)[0] == jnp.ravel(data)[0]
    return jax.tree.map(lambda x: jnp.where(same, x, x), tree)
