"""A learned place-feature encoder: an alternative input layer to raw-pixel windows (`memory.features="learned"`).

The paper (Tangruamsub et al., IEICE 2012, Sec. 5.8) notes the memory layer takes any
real-valued feature vector, not only the raw 24x24 gray-level windows of Sec. 5.2. This
module learns one without labels from an exploration run: a small MLP maps a flattened
24x24 window (576-d) to a low-dimensional unit vector, trained with a temporal InfoNCE
loss (windows of frames at most `positive_window` steps apart are positives, all others
negatives), so views of the same place land close together whatever the window position
and noise.

Everything is a pure function of arrays and an explicit PRNG key; training is one jitted
`lax.scan` over `optax.adam` steps, deterministic per key.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import optax

from soiam_jax import features

Array = jax.Array


@dataclasses.dataclass(frozen=True)
class EncoderConfig:
    """Static settings (hashable; a jit static argument). Holds no seed: keys are explicit.

    window: side of the square input window (paper: 24, i.e. 576-d inputs).
    hidden: widths of the hidden layers of the MLP; out_dim: feature dimension.
    learning_rate, steps, batch: Adam step size, number of steps, anchor/positive pairs per step.
    temperature: InfoNCE softmax temperature on cosine similarities.
    positive_window: frames t, t' with |t - t'| <= positive_window are positives (0: only
      two random windows of the same frame).
    noise: std of the Gaussian pixel noise added to each view; brightness: half-range of a
      uniform gray-level offset per view (kept small: plain gray walls are a place cue).
    """

    window: int = 24
    hidden: tuple[int, ...] = (256, 128)
    out_dim: int = 32
    learning_rate: float = 1e-3
    steps: int = 1000
    batch: int = 128
    temperature: float = 0.1
    positive_window: int = 2
    noise: float = 0.02
    brightness: float = 0.03

    def __post_init__(self):
        if self.window < 1 or self.out_dim < 1 or self.batch < 2 or self.steps < 1:
            raise ValueError(f"bad EncoderConfig: {self}")
        if self.positive_window < 0 or self.temperature <= 0:
            raise ValueError(f"bad EncoderConfig: {self}")
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))


@partial(jax.jit, static_argnums=1)
def init_params(key: Array, config: EncoderConfig = EncoderConfig()) -> dict[str, Array]:
    """MLP weights {"w0", "b0", ..., "wL", "bL"} (float32), He-normal weights, zero biases."""
    sizes = (config.window * config.window, *config.hidden, config.out_dim)
    keys = jax.random.split(key, len(sizes) - 1)
    params = {}
    for i, (k, n_in, n_out) in enumerate(zip(keys, sizes[:-1], sizes[1:])):
        params[f"w{i}"] = jax.random.normal(k, (n_in, n_out), jnp.float32) * jnp.sqrt(2.0 / n_in)
        params[f"b{i}"] = jnp.zeros((n_out,), jnp.float32)
    return params


@jax.jit
def encode(params: dict[str, Array], windows: Array) -> Array:
    """Features [..., out_dim] of flattened windows [..., window**2] with gray levels in [0, 1].

    Outputs are L2-normalised: InfoNCE scores cosine similarities, so the norm carries no
    trained meaning and would only add scale noise; on the unit sphere Euclidean distance
    is a monotone function of cosine similarity, so the memory layer's Euclidean
    neighbour-relative thresholds see exactly the geometry the encoder was trained for.
    Works on any leading batch shape (and under vmap)."""
    n = len(params) // 2
    h = jnp.asarray(windows, jnp.float32) - 0.5
    for i in range(n):
        h = h @ params[f"w{i}"] + params[f"b{i}"]
        if i < n - 1:
            h = jax.nn.gelu(h)
    return h / jnp.sqrt(jnp.sum(h * h, axis=-1, keepdims=True) + 1e-12)


@partial(jax.jit, static_argnums=2)
def encode_images(params: dict[str, Array], images: Array, window: int = 24) -> Array:
    """Test-time features [..., out_dim] of images [..., H, W]: their centre windows (Sec. 5.2)."""
    images = jnp.asarray(images, jnp.float32)
    lead = images.shape[:-2]
    flat = images.reshape((-1,) + images.shape[-2:])
    wins = jax.vmap(lambda im: features.centre_window(im, window))(flat)
    return encode(params, wins).reshape(lead + (-1,))


def _views(key: Array, frames: Array, times: Array, config: EncoderConfig) -> Array:
    """One augmented view per time index: a random window, a gray-level offset and noise
    [len(times), window**2], clipped to [0, 1]."""
    n = times.shape[0]
    _, h, w = frames.shape
    k_r, k_c, k_b, k_n = jax.random.split(key, 4)
    rows = jax.random.randint(k_r, (n,), 0, h - config.window + 1)
    cols = jax.random.randint(k_c, (n,), 0, w - config.window + 1)
    wins = jax.vmap(lambda t, r, c: features.window(frames[t], r, c, config.window))(times, rows, cols)
    offset = jax.random.uniform(k_b, (n, 1), minval=-config.brightness, maxval=config.brightness)
    wins = wins + offset + config.noise * jax.random.normal(k_n, wins.shape)
    return jnp.clip(wins, 0.0, 1.0)


def _batch(key: Array, frames: Array, segments: Array, config: EncoderConfig):
    """Anchor and positive views [batch, window**2] and their frame indices [batch]. A
    positive that would fall in another segment (another leg of a guided run, which starts
    elsewhere) is the anchor's own frame instead."""
    t_count = frames.shape[0]
    k_t, k_o, k_a, k_p = jax.random.split(key, 4)
    t_a = jax.random.randint(k_t, (config.batch,), 0, t_count)
    offset = jax.random.randint(k_o, (config.batch,), -config.positive_window, config.positive_window + 1)
    t_p = jnp.clip(t_a + offset, 0, t_count - 1)
    t_p = jnp.where(segments[t_p] == segments[t_a], t_p, t_a)
    return _views(k_a, frames, t_a, config), _views(k_p, frames, t_p, config), t_a, t_p


