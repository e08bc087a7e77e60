"""SOIAM memory layer (paper Sec. 4.1) as fixed-capacity, pure-functional JAX state.

The memory is a graph of nodes stored in padded arrays of static shape: a node keeps its
slot until it is deleted (slots are stable, nothing is re-indexed) and a cluster is a
connected component of the node graph. `step` applies one input by the rules of Sec. 4.1
with the resolutions of docs/design.md:

  step 1   an empty memory (fewer than two nodes) simply inserts
  step 3   s1, s2 = nearest and second-nearest live node (Eq. 1-2 print arg max; nearest
           means arg min, as in SOINN). Insert if ||x-W_s1|| > T_s1 OR ||x-W_s2|| > T_s2.
  step 4   new node W=x, M=1, et=0 in the lowest free slot; steps 5-10 are then skipped
           ("go to step 2"). T is never stored: it is computed from Eq. 12 when needed.
  step 3   M_s1 += 1 only when no node is inserted (SOINN), so W_s1 stays the running mean
           of the inputs it won; `Params.literal_win_count` counts every win (paper order).
  step 5   create edge s1-s2 if missing and set its age to 0 (an existing one is reset too)
  step 6   age of every edge of s1 += 1 (after the reset, as in SOINN)
  step 7   et of every live node += 1 (`Params.idle_et`: et of s1 is then reset to 0,
           so et is idle time rather than age -- a SOINN-family option, off by default)
  step 8   W_s1 += (x-W_s1)/M_s1; W_t += (x-W_t)/(c*M_s1) for neighbours t of s1 after
           steps 5-6 (delta_t is undefined in the paper; E-SOINN's rule, c=neighbor_rate)
  step 9   delete edges older than age_max (only s1's edges aged, so only its row)
  step 10  delete nodes with <= 1 neighbour and et > et_max; with `density_guard` g > 0 a
           node with exactly one neighbour survives if M >= g*mean(M) (SOINN's density
           test; isolated nodes are always deleted). g = 0 is the paper's literal rule.
           `cleanup_period` k > 1 runs step 10 only on every k-th input (SOINN's lambda).
  step 11  `finalize`: cap every cluster at node_limit nodes without splitting it.
  Eq. 12   T_i = max distance to i's neighbours, else min distance to any other live node
  Eq. 13   prototype = live node of a cluster nearest to the cluster's unweighted mean

Full memory: an input that needs a new node is counted in `info.overflow` and learned
by the winner (steps 5-10) instead. A non-finite input leaves the state unchanged and sets
`info.rejected`. Every write is a masked row or element update, never a select over the
whole state, so `step` stays cheap under `vmap` and inside `lax.scan`.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

Array = jax.Array
_NO_EDGE = -1


def _cast(value, dtype, name):
    """value as a NumPy array of dtype; an integer field given a fraction is an error, so
    that Params(age_max=50.7) does not silently become 50."""
    array = np.asarray(value)
    if np.issubdtype(dtype, np.integer) and np.any(array != np.round(array)):
        raise ValueError(f"parameter {name} must be a whole number, got {value}")
    return array.astype(dtype)


def cast_fields(params, dtypes: dict) -> None:
    """Give the fields of a frozen parameter dataclass their dtypes (in __post_init__).
    Only concrete values are cast: JAX rebuilds pytrees from tracers and placeholder
    objects when it flattens and unflattens them."""
    for name, dtype in dtypes.items():
        value = getattr(params, name)
        if isinstance(value, (bool, int, float, np.ndarray, np.generic)):
            object.__setattr__(params, name, _cast(value, dtype, name))
        elif isinstance(value, jax.Array) and not isinstance(value, jax.core.Tracer):
            object.__setattr__(params, name, jnp.asarray(_cast(np.asarray(value), dtype, name)))


def _pytree_dataclass(cls):
    """Frozen dataclass whose fields are all pytree leaves (arrays)."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = [f.name for f in dataclasses.fields(cls)]
    return jax.tree_util.register_dataclass(cls, data_fields=fields, meta_fields=[])


