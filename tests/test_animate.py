"""Episode pictures (`soiam_jax.animate`) drawn from a hand-made episode: no simulation."""

import numpy as np
import pytest

from soiam_jax import animate, graph, navigate
from soiam_jax.world import env


def _episode(baseline: bool, moves: int = 4) -> navigate.Episode:
    steps = np.arange(moves + 1, dtype=np.float32)
    poses = np.stack([0.05 * steps, np.zeros_like(steps), np.zeros_like(steps)], axis=1)
    walk = np.stack([np.zeros_like(steps), -0.08 * steps, np.zeros_like(steps)], axis=1)
    plan = graph.Plan(nodes=np.array([3, 5, -1], np.int32), num_nodes=np.int32(2),
                      actions=np.zeros((3, 2), np.float32), assoc_index=np.array([0, -1, -1], np.int32),
                      reachable=np.bool_(True))
    return navigate.Episode(
        outcome=np.int32(navigate.REACHED), moves=np.int32(moves), replans=np.int32(0), first_plan=plan,
        poses=poses, images=np.full((moves + 1, 40, 40), 0.5, np.float32),
        believed=np.full(moves + 1, 3, np.int32), expected=np.full(moves + 1, 5, np.int32),
        actions=np.zeros((moves + 1, 2), np.float32),
        baseline_poses=walk if baseline else np.full_like(walk, np.nan), baseline_success=np.bool_(False))


def _red_pixels(frame) -> int:
    """Pixels clearly redder than grey, blue or orange-yellow: the baseline's dashes (tab:red,
    anti-aliased)."""
    r, g, b = np.moveaxis(np.asarray(frame, dtype=int), -1, 0)
    return int(((r - g > 50) & (r - b > 50) & (g < 150)).sum())


@pytest.fixture(scope="module")
def world():
    return env.load_world("exp1_blocks")


def test_frames_draw_the_baseline_path_only_when_one_ran(world):
    with_walk = animate.episode_frames(world, _episode(True), goal="camera")
    without = animate.episode_frames(world, _episode(False), goal="camera")
    assert len(with_walk) == len(without) == len(animate.frame_indices(4)) == 5
    # The dashes add red pixels; without a baseline none are drawn, in any frame.
    assert _red_pixels(with_walk[-1]) > _red_pixels(without[-1]) + 20
    assert len({_red_pixels(f) for f in without}) == 1
    assert _red_pixels(with_walk[0]) < _red_pixels(with_walk[-1])  # the path grows frame by frame


def test_gif_and_bad_input(world, tmp_path):
    from PIL import Image

    path = animate.episode_gif(world, _episode(True, moves=30), tmp_path / "ep.gif", max_frames=7)
    with Image.open(path) as gif:
        assert gif.n_frames == len(animate.frame_indices(30, 7)) == 7
    batched = _episode(True)
    batched = navigate.Episode(**{**batched.__dict__, "poses": np.stack([batched.poses] * 2)})
    with pytest.raises(ValueError, match="pass one episode"):
        animate.episode_frames(world, batched)
    with pytest.raises(ValueError, match="not a place"):
        animate.episode_frames(world, _episode(True), goal="nowhere")
