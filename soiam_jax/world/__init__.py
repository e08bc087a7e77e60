"""MuJoCo-MJX e-puck worlds (paper Sec. 4.3, 5.1-5.2). Imports mujoco: not loaded by `import soiam_jax`."""