def info_nce(z_a: Array, z_p: Array, t_a: Array, t_p: Array, config: EncoderConfig,
             same_segment: Array | None = None) -> Array:
    """Symmetric multi-positive InfoNCE on unit features [B, D]. Pair (i, j) is a positive
    when |t_a[i] - t_p[j]| <= positive_window (so temporally close batch mates are not
    pushed apart as false negatives) and, given `same_segment` [B, B], both frames are in
    one segment; each row's loss averages -log softmax over its positives (the diagonal
    always is one)."""
    logits = (z_a @ z_p.T) / config.temperature
    pos = jnp.abs(t_a[:, None] - t_p[None, :]) <= config.positive_window
    if same_segment is not None:
        pos = pos & same_segment
    pos = (pos | jnp.eye(pos.shape[0], dtype=bool)).astype(jnp.float32)

    def one_side(lg, ps):
        logp = jax.nn.log_softmax(lg, axis=1)
        return -jnp.mean(jnp.sum(ps * logp, axis=1) / jnp.sum(ps, axis=1))

    return 0.5 * (one_side(logits, pos) + one_side(logits.T, pos.T))


@partial(jax.jit, static_argnums=3)
def _train(key: Array, frames: Array, segments: Array, config: EncoderConfig):
    k_init, k_steps = jax.random.split(key)
    params = init_params(k_init, config)
    opt = optax.adam(config.learning_rate)

    def loss_fn(p, batch_key):
        a, b, t_a, t_p = _batch(batch_key, frames, segments, config)
        same = segments[t_a][:, None] == segments[t_p][None, :]
        return info_nce(encode(p, a), encode(p, b), t_a, t_p, config, same)

    def step(carry, batch_key):
        p, s = carry
        loss, grads = jax.value_and_grad(loss_fn)(p, batch_key)
        updates, s = opt.update(grads, s, p)
        return (optax.apply_updates(p, updates), s), loss

    (params, _), losses = jax.lax.scan(step, (params, opt.init(params)), jax.random.split(k_steps, config.steps))
    return params, losses


def train_encoder(key: Array, frames: Array, config: EncoderConfig = EncoderConfig(),
                  segments: Array | None = None):
    """Train the encoder on an exploration run's images in time order, frames [T, H, W] in
    [0, 1] (T >= 2, H, W >= window). `segments` [T] int marks runs of consecutive frames
    (e.g. the legs of a guided exploration): frames of different segments are never
    positives. Returns (params, losses [steps] float32). Deterministic per key; one
    compilation per (frame shape, config); vmappable over keys and frames."""
    frames = jnp.asarray(frames, jnp.float32)
    if frames.ndim != 3 or frames.shape[0] < 2 or min(frames.shape[1:]) < config.window:
        raise ValueError(f"expected frames [T>=2, H, W >= {config.window}], got shape {frames.shape}")
    segments = jnp.zeros(frames.shape[0], jnp.int32) if segments is None else jnp.asarray(segments, jnp.int32)
    if segments.shape != frames.shape[:1]:
        raise ValueError(f"segments must have shape [{frames.shape[0]}], got {segments.shape}")
    return _train(key, frames, segments, config)


def place_features(params: dict[str, Array] | None, windows: Array) -> Array:
    """The input layer (Sec. 5.2, 5.8): raw windows [..., 576] when `params` is None (the
    paper), else their learned features [..., out_dim]."""
    return jnp.asarray(windows, jnp.float32) if params is None else encode(params, windows)


def plot_loss(losses, path, smooth: int = 20):
    """Save the loss curve (raw and a `smooth`-step moving average) to `path`; returns path.
    Needs matplotlib (an optional dependency), imported only here."""
    import numpy as np
    from matplotlib.figure import Figure  # no pyplot: leaves the caller's backend alone

    losses = np.asarray(losses, np.float64)
    fig = Figure(figsize=(6, 3.5))
    ax = fig.add_subplot()
    ax.plot(losses, lw=0.8, alpha=0.4, label="loss")
    if smooth > 1 and len(losses) >= smooth:
        ma = np.convolve(losses, np.ones(smooth) / smooth, mode="valid")
        ax.plot(np.arange(smooth - 1, len(losses)), ma, lw=1.5, label=f"{smooth}-step mean")
    ax.set_xlabel("step")
    ax.set_ylabel("InfoNCE loss")
    ax.set_title("place-feature encoder training")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