@_pytree_dataclass
class Params:
    """Numeric hyper-parameters of the memory layer: a pytree of array scalars.

    Because every field is an array leaf, a batch of Params can be `vmap`ped (a
    hyper-parameter sweep) and new values never trigger recompilation.
    """

    age_max: Any = 50  # step 9: edges older than this are deleted
    et_max: Any = 100  # step 10: effective-time limit for deleting nodes with <= 1 neighbour
    node_limit: Any = 64  # step 11: most nodes a cluster keeps after `finalize`
    neighbor_rate: Any = 100.0  # step 8: c in delta_t = 1 / (c * M_s1)
    density_guard: Any = 0.0  # step 10: SOINN's keep-if-M >= g*mean(M); 0 = literal paper
    literal_win_count: Any = False  # step 3: also count M_s1 += 1 when inserting
    idle_et: Any = False  # step 7: reset et of the winner (idle time, not age)
    cleanup_period: Any = 1  # step 10 runs on every k-th input only (SOINN's lambda); 1 = paper

    @classmethod
    def soinn(cls, **overrides) -> "Params":
        """The SOINN-family options together (density guard, clean-up every 50 inputs,
        idle-time et): fewer noise clusters than the literal rules on the 2-D SOINN set
        (README, "Behaviour on known data")."""
        options = dict(age_max=50, et_max=50, density_guard=1.0, cleanup_period=50, idle_et=True)
        return cls(**{**options, **overrides})

    def __post_init__(self):
        dtypes = dict(age_max=np.int32, et_max=np.int32, node_limit=np.int32,
                      neighbor_rate=np.float32, density_guard=np.float32,
                      literal_win_count=np.bool_, idle_et=np.bool_, cleanup_period=np.int32)
        cast_fields(self, dtypes)


@_pytree_dataclass
class MemoryState:
    """The memory's nodes and edges as padded arrays. Shapes give capacity C and dim D.

    Only slots with `alive` set hold nodes; the contents of dead slots are ignored.
    `edge_age[i, j]` is the age of edge i-j (symmetric), -1 where there is no edge; dead
    slots never have edges. `sq_norm`, `degree` and `neighbour_sum` are caches derived from
    the first five fields, kept so that a step costs a few matrix-vector products plus
    O(capacity) work: the squared norms (taken around `origin`, so that float32 does not
    cancel for data far from 0) turn distance searches into products; the degree and the
    sum of neighbour slots find the single neighbour of a node deleted in step 10.
    """

    weights: Array  # [C, D] float, W_i
    alive: Array  # [C] bool
    wins: Array  # [C] int32, M_i (accumulated wins)
    et: Array  # [C] int32, effective time
    edge_age: Array  # [C, C] int32, -1 = no edge
    sq_norm: Array  # [C] float, cache: ||W_i - origin||^2
    degree: Array  # [C] int32, cache: number of neighbours of i
    neighbour_sum: Array  # [C] int32, cache: sum of the slot ids of i's neighbours
    steps: Array  # [] int32, finite inputs seen (for `Params.cleanup_period`)
    origin: Array  # [D] the first input learned: distances are expanded around it

    @property
    def capacity(self) -> int:
        return self.weights.shape[-2]

    @property
    def dim(self) -> int:
        return self.weights.shape[-1]


@_pytree_dataclass
class StepInfo:
    """What one `step` did (all scalars; batched under `vmap`)."""

    inserted: Array  # a new node was created for the input
    winner: Array  # s1, -1 when the memory had fewer than two nodes or input rejected
    second: Array  # s2, -1 likewise
    dist: Array  # ||x - W_s1|| (inf when there was no winner)
    overflow: Array  # the input needed a new node but the memory was full
    rejected: Array  # the input was not finite; the state is unchanged
    deleted: Array  # number of nodes removed by step 10


