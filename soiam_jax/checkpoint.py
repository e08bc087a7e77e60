"""Save and restore the learned memories of a multi-seed sweep with orbax-checkpoint.

A run directory holds

    run_dir/config.json          `write_config`: the experiment Config plus free metadata (JSON)
    run_dir/checkpoints/<chunk>/ one orbax CheckpointManager step per chunk of seeds:
        arrays/                  the chunk's arrays (orbax StandardSave of nested dicts)
        meta/                    JSON: seeds, PRNG implementation, a SHA-256 digest per array
    run_dir/manifests/<chunk>.json  size and SHA-256 of every file of the step directory,
                                 written once the step is committed

A chunk's tree is {"state": LearnerState, "map": graph.Map, "seeds": int32 [S],
"keys": uint32 [S, K] (jax.random.key_data), optional "trace": experiment.Trace (the
exploration's views, moves and true poses: the repeat navigator's view map is built from
it), optional "encoder": dict of arrays}, every array batched over the chunk's S seeds (a shared encoder, whose arrays are not all of
leading size S, is kept unbatched). Dataclasses are written as nested dicts keyed by
field name (`to_tree`) and rebuilt from templates sized by config.json (`from_tree`):
nothing is pickled.

Orbax writes a step into `<chunk>.orbax-checkpoint-tmp-<timestamp>/` and renames it to
`<chunk>/` when it is complete, so a save killed at any point never shows up in
`completed_chunks`. Orbax itself does not notice every damaged file (a flipped byte in an
array's data reads back silently, a damaged metadata file is skipped), so restoring also
checks the files against the chunk's manifest and every array against its digest; any
damage is a `CheckpointError` that names the file or the step directory.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import orbax.checkpoint as ocp

from soiam_jax import experiment, graph, learner

FORMAT = "soiam_jax.checkpoint/1"
CONFIG_FILE = "config.json"
CHECKPOINTS = "checkpoints"
MANIFESTS = "manifests"
_TMP_MARK = ".orbax-checkpoint-tmp"  # orbax's temporary step directories: <step>.orbax-checkpoint-tmp-<ns>
_TREE_KEYS = ("state", "map", "seeds", "keys", "trace", "encoder")
# The arrays of an experiment.Trace that a checkpoint keeps (its encoder is saved apart), and
# the axes that every seed's arrays share: N images, T moves.
TRACE_FIELDS = {"poses": ("N", 3), "centre": ("N", None), "move_from": ("T",), "actions": ("T", 2),
                "windows": ("N", None), "strips": ("N", None, None)}
_TRACE_DTYPES = {"move_from": np.int32}


class CheckpointError(ValueError):
    """A checkpoint on disk is damaged, incomplete or does not match its config.json."""


# --------------------------------------------------------------------------- trees


def to_tree(obj: Any) -> Any:
    """Dataclasses (and dicts) as nested dicts keyed by field name, leaves as NumPy arrays."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_tree(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {_check_key(k): to_tree(v) for k, v in obj.items()}
    return np.asarray(jax.device_get(obj))


def from_tree(template: Any, tree: Any, where: str = "") -> Any:
    """Inverse of `to_tree`: rebuild the dataclasses of `template` (an instance, e.g. from
    `jax.eval_shape`) from nested dicts; leaves are taken from `tree` as they are. A missing
    or extra field is a ValueError naming it."""
    if dataclasses.is_dataclass(template) and not isinstance(template, type):
        names = [f.name for f in dataclasses.fields(template)]
        if not isinstance(tree, dict) or set(tree) != set(names):
            got = sorted(tree) if isinstance(tree, dict) else type(tree).__name__
            raise ValueError(f"{where or 'tree'}: expected the fields {names} of {type(template).__name__}, got {got}")
        return type(template)(**{n: from_tree(getattr(template, n), tree[n], _join(where, n)) for n in names})
    if isinstance(template, dict):
        if not isinstance(tree, dict) or set(tree) != set(template):
            got = sorted(tree) if isinstance(tree, dict) else type(tree).__name__
            raise ValueError(f"{where or 'tree'}: expected the keys {sorted(template)}, got {got}")
        return {k: from_tree(template[k], tree[k], _join(where, k)) for k in template}
    return tree


def _check_key(key) -> str:
    if not isinstance(key, str) or not key or "." in key or "/" in key:
        raise ValueError(f"checkpoint dict keys must be non-empty strings without '.' or '/', got {key!r}")
    return key


