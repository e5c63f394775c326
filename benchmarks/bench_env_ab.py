"""Control steps/s of gym_door in several checkouts, measured side by side in alternating bursts.

    git worktree add /tmp/old <commit>
    MUJOCO_GL=egl python benchmarks/bench_env_ab.py --obs_type clouds --bursts 30 --steps 30 /tmp/old .

One env per checkout lives in its own process (that checkout and its `envs/` first on `PYTHONPATH`), driven
by the scripted expert as in `bench_env.py --speed` (a new seeded episode every 200 steps, resets not
timed). The processes step in turn, `--steps` control steps each, the order reversed every burst, so a
machine whose speed drifts (these 2-core machines swing up to 2x within the hour) slows every checkout
alike. Prints each checkout's steps/s over all bursts and its speed relative to the first checkout, overall
and per burst (min / median / max).
"""

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

EPISODE_STEPS = 200


def worker(obs_type: str, robot: str) -> None:
    """Serve bursts: read a step count on stdin, step that many times, write the stepping seconds."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from gym_door.env import DoorEnv
    from gym_door.expert import DoorExpert

    # Older checkouts have only the Panda and no `robot` argument.
    env = DoorEnv(obs_type=obs_type, **({} if robot == "panda" else {"robot": robot}))
    seed, steps, expert = 0, EPISODE_STEPS, None
    print("ready", flush=True)
    for line in sys.stdin:
        elapsed = 0.0
        for _ in range(int(line)):
            if steps == EPISODE_STEPS:
                env.reset(seed=seed)
                expert = DoorExpert(env.fps)
                expert.reset(env.privileged_state())
                env.step(expert.act(env.privileged_state()))  # the first render makes the GL context
                seed, steps = seed + 1, 0
            action = expert.act(env.privileged_state())
            start = time.perf_counter()
            env.step(action)
            elapsed += time.perf_counter() - start
            steps += 1
        print(elapsed, flush=True)


def start_worker(tree: Path, obs_type: str, robot: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": f"{tree}{os.pathsep}{tree / 'envs'}", "MUJOCO_GL": "egl"}
    command = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--worker",
        "--obs_type",
        obs_type,
        "--robot",
        robot,
    ]
    # Run outside the checkouts so that none of them is imported from the working directory.
    process = subprocess.Popen(
        command, env=env, cwd="/", stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    if process.stdout.readline().strip() != "ready":
        raise RuntimeError(f"the env of {tree} did not start (exit code {process.wait()})")
    return process


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "trees", nargs="*", type=Path, help="checkouts to compare (the first is the reference)"
    )
    parser.add_argument("--obs_type", default="clouds", choices=["full", "clouds", "state"])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--bursts", type=int, default=30)
    parser.add_argument("--steps", type=int, default=30, help="control steps per burst")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.obs_type, args.robot)
        return
    if len(args.trees) < 2:
        parser.error("give at least two checkouts")
    missing = [str(tree) for tree in args.trees if not (tree / "envs" / "gym_door").is_dir()]
    if missing:
        parser.error(f"not a checkout of this repo (no envs/gym_door): {', '.join(missing)}")
    trees = [tree.resolve() for tree in args.trees]
    processes = [start_worker(tree, args.obs_type, args.robot) for tree in trees]
    totals = [0.0] * len(trees)
    relative: list[list[float]] = [[] for _ in trees]
    try:
        for burst in range(args.bursts):
            seconds = [0.0] * len(trees)
            order = range(len(trees)) if burst % 2 == 0 else reversed(range(len(trees)))
            for i in order:
                processes[i].stdin.write(f"{args.steps}\n")
                processes[i].stdin.flush()
                seconds[i] = float(processes[i].stdout.readline())
                totals[i] += seconds[i]
            for i in range(len(trees)):
                relative[i].append(seconds[0] / seconds[i])
    finally:
        for process in processes:
            process.stdin.close()
            process.wait()
    steps = args.bursts * args.steps
    print(
        f"\n### {args.robot}, obs_type={args.obs_type}: {args.bursts} alternating bursts of {args.steps} control "
        f"steps, {os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M')}\n"
    )
    print("| checkout | steps/s | vs first | per burst: min / median / max |")
    print("|---|---|---|---|")
    for tree, total, ratios in zip(trees, totals, relative, strict=True):
        print(
            f"| {tree} | {steps / total:.1f} | {totals[0] / total:.2f}x "
            f"| {min(ratios):.2f} / {statistics.median(ratios):.2f} / {max(ratios):.2f} |"
        )


if __name__ == "__main__":
    main()
