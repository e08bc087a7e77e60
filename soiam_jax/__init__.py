"""soiam_jax: SOIAM associative-memory robot navigation (Tangruamsub et al., IEICE 2012) in JAX.

`import soiam_jax as sj` gives the memory layer (paper Sec. 4.1) as pure functions over
fixed-capacity arrays: `sj.init`, `sj.step`, `sj.fit`, `sj.clusters`, `sj.predict`, ...
The simulator (MuJoCo MJX) lives in `soiam_jax.world` and is imported only on demand.
"""

from soiam_jax.memory import (
    MemoryState,
    Params,
    StepInfo,
    clusters,
    finalize,
    fit,
    init,
    num_clusters,
    predict,
    prototypes,
    step,
)

from soiam_jax import evaluation, plot, toydata  # noqa: E402, F401  (submodules, light: no heavy imports)

__version__ = "0.1.0"

__all__ = [
    "MemoryState",
    "Params",
    "StepInfo",
    "clusters",
    "finalize",
    "fit",
    "init",
    "num_clusters",
    "predict",
    "prototypes",
    "step",
]