def init(capacity: int = 256, dim: int = 576, dtype=jnp.float32) -> MemoryState:
    """An empty memory with room for `capacity` nodes of dimension `dim` (float32 weights
    unless `dtype` says otherwise; float64 needs `jax_enable_x64`)."""
    if int(capacity) < 2:
        raise ValueError(f"capacity must be at least 2 (step 1 starts with two nodes), got {capacity}")
    if int(dim) < 1:
        raise ValueError(f"dim must be positive, got {dim}")
    c, d = int(capacity), int(dim)
    return MemoryState(
        weights=jnp.zeros((c, d), dtype),
        alive=jnp.zeros((c,), bool),
        wins=jnp.zeros((c,), jnp.int32),
        et=jnp.zeros((c,), jnp.int32),
        edge_age=jnp.full((c, c), _NO_EDGE, jnp.int32),
        sq_norm=jnp.zeros((c,), dtype),
        degree=jnp.zeros((c,), jnp.int32),
        neighbour_sum=jnp.zeros((c,), jnp.int32),
        steps=jnp.zeros((), jnp.int32),
        origin=jnp.zeros((d,), dtype),
    )


def _check_input(state: MemoryState, x: Array, ndim: int, what: str) -> None:
    """Trace-time shape check: a wrong dimension is a ValueError, not a broadcast."""
    shape = jnp.shape(x)
    if len(shape) != ndim or shape[-1] != state.dim:
        want = "(dim,)" if ndim == 1 else "(T, dim)"
        raise ValueError(f"{what} expects an input of shape {want} with dim={state.dim}, got shape {shape}")


def _sq_dist(weights: Array, x: Array) -> Array:
    """Squared Euclidean distance from x [D] to every row of weights [C, D]."""
    return jnp.sum(jnp.square(weights - x), axis=-1)


def refresh_caches(state: MemoryState) -> MemoryState:
    """Recompute the derived fields (sq_norm, degree, neighbour_sum) from the others; for
    states edited by hand and after bulk edits such as `finalize`."""
    adjacent = state.edge_age >= 0
    slots = jnp.arange(state.capacity, dtype=jnp.int32)
    return dataclasses.replace(
        state,
        sq_norm=jnp.sum(jnp.square(state.weights - state.origin), axis=-1),
        degree=jnp.sum(adjacent, axis=1).astype(jnp.int32),
        neighbour_sum=jnp.sum(jnp.where(adjacent, slots[None, :], 0), axis=1).astype(jnp.int32),
    )


# Rows of the weight matrix are read and written CHUNK at a time, so the cost of a step
# follows the number of neighbours rather than the capacity.
CHUNK = 16


def _compact(mask: Array) -> Array:
    """Slots where mask is set, in increasing order, padded with C (out of range) to C+CHUNK
    so that every CHUNK-long slice is in range."""
    c = mask.shape[0]
    position = jnp.where(mask, jnp.cumsum(mask) - 1, c + CHUNK)
    return jnp.full(c + CHUNK, c, jnp.int32).at[position].set(jnp.arange(c, dtype=jnp.int32), mode="drop")


def _chunk_sq_dist(weights: Array, slots: Array, w: Array) -> Array:
    """Exact squared distances ||W_j - w||^2 for the slots j of one chunk (+inf for padding)."""
    rows = weights.at[slots].get(mode="fill", fill_value=0.0)
    sq = jnp.sum(jnp.square(rows - w), axis=-1)
    return jnp.where(slots < weights.shape[0], sq, jnp.inf)


def _write_chunk(weights, sq_norm, slots, x, rates, origin):
    """W_j += rate_j * (x - W_j) for one chunk of slots (rate 1 writes x itself), in place,
    refreshing the cached squared norms. Out-of-range slots are padding."""
    rows = weights.at[slots].get(mode="fill", fill_value=0.0)
    rows = jnp.where(rates[:, None] == 1.0, x, rows + rates[:, None] * (x - rows))
    weights = weights.at[slots].set(rows, mode="drop")
    sq_norm = sq_norm.at[slots].set(jnp.sum(jnp.square(rows - origin), axis=-1), mode="drop")
    return weights, sq_norm


@jax.custom_batching.custom_vmap
def _write_rows(weights, sq_norm, slots, count, x, rates, origin):
    """Steps 4 and 8 as row writes: `_write_chunk` over the first `count` entries of
    `slots` (padded with out-of-range slots), CHUNK rows at a time. The first chunk is
    written unconditionally, later ones (more than CHUNK-1 neighbours) in a loop."""
    weights, sq_norm = _write_chunk(weights, sq_norm, slots[:CHUNK], x, rates[:CHUNK], origin)

    def body(carry):
        w, n, k = carry
        chunk = jax.lax.dynamic_slice(slots, (k,), (CHUNK,))
        w, n = _write_chunk(w, n, chunk, x, jax.lax.dynamic_slice(rates, (k,), (CHUNK,)), origin)
        return w, n, k + CHUNK

    weights, sq_norm, _ = jax.lax.while_loop(lambda c: c[2] < count, body, (weights, sq_norm, jnp.int32(CHUNK)))
    return weights, sq_norm


