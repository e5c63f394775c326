"""The fixed camera's renderer (`gym_door.rendering`): segmentation ids and the rasteriser's threads."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import subprocess
import sys
import textwrap

import numpy as np

from gym_door import constants as c
from gym_door.env import DoorEnv
from gym_door.rendering import CameraRenderer


def test_geom_ids_stay_right_across_passes_and_states():
    env = DoorEnv(obs_type="full")
    obs, _ = env.reset(seed=3)
    renderer = CameraRenderer(env.model, c.CAMERA, 128, 128)
    try:
        for step in range(3):
            for floor in (True, False, True):
                _, ids = renderer.depth_and_geoms(env.data, 128, 128, floor=floor)
                fresh = CameraRenderer(env.model, c.CAMERA, 128, 128)
                _, expected = fresh.depth_and_geoms(env.data, 128, 128, floor=floor)
                fresh.close()
                np.testing.assert_array_equal(ids, expected, err_msg=f"step {step}, floor={floor}")
                assert np.isin(env._door_geoms, ids).any()
                assert (c.FLOOR_GEOM_GROUP in env.model.geom_group[ids[ids >= 0]]) == floor
            action = obs["agent_pos"].copy()
            action[2] += 0.05  # lift the gripper: the scene's drawn pixels change
            obs, *_ = env.step(action)
    finally:
        renderer.close()
        env.close()


def test_depth_and_drawn_is_the_pass_with_the_floor_bit_for_bit():
    """The crop's pass (floor from a cached floor-only pass) gives `depth_and_geoms`'s depth and drawn pixels, also
    after the camera moves (the cache is made again) and at a second image size."""
    env = DoorEnv(obs_type="clouds", variation=2)
    obs, _ = env.reset(seed=0)
    renderer = CameraRenderer(env.model, c.CAMERA, 128, 128)
    try:
        for step in range(4):
            if step == 2:  # a new camera pose: the cached floor would be wrong
                env.model.cam_pos[env._camera_id] += [0.05, -0.05, 0.05]
                env.set_door_angle(0.4)
            for size, floor in (((128, 128), True), ((64, 96), True), ((128, 128), False)):
                depth, drawn, floor_seen = renderer.depth_and_drawn(env.data, *size, floor=floor)
                expected, ids = renderer.depth_and_geoms(env.data, *size, floor=floor)
                np.testing.assert_array_equal(depth, expected, err_msg=f"step {step}, {size}, floor={floor}")
                np.testing.assert_array_equal(drawn, ids >= 0)
                is_floor = np.isin(ids, np.flatnonzero(env.model.geom_group == c.FLOOR_GEOM_GROUP))
                np.testing.assert_array_equal(floor_seen, is_floor)
                assert floor_seen.any() == floor
            action = obs["agent_pos"].copy()
            action[2] += 0.05
            obs, *_ = env.step(action)
    finally:
        renderer.close()
        env.close()


_RENDER = textwrap.dedent(
    """
    import os, sys
    import numpy as np
    from gym_door.env import DoorEnv
    env = DoorEnv(obs_type="full")
    obs, _ = env.reset(seed=1)
    np.savez(sys.argv[1], threads=os.environ["LP_NUM_THREADS"], rgb=obs["pixels"]["front"],
             cloud=obs["point_cloud"], scene=obs["scene_point_cloud"], video=env.render())
    env.close()
    """
)


def _render_in_a_fresh_process(out, threads: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "LP_NUM_THREADS"}
    if threads is not None:
        env["LP_NUM_THREADS"] = threads
    result = subprocess.run(
        [sys.executable, "-c", _RENDER, str(out)], env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-3000:]
    with np.load(out) as stored:
        return dict(stored)


def test_rasteriser_renders_in_the_calling_thread_unless_told_otherwise(tmp_path):
    default = _render_in_a_fresh_process(tmp_path / "default.npz", None)
    threaded = _render_in_a_fresh_process(tmp_path / "threaded.npz", "2")
    assert default.pop("threads") == "0"
    assert threaded.pop("threads") == "2"  # the user's setting wins
    for key, image in default.items():
        np.testing.assert_array_equal(image, threaded[key], err_msg=key)
