"""The paper's Experiments 1-4 (Sec. 5.3-5.6) over many seeds, phase by phase, into the results dict.

`reproduce` traces and compiles every program (`programs.Units`), then runs each experiment's
phases as one jit(vmap) call over all seeds, aggregates the metrics (`stats`), draws the
figures and GIFs, writes results.json and REPORT.md. Seed i's key is
fold_in(fold_in(key(base_seed), i), experiment), so results do not depend on which
experiments run. Figures and GIFs never stop a run: a failure is recorded in the results.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import pathlib
import platform
import time
import traceback

from soiam_jax.report.figures import (fig_action_sequences, fig_assoc_map, fig_clusters, fig_exp2_coverage,
                                      fig_outcomes, fig_rates)
from soiam_jax.report.gifs import pick_episode, write_gif
from soiam_jax.report.markdown import write_report
from soiam_jax.report.paper import COMMANDS, PAPER_GOAL_IMAGES, ROBUST_NOISE
from soiam_jax.report.programs import Units, evaluate_program, explore_program, map_program, plan_program
from soiam_jax.report.stats import (cluster_sizes, extent, mean_ci, memory_stats, pooled, size_summary,
                                    start_recognition, task_table, to_host)


def setup_jax() -> None:
    """XLA's persistent compilation cache in the library's one cache folder (`soiam_jax.programs`)."""
    from soiam_jax import programs

    programs.enable_cache()


def noise(config, factor=1.0, action=None):
    """The traced (image noise, action noise) arguments of a program."""
    import jax.numpy as jnp

    return (jnp.float32(config.world.image_noise * factor),
            jnp.float32(config.world.action_noise if action is None else action))


@dataclasses.dataclass
class Run:
    """One reproduction: its configs and worlds, the seeds' keys, the programs, the output
    folder, and what the phases produce (results, robustness rows, GIF notes)."""

    configs: dict
    worlds: dict
    only: list
    seeds: int
    root_keys: object
    units: Units
    out: pathlib.Path
    no_robustness: bool = False
    no_gif: bool = False
    results: dict = dataclasses.field(default_factory=dict)
    robust_rows: list = dataclasses.field(default_factory=list)
    gif_notes: list = dataclasses.field(default_factory=list)
    inputs: dict = dataclasses.field(default_factory=dict)  # keys and initial states, shared by compile and run
    plots_ok: bool = True

    @property
    def seed_ids(self):
        import numpy as np

        return np.arange(self.seeds)

    def keys_for(self, tag: int, parts: int):
        import jax

        ks = jax.vmap(lambda k: jax.random.split(jax.random.fold_in(k, tag), parts))(self.root_keys)
        return [ks[:, i] for i in range(parts)]

    def empty_states(self, config):
        import jax
        import jax.numpy as jnp
        from soiam_jax import experiment

        one = experiment.init_state(config)
        return jax.tree.map(lambda a: jnp.broadcast_to(a, (self.seeds,) + a.shape), one)

    def guarded(self, what, fn, *a, **k):
        """Figures and GIFs never stop the run: a failure is reported and recorded."""
        if not self.plots_ok:
            return None
        try:
            return fn(*a, **k)
        except Exception as error:  # noqa: BLE001
            traceback.print_exc()
            self.results.setdefault("figure_errors", []).append(f"{what}: {type(error).__name__}: {error}")
            return None


# --------------------------------------------------------------------------------------------
# Tracing and compiling.


def compile_exp1(run: Run) -> None:
    import jax
    import jax.numpy as jnp

    configs, worlds, units, seeds = run.configs, run.worlds, run.units, run.seeds
    keys_for, empty_states = run.keys_for, run.empty_states
    c1, w1 = configs["exp1"], worlds["exp1"]
    kx, ke = keys_for(1, 2)
    st0 = empty_states(c1)
    id1 = f"exp1_blocks {c1!r}"
    low = units.add("exp1.explore", explore_program(w1, c1), kx, *noise(c1), st0, ident=id1)
    st_spec, tr_spec = low.out_info
    units.add("exp1.evaluate", evaluate_program(w1, c1), ke, st_spec, tr_spec, *noise(c1), ident=id1)
    if "exp1_40" in configs:
        units.add("exp1.explore40", explore_program(w1, configs["exp1_40"]), kx, *noise(c1), st0,
                  ident=f"exp1_blocks {configs['exp1_40']!r}")
    low_m = units.add("exp1.build_map", map_program(c1), st_spec, ident=id1)
    map_spec = low_m.out_info
    ij = jax.ShapeDtypeStruct((seeds,), jnp.int32)
    units.add("exp1.plan", plan_program(), map_spec, ij, ij, ident=id1)
    run.inputs["exp1"] = (kx, ke, st0)


def compile_exp2(run: Run) -> None:
    configs, worlds, units = run.configs, run.worlds, run.units
    keys_for, empty_states = run.keys_for, run.empty_states
    c2 = configs["exp2"]
    st0_2 = empty_states(c2)
    kx1, kx2, ke2 = keys_for(2, 3)
    low = units.add("exp2.explore_phase1", explore_program(worlds["exp2_phase1"], c2), kx1, *noise(c2), st0_2,
                    ident=f"exp2_phase1 {c2!r}")
    st_spec2, tr_spec2 = low.out_info
    units.add("exp2.explore_phase2", explore_program(worlds["exp2_phase2"], c2), kx2, *noise(c2), st_spec2,
              ident=f"exp2_phase2 {c2!r}")
    units.add("exp2.evaluate_open", evaluate_program(worlds["exp2_open"], c2, two_traces=True),
              ke2, st_spec2, tr_spec2, tr_spec2, *noise(c2), ident=f"exp2_open {c2!r}")
    run.inputs["exp2"] = (kx1, kx2, ke2, st0_2)


def compile_exp34(run: Run, name: str) -> None:
    configs, worlds, units = run.configs, run.worlds, run.units
    keys_for, empty_states = run.keys_for, run.empty_states
    c, w = configs[name], worlds[name]
    kx_, ke_ = keys_for(int(name[-1]), 2)
    low = units.add(f"{name}.explore", explore_program(w, c), kx_, *noise(c), empty_states(c),
                    ident=f"exp3_symbols {c!r}")
    s_spec, t_spec = low.out_info
    units.add(f"{name}.evaluate", evaluate_program(w, c), ke_, s_spec, t_spec, *noise(c),
              ident=f"exp3_symbols {c!r}")
    if name == "exp4":  # the recognition ablation: the same memories, perfect place recognition
        oracle = c.replace({"nav.perception": "oracle"})
        units.add("exp4.evaluate_oracle", evaluate_program(w, oracle), ke_, s_spec, t_spec, *noise(c),
                  ident=f"exp3_symbols {oracle!r}")


# --------------------------------------------------------------------------------------------
# Running the phases and aggregating them.


def run_exp1(run: Run) -> None:
    import jax
    import jax.numpy as jnp
    from soiam_jax import sweep

    configs, worlds, units, seeds, seed_ids, out = run.configs, run.worlds, run.units, run.seeds, run.seed_ids, run.out
    results, robust_rows, gif_notes, guarded = run.results, run.robust_rows, run.gif_notes, run.guarded
    kx, ke, st0 = run.inputs["exp1"]
    print("Exp 1 ...", flush=True)
    c1, w1 = configs["exp1"], worlds["exp1"]
    (st1, tr1), t_explore = units.run("exp1.explore", kx, *noise(c1), st0, label="explore+learn")
    r1, t_eval = units.run("exp1.evaluate", ke, st1, tr1, *noise(c1), label="evaluate")
    if "exp1_40" in configs:
        (st40, _), t40 = units.run("exp1.explore40", kx, *noise(c1), st0, label="explore+learn 40 images")
        sizes40 = cluster_sizes(st40.places)
    else:
        t40, sizes40 = None, None
    map1, t_map = units.run("exp1.build_map", st1, label="build map")
    start_c = jnp.asarray(r1["episodes"].believed[:, 0, 0], jnp.int32)
    goal_c = jnp.asarray(r1["metrics"]["goal_cluster"][:, 1], jnp.int32)
    _, t_plan = units.run("exp1.plan", map1, start_c, goal_c, label="plan")
    m1 = to_host(r1["metrics"])
    host1 = to_host({"episodes": r1["episodes"], "map": r1["map"]})
    tr1h, st1h = to_host(tr1), to_host(st1)
    sizes1 = cluster_sizes(st1.places, tr1.centre)
    rows1 = sweep.seed_rows(m1, seed_ids, t_explore / seeds)
    n_img = c1.num_images
    exp1 = {"tasks": list(c1.eval.tasks), "per_task": task_table(m1, c1.eval.tasks), "pooled": pooled(m1),
            "pooled_spawn": pooled(m1, range(len(PAPER_GOAL_IMAGES), len(c1.eval.tasks))),
            "memory": memory_stats(m1), "cluster_sizes": size_summary(sizes1),
            "cluster_sizes_40_images": size_summary(sizes40) if sizes40 else None, "per_seed_clusters": sizes1,
            "per_seed_clusters_40_images": [{k: v for k, v in r.items() if k != "sizes"} for r in sizes40 or []],
            "images": n_img, "sub_images": n_img * c1.memory.windows, "extent_m": extent(tr1h.poses),
            "summary": {k: list(v) for k, v in sweep.summarize(rows1).items()}, "per_seed": rows1}
    results["experiments"]["exp1"] = exp1
    results["timing"]["exp1"] = {"explore_learn_s": t_explore, "evaluate_s": t_eval, "build_map_s": t_map,
                                 "plan_s": t_plan, "explore_learn_40_s": t40, "seeds": seeds,
                                 "tasks": len(c1.eval.tasks), "images": n_img}
    robust_rows.append({"condition": "Exp 1 as configured", "scene": "exp1_blocks",
                        "image_noise": c1.world.image_noise, "action_noise": c1.world.action_noise, **pooled(m1)})
    if not run.no_robustness:
        for label, factor, action in ROBUST_NOISE:
            (s_, t_), _ = units.run("exp1.explore", kx, *noise(c1, factor, action), st0, label=f"explore {label}")
            r_, _ = units.run("exp1.evaluate", ke, s_, t_, *noise(c1, factor, action), label=f"evaluate {label}")
            m_ = to_host(r_["metrics"])
            robust_rows.append({"condition": f"Exp 1, {label}", "scene": "exp1_blocks",
                                "image_noise": float(c1.world.image_noise * factor),
                                "action_noise": float(c1.world.action_noise if action is None else action),
                                **pooled(m_), "clusters": mean_ci(m_["place_clusters"])})
    state0 = jax.tree.map(lambda a: a[0], st1h)
    trace0 = jax.tree.map(lambda a: a[0], tr1h)
    map0 = jax.tree.map(lambda a: a[0], host1["map"])
    guarded("exp1 clusters", fig_clusters, out / "exp1_clusters.png", state0.places, sizes1, 11,
            f"{n_img} images", sizes40)
    guarded("exp1 associations/map", fig_assoc_map, out / "exp1_associations.png", out / "exp1_map.png",
            w1, state0, trace0, map0, c1.memory.place_unit)
    seed_fig = pick_episode(m1, 1)[0]
    guarded("exp1 action sequences", fig_action_sequences, out / "exp1_action_sequences.png", w1,
            host1["episodes"], tr1h, seed_fig, [0, 1], list(c1.eval.tasks[:2]))
    if not run.no_gif:
        def goal1(seed, task, tasks=c1.eval.tasks):
            token = tasks[task].split(">")[1]
            return token if not token.startswith("train:") else tuple(tr1h.poses[seed, int(token[6:]), :2])
        guarded("exp1 gif", write_gif, out, "exp1_episode.gif", w1, host1, m1, c1.eval.tasks, 0, goal1,
                "Exp 1", gif_notes)


def run_exp2(run: Run) -> None:
    import numpy as np

    configs, worlds, units, seeds, out = run.configs, run.worlds, run.units, run.seeds, run.out
    results, robust_rows, gif_notes, guarded = run.results, run.robust_rows, run.gif_notes, run.guarded
    kx1, kx2, ke2, st0_2 = run.inputs["exp2"]
    print("Exp 2 ...", flush=True)
    c2 = configs["exp2"]
    (s1, t1), tx1 = units.run("exp2.explore_phase1", kx1, *noise(c2), st0_2, label="explore+learn phase 1")
    o1, te1 = units.run("exp2.evaluate_open", ke2, s1, t1, t1, *noise(c2), label="evaluate after phase 1")
    (s2, t2), tx2 = units.run("exp2.explore_phase2", kx2, *noise(c2), s1, label="explore+learn phase 2")
    o2, te2 = units.run("exp2.evaluate_open", ke2, s2, t1, t2, *noise(c2), label="evaluate after phase 2")
    m21, m22 = to_host(o1["metrics"]), to_host(o2["metrics"])
    t1h, t2h = to_host(t1), to_host(t2)
    site_two = np.asarray(worlds["exp2_open"].places["two"][:2])
    site_one = np.asarray(worlds["exp2_open"].places["one"][:2])
    nearest_two = np.linalg.norm(t1h.poses[:, :, :2] - site_two, axis=-1).min(axis=1)
    max_x1 = t1h.poses[:, :, 0].max(axis=1)
    min_x2 = t2h.poses[:, :, 0].min(axis=1)
    exp2 = {"tasks": list(c2.eval.tasks),
            "after_phase1": {"per_task": task_table(m21, c2.eval.tasks), "memory": memory_stats(m21)},
            "after_phase2": {"per_task": task_table(m22, c2.eval.tasks), "memory": memory_stats(m22)},
            "phase1_max_x": mean_ci(max_x1), "phase2_min_x": mean_ci(min_x2),
            "extent_m": {"phase1": extent(t1h.poses), "phase2": extent(t2h.poses)},
            "phase1_nearest_to_two_m": mean_ci(nearest_two),
            "phase2_nearest_to_one_m": mean_ci(np.linalg.norm(t2h.poses[:, :, :2] - site_one, axis=-1).min(axis=1))}
    results["experiments"]["exp2"] = exp2
    results["timing"]["exp2"] = {"explore_learn_phase1_s": tx1, "explore_learn_phase2_s": tx2,
                                 "evaluate_after_phase1_s": te1, "evaluate_after_phase2_s": te2,
                                 "seeds": seeds, "tasks": len(c2.eval.tasks), "images_per_phase": c2.num_images}
    robust_rows.append({"condition": "Exp 2 after phase 1: goal behind the wall (one>two)",
                        "scene": "exp2_open", **pooled(m21, [0])})
    robust_rows.append({"condition": "Exp 2 after phase 1: start never seen (two>one)",
                        "scene": "exp2_open", **pooled(m21, [1]),
                        "note": f"phase-1 images came no nearer than {nearest_two.min():.2f} m to the start site"})
    p1, p2 = exp2["after_phase1"]["per_task"][0], exp2["after_phase2"]["per_task"][0]
    guarded("exp2 rates", fig_rates, out / "exp2_incremental.png",
            [("one>two after phase 1", {"path found": p1["path_found"], "true success": p1["success"],
                                        "random walk": p1["baseline_success"]}),
             ("one>two after phase 2", {"path found": p2["path_found"], "true success": p2["success"],
                                        "random walk": p2["baseline_success"]})],
            "Exp 2: incremental learning, evaluated in the open arena (95 % Wilson)")
    guarded("exp2 coverage", fig_exp2_coverage, out / "exp2_coverage.png", worlds["exp2_open"], t1h, t2h, 0)
    if not run.no_gif:
        guarded("exp2 gif", write_gif, out, "exp2_episode.gif", worlds["exp2_open"], to_host(o2), m22, c2.eval.tasks, 0,
                lambda seed, task: c2.eval.tasks[task].split(">")[1], "Exp 2 after phase 2", gif_notes)


def run_exp34(run: Run, name: str, tag: str) -> None:
    from soiam_jax import sweep

    configs, worlds, units, seeds, seed_ids, out = run.configs, run.worlds, run.units, run.seeds, run.seed_ids, run.out
    results, gif_notes, guarded = run.results, run.gif_notes, run.guarded
    keys_for, empty_states = run.keys_for, run.empty_states
    c, w = configs[name], worlds[name]
    kx_, ke_ = keys_for(int(name[-1]), 2)
    (s_, t_), tx = units.run(f"{name}.explore", kx_, *noise(c), empty_states(c), label="explore+learn")
    r_, te = units.run(f"{name}.evaluate", ke_, s_, t_, *noise(c), label="evaluate")
    m_ = to_host(r_["metrics"])
    rows_ = sweep.seed_rows(m_, seed_ids, tx / seeds)
    entry = {"tasks": list(c.eval.tasks), "per_task": task_table(m_, c.eval.tasks), "pooled": pooled(m_),
             "extent_m": extent(to_host(t_.poses)),
             "memory": memory_stats(m_), "summary": {k: list(v) for k, v in sweep.summarize(rows_).items()},
             "per_seed": rows_}
    if name == "exp3":
        entry["commands"] = [{"command": cmd, "task": task} for cmd, task in zip(COMMANDS, c.eval.tasks)]
    else:
        entry["start_recognition"] = start_recognition(m_)
        r_o, _ = units.run("exp4.evaluate_oracle", ke_, s_, t_, *noise(c), label="evaluate, oracle perception")
        m_o = to_host(r_o["metrics"])
        entry["oracle_perception"] = {"per_task": task_table(m_o, c.eval.tasks), "pooled": pooled(m_o)}
    results["experiments"][name] = entry
    results["timing"][name] = {"explore_learn_s": tx, "evaluate_s": te, "seeds": seeds, "tasks": len(c.eval.tasks),
                               "images": c.num_images}
    if name == "exp4":
        guarded("exp4 rooms", fig_rates, out / "exp4_rooms.png",
                [(f"room {row['task'].split('>')[1]}", {"true success": row["success"],
                                                         "on the goal's way": row["toward_goal"],
                                                         "path found": row["path_found"],
                                                         "random walk": row["baseline_success"],
                                                         "random walk, goal's way": row["baseline_toward_goal"]})
                 for row in entry["per_task"]] +
                [("all rooms", {"true success": entry["pooled"]["success"],
                                "on the goal's way": entry["pooled"]["toward_goal"],
                                "path found": entry["pooled"]["path_found"],
                                "random walk": entry["pooled"]["baseline_success"],
                                "random walk, goal's way": entry["pooled"]["baseline_toward_goal"]})] +
                [("all rooms, oracle perception", {k: entry["oracle_perception"]["pooled"][v] for k, v in (
                    ("true success", "success"), ("on the goal's way", "toward_goal"),
                    ("path found", "path_found"))})],
                "Exp 4: guided training, goal by room name (95 % Wilson)", paper_line=0.9)
    else:
        guarded("exp3 commands", fig_rates, out / "exp3_commands.png",
                [(f'"{row["command"]}"', {"true success": t["success"], "path found": t["path_found"],
                                          "random walk": t["baseline_success"]})
                 for row, t in zip(entry["commands"], entry["per_task"])],
                "Exp 3: goals given by spoken commands (95 % Wilson)")
    if not run.no_gif:
        guarded(f"{name} gif", write_gif, out, f"{name}_episode.gif", w, to_host(r_), m_, c.eval.tasks, 0,
                lambda seed, task, tasks=c.eval.tasks: tasks[task].split(">")[1], tag, gif_notes)


# --------------------------------------------------------------------------------------------
# The whole run.


def reproduce(configs: dict, worlds: dict, *, only, mode: str, seeds: int, base_seed: int, out: pathlib.Path,
              threads: int = 2, export_cache: bool = True, no_robustness: bool = False, no_gif: bool = False,
              command: str = "", wall0: float | None = None, split: str = "test") -> tuple[dict, str]:
    """Trace and compile every program, run the experiments in `only`, write results.json,
    the figures, the GIFs and REPORT.md into `out`; returns (results, the report's text).
    Seed i is the `split`'s seed i (`soiam_jax.splits`: the test split's unless told).
    `wall0` (time.perf_counter) is when the run began, for its total wall time."""
    import jax
    import numpy as np
    from soiam_jax import splits, sweep

    first_seed = splits.check(split, seed=splits.get(split).seed(seeds - 1)).seeds.start
    wall0 = time.perf_counter() if wall0 is None else wall0
    print(f"reproduce ({mode}): {seeds} {split} seeds of {', '.join(only)} on {jax.device_count()} {jax.default_backend()} "
          f"device(s) -> {out}", flush=True)
    root_keys = sweep.seed_keys(base_seed, first_seed + np.arange(seeds))

    cache_dir = pathlib.Path(jax.config.jax_compilation_cache_dir)
    units = Units(threads, cache_dir.parent / "reproduce-exports" if export_cache else None)
    run = Run(configs, worlds, list(only), seeds, root_keys, units, out, no_robustness=no_robustness, no_gif=no_gif)
    t_compile0 = time.perf_counter()
    print("tracing and compiling (cached on disk after the first run) ...", flush=True)
    if "exp1" in only:
        compile_exp1(run)
    if "exp2" in only:
        compile_exp2(run)
    for name in ("exp3", "exp4"):
        if name in only:
            compile_exp34(run, name)
    units.wait()
    compile_wall = time.perf_counter() - t_compile0
    print(f"all programs ready in {compile_wall:.1f} s (tracing + compiling, {threads} threads)", flush=True)

    run.results = results = {
        "mode": mode, "seeds": seeds, "base_seed": base_seed, "split": split, "first_seed": first_seed,
        "experiments": {}, "robustness": [],
        "timing": {}, "versions": sweep.versions(), "device": sweep.device_info(),
        "xla_flags": os.environ.get("XLA_FLAGS", ""), "command": command,
        "date": datetime.datetime.now().isoformat(timespec="seconds"), "host": platform.node(),
        "configs": {k: dataclasses.asdict(v) for k, v in configs.items()}}
    try:
        import matplotlib  # noqa: F401
        import PIL  # noqa: F401
    except ImportError:
        run.plots_ok = False
        print("matplotlib or pillow missing: no figures or GIFs", flush=True)

    if "exp1" in only:
        run_exp1(run)
    if "exp2" in only:
        run_exp2(run)
    for name, tag in (("exp3", "Exp 3"), ("exp4", "Exp 4")):
        if name in only:
            run_exp34(run, name, tag)

    results["robustness"] = run.robust_rows
    if run.robust_rows:
        run.guarded("robustness", fig_outcomes, out / "robustness_outcomes.png", run.robust_rows)
    results["timing"]["compile_wall_s"] = compile_wall
    results["timing"]["units"] = units.timing
    results["timing"]["total_wall_s"] = time.perf_counter() - wall0
    results["gifs"] = run.gif_notes
    (out / "results.json").write_text(json.dumps(results, indent=1, default=_json_default))
    return results, write_report(out, results, configs)


def rewrite_report(out: pathlib.Path, saved: dict) -> str:
    """REPORT.md again from a saved results.json (`--report-only`); returns its text."""
    from soiam_jax import experiment

    configs = {k: experiment.Config.from_dict(c) for k, c in saved["configs"].items()}
    return write_report(out, saved, configs)


def _json_default(value):
    import numpy as np

    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)
