"""The env: reset/step/observe as pure functions, vmapped over seeds with one compile;
moves follow the wheel commands and walls stop the robot; scene conventions are checked."""


import dataclasses

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from soiam_jax.world import env


@pytest.fixture(scope="module")
def world():
    return env.load_world("exp1_blocks", action_seconds=0.5)


def test_scene_errors_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="scenes: exp1_blocks"):
        env.load_world("no_such_arena")
    bad = tmp_path / "bad.xml"
    bad.write_text('<mujoco><asset><material name="m"/></asset><worldbody>'
                   '<geom type="plane" size="1 1 1"/></worldbody></mujoco>')
    with pytest.raises(ValueError, match=r"bad.xml.*epuck.*eye.*place_"):
        env.load_world(bad)


def test_world_has_the_places(world):
    assert set(world.places) == {"camera", "coffee", "chelsea", "rocket"}
    assert world.spawns == ((0.0, 0.0, 0.0),)


def test_rollout_vmapped_over_seeds(world):
    @jax.jit
    @chex.assert_max_traces(n=1)
    def rollout(key):
        state = env.reset(world, key)
        start = env.pose(world, state)
        def body(s, _):
            s = env.step(world, s, jnp.array([1.0, 1.0]))  # forward
            return s, env.pose(world, s)
        state, poses = jax.lax.scan(body, state, None, length=12)  # 6 s: reaches a wall
        image = env.observe(world, state, jax.random.key(1))
        return start, poses, image

    start, poses, images = jax.vmap(rollout)(jax.random.split(jax.random.key(0), 3))
    start, poses = np.asarray(start), np.asarray(poses)
    assert len({round(float(y), 3) for y in start[:, 2]}) == 3  # random spawn yaw per seed
    first = poses[:, 0]
    travelled = np.linalg.norm(first[:, :2] - start[:, :2], axis=1)
    np.testing.assert_allclose(travelled, 0.5 * 6.28 * 0.02, rtol=0.15)  # first move: ~0.06 m
    heading = np.arctan2(first[:, 1] - start[:, 1], first[:, 0] - start[:, 0])
    np.testing.assert_allclose(np.angle(np.exp(1j * (heading - start[:, 2]))), 0, atol=0.1)
    assert (np.abs(poses[:, :, :2]) < 0.6).all()  # walls (inner face at 0.6 m) hold the robot
    assert images.shape == (3, 40, 40) and float(images.std()) > 0.05


def test_wheel_slip_grows_with_the_command_and_spares_a_robot_told_to_stand_still(world):
    """`action_noise` is a relative error of each wheel's speed: a zero command does not move
    the robot, a drive of one move scatters by about that fraction of its length, and
    without it every seed moves alike (one program: the noise level is data)."""
    def moved(w, key, action):
        s = env.reset(w, key)
        before = env.pose(w, s)
        return env.pose(w, env.step(w, s, action)) - before

    keys = jax.random.split(jax.random.key(3), 16)
    noisy = dataclasses.replace(world, action_noise=0.05)
    program = jax.jit(jax.vmap(moved, in_axes=(None, 0, None)))
    run = lambda w, a: np.asarray(program(w, keys, jnp.asarray(a, jnp.float32)))
    np.testing.assert_allclose(run(noisy, [0.0, 0.0])[:, :2], 0.0, atol=1e-4)
    slip, clean = (np.linalg.norm(run(w, [0.8, 0.8])[:, :2], axis=1) for w in (noisy, world))
    assert 0.01 < slip.std() / slip.mean() < 0.1 and slip.std() > 5 * clean.std()
    assert program._cache_size() == 1


@pytest.mark.parametrize("scene,places", [
    ("exp2_phase1", {"one", "two"}), ("exp2_phase2", {"one", "two"}),
    ("exp3_symbols", {"one", "two", "three", "four", "ichi", "ni", "san", "yon",
                      "camera", "coffee", "chelsea", "rocket"})])
def test_every_arena_follows_the_conventions(scene, places):
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(env.SCENES / f"{scene}.xml"))
    names = {model.site(i).name[len("place_"):] for i in range(model.nsite) if model.site(i).name.startswith("place_")}
    assert names == places
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "epuck") > 0 and model.nmat > 0
    if scene.startswith("exp2"):
        divider = model.geom("divider")
        x = model.geom_pos[divider.id][0]
        assert (x > 0) == (scene == "exp2_phase1")  # phase 1 walls off the east, phase 2 the west