@_write_rows.def_vmap
def _write_rows_batched(axis_size, in_batched, weights, sq_norm, slots, count, x, rates, origin):
    """Batched `_write_rows`: one loop for the whole batch, until the memory with the most
    rows is done. (A vmapped while_loop would select between the old and new weights of
    every memory at every iteration, copying the whole batch.)"""
    args = [a if batched else jnp.broadcast_to(a, (axis_size,) + jnp.shape(a))
            for a, batched in zip((weights, sq_norm, slots, count, x, rates, origin), in_batched)]
    weights, sq_norm, slots, count, x, rates, origin = args
    chunk = jax.vmap(_write_chunk)
    weights, sq_norm = chunk(weights, sq_norm, slots[:, :CHUNK], x, rates[:, :CHUNK], origin)

    def body(carry):
        w, n, k = carry
        w, n = chunk(w, n, jax.lax.dynamic_slice_in_dim(slots, k, CHUNK, axis=1), x,
                     jax.lax.dynamic_slice_in_dim(rates, k, CHUNK, axis=1), origin)
        return w, n, k + CHUNK

    most = jnp.max(count)
    weights, sq_norm, _ = jax.lax.while_loop(lambda c: c[2] < most, body, (weights, sq_norm, jnp.int32(CHUNK)))
    return (weights, sq_norm), (True, True)


def _dots_with_rows(weights: Array, rows: Array) -> Array:
    """rows @ weights.T for a few rows [k, D] -> [k, C]. On GPUs one product reads the
    weights once for all k rows; XLA's CPU backend runs k matrix-vector products faster
    than one skinny matrix product."""
    return jax.lax.platform_dependent(
        weights, rows,
        cpu=lambda w, r: jnp.stack([w @ r[k] for k in range(r.shape[0])]),
        default=lambda w, r: jnp.einsum("cd,kd->kc", w, r))


def _set(a: Array, index, value, gate) -> Array:
    """a[index] = value where gate, as one in-place element/row write."""
    return a.at[index].set(jnp.where(gate, value, a[index]))


