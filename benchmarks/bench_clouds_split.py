"""Where a `clouds` env step's time goes, and whether its two farthest-point samplings could overlap in threads.

    MUJOCO_GL=egl python benchmarks/bench_clouds_split.py --steps 200 --robot panda --variation 1

Holds the arm still (the action is the observed pose) and times, after 10 steps of warm-up: the whole step,
the 50 physics substeps, the IK solve, the sensing (`DoorEnv._sense`) and its parts: the depth + segmentation
pass, deprojection, the scene box, the door mask, and the door and scene FPS on the clouds this state gives.
Then it samples two clouds of the FPS's real sizes one after the other and in two threads: if `fpsample` held
the GIL, the threaded pair is no faster. Each part is timed on its own (mean over `--steps` calls), so the
parts need not add up to the step.
"""

import argparse
import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from gym_door import sensing
from gym_door.env import DoorEnv
from gym_door.rotations import rot6d_to_matrix


def mean_ms(fn: Callable[[], object], calls: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return 1e3 * (time.perf_counter() - start) / calls


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=200, help="calls per timed part")
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--variation", type=int, default=1)
    args = parser.parse_args()

    env = DoorEnv(variation=args.variation, obs_type="clouds", robot=args.robot)
    obs, _ = env.reset(seed=0)
    action = obs["agent_pos"].astype(np.float64)
    for _ in range(10):
        env.step(action)
    model, data, cam = env.model, env.data, env._camera_id
    renderer = env._get_renderer()
    depth, geom_ids = renderer.depth_and_geoms(data, *env.cloud_size, floor=False)
    drawn = geom_ids >= 0
    pose = (model.cam_fovy[cam], data.cam_xpos[cam], data.cam_xmat[cam].reshape(3, 3))
    points = sensing.depth_to_points(depth, *pose, mask=drawn)
    door = np.isin(geom_ids[drawn], env._door_geoms)
    seen = sensing.in_box(points, sensing.SCENE_BOX_LOW, sensing.SCENE_BOX_HIGH)
    door_points, scene_points = points[door], points[seen]
    rng = np.random.default_rng(0)

    def fps_door() -> np.ndarray:
        return sensing.farthest_point_sample(door_points, env.num_points, rng)

    def fps_scene() -> np.ndarray:
        return sensing.farthest_point_sample(scene_points, env.scene_num_points, rng)

    def substeps() -> None:
        for _ in range(len(env._ramp_fractions)):
            mujoco.mj_step(model, data)

    parts = {
        "step": lambda: env.step(action),
        f"{len(env._ramp_fractions)} physics substeps": substeps,
        "IK solve": lambda: env.controller.solve(action[:3], rot6d_to_matrix(action[3:9])),
        "sensing (_sense)": env._sense,
        "  depth + segmentation pass": lambda: renderer.depth_and_geoms(data, *env.cloud_size, floor=False),
        "  deprojection": lambda: sensing.depth_to_points(depth, *pose, mask=drawn),
        "  scene box": lambda: sensing.in_box(points, sensing.SCENE_BOX_LOW, sensing.SCENE_BOX_HIGH),
        "  door mask": lambda: np.isin(geom_ids[drawn], env._door_geoms),
        f"  door FPS ({len(door_points)} -> {env.num_points})": fps_door,
        f"  scene FPS ({len(scene_points)} -> {env.scene_num_points})": fps_scene,
    }
    print(f"{args.robot}, variation {args.variation}, {args.steps} calls per part, ms per call:")
    for name, fn in parts.items():
        print(f"{name:40s} {mean_ms(fn, args.steps):7.2f}")

    with ThreadPoolExecutor(1) as pool:

        def threaded() -> None:
            other = pool.submit(fps_scene)
            fps_door()
            other.result()

        sequential = mean_ms(lambda: (fps_door(), fps_scene()), args.steps)
        parallel = mean_ms(threaded, args.steps)
    print(f"{'both FPS, one after the other':40s} {sequential:7.2f}")
    print(f"{'both FPS, in two threads':40s} {parallel:7.2f}")
    env.close()


if __name__ == "__main__":
    main()
