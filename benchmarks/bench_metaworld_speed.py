"""Control steps per second of `--env.type=metaworld_pointcloud`, side by side with LeRobot's own MetaWorld env.

    MUJOCO_GL=egl python benchmarks/bench_metaworld_speed.py --steps 200 --rounds 3

Each env is driven by MetaWorld's scripted policy from the same seeded reset (so the arm moves and the object
is touched as in a recording), one env in one process; the reset and the first step (which creates the GL
context) are not timed. Rows: ours with `obs_type` clouds / full / state, and LeRobot's `MetaworldEnv` with
its defaults (`pixels_agent_pos`, one 480x480 colour render a step). Rounds alternate between the envs so that
a change of machine load falls on all of them. Printed as markdown, with the load average before and after.
"""

import argparse
import multiprocessing
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from lerobot_objectcentric.metaworld import tasks

ENVS = {
    "clouds": "ours, `clouds` (depth + segmentation 128 px)",
    "full": "ours, `full` (+ colour 128 px)",
    "state": "ours, `state` (no render)",
    "lerobot": "LeRobot `MetaworldEnv` (colour 480 px)",
}


def _ours(task: str, obs_type: str):
    from lerobot_objectcentric.metaworld.env import MetaworldPointcloudEnv

    return MetaworldPointcloudEnv(task=task, obs_type=obs_type, terminate_on_success=False)


def steps_per_second(task: str, env_name: str, steps: int, seed: int = 0) -> float:
    """Scripted-policy control steps per second of one env (`env_name`: an `obs_type` of ours, or "lerobot")."""
    from lerobot.envs.metaworld import MetaworldEnv

    from lerobot_objectcentric.metaworld import experts

    if env_name == "lerobot":
        env = MetaworldEnv(task=task)
        env.reset(seed=seed)
        policy = experts.expert_policy(env)
        raw = lambda: env._env._get_obs()  # noqa: E731  (MetaWorld's 39-D observation)
        act = lambda: policy.get_action(raw())  # noqa: E731
    else:
        env = _ours(task, env_name)
        env.reset(seed=seed)
        policy = experts.expert_policy(env)
        act = lambda: env.metaworld_target(policy.get_action(env.raw_observation))  # noqa: E731
    env.step(act())
    start = time.perf_counter()
    for _ in range(steps):
        env.step(act())
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(tasks.TASKS), choices=list(tasks.TASKS))
    parser.add_argument("--steps", type=int, default=200, help="timed control steps per measurement")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--envs", nargs="+", default=list(ENVS), choices=list(ENVS))
    args = parser.parse_args()
    envs = args.envs
    load_before = os.getloadavg()
    rates = {(task, env): [] for task in args.tasks for env in envs}
    # A fresh process per measurement: each env makes its own GL context, at the rasteriser's own threads
    # setting (ours sets `LP_NUM_THREADS`, `gym_door.rendering`; LeRobot's env keeps llvmpipe's default).
    with ProcessPoolExecutor(
        max_workers=1, mp_context=multiprocessing.get_context("spawn"), max_tasks_per_child=1
    ) as pool:
        for _ in range(args.rounds):
            for task in args.tasks:
                for env in envs:
                    rates[task, env].append(pool.submit(steps_per_second, task, env, args.steps).result())
    load_after = os.getloadavg()
    print(
        f"\n### Control steps per second, one env, scripted policy, {args.steps} steps x {args.rounds} rounds, "
        f"{os.cpu_count()} CPUs, {platform.processor() or platform.machine()}, load "
        f"{load_before[0]:.2f} before / {load_after[0]:.2f} after\n"
    )
    print("| task | " + " | ".join(ENVS[e] for e in envs) + " |")
    print("|---|" + "---|" * len(envs))
    for task in args.tasks:
        cells = [
            f"{np.median(rates[task, e]):.0f} ({min(rates[task, e]):.0f}-{max(rates[task, e]):.0f})"
            for e in envs
        ]
        print(f"| {task} | " + " | ".join(cells) + " |")
    print("\nSteps/s: median (min-max) over the rounds.")


if __name__ == "__main__":
    main()
