"""What the Sawyer's claw opening (MetaWorld's `agent_pos[9]`) reads closed on nothing and closed on each task's
object: the numbers behind the tracker's Sawyer band (`contact.gripper.GRIPPER_BANDS["sawyer"]`, issue 38).

Usage:
  python benchmarks/gripper_band.py [--tasks door-open-v3 ...] [--seeds 0 1 2 3 4]

`empty`: per seed, the hand lifted 5 cm from its start, away from the object, and the claws commanded shut for
40 steps; the reading over the last 10. `expert`: the recorder's expert at the training placement (the
recorder's defaults); per step the reading, the commanded opening, and whether a geom under `right_hand`
touches the object. It prints the readings of the steps commanded shut (opening target < 1 cm) split by that
touch, and of the steps commanded open.
"""

import argparse

import numpy as np

import lerobot_objectcentric  # noqa: F401
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig
from lerobot_objectcentric.metaworld.record import HOLD_STEPS, apply_record_defaults
from lerobot_objectcentric.metaworld.tasks import HAND_HIGH, HAND_LOW, TASKS

SHUT_TARGET = 0.01  # [m] a commanded opening below this counts as "commanded shut"


def summary(values: list[float]) -> str:
    if not values:
        return "none"
    v = np.asarray(values) * 1000
    return f"{np.min(v):.1f}-{np.max(v):.1f} mm (median {np.median(v):.1f}, {len(v)} steps)"


def closed_on_nothing(env, seed: int) -> list[float]:
    obs, _ = env.reset(seed=seed)
    target = obs["agent_pos"].astype(np.float64)
    target[:3] = np.clip(target[:3] + np.array([0.0, 0.0, 0.05]), HAND_LOW, HAND_HIGH)
    target[9] = 0.0
    readings = []
    for _ in range(40):
        obs, *_ = env.step(target)
        if env._gripper_object_touch() is not None:
            raise RuntimeError(f"seed {seed}: the shut claws touch the object; move the hand elsewhere")
        readings.append(float(obs["agent_pos"][9]))
    return readings[-10:]


def expert_steps(env, seed: int) -> dict[str, list[float]]:
    from lerobot_objectcentric.metaworld import experts

    obs, _ = env.reset(seed=seed)
    policy = experts.expert_policy(env)
    out = {"shut, touching": [], "shut, not touching": [], "open": []}
    success_at = None
    for t in range(env._max_episode_steps):
        action = env.metaworld_target(policy.get_action(env.raw_observation))
        obs, _, _, truncated, info = env.step(action)
        touching = env._gripper_object_touch() is not None
        shut = action[9] < SHUT_TARGET
        key = ("shut, touching" if touching else "shut, not touching") if shut else "open"
        out[key].append(float(obs["agent_pos"][9]))
        if success_at is None and info["is_success"]:
            success_at = t
        if truncated or (success_at is not None and t >= success_at + HOLD_STEPS):
            break
    return out


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--tasks", nargs="+", default=list(TASKS))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    args = p.parse_args()
    for task in args.tasks:
        cfg = MetaworldPointcloudEnvConfig(task=task, obs_type="state")
        env = cfg.make_env(terminate_on_success=False).unwrapped
        empty = [r for seed in args.seeds for r in closed_on_nothing(env, seed)]
        print(f"{task}: closed on nothing {summary(empty)}", flush=True)
        cfg = MetaworldPointcloudEnvConfig(task=task, obs_type="state")
        apply_record_defaults(cfg)
        env = cfg.make_env(terminate_on_success=False).unwrapped
        steps: dict[str, list[float]] = {}
        for seed in args.seeds:
            for key, values in expert_steps(env, seed).items():
                steps.setdefault(key, []).extend(values)
        for key, values in steps.items():
            print(f"{task}: expert, {key}: {summary(values)}", flush=True)


if __name__ == "__main__":
    main()
