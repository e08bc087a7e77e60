"""scenes/epuck.xml drives like a differential-drive robot, in C MuJoCo and in MJX.

Ideal kinematics (wheel radius r = 0.02 m, axle b = 0.052 m): forward speed r(ωL+ωR)/2,
turn rate r(ωR-ωL)/b. Measured over 1 s after a 0.5 s start-up; tolerances 3 % for the
speed and 5 % for the turn rate (wheel contacts are soft, so the effective radius is a
little smaller), and MJX must agree with C MuJoCo to 1 %.
"""

import pathlib

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

SCENES = pathlib.Path(__file__).resolve().parent.parent / "soiam_jax" / "scenes"
FLAT = f"""<mujoco><include file="{SCENES / 'epuck.xml'}"/>
<asset><material name="floor" rgba="0.8 0.8 0.8 1"/></asset>
<worldbody><geom name="floor" type="plane" size="2 2 0.1" material="floor" contype="1" conaffinity="1"/>
</worldbody></mujoco>"""
R, AXLE = 0.02, 0.052
CASES = {"straight": (6.28, 6.28), "turn": (-3.0, 3.0), "arc": (2.0, 5.0)}


def yaw(qpos):
    return 2 * np.arctan2(qpos[..., 6], qpos[..., 3])


def rates(q0, q1, seconds):
    """Forward speed in the robot's frame and turn rate between two free-joint poses."""
    heading = yaw(q0)
    dxy = q1[:2] - q0[:2]
    forward = dxy[0] * np.cos(heading) + dxy[1] * np.sin(heading)
    return forward / seconds, np.angle(np.exp(1j * (yaw(q1) - yaw(q0)))) / seconds


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(FLAT)


def c_mujoco_rates(model, left, right):
    data = mujoco.MjData(model)
    data.ctrl[:] = [left, right]
    steps = lambda s: int(round(s / model.opt.timestep))
    mujoco.mj_step(model, data, nstep=steps(0.5))
    q0 = data.qpos.copy()
    mujoco.mj_step(model, data, nstep=steps(0.25))  # short enough that the arc stays < 2 rad
    return rates(q0, data.qpos.copy(), 0.25)


def test_model_conventions(model):
    assert model.body("epuck").id > 0 and model.camera("eye").id >= 0
    np.testing.assert_allclose(model.cam_pos[model.camera("eye").id], [0.03, 0, 0.028])
    assert model.nmat >= 1  # mjx.ray needs a material
    np.testing.assert_allclose(mujoco.mj_getTotalmass(model) - 0.0, 0.154, atol=0.005)


@pytest.mark.parametrize("case", CASES)
def test_c_mujoco_matches_kinematics(model, case):
    left, right = CASES[case]
    speed, turn = c_mujoco_rates(model, left, right)
    np.testing.assert_allclose(speed, R * (left + right) / 2, rtol=0.03, atol=0.002)
    np.testing.assert_allclose(turn, R * (right - left) / AXLE, rtol=0.05, atol=0.02)


def test_mjx_matches_c_mujoco(model):
    mx = mjx.put_model(model)
    dt = model.opt.timestep
    start, end = int(round(0.5 / dt)), int(round(0.75 / dt))

    @jax.jit
    def trajectory(ctrl):
        data = mjx.forward(mx, mjx.make_data(mx).replace(ctrl=ctrl))
        _, qpos = jax.lax.scan(lambda d, _: (mjx.step(mx, d), d.qpos), data, None, length=end + 1)
        return qpos[start], qpos[end]

    ctrls = jnp.asarray(list(CASES.values()), jnp.float32)
    q0, q1 = jax.vmap(trajectory)(ctrls)
    for i, (left, right) in enumerate(CASES.values()):
        speed, turn = rates(np.asarray(q0[i]), np.asarray(q1[i]), 0.25)
        c_speed, c_turn = c_mujoco_rates(model, left, right)
        np.testing.assert_allclose([speed, turn], [c_speed, c_turn], rtol=0.01, atol=0.002)
