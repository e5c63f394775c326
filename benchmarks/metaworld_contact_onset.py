"""Where the MetaWorld expert first touches the object vs where it touches when the object starts to move.

For each task, runs the scripted expert with the recorder's defaults (`record.apply_record_defaults`) and
reports, per episode, the first gripper-object contact (the recorder's label before issue 38) and the contact
in effect when the task's success error has shrunk by `env.CONTACT_ONSET_M` (the label since), both
relative to the success part (e.g. handle-pull's `handleRight`) at reset, in the object's frame, plus the tcp at
onset. Spreads (std over episodes) of those offsets tell whether a label is a consistent place on the object.

Usage: python benchmarks/metaworld_contact_onset.py TASK [EPISODES]
"""

import sys

import numpy as np

import lerobot_objectcentric  # noqa: F401
from lerobot_objectcentric.metaworld import tasks
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig
from lerobot_objectcentric.metaworld.record import HOLD_STEPS, apply_record_defaults


def main() -> None:
    task, episodes = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 5
    cfg = MetaworldPointcloudEnvConfig(task=task, obs_type="state")
    apply_record_defaults(cfg)
    env = cfg.make_env(terminate_on_success=False).unwrapped
    rows = []
    for seed in range(episodes):
        env.reset(seed=seed)
        mw = env._env
        mat = mw.data.xmat[env._root].reshape(3, 3).copy()
        kind, name = tasks.get_task(task).part
        part0 = (mw.data.body(name).xpos if kind == "body" else getattr(mw.data, kind)(name).xpos).copy()
        onset = first = None
        success_at = None
        for t in range(env._max_episode_steps):
            _, _, _, trunc, info = env.step(
                env.metaworld_target(env.expert_policy.get_action(env.raw_observation))
            )
            if first is None and env.contact is not None:
                first = (t, env.contact_point())
            if onset is None and env.contact_fixed:
                onset = (t, env.contact_point(), mw.tcp_center.copy())
            if success_at is None and info["is_success"]:
                success_at = t
            if trunc or (success_at is not None and t >= success_at + HOLD_STEPS):
                break
        if first is None or onset is None or success_at is None:
            print(f"seed {seed}: first {first is not None} onset {onset is not None} success {success_at}")
            continue
        # Object frame, relative to the part at reset: the first touch, the onset contact, the tcp at onset.
        row = [mat.T @ (p - part0) for p in (first[1], onset[1], onset[2])]
        rows.append(row)
        print(
            f"seed {seed}: first@{first[0]} onset@{onset[0]} success@{success_at} first-part {np.round(row[0], 3)} "
            f"onset-part {np.round(row[1], 3)} tcp-part {np.round(row[2], 3)}",
            flush=True,
        )
    rows = np.asarray(rows)
    for i, name in enumerate(["first contact", "onset contact", "tcp at onset"]):
        print(
            f"{task} {name}: mean {np.round(np.nanmean(rows[:, i], 0), 3)} std {np.round(np.nanstd(rows[:, i], 0), 3)} [m]"
        )


if __name__ == "__main__":
    main()
