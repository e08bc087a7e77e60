"""Compiled programs that are built once: one cache folder, exported programs, arenas as arguments.

Compiling a whole vmapped experiment costs a minute or more on a CPU, and XLA's persistent
cache alone still traces and lowers it (tens of seconds) to find its entry. So:

- `enable_cache()` points XLA's persistent compilation cache at one folder
  (`cache_dir()`: `$SOIAM_JAX_CACHE`, default `~/.cache/soiam_jax`) for the sweep, the
  report, the scripts and the tests;
- `build(name, fn, args, ident)` traces `fn` once and saves it with `jax.export`
  (StableHLO) under that folder, keyed by a hash of the library's sources, the scenes, the
  versions, the program's name, `ident` (what it closes over: its config), the structure
  of the world and the shapes of the arguments. A later process with nothing changed
  loads it instead of tracing, and XLA's cache then gives the executable back: a second
  run starts in seconds. Every compile goes through the exported program, so a cold and a
  warm run execute the same program (the same numbers).

The world (`soiam_jax.world.env.World`) is an argument, not a constant: arenas of one
structure (geom types, number of places, textures of one size) share one program.
Beside each exported program its output structure is kept (a pickled treedef of the
library's classes). Writes are atomic (a temporary file renamed), so two test workers may
share the folder.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pathlib
import pickle
import time
import typing

import jax
import jax.numpy as jnp

ROOT = pathlib.Path(__file__).resolve().parent.parent
CACHE_ENV = "SOIAM_JAX_CACHE"
_HOST_ONLY = {"animate.py", "plot.py", "stats.py", "sweep.py", "checkpoint.py", "programs.py"}  # never traced
_FINGERPRINT: dict = {}


def cache_dir() -> pathlib.Path:
    """The one cache folder: `$SOIAM_JAX_CACHE`, default `~/.cache/soiam_jax`. XLA's
    executables go to `xla/`, exported programs to `programs/`."""
    return pathlib.Path(os.environ.get(CACHE_ENV, str(pathlib.Path.home() / ".cache" / "soiam_jax")))


def enable_cache(min_compile_seconds: float = 1.0) -> pathlib.Path:
    """Turn on XLA's persistent compilation cache in `cache_dir()/xla`; returns the folder.
    Programs that compile faster than `min_compile_seconds` are not stored. Processes may
    share the folder: an entry's name is a hash of its program, and an entry read while
    another process still writes it fails to load with a warning and is compiled again."""
    folder = cache_dir() / "xla"
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", min_compile_seconds)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return folder


def source_fingerprint() -> str:
    """Hash of everything a traced program depends on: the library's traced modules, the
    scenes, the versions of jax/jaxlib/mujoco/mujoco-mjx, the backend and the XLA flags."""
    backend = jax.default_backend()
    if backend in _FINGERPRINT:
        return _FINGERPRINT[backend]
    import importlib.metadata as md

    h = hashlib.sha256()
    for folder, pattern in ((ROOT / "soiam_jax", "**/*.py"), (ROOT / "soiam_jax" / "scenes", "**/*")):
        for path in sorted(folder.glob(pattern)):
            rel = path.relative_to(ROOT)
            if not path.is_file() or (folder.name == "soiam_jax" and (
                    path.name in _HOST_ONLY or (rel.parts[1] == "report" and path.name != "programs.py"))):
                continue
            h.update(str(rel).encode())
            h.update(path.read_bytes())
    for name in ("jax", "jaxlib", "mujoco", "mujoco-mjx"):
        try:
            h.update(f"{name}={md.version(name)}".encode())
        except md.PackageNotFoundError:
            pass
    h.update(f"{backend}|{jax.devices()[0].device_kind}|{jax.device_count()}".encode())
    h.update(os.environ.get("XLA_FLAGS", "").encode())
    _FINGERPRINT[backend] = h.hexdigest()
    return _FINGERPRINT[backend]


def _specs(leaves) -> list:
    """Shapes and dtypes of `leaves`; on several devices also their shardings (the sweep
    shards seeds and replicates the world)."""
    several = jax.device_count() > 1
    return [jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=a.sharding if several and isinstance(a, jax.Array) else None)
            for a in leaves]


def program_key(name: str, ident: str, specs) -> str:
    """The cache key of program `name` closing over `ident` (with its arguments' static
    structure) at argument shapes `specs`, under the sources and versions."""
    shapes = str([(a.shape, str(a.dtype), str(a.sharding)) for a in specs])
    digest = hashlib.sha256("|".join([source_fingerprint(), name, ident, shapes]).encode())
    return f"{name}-{digest.hexdigest()[:24]}"


@dataclasses.dataclass
class Built:
    """A compiled program and how it came about (`how`: "traced" or "loaded"), with its
    tracing (or loading) and compiling seconds. Call it with arguments of the structure
    and shapes it was built for."""

    compiled: typing.Callable
    in_tree: typing.Any
    out_tree: typing.Any
    how: str
    trace_s: float
    compile_s: float
    ops: int | None = None  # StableHLO operations of the lowered program (`count_ops`), when asked for

    def __call__(self, *args):
        leaves, tree = _leaves(args)
        if tree != self.in_tree:
            raise ValueError("arguments of another structure than the program was built for "
                             "(another arena structure or config): build it for them")
        return jax.tree.unflatten(self.out_tree, self.compiled(*leaves))


def _leaves(args):
    """(leaves, structure) of `args`, Python numbers (e.g. a world's noise levels) as arrays."""
    leaves, tree = jax.tree.flatten(args)
    return [a if hasattr(a, "shape") else jnp.asarray(a) for a in leaves], tree


def _flat(fn, in_tree, box):
    """`fn` over the leaves of its arguments, returning the leaves of its outputs (their
    structure goes to `box`): exported programs then hold plain lists, and no pytree
    class needs a serializer."""
    def flat(*leaves):
        out_leaves, box["out_tree"] = jax.tree.flatten(fn(*jax.tree.unflatten(in_tree, leaves)))
        return out_leaves
    return flat


def _exported(name, flat, specs, box, ident, folder):
    """(jitted callable, out_tree, how): the flat program loaded from the export cache, or
    traced, exported and saved there."""
    from jax import export

    folder.mkdir(parents=True, exist_ok=True)
    stem = program_key(name, ident, specs)
    blob, tree_file = folder / f"{stem}.stablehlo", folder / f"{stem}.tree"
    if blob.exists() and tree_file.exists():
        try:
            out_tree = pickle.loads(tree_file.read_bytes())  # our own cache: a treedef of the library's classes
            return jax.jit(export.deserialize(bytearray(blob.read_bytes())).call), out_tree, "loaded"
        except Exception as error:  # noqa: BLE001 -- a damaged entry: trace it again
            print(f"  ({name}: cached program unreadable ({type(error).__name__}); tracing it again)", flush=True)
    program = export.export(jax.jit(flat))(*specs)
    tmp = folder / f"{stem}.{os.getpid()}.tmp"
    tmp.write_bytes(pickle.dumps(box["out_tree"]))
    os.replace(tmp, tree_file)
    tmp.write_bytes(program.serialize())
    os.replace(tmp, blob)
    return jax.jit(program.call), box["out_tree"], "traced"


def build(name: str, fn: typing.Callable, args: tuple, ident: str = "", export: bool | None = None,
          count: bool = False) -> Built:
    """Compile `fn(*args)` (a Python function of pytrees that closes over no array that
    varies) at `args` (arrays or ShapeDtypeStructs). `ident` names what `fn` closes over
    (e.g. `repr(config)`): programs of equal name, ident, argument structure and shapes
    are one program. With `export` (default: where jax.export's serializer
    is installed) the traced program is kept in `cache_dir()/programs`; otherwise it is
    traced each time. On several devices the arguments' shardings are part of the
    program. `count` also counts the lowered program's operations."""
    if export is None:
        export = _has_flatbuffers()
    leaves, in_tree = _leaves(args)
    specs = _specs(leaves)
    box = {}
    flat = _flat(fn, in_tree, box)
    t0 = time.perf_counter()
    lowered, how = None, "traced"
    if export:
        try:
            program, out_tree, how = _exported(name, flat, specs, box, f"{ident}|{_static_key(in_tree)}",
                                               cache_dir() / "programs")
            lowered = program.lower(*specs)
        except Exception as error:  # noqa: BLE001 -- a program jax.export cannot serialize: trace it
            print(f"  ({name}: not exported: {type(error).__name__}: {str(error)[:300]})", flush=True)
            lowered, how = None, "traced"
    if lowered is None:
        lowered = jax.jit(flat).lower(*specs)
        out_tree = box["out_tree"]
    t1 = time.perf_counter()
    compiled = lowered.compile()
    return Built(compiled=compiled, in_tree=in_tree, out_tree=out_tree, how=how, trace_s=t1 - t0,
                 compile_s=time.perf_counter() - t1, ops=count_ops(lowered) if count else None)


def count_ops(lowered) -> int:
    """Operations of a lowered program (lines of its StableHLO text that assign a value):
    its size, which grows with unrolled loops and duplicated stages, not with array sizes."""
    return sum(1 for line in lowered.as_text().splitlines() if " = " in line and line.lstrip().startswith("%"))


def _static_key(treedef) -> str:
    """A hash of a structure with its static parts (e.g. a world's geom types and place
    words, pickled by value)."""
    try:
        return hashlib.sha256(pickle.dumps(treedef)).hexdigest()
    except (pickle.PicklingError, TypeError, AttributeError):
        return str(treedef)


def _has_flatbuffers() -> bool:
    try:
        import flatbuffers  # noqa: F401
    except ImportError:
        return False
    return True
