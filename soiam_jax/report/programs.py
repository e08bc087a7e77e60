"""The reproduction's programs, each one jit(vmap) over seeds, and the cache that keeps them.

The builders (`explore_program`, `evaluate_program`, `map_program`, `plan_program`) wrap
`soiam_jax.experiment` phases (exploration and learning, Sec. 4-5; closed-loop navigation;
the map, Sec. 4.2; shortest paths) with image and action noise as traced arguments, so the
robustness rows reuse the same programs. `Units` traces them on the main thread, compiles
them in a thread pool and saves each traced program with jax.export, keyed by a hash of the
sources, so an unchanged run skips tracing.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import json
import os
import pathlib
import threading
import time

from soiam_jax.programs import source_fingerprint


_REGISTERED: set = set()


def _tuplify(value):
    return tuple(_tuplify(v) for v in value) if isinstance(value, list) else value


def _register_tree_types(treedef) -> list[str]:
    """Make the custom pytree nodes of `treedef` (the library's state dataclasses) known to
    jax.export's serializer; returns their import names for the cache's sidecar."""
    from jax import export

    names, stack = [], [treedef]
    while stack:
        td = stack.pop()
        data = td.node_data()
        if data is not None and data[0] not in (dict, list, tuple, type(None)):
            cls = data[0]
            name = f"{cls.__module__}:{cls.__qualname__}"
            names.append(name)
            if name not in _REGISTERED:
                export.register_pytree_node_serialization(
                    cls, serialized_name=name, serialize_auxdata=lambda aux: json.dumps(aux).encode(),
                    deserialize_auxdata=lambda b: _tuplify(json.loads(b)))
                _REGISTERED.add(name)
        stack.extend(td.children())
    return sorted(set(names))


def _register_names(names) -> None:
    import importlib
    from jax import export

    for name in names:
        if name in _REGISTERED:
            continue
        module, _, qual = name.partition(":")
        obj = importlib.import_module(module)
        for part in qual.split("."):
            obj = getattr(obj, part)
        export.register_pytree_node_serialization(
            obj, serialized_name=name, serialize_auxdata=lambda aux: json.dumps(aux).encode(),
            deserialize_auxdata=lambda b: _tuplify(json.loads(b)))
        _REGISTERED.add(name)


class Units:
    """Every program of the run: traced on the main thread, compiled in a thread pool.

    Tracing the vmapped navigation is slow (about a minute per experiment on 2 CPU cores,
    and XLA's persistent cache still needs it to find its entry). So each traced program is
    also saved with jax.export (StableHLO, no pickle) under the cache folder, keyed by a hash
    of the library's sources, the scenes, the config and the shapes; a
    later run with nothing changed loads it instead of tracing. Without flatbuffers (which
    jax.export's serializer needs), or if exporting fails, it simply traces."""

    def __init__(self, threads: int, cache: pathlib.Path | None):
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=max(1, threads))
        self.units = {}
        self.timing = {}
        self.lock = threading.Lock()
        self.cache = cache
        self.fingerprint = None
        if cache is not None:
            try:
                import flatbuffers  # noqa: F401
                cache.mkdir(parents=True, exist_ok=True)
                self.fingerprint = source_fingerprint()  # the library's (soiam_jax.programs)
            except (ImportError, OSError) as error:
                print(f"  (no export cache: {error}; every program is traced)", flush=True)
                self.cache = None

    def _exported(self, name, fn, args, ident):
        """(callable, how): the program loaded from the export cache, or exported and saved."""
        import hashlib
        import jax
        from jax import export

        specs = jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape, a.dtype), args)
        key = hashlib.sha256("|".join([self.fingerprint, name, ident, str(jax.tree.structure(specs)),
                                       str([(a.shape, str(a.dtype)) for a in jax.tree.leaves(specs)])]).encode())
        stem = f"{name}-{key.hexdigest()[:24]}"
        blob, meta = self.cache / f"{stem}.stablehlo", self.cache / f"{stem}.json"
        if blob.exists() and meta.exists():
            _register_names(json.loads(meta.read_text())["types"])
            return jax.jit(export.deserialize(bytearray(blob.read_bytes())).call), "loaded from the export cache"
        _register_tree_types(jax.tree.structure(specs))
        exported = export.export(fn)(*specs)
        types = _register_tree_types(exported.in_tree) + _register_tree_types(exported.out_tree)
        tmp = self.cache / f"{stem}.tmp"
        tmp.write_bytes(exported.serialize())
        os.replace(tmp, blob)
        meta.write_text(json.dumps({"name": name, "types": sorted(set(types))}))
        return jax.jit(exported.call), "traced and exported"

    def add(self, name: str, fn, *args, ident: str = ""):
        """Trace `fn` at `args` (arrays or ShapeDtypeStructs), or load it from the export
        cache, and compile it in the pool; returns the lowered object (`out_info` gives the
        output shapes). `ident` names what the program closes over (its config)."""
        t0 = time.perf_counter()
        how = "traced"
        lowered = None
        if self.cache is not None:
            try:
                program, how = self._exported(name, fn, args, ident)
                lowered = program.lower(*args)
            except Exception as error:  # noqa: BLE001 -- any failure: trace as usual
                print(f"  ({name}: export cache not used: {type(error).__name__}: {str(error)[:600]})", flush=True)
                how, lowered = "traced", None
        if lowered is None:
            lowered = fn.lower(*args)
        lower_s = time.perf_counter() - t0

        def compile_it():
            t = time.perf_counter()
            compiled = lowered.compile()
            with self.lock:
                self.timing.setdefault(name, {})["compile_s"] = time.perf_counter() - t
            return compiled

        self.timing.setdefault(name, {}).update(lower_s=lower_s, how=how)
        self.units[name] = self.pool.submit(compile_it)
        print(f"  {name}: {how} in {lower_s:.1f} s; compiling", flush=True)
        return lowered

    def wait(self):
        for future in self.units.values():
            future.result()

    def run(self, name: str, *args, label: str | None = None):
        import jax

        compiled = self.units[name].result()
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        seconds = time.perf_counter() - t0
        self.timing.setdefault(name, {}).setdefault("runs", []).append(
            {"label": label or name, "run_s": seconds})
        return out, seconds


