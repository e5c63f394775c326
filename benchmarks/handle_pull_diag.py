"""Diagnostics of handle-pull-v3 (issue 38): policy rollouts and open-loop replays with per-step logs.

Usage:
  python benchmarks/handle_pull_diag.py policy CKPT OUT.npz [--xy X Y] [--seeds 0 1 2] [--steps 300]
      [--override key=value ...] [--record_starts] [--action_reference hand|mocap]
  python benchmarks/handle_pull_diag.py replay DATASET_ROOT OUT.npz [--episodes 0 1 2]
  python benchmarks/handle_pull_diag.py expert OUT.npz [--expert metaworld|smooth] [--placement train|standard]
      [--xy X Y] [--seeds 0 1 2] [--steps 500] [--target_noise STD] [--target_bias DX DY DZ]
  python benchmarks/handle_pull_diag.py track DATASET_ROOT OUT.npz [--episodes 0 1 2] [--grasp_width W]
      [--empty_width W] [--robot_type sawyer|panda|...]

Logs per step: hand position, object joint, 10-D action target, p* (policy), first contact, success.
`expert` runs a scripted expert through the env's 10-D action path, as the recorder does (`--placement train`:
the recorder's defaults, the training placement with its noise and the varied hand starts; `standard`:
MetaWorld's own randomisation and hand start), and prints per episode success, steps to success, the number of
downward steps of the hand > 3 mm (the ratchet) and the largest lead of the mocap target over the hand (z).
`--target_noise` / `--target_bias` perturb the expert's 10-D target as a learned policy's error would: MetaWorld
adds each step's (target - hand) to its mocap target, so the perturbation accumulates there.
`track` runs the contact tracker (`contact.tracking`) over recorded demos with a perfect per-step estimate (the
centre of each frame's labelled points) and the recorded hand state, and prints how far the tracked p* gets from
it: what the tracker alone costs at inference (training uses the label). The band widths left unset are those of
the dataset's gripper (its `robot_type`, or `--robot_type`: `contact.gripper`), as a policy trained on it gets.
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch

import lerobot_objectcentric  # noqa: F401
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig
from lerobot_objectcentric.metaworld.record import (
    RECORD_START_XYZ_NOISE,
    RECORD_START_YAW_NOISE_DEG,
    apply_record_defaults,
)

OBS_STATE_KEY = "observation.state"


def batched(obs: dict) -> dict:
    out = {}
    for k, v in obs.items():
        out[k] = batched(v) if isinstance(v, dict) else np.asarray(v)[None]
    return out


def rollout_policy(args) -> dict:
    from lerobot_objectcentric.benchmark.speed import load_policy_chain

    cfg = MetaworldPointcloudEnvConfig(
        task="handle-pull-v3",
        obs_type="clouds",
        object_xy=args.xy,
        episode_length=args.steps,
        action_reference=args.action_reference,
    )
    if args.record_starts:
        # The recorder's varied hand starts (without them, at an `--xy`, the seeds differ in cloud noise only).
        cfg.start_xyz_noise = list(RECORD_START_XYZ_NOISE)
        cfg.start_yaw_noise_deg = RECORD_START_YAW_NOISE_DEG
    overrides = dict(kv.split("=", 1) for kv in args.override)
    policy, to_batch, to_action = load_policy_chain(Path(args.path), cfg, overrides, "cpu")
    env = cfg.make_env(terminate_on_success=True)
    logs = {}
    for seed in args.seeds:
        obs, info = env.reset(seed=seed)
        policy.reset()
        rec = {
            "hand": [],
            "joint": [],
            "target": [],
            "pstar": [],
            "success": [],
            "contact": [],
            "handle": [],
            "tcp": [],
        }
        mw = env.unwrapped._env
        for _ in range(args.steps):
            rec["handle"].append(mw.data.site("handleRight").xpos.copy())
            rec["tcp"].append(mw.tcp_center.copy())
            batch = to_batch(batched(obs))
            with torch.inference_mode():
                action = to_action(policy.select_action(batch))[0]
            pstar = policy.tracked_contact_point
            rec["pstar"].append(np.full(3, np.nan) if pstar is None else pstar[0].numpy())
            rec["hand"].append(obs["agent_pos"][:3])
            rec["joint"].append(info["object_joint"])
            rec["target"].append(action)
            rec["contact"].append(info.get("contact_point", np.full(3, np.nan)))
            obs, _, term, trunc, info = env.step(action)
            rec["success"].append(info["is_success"])
            if term or trunc:
                break
        rec = {k: np.asarray(v) for k, v in rec.items()}
        rec["box"] = env.unwrapped._env.data.xpos[env.unwrapped._root].copy()
        print(
            f"seed {seed}: steps {len(rec['hand'])} success {bool(rec['success'].any())} "
            f"joint {rec['joint'][0]:.4f}->{rec['joint'].max():.4f} box {np.round(rec['box'], 3)}",
            flush=True,
        )
        logs[f"s{seed}"] = rec
    return logs


def replay(args) -> dict:
    import pandas as pd

    root = Path(args.path)
    info = json.loads((root / "meta/info.json").read_text())
    df = pd.read_parquet(
        root / "data/chunk-000/file-000.parquet", columns=["action", "episode_index", "episode_seed"]
    )
    cfg = MetaworldPointcloudEnvConfig(
        task="handle-pull-v3", obs_type="state", action_reference=args.action_reference
    )
    apply_record_defaults(cfg)
    env = cfg.make_env(terminate_on_success=False)
    logs = {}
    del info
    for e in args.episodes:
        d = df[df.episode_index == e]
        seed = int(np.ravel(d.episode_seed.iloc[0])[0])
        actions = np.stack(d.action.values)
        obs, info = env.reset(seed=seed)
        rec = {"hand": [], "joint": [], "success": [], "handle": [], "tcp": [], "width": []}
        mw = env.unwrapped._env
        for a in actions:
            rec["hand"].append(obs["agent_pos"][:3])
            rec["width"].append(obs["agent_pos"][9])
            rec["handle"].append(mw.data.site("handleRight").xpos.copy())
            rec["tcp"].append(mw.tcp_center.copy())
            rec["joint"].append(info["object_joint"])
            obs, _, _, _, info = env.step(a)
            rec["success"].append(info["is_success"])
        rec = {k: np.asarray(v) for k, v in rec.items()}
        print(
            f"episode {e} seed {seed}: {len(actions)} steps success {bool(rec['success'].any())}", flush=True
        )
        logs[f"e{e}"] = rec
    return logs


RATCHET_STEP_M = 0.003  # [m] a downward hand step larger than this counts as a ratchet step


LIFT_ONSET_M = 0.005  # [m] the lever has started to rise once its joint is this far above its start


def ratchet_steps(hand_z: np.ndarray, joint: np.ndarray | None = None) -> int:
    """Downward steps of the hand larger than `RATCHET_STEP_M` in `hand_z` (T,) [m]; with `joint` (T,), only
    those after the lever first rose `LIFT_ONSET_M` above its start (the descents that the lift interrupts)."""
    down = np.diff(np.asarray(hand_z)) < -RATCHET_STEP_M
    if joint is not None:
        risen = np.flatnonzero(np.asarray(joint) - joint[0] >= LIFT_ONSET_M)
        down = down[risen[0] :] if len(risen) else down[:0]
    return int(down.sum())


def run_expert(args) -> dict:
    from lerobot_objectcentric.metaworld import experts

    cfg = MetaworldPointcloudEnvConfig(
        task="handle-pull-v3", obs_type="state", object_xy=args.xy, action_reference=args.action_reference
    )
    if args.placement == "train":
        apply_record_defaults(cfg)
    env = cfg.make_env(terminate_on_success=False).unwrapped
    policy = env.expert_policy if args.expert == "metaworld" else experts.SmoothHandlePullV3Policy()
    bias = np.zeros(10)
    bias[:3] = args.target_bias
    logs, rows = {}, []
    for seed in args.seeds:
        obs, info = env.reset(seed=seed)
        noise = np.random.default_rng(seed)
        mw = env._env
        rec = {"hand": [], "joint": [], "success": [], "handle": [], "mocap_lead": []}
        for _ in range(args.steps):
            rec["hand"].append(obs["agent_pos"][:3])
            rec["handle"].append(mw.data.site("handleRight").xpos.copy())
            rec["joint"].append(info["object_joint"])
            target = env.metaworld_target(policy.get_action(env.raw_observation)).astype(np.float64) + bias
            target[:3] += noise.normal(0.0, args.target_noise, 3)
            obs, _, _, truncated, info = env.step(target)
            rec["mocap_lead"].append(mw.data.mocap_pos[0] - env.hand_position())
            rec["success"].append(info["is_success"])
            if info["is_success"] or truncated:
                break
        rec = {k: np.asarray(v) for k, v in rec.items()}
        success, steps = bool(rec["success"].any()), len(rec["hand"])
        lead = rec["mocap_lead"]
        rows.append(
            (
                success,
                steps,
                ratchet_steps(rec["hand"][:, 2]),
                ratchet_steps(rec["hand"][:, 2], rec["joint"]),
                float(np.abs(lead[:, 2]).max()),
                float(np.linalg.norm(lead, axis=1)[steps // 2 :].max()),
            )
        )
        print(f"seed {seed}: success {success} steps {steps} down {rows[-1][2]} after lift {rows[-1][3]}")
        logs[f"s{seed}"] = rec
    ok, steps, down, after, lead, lead_late = (np.array(c) for c in zip(*rows, strict=True))
    won = steps[ok] if ok.any() else np.zeros(1, dtype=int)
    print(
        f"{args.expert} {args.placement}: success {ok.sum()}/{len(ok)}, steps of successes median "
        f"{np.median(won):.0f} [{won.min()}-{won.max()}], downward steps > 3 mm median {np.median(down):.0f} "
        f"[{down.min()}-{down.max()}], of them after the lift began {np.median(after):.0f} "
        f"[{after.min()}-{after.max()}], mocap target minus hand: |z| max {lead.max():.3f} m, norm over the "
        f"episodes' second halves median {np.median(lead_late):.3f} max {lead_late.max():.3f} m",
        flush=True,
    )
    return logs


def track_demos(args) -> dict:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from lerobot_objectcentric.constants import OBS_CONTACT_LABEL, OBS_POINT_CLOUD
    from lerobot_objectcentric.contact.gripper import resolve_band
    from lerobot_objectcentric.contact.tracking import track_contact_point

    robot_type = args.robot_type or json.loads((Path(args.path) / "meta/info.json").read_text())["robot_type"]
    band = resolve_band(args.empty_width, args.grasp_width, robot_type)
    columns = [OBS_STATE_KEY, OBS_POINT_CLOUD, OBS_CONTACT_LABEL, "episode_index"]
    files = sorted((Path(args.path) / "data").glob("*/*.parquet"))
    table = pa.concat_tables([pq.read_table(f, columns=columns) for f in files])
    episode = table.column("episode_index").to_numpy()
    logs, rows = {}, []
    for e in args.episodes:
        rec = {"error": [], "attached": []}
        track = None
        for i in np.flatnonzero(episode == e):
            state = np.asarray(table.column(OBS_STATE_KEY)[i].as_py(), dtype=np.float32)
            cloud = np.asarray(table.column(OBS_POINT_CLOUD)[i].as_py(), dtype=np.float32).reshape(-1, 3)
            label = np.asarray(table.column(OBS_CONTACT_LABEL)[i].as_py()) > 0.5
            true = cloud[label].mean(axis=0)
            track = track_contact_point(
                track,
                torch.from_numpy(true[None]),
                torch.tensor([int(label.sum())]),
                torch.from_numpy(state[None]),
                band.grasp_width,
                args.attach_radius,
                band.empty_width,
            )
            rec["error"].append(float(np.linalg.norm(track.point[0].numpy() - true)))
            rec["attached"].append(bool(track.attached[0]))
        rec = {k: np.asarray(v) for k, v in rec.items()}
        rows.append((rec["error"].max(), rec["error"][-15:].mean(), rec["attached"].mean()))
        logs[f"e{e}"] = rec
    worst, late, attached = (np.array(c) for c in zip(*rows, strict=True))
    print(
        f"{robot_type}: grasp_width {band.grasp_width} empty_width {band.empty_width}: |tracked p* - label| max per episode "
        f"median {np.median(worst) * 1000:.0f} mm [{worst.min() * 1000:.0f}-{worst.max() * 1000:.0f}], mean over "
        f"the last 15 frames median {np.median(late) * 1000:.0f} mm, attached {attached.mean() * 100:.0f}% of "
        f"frames ({len(rows)} episodes)",
        flush=True,
    )
    return logs


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["policy", "replay", "expert", "track"])
    p.add_argument("paths", nargs="+", help="CKPT OUT / DATASET_ROOT OUT / OUT (expert)")
    p.add_argument("--expert", choices=["metaworld", "smooth"], default="smooth")
    p.add_argument("--placement", choices=["train", "standard"], default="train")
    p.add_argument("--xy", type=float, nargs=2, default=None)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--episodes", type=int, nargs="+", default=[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument(
        "--target_noise", type=float, default=0.0, help="expert: std [m] of noise added to the 10-D target"
    )
    p.add_argument(
        "--target_bias", type=float, nargs=3, default=[0.0, 0.0, 0.0], help="expert: [m] added to the target"
    )
    p.add_argument("--override", nargs="*", default=[])
    p.add_argument(
        "--action_reference", choices=["hand", "mocap"], default="hand", help="policy, expert: the env's"
    )
    p.add_argument("--record_starts", action="store_true", help="policy: the recorder's varied hand starts")
    p.add_argument("--grasp_width", type=float, default=None, help="track: tracking_grasp_width [m]")
    p.add_argument("--empty_width", type=float, default=None, help="track: tracking_empty_width [m]")
    p.add_argument("--robot_type", default=None, help="track: the gripper's (default: the dataset's)")
    p.add_argument("--attach_radius", type=float, default=0.06, help="track: tracking_attach_radius [m]")
    args = p.parse_args()
    *path, args.out = args.paths
    args.path = path[0] if path else None
    logs = {"policy": rollout_policy, "replay": replay, "expert": run_expert, "track": track_demos}[
        args.mode
    ](args)
    np.savez(args.out, **{f"{k}/{f}": v for k, rec in logs.items() for f, v in rec.items()})


if __name__ == "__main__":
    main()
