"""Benchmark of the e-puck world: physics steps/s of `env.step` and frames/s of `env.observe`,
vmapped over N worlds, against the C MuJoCo single-world loop measured in the same run.

What is timed, for each number of worlds N (`--worlds`):

- `jit(vmap(env.step))` on the `exp1_blocks` arena. One env.step holds a wheel command for
  `world.action_seconds`, i.e. `world.substeps` `mjx.step` calls in a `lax.scan`, so one
  call advances N x substeps physics steps. A timed repeat chains `--moves` calls; each
  world drives with its own random (L, R) command, held for the whole run.
- `jit(vmap(env.observe))`: the textured 40x40 ray-cast camera (1,600 `mjx.ray` casts per
  frame), one frame per world per call, `--frame-calls` calls per repeat.
- The median of `--repeats` repeats after a warm-up call. Compile time is
  `lower().compile()`, reported apart for step and observe.

Baseline, same process, same MjModel: `mujoco.mj_step` in a Python loop on one world, with
the ctrl of world 0, on this machine's CPU. The ratio column is each row's aggregate physics
steps/s over that loop's.

    python scripts/bench_world.py                          # CPU: N = 1, 64
    python scripts/bench_world.py --worlds 1,64,1024,4096  # GPU (the default there)
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import functools
import json
import pathlib
import statistics
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from soiam_jax.world import camera, env


def _version(name: str) -> str:
    from importlib import metadata
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "?"


def c_mujoco_rate(world: env.World, ctrl: np.ndarray, seconds: float, repeats: int) -> float:
    """Physics steps/s of `mujoco.mj_step` on one world in a Python loop, same model and ctrl,
    from the same start as `env.reset` (spawn site, its yaw). Median of `repeats` runs of
    about `seconds` each."""
    model = world.model
    data = mujoco.MjData(model)
    x, y, yaw = world.spawns[0]
    r = world.root
    data.qpos[r:r + 3] = (x, y, 0.0)
    data.qpos[r + 3:r + 7] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    mujoco.mj_forward(model, data)
    data.ctrl[:] = ctrl
    for _ in range(100):  # warm-up
        mujoco.mj_step(model, data)
    # Size a run from a short probe, then time whole runs.
    start = time.perf_counter()
    for _ in range(200):
        mujoco.mj_step(model, data)
    n = max(200, int(seconds * 200 / (time.perf_counter() - start)))
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(model, data)
        rates.append(n / (time.perf_counter() - start))
    return statistics.median(rates)


def start_states(world: env.World, n: int, seed: int = 0):
    """n reset worlds (random spawn yaw), their (L, R) commands and their image keys."""
    keys = jax.random.split(jax.random.key(seed), 3)
    states = jax.jit(jax.vmap(functools.partial(env.reset, world)))(jax.random.split(keys[0], n))
    actions = jax.random.uniform(keys[1], (n, 2), minval=-1.0, maxval=1.0)
    return jax.block_until_ready((states, actions, jax.random.split(keys[2], n)))


def _compile(fn, *args):
    start = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    return compiled, time.perf_counter() - start


def time_step(world: env.World, states, actions, moves: int, repeats: int):
    """(seconds per `moves` chained calls of vmap(env.step): median and all, compile
    seconds, final states)."""
    step, compile_s = _compile(jax.vmap(functools.partial(env.step, world)), states, actions)
    s = jax.block_until_ready(step(states, actions))  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(moves):
            s = step(s, actions)
        jax.block_until_ready(s)
        times.append(time.perf_counter() - start)
    return statistics.median(times), times, compile_s, s


def time_frames(render, states, keys, calls: int, repeats: int):
    """(seconds per `calls` calls of vmap(render): median and all, compile seconds, images)."""
    render, compile_s = _compile(jax.vmap(render), states, keys)
    images = jax.block_until_ready(render(states, keys))  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            images = render(states, keys)
        jax.block_until_ready(images)
        times.append(time.perf_counter() - start)
    return statistics.median(times), times, compile_s, images


def time_worlds(world: env.World, start_states, n: int, moves: int, frame_calls: int, repeats: int):
    """Aggregate physics steps/s, frames/s and compile seconds for the first n worlds of
    start_states (reset once for the largest N, so that reset compiles once). Frames are
    rendered from the worlds' states after the timed moves."""
    states, actions, frame_keys = jax.tree.map(lambda a: a[:n], start_states)
    t_step, step_times, step_compile, s = time_step(world, states, actions, moves, repeats)
    t_frames, frame_times, observe_compile, images = time_frames(
        functools.partial(env.observe, world), s, frame_keys, frame_calls, repeats)
    pose = np.asarray(jax.vmap(functools.partial(env.pose, world))(s))
    return dict(
        worlds=n, moves=moves, substeps=world.substeps,
        physics_steps_per_s=n * world.substeps * moves / t_step,
        env_steps_per_s=n * moves / t_step,
        frames_per_s=n * frame_calls / t_frames,
        step_compile_s=step_compile, observe_compile_s=observe_compile,
        step_s_median=t_step, step_s_all=step_times, frame_s_median=t_frames, frame_s_all=frame_times,
        finite=bool(np.isfinite(pose).all()), image_mean=float(jnp.mean(images)),
        first_action=np.asarray(actions[0]).tolist()), s