def _join(where: str, name: str) -> str:
    return f"{where}/{name}" if where else name


def _flatten(tree: dict, where: str = "") -> dict[str, np.ndarray]:
    """{"a/b/c": leaf} of a nested dict."""
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flatten(v, _join(where, k)))
        else:
            out[_join(where, k)] = v
    return out


def _digest(array: np.ndarray) -> str:
    array = np.ascontiguousarray(array)
    h = hashlib.sha256(f"{array.dtype.str}{array.shape}".encode())
    h.update(array.tobytes())
    return h.hexdigest()


def _templates(config: experiment.Config, dim: int):
    """Unbatched shapes and dtypes of one seed's LearnerState and Map under `config`."""
    state = jax.eval_shape(lambda: experiment.init_state(config, dim=dim))
    the_map = jax.eval_shape(lambda s: learner.build_map(experiment.learner_params(config), s), state)
    return state, the_map


def _check_shapes(template, tree: dict, batch: int, what: str, error) -> None:
    """Every leaf of `tree` (nested dicts) has shape (batch,) + template's and its dtype."""
    want, got = _flatten(_shape_tree(template)), _flatten(tree)
    if set(want) != set(got):
        raise error(f"{what}: fields {sorted(set(want) - set(got))} missing, {sorted(set(got) - set(want))} "
                    f"unexpected for {type(template).__name__}")
    for path, leaf in got.items():
        shape, dtype = want[path]
        if tuple(leaf.shape) != (batch, *shape) or np.dtype(leaf.dtype) != np.dtype(dtype):
            raise error(f"{what}/{path} has shape {tuple(leaf.shape)} and dtype {leaf.dtype}; config.json "
                        f"(capacities, {batch} seeds) needs shape {(batch, *shape)} and dtype {np.dtype(dtype)}")


def _shape_tree(template) -> dict:
    """`to_tree` of a template of ShapeDtypeStructs: leaves are (shape, dtype)."""
    return {f.name: _shape_tree(getattr(template, f.name)) if dataclasses.is_dataclass(getattr(template, f.name))
            else (tuple(getattr(template, f.name).shape), getattr(template, f.name).dtype)
            for f in dataclasses.fields(template)}


# --------------------------------------------------------------------------- run directory


def _run_path(run_dir, must_exist: bool = True) -> Path:
    path = Path(run_dir).expanduser().absolute()
    if must_exist and not path.is_dir():
        raise FileNotFoundError(f"run directory {path} does not exist")
    return path


def _json_default(value):
    if isinstance(value, (np.generic, np.ndarray, jax.Array)):
        return np.asarray(value).tolist()
    if isinstance(value, (Path, tuple, set, frozenset)):
        return str(value) if isinstance(value, Path) else list(value)
    raise TypeError(f"config.json: {type(value).__name__} {value!r} is not JSON serialisable")


