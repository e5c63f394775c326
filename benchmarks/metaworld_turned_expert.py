"""Can the Sawyer open a turned MetaWorld object at all? MetaWorld's scripted policy, run in the object's frame.

    MUJOCO_GL=egl python benchmarks/metaworld_turned_expert.py --task drawer-open-v3 --yaws 0 30 -30 --episodes 3

The scripted policies are written in world coordinates for an unturned object. Here each step's 39-D observation
has its positions (hand, object, their previous values, goal) turned back by -yaw about the object's origin, and
the policy's position delta is turned by +yaw: the policy sees the object unturned, and the object-centric policy
is asked to do no more than that. The hand's orientation cannot turn (MetaWorld's mocap holds it), so a success
rate below the unturned one measures what the fixed hand costs, not what a learned policy gets wrong. The object
is placed by MetaWorld's own draw (the standard protocol), turned by `--yaws`.
"""

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from lerobot_objectcentric.metaworld.env import MAX_EPISODE_STEPS, MetaworldPointcloudEnv

# Slices of MetaWorld's observation that hold positions: hand, object, previous hand, previous object, goal.
POSITION_SLICES = (slice(0, 3), slice(4, 7), slice(18, 21), slice(22, 25), slice(36, 39))


def rotation_about_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def run_episode(env: MetaworldPointcloudEnv, seed: int, yaw_deg: float) -> tuple[bool, int, float]:
    """One episode of the scripted policy in the object's frame: (success, steps, the object's joint at the end)."""
    env.reset(seed=seed)
    turn = rotation_about_z(np.deg2rad(yaw_deg))
    origin = env._env.data.xpos[env._root].copy()
    policy = env.expert_policy
    info, steps = {"is_success": False}, 0
    while steps < MAX_EPISODE_STEPS - 1:
        steps += 1
        raw = env.raw_observation.copy()
        for part in POSITION_SLICES:
            raw[part] = origin + turn.T @ (raw[part] - origin)
        action = policy.get_action(raw)
        action[:3] = turn @ action[:3]
        _, _, terminated, truncated, info = env.step(env.metaworld_target(action))
        if terminated or truncated:
            break
    return bool(info["is_success"]), steps, env.object_joint()


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", default="drawer-open-v3")
    parser.add_argument("--yaws", type=float, nargs="+", default=[0.0, 30.0, -30.0])
    parser.add_argument("--episodes", type=int, default=3)
    args = parser.parse_args()
    for yaw_deg in args.yaws:
        env = MetaworldPointcloudEnv(task=args.task, obs_type="state", object_yaw_deg=yaw_deg)
        results = [run_episode(env, seed, yaw_deg) for seed in range(args.episodes)]
        env.close()
        for seed, (success, steps, joint) in enumerate(results):
            print(
                f"{args.task} yaw {yaw_deg:+.0f} deg, episode {seed}: success={success} steps={steps} joint={joint:.3f}"
            )
        wins = sum(success for success, _, _ in results)
        print(f"{args.task} yaw {yaw_deg:+.0f} deg: {wins}/{args.episodes} successful")


if __name__ == "__main__":
    main()
