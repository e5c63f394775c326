"""Training speed of a preset in several checkouts: short `lerobot-train` runs, alternating between them.

    git worktree add /tmp/old <commit>
    MUJOCO_GL=egl python benchmarks/bench_train_ab.py --policy dp3 --dataset_root <benchmark>/dataset_no_cameras \
        --repo_id local/door_v1_no_cameras --rounds 2 /tmp/old .

Each round runs `lerobot-train --config_path=<checkout>/configs/<policy>_<preset's configs>.json
--steps=<steps>` once per checkout (that checkout and its `envs/` first on `PYTHONPATH`, with the
environment of the benchmark's jobs: the preset's torch threads unless `OMP_NUM_THREADS` is set), the order
reversed every round, so a machine whose
speed drifts slows every checkout alike. Prints each checkout's update time (LeRobot's logged `updt_s`,
min / median / max over all its log lines), the median wall time of a run with start-up, and the ratio of
the first checkout's median update to each one's. Extra `lerobot-train` flags go after `--`.
"""

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from lerobot_objectcentric.benchmark.config import PRESETS, job_env
from lerobot_objectcentric.benchmark.jobs import console_script

UPDATE_SECONDS = re.compile(r"updt_s:([0-9.]+)")


def config_path(tree: Path, policy: str, preset: str) -> Path:
    return tree / "configs" / f"{policy}_{PRESETS[preset].configs}.json"


def train_once(tree: Path, args: argparse.Namespace, output_dir: Path) -> tuple[list[float], float]:
    """One `lerobot-train` run in `tree`; returns its logged update times [s] and its wall time [s]."""
    command = [
        console_script("lerobot-train"),
        f"--config_path={config_path(tree, args.policy, args.preset)}",
        f"--dataset.repo_id={args.repo_id}",
        f"--dataset.root={args.dataset_root.resolve()}",
        f"--steps={args.steps}",
        f"--log_freq={args.log_freq}",
        "--save_checkpoint=false",
        f"--output_dir={output_dir}",
        *args.train_args,
    ]
    env = {**os.environ, **job_env(PRESETS[args.preset]), "PYTHONPATH": f"{tree}{os.pathsep}{tree / 'envs'}"}
    start = time.perf_counter()
    # Run outside the checkouts so that none of them is imported from the working directory.
    result = subprocess.run(command, env=env, cwd="/", capture_output=True, text=True)
    wall = time.perf_counter() - start
    log = result.stdout + result.stderr
    if result.returncode != 0:
        raise RuntimeError(f"lerobot-train failed in {tree} (exit code {result.returncode}):\n{log[-3000:]}")
    updates = [float(value) for value in UPDATE_SECONDS.findall(log)]
    if not updates:
        raise RuntimeError(f"no `updt_s` in the log of {tree}; is --steps >= --log_freq?")
    return updates, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "trees", nargs="*", type=Path, help="checkouts to compare (the first is the reference)"
    )
    parser.add_argument("--policy", required=True, help="e.g. dp3, objectcentric_act, act")
    parser.add_argument("--preset", default="cpu", choices=sorted(PRESETS))
    parser.add_argument("--dataset_root", type=Path, required=True)
    parser.add_argument("--repo_id", required=True)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--log_freq", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=2)
    argv = sys.argv[1:]
    split = argv.index("--") if "--" in argv else len(argv)
    args = parser.parse_args(argv[:split])
    args.train_args = argv[split + 1 :]
    if len(args.trees) < 2:
        parser.error("give at least two checkouts")
    missing = [str(tree) for tree in args.trees if not config_path(tree, args.policy, args.preset).is_file()]
    if missing:
        parser.error(f"no {config_path(Path(), args.policy, args.preset)} in: {', '.join(missing)}")
    if not (args.dataset_root / "meta" / "info.json").is_file():
        parser.error(f"--dataset_root {args.dataset_root} is not a LeRobotDataset (no meta/info.json)")
    trees = [tree.resolve() for tree in args.trees]
    updates: list[list[float]] = [[] for _ in trees]
    walls: list[list[float]] = [[] for _ in trees]
    with tempfile.TemporaryDirectory() as scratch:
        for round_ in range(args.rounds):
            order = range(len(trees)) if round_ % 2 == 0 else reversed(range(len(trees)))
            for i in order:
                run_updates, wall = train_once(trees[i], args, Path(scratch) / f"run{round_}_{i}")
                updates[i] += run_updates
                walls[i].append(wall)
                print(
                    f"{time.strftime('%H:%M:%S')} {trees[i]}: updt_s {run_updates}, {wall:.1f} s", flush=True
                )
    print(
        f"\n### {args.policy} ({args.preset} preset): {args.rounds} alternating rounds of {args.steps} steps, "
        f"{os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M')}\n"
    )
    print("| checkout | update [s]: min / median / max | run with start-up [s], median | vs first |")
    print("|---|---|---|---|")
    reference = statistics.median(updates[0])
    for tree, tree_updates, tree_walls in zip(trees, updates, walls, strict=True):
        median = statistics.median(tree_updates)
        print(
            f"| {tree} | {min(tree_updates):.3f} / {median:.3f} / {max(tree_updates):.3f} "
            f"| {statistics.median(tree_walls):.1f} | {reference / median:.2f}x |"
        )


if __name__ == "__main__":
    main()