def profile(world: env.World, start_states, final_states, n: int, moves: int, frame_calls: int,
            repeats: int):
    """Where the time goes at n worlds: physics with contacts disabled (no collision
    detection, no contact constraints), and ray casting alone (depth, no texture lookup)."""
    _, actions, frame_keys = jax.tree.map(lambda a: a[:n], start_states)
    model = copy.deepcopy(world.model)
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    free = dataclasses.replace(world, model=model, mx=mjx.put_model(model))
    # The data must come from the contact-free model: mjx sizes the contact and constraint
    # arrays from the model, and stale contacts in the data would still be solved.
    free_states = jax.vmap(functools.partial(env.reset, free))(jax.random.split(jax.random.key(0), n))
    assert free_states.data._impl.contact.dist.shape[-1] == 0
    t_free, _, _, _ = time_step(free, free_states, actions, moves, repeats)
    t_cast, _, _, _ = time_frames(lambda s, k: camera.cast(world.camera, world.mx, s.data)[0],
                                  final_states, frame_keys, frame_calls, repeats)
    return dict(worlds=n, no_contact_physics_steps_per_s=n * world.substeps * moves / t_free,
                cast_only_frames_per_s=n * frame_calls / t_cast)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--worlds", type=str, default=None,
                        help="comma-separated numbers of worlds (default: 1,64 on CPU, 1,64,1024,4096 else)")
    parser.add_argument("--scene", default="exp1_blocks")
    parser.add_argument("--moves", type=int, default=None,
                        help="env.step calls per timed repeat (default: 2 on CPU, 10 else)")
    parser.add_argument("--frame-calls", type=int, default=None,
                        help="observe calls per timed repeat (default: 2 on CPU, 20 else)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline-seconds", type=float, default=1.0, help="length of one C MuJoCo run")
    parser.add_argument("--profile", action="store_true",
                        help="at the largest N, also time physics without contacts and ray casting alone")
    parser.add_argument("--json", type=pathlib.Path, help="also write the rows as JSON here")
    args = parser.parse_args()

    device = jax.devices()[0]
    cpu = device.platform == "cpu"
    worlds = [int(w) for w in (args.worlds or ("1,64" if cpu else "1,64,1024,4096")).split(",")]
    moves = args.moves or (2 if cpu else 10)
    frame_calls = args.frame_calls or (2 if cpu else 20)

    world = env.load_world(args.scene)
    m = world.model
    ncon = mjx.make_data(world.mx)._impl.contact.dist.shape[0]
    print(f"# world benchmark on {device.platform}: {device.device_kind}, jax {jax.__version__}, "
          f"mujoco {mujoco.__version__}, mujoco-mjx {_version('mujoco-mjx')}, impl {world.mx.impl.name}")
    print(f"# scene {args.scene}: nq {m.nq} nv {m.nv} ngeom {m.ngeom}, {ncon} mjx contact slots, "
          f"timestep {m.opt.timestep} s, {world.substeps} substeps per env.step "
          f"({world.action_seconds} s), {moves} env.steps and {frame_calls} observe calls per repeat, "
          f"median of {args.repeats}; camera {world.camera.rays.shape[0]}x{world.camera.rays.shape[1]} rays")

    starts = start_states(world, max(worlds))
    ctrl = np.clip(np.asarray(starts[1][0]), -1, 1) * env.MAX_WHEEL_SPEED  # world 0's command
    c_rate = c_mujoco_rate(world, ctrl, args.baseline_seconds, args.repeats)
    print(f"# baseline: C MuJoCo mj_step, 1 world, Python loop on the host CPU: {c_rate:,.0f} physics steps/s")

    rows = []
    for n in worlds:
        row, final = time_worlds(world, starts, n, moves, frame_calls, args.repeats)
        row["ratio_vs_c_mujoco"] = row["physics_steps_per_s"] / c_rate
        rows.append(row)
        print(f"#   N={n}: done ({row['step_s_median']:.3f} s per {moves} env.steps, "
              f"{row['frame_s_median']:.3f} s per {frame_calls} observe calls, finite={row['finite']})", flush=True)

    print("| worlds | physics steps/s | x C MuJoCo 1-world loop | frames/s | compile s (step / observe) |")
    print("|---|---|---|---|---|")
    print(f"| C MuJoCo mj_step (1 world, CPU) | {c_rate:,.0f} | 1.00 | | |")
    for row in rows:
        print(f"| {row['worlds']} | {row['physics_steps_per_s']:,.0f} | {row['ratio_vs_c_mujoco']:.2f} | "
              f"{row['frames_per_s']:,.0f} | {row['step_compile_s']:.1f} / {row['observe_compile_s']:.1f} |")
    meta = dict(device=str(device.device_kind), platform=device.platform, jax=jax.__version__,
                mujoco=mujoco.__version__, mujoco_mjx=_version("mujoco-mjx"), scene=args.scene,
                timestep=float(m.opt.timestep), substeps=world.substeps, mjx_contact_slots=int(ncon),
                c_mujoco_physics_steps_per_s=c_rate, c_mujoco_ctrl=ctrl.tolist(), rows=rows)
    if args.json:
        args.json.write_text(json.dumps(meta, indent=1))
    if args.profile:
        prof = profile(world, starts, final, worlds[-1], moves, frame_calls, args.repeats)
        last = rows[-1]
        print(f"\nProfile at {prof['worlds']} worlds: physics without contacts "
              f"{prof['no_contact_physics_steps_per_s']:,.0f} steps/s "
              f"({prof['no_contact_physics_steps_per_s'] / last['physics_steps_per_s']:.2f}x with contacts); "
              f"ray casting alone {prof['cast_only_frames_per_s']:,.0f} frames/s "
              f"({prof['cast_only_frames_per_s'] / last['frames_per_s']:.2f}x the textured frames)")
        if args.json:
            args.json.write_text(json.dumps(dict(meta, profile=prof), indent=1))


if __name__ == "__main__":
    main()