def _write_json_atomic(path: Path, data: dict) -> None:
    """Write JSON to a temporary file in the same folder, fsync it and rename it over `path`."""
    text = json.dumps(data, indent=2, sort_keys=True, default=_json_default, allow_nan=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text + "\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_config(run_dir, config: experiment.Config, extra: dict | None = None, *, overwrite: bool = False) -> Path:
    """Create `run_dir` and write `config.json` = {"format", "config": asdict(config),
    "extra": extra} (JSON only). Rewriting a run's config.json with a different Config is
    a ValueError unless `overwrite` (the same Config rewrites `extra`). Returns the path."""
    if not isinstance(config, experiment.Config):
        raise TypeError(f"config must be an experiment.Config, got {type(config).__name__}")
    run = _run_path(run_dir, must_exist=False)
    run.mkdir(parents=True, exist_ok=True)
    path = run / CONFIG_FILE
    if path.exists() and not overwrite:
        old = read_config(run)
        if old != config:
            new = config.flat()
            changed = [name for name, value in old.flat().items() if new[name] != value]
            raise ValueError(f"{path} already holds a different config (fields {', '.join(changed)} differ); "
                             "use another run directory or overwrite=True")
    _write_json_atomic(path, dict(format=FORMAT, config=dataclasses.asdict(config), extra=dict(extra or {})))
    return path


def _read_config_json(run: Path) -> dict:
    path = run / CONFIG_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist (write it with checkpoint.write_config)")
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise CheckpointError(f"{path} is not valid JSON: {error}") from None
    if not isinstance(data, dict) or not isinstance(data.get("config"), dict):
        raise CheckpointError(f"{path} has no 'config' object (not written by checkpoint.write_config)")
    return data


def read_config(run_dir) -> experiment.Config:
    """The experiment Config of a run: the nested form, or the flat form that earlier
    versions wrote (`Config.from_dict`); anything else is a CheckpointError naming the file."""
    run = _run_path(run_dir)
    fields = _read_config_json(run)["config"]
    try:
        return experiment.Config.from_dict(fields)
    except (TypeError, ValueError) as error:
        raise CheckpointError(f"{run / CONFIG_FILE}: invalid config ({error}); was it written by another version "
                              "of soiam_jax?") from None


def read_meta(run_dir) -> dict:
    """The free metadata written with the config (`write_config(..., extra)`)."""
    return dict(_read_config_json(_run_path(run_dir)).get("extra") or {})


read_extra = read_meta


# --------------------------------------------------------------------------- orbax


def _manager(run: Path, write: bool = False) -> ocp.CheckpointManager:
    options = ocp.CheckpointManagerOptions(
        max_to_keep=None, enable_async_checkpointing=False, create=write)
    return ocp.CheckpointManager(run / CHECKPOINTS, options=options)


def _steps(run: Path) -> list[int]:
    if not (run / CHECKPOINTS).is_dir():
        return []
    with _manager(run) as mgr:
        return sorted(int(s) for s in mgr.all_steps())


def completed_chunks(run_dir) -> list[int]:
    """Chunks whose orbax step is committed (orbax's all_steps: steps still in, or left
    in, a temporary directory are not listed). [] before the first save."""
    return _steps(_run_path(run_dir))


def chunk_problem(run_dir, chunk: int) -> str | None:
    """Why chunk `chunk` of a run cannot be trusted (not committed; a file missing,
    truncated or changed against its manifest; no manifest), or None when it is whole.
    Reads file sizes and checksums, not the arrays: what `--resume` checks before it keeps
    a chunk."""
    run = _run_path(run_dir)
    chunk = _chunk_index(chunk)
    if chunk not in _steps(run):
        return "not saved"
    if not _manifest_path(run, chunk).is_file():
        return f"no manifest ({_manifest_path(run, chunk)}): the save did not finish"
    try:
        _check_manifest(run, chunk)
    except CheckpointError as error:
        return str(error)
    return None


def _chunk_index(chunk) -> int:
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or int(chunk) < 0:
        raise ValueError(f"chunk must be a non-negative integer, got {chunk!r}")
    return int(chunk)


def _step_dir(run: Path, chunk: int) -> Path:
    return run / CHECKPOINTS / str(chunk)


def _manifest_path(run: Path, chunk: int) -> Path:
    return run / MANIFESTS / f"{chunk}.json"


def _sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _files_of(step_dir: Path) -> dict[str, list]:
    """{relative path: [size, sha256]} of every file under a step directory."""
    out = {}
    for root, _, files in os.walk(step_dir):
        for name in files:
            path = Path(root) / name
            out[str(path.relative_to(step_dir))] = [path.stat().st_size, _sha256_file(path)]
    return out


def _check_manifest(run: Path, chunk: int) -> None:
    """Compare the step's files with its manifest (if the save got as far as writing one)."""
    path = _manifest_path(run, chunk)
    if not path.is_file():
        return
    step_dir = _step_dir(run, chunk)
    try:
        listed = json.loads(path.read_text())["files"]
    except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as error:
        raise CheckpointError(f"manifest {path} of chunk {chunk} is damaged ({error!r}); "
                              f"the checkpoint in {step_dir} cannot be verified") from None
    problems = []
    for rel, (size, sha) in sorted(listed.items()):
        file = step_dir / rel
        if not file.is_file():
            problems.append(f"{file} is missing")
            continue
        actual = file.stat().st_size
        if actual != size:
            problems.append(f"{file} has {actual} bytes, {size} when saved (truncated?)" if actual < size
                            else f"{file} has {actual} bytes, {size} when saved")
        elif _sha256_file(file) != sha:
            problems.append(f"{file} differs from the saved file (checksum mismatch)")
    if problems:
        raise CheckpointError(f"chunk {chunk} checkpoint {step_dir} is damaged: " + "; ".join(problems))


def _orbax_error(chunk: int, step_dir: Path, error: Exception) -> CheckpointError:
    text = str(error)
    files = re.findall(r'local file "([^"]+)"', text)
    named = re.findall(r"(/[^\s'\"]+)", text) if not files else []
    where = files[-1] if files else next((n.rstrip(".,;:)") for n in named if str(step_dir) in n), None)
    first = text.splitlines()[0] if text else type(error).__name__
    if len(first) > 300:
        first = first[:300] + "..."
    culprit = f" ({where})" if where else ""
    return CheckpointError(f"chunk {chunk} checkpoint {step_dir} cannot be read{culprit}: "
                           f"{type(error).__name__}: {first}")


def _read_meta(run: Path, chunk: int, mgr: ocp.CheckpointManager) -> dict:
    step_dir = _step_dir(run, chunk)
    try:
        meta = mgr.restore(chunk, args=ocp.args.Composite(meta=ocp.args.JsonRestore()))["meta"]
    except Exception as error:  # orbax/tensorstore raise many types
        raise _orbax_error(chunk, step_dir, error) from error
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or "seeds" not in meta:
        raise CheckpointError(f"chunk {chunk} checkpoint {step_dir}: its meta item is not a {FORMAT} record")
    return meta


def _seed_ranges(seeds) -> str:
    seeds = sorted(int(s) for s in seeds)
    parts, i = [], 0
    while i < len(seeds):
        j = i
        while j + 1 < len(seeds) and seeds[j + 1] == seeds[j] + 1:
            j += 1
        parts.append(str(seeds[i]) if i == j else f"{seeds[i]}-{seeds[j]}")
        i = j + 1
    return ", ".join(parts) if parts else "none"


# --------------------------------------------------------------------------- save


def _pack(tree: dict, config: experiment.Config, encoder_batched: bool | None):
    """Validate a chunk's tree and turn it into nested dicts of NumPy arrays plus meta."""
    if not isinstance(tree, dict):
        raise TypeError(f"tree must be a dict with keys {_TREE_KEYS}, got {type(tree).__name__}")
    unknown = sorted(set(tree) - set(_TREE_KEYS))
    missing = [k for k in ("state", "map", "seeds", "keys") if k not in tree]
    if unknown or missing:
        raise ValueError(f"tree: missing keys {missing}, unknown keys {unknown} (expected {_TREE_KEYS})")
    if not isinstance(tree["state"], learner.LearnerState):
        raise TypeError(f"tree['state'] must be a learner.LearnerState, got {type(tree['state']).__name__}")
    if not isinstance(tree["map"], graph.Map):
        raise TypeError(f"tree['map'] must be a graph.Map, got {type(tree['map']).__name__}")

    seeds = np.asarray(jax.device_get(tree["seeds"]))
    if seeds.ndim != 1 or seeds.size == 0 or not np.issubdtype(seeds.dtype, np.integer):
        raise ValueError(f"tree['seeds'] must be a non-empty 1-D integer array, got {seeds.dtype} {seeds.shape}")
    if seeds.min() < np.iinfo(np.int32).min or seeds.max() > np.iinfo(np.int32).max:
        raise ValueError("tree['seeds'] must fit in int32")
    if len(np.unique(seeds)) != len(seeds):
        raise ValueError(f"tree['seeds'] has repeated seeds: {seeds.tolist()}")
    s = len(seeds)
    keys = tree["keys"]
    impl = str(jax.config.jax_default_prng_impl)
    if jax.dtypes.issubdtype(getattr(keys, "dtype", None), jax.dtypes.prng_key):
        impl = str(jax.random.key_impl(keys))
        keys = jax.random.key_data(keys)
    keys = np.asarray(jax.device_get(keys))
    if keys.ndim != 2 or keys.shape[0] != s or keys.dtype != np.uint32:
        raise ValueError(f"tree['keys'] must be uint32 [{s}, K] raw key data (jax.random.key_data), "
                         f"got {keys.dtype} {keys.shape}")

    state, the_map = to_tree(tree["state"]), to_tree(tree["map"])
    weights = state["places"]["weights"]
    if weights.ndim != 3:
        raise ValueError(f"tree['state'] must be batched over the chunk's seeds: places.weights has shape "
                         f"{weights.shape}, expected ({s}, capacity, dim)")
    state_t, map_t = _templates(config, int(weights.shape[-1]))
    _check_shapes(state_t, state, s, "state", ValueError)
    _check_shapes(map_t, the_map, s, "map", ValueError)

    arrays = dict(state=state, map=the_map, seeds=seeds.astype(np.int32), keys=keys)
    if tree.get("trace") is not None:
        arrays["trace"] = _pack_trace(tree["trace"], s)
    encoder = tree.get("encoder")
    has_encoder = encoder is not None
    if has_encoder:
        if not isinstance(encoder, dict):
            raise TypeError(f"tree['encoder'] must be a dict of arrays, got {type(encoder).__name__}")
        encoder = to_tree(encoder)
        leaves = _flatten(encoder)
        if encoder_batched is None:
            encoder_batched = bool(leaves) and all(a.ndim >= 1 and a.shape[0] == s for a in leaves.values())
        elif encoder_batched and not all(a.ndim >= 1 and a.shape[0] == s for a in leaves.values()):
            raise ValueError(f"encoder_batched=True but not every encoder array has leading size {s}")
        if leaves:
            arrays["encoder"] = encoder
    meta = dict(
        format=FORMAT,
        chunk=None,  # set by save_chunk
        seeds=[int(x) for x in seeds],
        prng_impl=impl,
        has_trace="trace" in arrays,
        has_encoder=has_encoder,
        encoder_batched=bool(encoder_batched) if has_encoder else False,
        encoder_empty=has_encoder and not arrays.get("encoder"),
        digests={path: _digest(a) for path, a in _flatten(arrays).items()},
        versions=dict(jax=jax.__version__, orbax_checkpoint=getattr(ocp, "__version__", "unknown")),
    )
    return arrays, meta


def _pack_trace(trace, batch: int) -> dict:
    """A chunk's exploration trace as a dict of NumPy arrays [S, ...], checked against the
    axes every seed's trace shares (`TRACE_FIELDS`); the encoder is not kept here."""
    if not isinstance(trace, experiment.Trace):
        raise TypeError(f"tree['trace'] must be an experiment.Trace, got {type(trace).__name__}")
    arrays = {name: np.asarray(jax.device_get(getattr(trace, name))) for name in TRACE_FIELDS}
    sizes = {}
    for name, axes in TRACE_FIELDS.items():
        a = arrays[name]
        want = np.dtype(_TRACE_DTYPES.get(name, np.float32))
        if a.ndim != len(axes) + 1 or a.shape[0] != batch or a.dtype != want:
            raise ValueError(f"tree['trace'].{name} must be {want} [{batch}, {', '.join(str(x or '?') for x in axes)}] "
                             f"(batched over the chunk's seeds), got {a.dtype} {a.shape}")
        for axis, size in zip(axes, a.shape[1:]):
            if isinstance(axis, int) and size != axis:
                raise ValueError(f"tree['trace'].{name} has shape {a.shape}, expected size {axis} on that axis")
            if isinstance(axis, str) and sizes.setdefault(axis, size) != size:
                raise ValueError(f"tree['trace'].{name} has {size} {'images' if axis == 'N' else 'moves'}, "
                                 f"the trace's other arrays {sizes[axis]}")
    if arrays["move_from"].size and (arrays["move_from"].min() < 0 or arrays["move_from"].max() >= sizes["N"]):
        raise ValueError(f"tree['trace'].move_from indexes images outside 0..{sizes['N'] - 1}")
    return arrays


def save_chunk(run_dir, chunk: int, tree: dict, *, encoder_batched: bool | None = None,
               overwrite: bool = False) -> None:
    """Save one chunk of seeds as orbax step `chunk` of `run_dir/checkpoints/`, synchronously.

    `tree` = {"state": LearnerState [S, ...], "map": graph.Map [S, ...], "seeds": int [S],
    "keys": uint32 [S, K] (or typed PRNG keys), optional "trace": experiment.Trace [S, ...]
    (its encoder is not saved with it), optional "encoder": dict of arrays}. The
    shapes must match the run's config.json (written first by `write_config`). The encoder
    is taken as per-seed when every array has leading size S, else as shared; pass
    `encoder_batched` to say which. A seed already saved in another chunk, or a chunk
    already saved (unless `overwrite`), is a ValueError. When this returns, the step is
    committed and its manifest written; a save killed earlier leaves only orbax's
    temporary directory, which `completed_chunks` ignores and the next save of the chunk
    removes."""
    run = _run_path(run_dir)
    config = read_config(run)
    chunk = _chunk_index(chunk)
    arrays, meta = _pack(tree, config, encoder_batched)
    meta["chunk"] = chunk

    (run / CHECKPOINTS).mkdir(exist_ok=True)
    (run / MANIFESTS).mkdir(exist_ok=True)
    with _manager(run, write=True) as mgr:
        steps = sorted(int(x) for x in mgr.all_steps())
        if chunk in steps and not overwrite:
            raise ValueError(f"chunk {chunk} is already saved in {_step_dir(run, chunk)} (overwrite=True replaces it)")
        for other in steps:
            if other == chunk:
                continue
            try:
                taken = set(_read_meta(run, other, mgr)["seeds"]) & set(meta["seeds"])
            except CheckpointError:
                continue  # a damaged chunk is reported when it is restored
            if taken:
                raise ValueError(f"seeds {_seed_ranges(taken)} are already saved in chunk {other} of {run}")
        if chunk in steps:  # overwrite: the old step goes first (a crash from here on loses the chunk)
            _manifest_path(run, chunk).unlink(missing_ok=True)
            mgr.delete(chunk)
        # Stale temporary directories of this chunk (a killed save) are replaced by this one.
        for stale in (run / CHECKPOINTS).glob(f"{chunk}{_TMP_MARK}*"):
            shutil.rmtree(stale, ignore_errors=True)
        # force: CheckpointManager skips (returns False) any step <= its latest step.
        saved = mgr.save(chunk, args=ocp.args.Composite(arrays=ocp.args.StandardSave(arrays),
                                                       meta=ocp.args.JsonSave(meta)), force=True)
        mgr.wait_until_finished()
        if not saved or chunk not in mgr.all_steps():
            raise RuntimeError(f"orbax did not save chunk {chunk} in {run / CHECKPOINTS}")
    step_dir = _step_dir(run, chunk)
    _write_json_atomic(_manifest_path(run, chunk), dict(format=FORMAT, chunk=chunk, files=_files_of(step_dir)))


# --------------------------------------------------------------------------- restore


def _restore(run: Path, config: experiment.Config, chunk: int) -> tuple[dict, dict]:
    chunk = _chunk_index(chunk)
    step_dir = _step_dir(run, chunk)
    steps = _steps(run)
    if chunk not in steps:
        raise ValueError(f"chunk {chunk} is not a completed chunk of {run / CHECKPOINTS} "
                         f"(completed: {steps or 'none'})")
    _check_manifest(run, chunk)
    with _manager(run) as mgr:
        try:
            restored = mgr.restore(chunk, args=ocp.args.Composite(arrays=ocp.args.StandardRestore(),
                                                                  meta=ocp.args.JsonRestore()))
        except Exception as error:  # orbax/tensorstore raise many types
            raise _orbax_error(chunk, step_dir, error) from error
    arrays, meta = restored["arrays"], restored["meta"]
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"chunk {chunk} checkpoint {step_dir}: its meta item is not a {FORMAT} record")
    if meta.get("chunk") != chunk:
        raise CheckpointError(f"chunk {chunk} checkpoint {step_dir} was saved as chunk {meta.get('chunk')} "
                              "(step directory renamed?)")

    flat = {path: np.asarray(a) for path, a in _flatten(arrays).items()}
    digests = meta.get("digests", {})
    if set(flat) != set(digests):
        raise CheckpointError(f"chunk {chunk} checkpoint {step_dir}: arrays {sorted(set(digests) - set(flat))} "
                              f"missing, {sorted(set(flat) - set(digests))} unexpected")
    bad = [path for path, a in flat.items() if _digest(a) != digests[path]]
    if bad:
        raise CheckpointError(f"chunk {chunk} checkpoint {step_dir} is damaged: arrays {bad} differ from what "
                              "was saved (checksum mismatch)")
    seeds = flat["seeds"]
    if seeds.tolist() != meta["seeds"]:
        raise CheckpointError(f"chunk {chunk} checkpoint {step_dir}: seeds differ from its meta record")
    s = len(seeds)
    try:
        state_t, map_t = _templates(config, int(flat["state/places/weights"].shape[-1]))
        _check_shapes(state_t, arrays["state"], s, "state", CheckpointError)
        _check_shapes(map_t, arrays["map"], s, "map", CheckpointError)
        to_jax = lambda t: jax.tree.map(jnp.asarray, t)
        out = dict(state=to_jax(from_tree(state_t, arrays["state"], "state")),
                   map=to_jax(from_tree(map_t, arrays["map"], "map")),
                   seeds=jnp.asarray(seeds), keys=jnp.asarray(flat["keys"]))
    except (ValueError, KeyError) as error:
        if isinstance(error, CheckpointError):
            raise CheckpointError(f"chunk {chunk} checkpoint {step_dir}: {error}") from None
        raise CheckpointError(f"chunk {chunk} checkpoint {step_dir} does not match {run / CONFIG_FILE}: "
                              f"{error}") from None
    if meta.get("has_trace"):
        try:
            trace = {name: np.asarray(arrays["trace"][name]) for name in TRACE_FIELDS}
            _pack_trace(experiment.Trace(**trace), s)
        except (KeyError, TypeError, ValueError) as error:
            raise CheckpointError(f"chunk {chunk} checkpoint {step_dir}: its trace is not a saved "
                                  f"experiment.Trace ({error})") from None
        out["trace"] = experiment.Trace(**{name: jnp.asarray(a) for name, a in trace.items()})
    if meta.get("has_encoder"):
        out["encoder"] = {} if meta.get("encoder_empty") else jax.tree.map(jnp.asarray, arrays["encoder"])
    return out, meta