# The experiment phases as jit(vmap) over seeds. Image and action noise are traced arguments
# (the World's noise fields are plain multipliers), so the robustness rows reuse the programs.


def _noisy(world, image_noise, action_noise):
    return dataclasses.replace(world, image_noise=image_noise, action_noise=action_noise)


def explore_program(world, config):
    import jax
    from soiam_jax import experiment

    def one(key, image_noise, action_noise, state):
        return experiment.explore(_noisy(world, image_noise, action_noise), config, key, state)
    return jax.jit(jax.vmap(one, in_axes=(0, None, None, 0)))


def _join_traces(first, second):
    from soiam_jax import experiment

    return experiment.join_traces(first, second)


def evaluate_program(world, config, two_traces: bool = False):
    """evaluate() vmapped over seeds. With `two_traces`, the trace is the join of two phases'
    traces (Exp 2; after phase 1 the phase-1 trace is passed twice, which leaves every
    metric unchanged -- they use the set of places seen -- and keeps one program for both)."""
    import jax
    from soiam_jax import experiment

    if two_traces:
        def one(key, state, trace_a, trace_b, image_noise, action_noise):
            return experiment.evaluate(_noisy(world, image_noise, action_noise), config, key, state,
                                       _join_traces(trace_a, trace_b))
        return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, 0, None, None)))

    def one(key, state, trace, image_noise, action_noise):
        return experiment.evaluate(_noisy(world, image_noise, action_noise), config, key, state, trace)
    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None, None)))


def map_program(config):
    import jax
    from soiam_jax import experiment, learner

    params = experiment.learner_params(config)
    return jax.jit(jax.vmap(lambda state: learner.build_map(params, state, unit=config.memory.place_unit)))


def plan_program():
    import jax
    from soiam_jax import graph

    return jax.jit(jax.vmap(graph.plan))