def step(params: Params, state: MemoryState, x: Array) -> tuple[MemoryState, StepInfo]:
    """Learn one input x [dim] by steps 1-10 of Sec. 4.1. Pure; jit/vmap/scan-able.

    Cost: one matrix-vector product over the weights, plus work proportional to the
    neighbours of the two winners; every write is an in-place row or element update.
    """
    _check_input(state, x, 1, "step")
    dtype = state.weights.dtype
    x = jnp.asarray(x, dtype)
    c = state.capacity
    slots = jnp.arange(c, dtype=jnp.int32)
    # Huge finite inputs would overflow the squared norms: reject them with the non-finite.
    finite = jnp.all(jnp.isfinite(x)) & jnp.isfinite(jnp.sum(jnp.square(x - state.origin)))
    x = jnp.where(finite, x, 0.0)
    w, alive, wins, et, edge_age = state.weights, state.alive, state.wins, state.et, state.edge_age
    sq_norm, degree, nsum = state.sq_norm, state.degree, state.neighbour_sum

    # Step 3 (Eq. 1-2 as arg min). Distances come from one product W @ x and the cached
    # norms; the winners' own distances are then recomputed exactly from their rows.
    # Expanded around the origin o: ||W-x||^2 = ||W-o||^2 - 2 (W-o).(x-o) + ||x-o||^2.
    origin = jnp.where(jnp.any(alive) | ~finite, state.origin, x)  # the first input becomes o
    xo = x - origin
    approx = jnp.where(alive, sq_norm - 2.0 * (w @ xo - origin @ xo) + jnp.sum(jnp.square(xo)), jnp.inf)
    s1 = jnp.argmin(approx).astype(jnp.int32)
    s2 = jnp.argmin(approx.at[s1].set(jnp.inf)).astype(jnp.int32)
    sq12 = _chunk_sq_dist(w, jnp.stack([s1, s2]), x)
    sq1, sq2 = sq12[0], sq12[1]

    # Eq. 12 for s1 and s2 from the products W @ W_s (a loop over only the nearby
    # rows would read less, but a loop that reads the weights makes XLA copy them).
    winners = jnp.stack([s1, s2])
    centred = w[winners] - origin
    dots = _dots_with_rows(w, centred) - (centred @ origin)[:, None]  # [2, C]: (W_s-o).(W_j-o)

    def threshold(k):
        s = winners[k]
        pair = jnp.maximum(sq_norm + sq_norm[s] - 2.0 * dots[k], 0.0)
        nb = edge_age[s] >= 0
        others = alive & (slots != s)
        return jnp.where(degree[s] > 0, jnp.max(jnp.where(nb, pair, -jnp.inf)),
                         jnp.min(jnp.where(others, pair, jnp.inf)))

    bootstrap = jnp.sum(alive) < 2
    t1 = threshold(0)
    t2 = threshold(1)
    needs_node = bootstrap | (sq1 > t1) | (sq2 > t2)
    free = jnp.argmin(alive).astype(jnp.int32)  # lowest free slot
    has_free = ~alive[free]
    insert = finite & needs_node & has_free
    overflow = finite & needs_node & ~has_free
    learn = finite & ~bootstrap & ~insert  # steps 5-10 (a full memory learns instead)

    # Step 3: M_s1 += 1 (paper order: also when inserting, behind a flag).
    counts_win = learn | (params.literal_win_count & insert & ~bootstrap)
    wins = wins.at[s1].add(counts_win.astype(jnp.int32))

    # Step 4: the new node (a free slot never has edges, so edge_age needs no write).
    alive = _set(alive, free, True, insert)
    wins = _set(wins, free, 1, insert)
    et = _set(et, free, 0, insert)
    degree = _set(degree, free, 0, insert)
    nsum = _set(nsum, free, 0, insert)

    # Steps 5-6: connect s1-s2 with age 0, then age every edge of s1.
    old_row = edge_age[s1]
    row = _set(old_row, s2, 0, learn)
    row = jnp.where(learn & (row >= 0), row + 1, row)
    neighbours = row >= 0

    # Step 7: effective time of every live node.
    et = jnp.where(learn & alive, et + 1, et)
    et = _set(et, s1, 0, learn & params.idle_et)

    # Steps 4 and 8 as one list of row writes: the new node's row is x; otherwise the
    # winner moves by 1/M_s1 and its neighbours (after steps 5-6) by 1/(c*M_s1).
    m = wins[s1].astype(dtype)
    movers = neighbours & learn
    head = jnp.where(insert, free, jnp.where(learn, s1, c))
    targets = jnp.concatenate([head[None], _compact(movers)])
    rates = jnp.full(targets.shape, 1.0 / (params.neighbor_rate * m), dtype)
    rates = rates.at[0].set(jnp.where(insert, 1.0, 1.0 / m).astype(dtype))
    w, sq_norm = _write_rows(w, sq_norm, targets, 1 + jnp.sum(movers), x, rates, origin)

    # Step 9: drop s1's edges older than age_max, and update the degree caches.
    row = jnp.where(learn & (row > params.age_max), _NO_EDGE, row)
    gained = (row >= 0).astype(jnp.int32) - (old_row >= 0).astype(jnp.int32)  # per neighbour j
    degree = (degree + gained).at[s1].add(jnp.sum(gained).astype(jnp.int32))
    nsum = (nsum + gained * s1).at[s1].add(jnp.sum(gained * slots).astype(jnp.int32))

    # Step 10: delete nodes with <= 1 neighbour whose effective time is over et_max.
    steps = state.steps + finite.astype(jnp.int32)
    period = jnp.maximum(params.cleanup_period, 1)
    # Period 1 is the paper's step 10 (after learning only); a SOINN-style period k > 1
    # cleans up on every k-th input, whether or not that input inserted a node.
    cleanup = jnp.where(period > 1, finite & ~bootstrap & (steps % period == 0), learn)
    candidate = cleanup & alive & (degree <= 1) & (et > params.et_max)
    mean_wins = jnp.sum(jnp.where(alive, wins, 0)) / jnp.maximum(jnp.sum(alive), 1)
    guarded = (params.density_guard > 0) & (degree == 1) & (wins >= params.density_guard * mean_wins)
    delete = candidate & ~guarded
    alive = alive & ~delete
    # A deleted node has at most one neighbour, whose slot is its neighbour_sum.
    cut = delete & (degree == 1)
    other = jnp.where(cut, nsum, c)  # out of range -> dropped
    degree = degree.at[other].add(-1, mode="drop")
    nsum = nsum.at[other].add(-slots, mode="drop")

    # All edge writes in one scatter: row and column s1 (with the edges of deleted nodes
    # removed), and the single edge of every other deleted node.
    row = jnp.where(delete | delete[s1], _NO_EDGE, row)
    other = jnp.where((slots == s1) | (other == s1), c, other)
    s1s = jnp.full((c,), s1)
    edge_age = edge_age.at[jnp.concatenate([s1s, slots, slots, other]),
                           jnp.concatenate([slots, s1s, other, slots])].set(
        jnp.concatenate([row, row, jnp.full((2 * c,), _NO_EDGE, jnp.int32)]), mode="drop")

    new_state = MemoryState(weights=w, alive=alive, wins=wins, et=et, edge_age=edge_age,
                            sq_norm=sq_norm, degree=degree, neighbour_sum=nsum, steps=steps,
                            origin=origin)
    has_winner = finite & ~bootstrap
    info = StepInfo(
        inserted=insert,
        winner=jnp.where(has_winner, s1, -1).astype(jnp.int32),
        second=jnp.where(has_winner, s2, -1).astype(jnp.int32),
        dist=jnp.where(has_winner, jnp.sqrt(sq1), jnp.inf).astype(dtype),
        overflow=overflow,
        rejected=~finite,
        deleted=jnp.sum(delete).astype(jnp.int32),
    )
    return new_state, info