def restore_chunk(run_dir, chunk: int) -> dict:
    """One saved chunk, as saved: {"state": LearnerState, "map": graph.Map, "seeds",
    "keys", and "trace" (experiment.Trace, no encoder) and "encoder" if they were saved},
    all JAX arrays batched over the seeds.
    A chunk not completed is a ValueError; a damaged one a CheckpointError."""
    run = _run_path(run_dir)
    return _restore(run, read_config(run), chunk)[0]


def saved_seeds(run_dir) -> dict[int, list[int]]:
    """{chunk: its seeds} of every completed chunk (a damaged chunk is a CheckpointError)."""
    run = _run_path(run_dir)
    steps = _steps(run)
    if not steps:
        return {}
    with _manager(run) as mgr:
        return {c: list(_read_meta(run, c, mgr)["seeds"]) for c in steps}


def load(run_dir, seed: int) -> dict:
    """One seed's memories, unbatched JAX arrays: {"state": LearnerState, "map": graph.Map,
    "config": Config, "key": its PRNG key, "encoder": dict of arrays or None, "trace": the
    exploration's experiment.Trace with that encoder, or None where the chunk has none}.
    `experiment.evaluate(world, config, key, state, trace)` navigates with these memories,
    with either navigator. A seed that is in no completed chunk is a ValueError listing the
    saved seeds."""
    run = _run_path(run_dir)
    config = read_config(run)
    seed = int(seed)
    steps = _steps(run)
    found, seen, unreadable = None, [], []
    if steps:
        with _manager(run) as mgr:
            for c in steps:
                try:
                    seeds = _read_meta(run, c, mgr)["seeds"]
                except CheckpointError as error:
                    unreadable.append(error)
                    continue
                if seed in seeds:
                    found = (c, seeds.index(seed))
                    break
                seen.extend(seeds)
    if found is None:
        message = (f"seed {seed} is not in any completed chunk of {run / CHECKPOINTS} "
                   f"(saved seeds: {_seed_ranges(seen)}; completed chunks: {steps or 'none'})")
        if unreadable:
            raise CheckpointError(message + "; unreadable: " + "; ".join(str(e) for e in unreadable))
        raise ValueError(message)
    chunk, i = found
    tree, meta = _restore(run, config, chunk)
    pick = lambda t: jax.tree.map(lambda a: a[i], t)
    encoder = tree.get("encoder")
    if encoder is not None and meta.get("encoder_batched"):
        encoder = pick(encoder)
    trace = tree.get("trace")
    if trace is not None:
        trace = dataclasses.replace(pick(trace), encoder=encoder)
    return dict(state=pick(tree["state"]), map=pick(tree["map"]), config=config,
                key=jax.random.wrap_key_data(tree["keys"][i], impl=meta.get("prng_impl")),
                encoder=encoder, trace=trace)
