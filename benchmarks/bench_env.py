"""Benchmark gym_door: scripted-expert success per arm and variation, and control steps per second.

    MUJOCO_GL=egl python benchmarks/bench_env.py --expert --episodes 50      # success table, both arms
    MUJOCO_GL=egl python benchmarks/bench_env.py --speed --steps 100         # speed table
    MUJOCO_GL=egl python benchmarks/bench_env.py --expert --robots ur5e      # one arm

Without --expert/--speed both run, for every arm in `--robots` (default: all of `gym_door.robots.ROBOTS`). Expert episodes use seeds 0..episodes-1 and `obs_type="state"` (the
physics and the expert do not depend on rendering, so the outcome is the same as with full observations);
an episode stops at success, which `info["is_success"]` latches anyway. Tables are printed as markdown.
"""

import argparse
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from gym_door.constants import EPISODE_STEPS
from gym_door.env import DoorEnv
from gym_door.expert import DoorExpert
from gym_door.robots import ROBOTS


def expert_episode(robot: str, variation: int, seed: int, fps: int) -> tuple[bool, int, int]:
    """One expert episode: (success, control steps to success or the limit, steps with ik_clamped)."""
    env = DoorEnv(variation=variation, fps=fps, obs_type="state", robot=robot)
    env.reset(seed=seed)
    expert = DoorExpert(env.fps)
    expert.reset(env.privileged_state())
    clamped = steps = 0
    for _ in range(EPISODE_STEPS):
        *_, info = env.step(expert.act(env.privileged_state()))
        clamped += info["ik_clamped"]
        steps += 1
        if info["is_success"]:
            break
    env.close()
    return bool(info["is_success"]), steps, clamped


def bench_expert(robots: list[str], variations: list[int], episodes: int, fps: int, workers: int) -> None:
    print(f"\n### Scripted expert, {episodes} seeded episodes per variation, fps={fps}\n")
    print("| robot | variation | success | rate | mean steps to success | episodes with ik_clamped |")
    print("|---|---|---|---|---|---|")
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for robot, variation in [(r, v) for r in robots for v in variations]:
            jobs = [pool.submit(expert_episode, robot, variation, seed, fps) for seed in range(episodes)]
            results = [job.result() for job in jobs]
            successes = [steps for ok, steps, _ in results if ok]
            failed = [seed for seed, (ok, _, _) in enumerate(results) if not ok]
            clamped = sum(n > 0 for _, _, n in results)
            mean_steps = f"{np.mean(successes):.1f}" if successes else "-"
            note = f" (failed seeds {failed})" if failed else ""
            print(
                f"| {robot} | {variation} | {len(successes)}/{episodes}{note} | {100 * len(successes) / episodes:.0f}% "
                f"| {mean_steps} | {clamped} |"
            )


def steps_per_second(robot: str, obs_type: str, steps: int, fps: int) -> float:
    """Control steps per second of the expert-driven env (reset excluded)."""
    env = DoorEnv(fps=fps, obs_type=obs_type, robot=robot)
    env.reset(seed=0)
    expert = DoorExpert(env.fps)
    expert.reset(env.privileged_state())
    env.step(expert.act(env.privileged_state()))  # first render creates the GL context
    start = time.perf_counter()
    for _ in range(steps):
        env.step(expert.act(env.privileged_state()))
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def bench_speed(robots: list[str], steps: int, fps: int) -> None:
    print(
        f"\n### Control steps per second, fps={fps} ({round(1 / (fps * 0.002))} physics steps each), "
        f"128x128 images, {os.cpu_count()} CPUs, {platform.processor() or platform.machine()}\n"
    )
    print("| robot | obs_type | renders | steps/s | ms/step |")
    print("|---|---|---|---|---|")
    renders = {"full": "RGB + depth/segmentation", "clouds": "depth/segmentation", "state": "none"}
    for robot in robots:
        for obs_type in ("full", "clouds", "state"):
            rate = steps_per_second(robot, obs_type, steps, fps)
            print(f"| {robot} | {obs_type} | {renders[obs_type]} | {rate:.1f} | {1000 / rate:.1f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--expert", action="store_true", help="measure the scripted expert's success")
    parser.add_argument("--speed", action="store_true", help="measure control steps per second")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--robots", nargs="+", choices=sorted(ROBOTS), default=sorted(ROBOTS))
    parser.add_argument("--variations", type=int, nargs="+", default=[1, 2, 3, 4])
    parser.add_argument("--steps", type=int, default=100, help="control steps per speed measurement")
    parser.add_argument("--fps", type=int, default=10)
    parser.add_argument("--workers", type=int, default=1, help="processes for the expert episodes")
    args = parser.parse_args()
    run_all = not (args.expert or args.speed)
    if args.expert or run_all:
        bench_expert(args.robots, args.variations, args.episodes, args.fps, args.workers)
    if args.speed or run_all:
        bench_speed(args.robots, args.steps, args.fps)


if __name__ == "__main__":
    main()
