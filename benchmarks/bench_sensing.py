"""ms per `clouds` env step with the door cloud from the mask, from the crop, and from the crop with D435 noise.

Also the split of a crop step: the self-filter (`SelfFilter.place` + `contains` on the crop box's points), the
cut behind the door's face (`panel_face.points_behind_face` on what the self-filter leaves) and the noise model
(`StereoDepthNoise.apply` on the clouds' depth image), timed on the env's own frames. The scripted expert
drives every run with the same seeds; timings are medians over the steps. The settings take turns step by step
in one process, so a load that comes and goes (other jobs on the CPU) weighs on all of them alike.
`--no-depth` steps without the `depth` observation (as training does): crop without noise then renders no floor.

    MUJOCO_GL=egl python benchmarks/bench_sensing.py [--robot panda] [--episodes 3] [--steps 60] [--no-depth]
"""

import argparse
import time

import numpy as np

from gym_door import sensing
from gym_door.env import DoorEnv
from gym_door.expert import DoorExpert
from gym_door.panel_face import points_behind_face

SETTINGS = {
    "mask": {"cloud_source": "mask"},
    "crop": {"cloud_source": "crop"},
    "crop + realsense_d435": {"cloud_source": "crop", "depth_noise": "realsense_d435"},
}
SPLITS = ("self-filter", "face cut", "noise")


def time_step(env: DoorEnv, expert: DoorExpert, times: dict[str, list[float]]) -> None:
    """Append the wall time [s] of one `env.step` ("step"), and of the crop's parts (`SPLITS`) on its frame."""
    action = expert.act(env.privileged_state())
    start = time.perf_counter()
    obs, *_ = env.step(action)
    times["step"].append(time.perf_counter() - start)
    if env.self_filter is None:
        return
    exact = env._get_renderer().depth_and_geoms(env.data, *env.cloud_size, floor=True)[0]
    depth = obs.get("depth", exact)  # the noisy depth where the observation has it
    intrinsics, pose = env.camera_calibration()
    points = sensing.deproject(depth, intrinsics, pose[:3, 3], pose[:3, :3], mask=depth > 0)
    points = points[sensing.in_box(points, env.crop_box_low, env.crop_box_high)]
    start = time.perf_counter()
    env.self_filter.place(env.joint_positions())
    robot = env.self_filter.contains(points)
    times["self-filter"].append(time.perf_counter() - start)
    if env.crop_behind_face is not None:
        start = time.perf_counter()
        points_behind_face(points[~robot], pose[:3, 3], env.crop_behind_face)
        times["face cut"].append(time.perf_counter() - start)
    if env.depth_noise is not None:
        start = time.perf_counter()
        env.depth_noise.apply(exact, intrinsics, np.random.default_rng(0))
        times["noise"].append(time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--no-depth", action="store_true", help="step without the `depth` observation")
    args = parser.parse_args()
    envs = {
        name: DoorEnv(obs_type="clouds", robot=args.robot, obs_depth=not args.no_depth, **knobs)
        for name, knobs in SETTINGS.items()
    }
    times = {name: {split: [] for split in ("step", *SPLITS)} for name in SETTINGS}
    for seed in range(args.episodes):
        experts = {}
        for name, env in envs.items():
            env.reset(seed=seed)
            experts[name] = DoorExpert(env.fps)
            experts[name].reset(env.privileged_state())
        for _ in range(args.steps):
            for name, env in envs.items():
                time_step(env, experts[name], times[name])
    for env in envs.values():
        env.close()
    base = 1e3 * np.median(times["mask"]["step"])
    print(
        f"{'door cloud':24s} {'ms/step':>8s} {'vs mask':>8s}" + "".join(f" {split:>12s}" for split in SPLITS)
    )
    for name, split_times in times.items():
        ms = 1e3 * np.median(split_times["step"])
        split = [f"{1e3 * np.median(split_times[s]):.2f}" if split_times[s] else "-" for s in SPLITS]
        print(f"{name:24s} {ms:8.2f} {100 * (ms / base - 1):+7.1f}%" + "".join(f" {t:>12s}" for t in split))


if __name__ == "__main__":
    main()