@jax.jit
def _fit_scan(params: Params, state: MemoryState, xs: Array):
    return jax.lax.scan(lambda s, x: step(params, s, x), state, xs)


def fit(params: Params, state: MemoryState, xs: Array) -> tuple[MemoryState, StepInfo]:
    """Learn a stream xs [T, dim] in order: `lax.scan` of `step`. Returns per-step infos.

    Called eagerly on host data, a non-finite row is an error naming the first bad row;
    inside a trace such rows are skipped by `step` and flagged in `infos.rejected`.
    """
    _check_input(state, xs, 2, "fit")
    if not isinstance(xs, jax.core.Tracer):
        bad = ~np.isfinite(np.asarray(xs)).all(axis=1)
        if bad.any():
            row = int(np.argmax(bad))
            raise ValueError(f"fit: input row {row} is not finite ({int(bad.sum())} bad rows in all); "
                             "clean the stream or call step/fit under jit to skip them")
    return _fit_scan(params, state, xs)


def clusters(state: MemoryState) -> Array:
    """Cluster label of every slot: the smallest slot id of its connected component, -1
    for empty slots. Min-label propagation with pointer jumping, inside JAX."""
    c = state.capacity
    slots = jnp.arange(c, dtype=jnp.int32)
    adjacent = state.edge_age >= 0
    start = jnp.where(state.alive, slots, c)

    def propagate(carry):
        labels, _ = carry
        neighbour_min = jnp.min(jnp.where(adjacent, labels[None, :], c), axis=1)
        new = jnp.minimum(labels, neighbour_min)
        new = jnp.where(state.alive, new[jnp.minimum(new, c - 1)], c)  # pointer jumping
        return new, jnp.any(new != labels)

    labels, _ = jax.lax.while_loop(lambda carry: carry[1], propagate, (start, jnp.array(True)))
    return jnp.where(state.alive, labels, -1)


def node_labels(state: MemoryState) -> Array:
    """Every live node its own label (its slot), -1 for empty slots: places at the grain of
    nodes instead of clusters (`clusters` groups them by connected component)."""
    return jnp.where(state.alive, jnp.arange(state.capacity, dtype=jnp.int32), -1)


def place_labels(state: MemoryState, unit: str = "cluster") -> Array:
    """Labels of the memory's places: `unit="cluster"` (the paper) or `"node"`."""
    if unit not in ("cluster", "node"):
        raise ValueError(f"unit must be 'cluster' or 'node', got {unit!r}")
    return clusters(state) if unit == "cluster" else node_labels(state)


def num_clusters(state: MemoryState) -> Array:
    """Number of clusters (connected components of live nodes)."""
    slots = jnp.arange(state.capacity, dtype=jnp.int32)
    return jnp.sum(clusters(state) == slots).astype(jnp.int32)


def predict(state: MemoryState, x: Array) -> tuple[Array, Array, Array]:
    """Nearest live node to x [dim] (or each row of x [N, dim]), its cluster and distance."""
    if jnp.ndim(x) == 2:
        return jax.vmap(lambda row: predict(state, row))(x)
    _check_input(state, x, 1, "predict")
    sq = jnp.where(state.alive, _sq_dist(state.weights, jnp.asarray(x, state.weights.dtype)), jnp.inf)
    node = jnp.argmin(sq).astype(jnp.int32)
    return node, clusters(state)[node], jnp.sqrt(sq[node])


def prototypes(state: MemoryState) -> Array:
    """Eq. 13: for each cluster label l (a slot id), the live node nearest to the cluster's
    unweighted mean weight; [capacity] int32 indexed by label, -1 where l is no label."""
    c = state.capacity
    slots = jnp.arange(c, dtype=jnp.int32)
    labels = clusters(state)
    seg = jnp.where(state.alive, labels, c)  # dead slots go to a dropped segment
    total = jax.ops.segment_sum(jnp.where(state.alive[:, None], state.weights, 0.0), seg, c + 1)
    size = jax.ops.segment_sum(state.alive.astype(jnp.float32), seg, c + 1)
    mean = total / jnp.maximum(size, 1.0)[:, None]
    sq = jnp.where(state.alive, jnp.sum(jnp.square(state.weights - mean[seg]), axis=1), jnp.inf)
    best = jax.ops.segment_min(sq, seg, c + 1)
    is_best = state.alive & (sq == best[seg])
    proto = jax.ops.segment_min(jnp.where(is_best, slots, c), seg, c + 1)[:c]
    return jnp.where(labels == slots, proto, -1).astype(jnp.int32)


def finalize(params: Params, state: MemoryState, key: Array) -> MemoryState:
    """Step 11: cap every cluster at `node_limit` nodes, chosen at random with `key`.

    Deleting random nodes could cut a cluster in two. Instead each oversized cluster keeps
    a random connected subset: start from a random node and repeatedly add the frontier
    node with the lowest random priority until node_limit nodes are kept. The result has
    exactly node_limit nodes per oversized cluster and the same clusters as before.
    """
    c = state.capacity
    labels = clusters(state)
    seg = jnp.where(state.alive, labels, c)
    limit = jnp.maximum(params.node_limit, 1)
    size = jax.ops.segment_sum(state.alive.astype(jnp.int32), seg, c + 1)
    oversized = state.alive & (size[seg] > limit)
    priority = jax.random.permutation(key, c).astype(jnp.int32)  # distinct: no ties
    adjacent = state.edge_age >= 0

    def lowest_priority(mask):
        best = jax.ops.segment_min(jnp.where(mask, priority, c), seg, c + 1)
        return mask & (priority == best[seg])

    keep = (state.alive & ~oversized) | lowest_priority(oversized)

    def grow(carry):
        keep, _ = carry
        kept = jax.ops.segment_sum(keep.astype(jnp.int32), seg, c + 1)
        frontier = oversized & ~keep & jnp.any(adjacent & keep[None, :], axis=1)
        add = lowest_priority(frontier) & (kept[seg] < limit)
        return keep | add, jnp.any(add)

    keep, _ = jax.lax.while_loop(lambda carry: carry[1], grow, (keep, jnp.array(True)))
    drop = state.alive & ~keep
    edge_age = jnp.where(drop[:, None] | drop[None, :], _NO_EDGE, state.edge_age)
    return refresh_caches(dataclasses.replace(state, alive=keep, edge_age=edge_age))
