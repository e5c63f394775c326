"""Diagnostics of handle-pull-v3 (issue 38): policy rollouts and open-loop replays with per-step logs.

Usage:
  python benchmarks/handle_pull_diag.py policy CKPT OUT.npz [--xy X Y] [--seeds 0 1 2] [--steps 300]
      [--override key=value ...]
  python benchmarks/handle_pull_diag.py replay DATASET_ROOT OUT.npz [--episodes 0 1 2]
  python benchmarks/handle_pull_diag.py expert OUT.npz [--expert metaworld|smooth] [--placement train|standard]
      [--xy X Y] [--seeds 0 1 2] [--steps 500]

Logs per step: hand position, object joint, 10-D action target, p* (policy), first contact, success.
`expert` runs a scripted expert through the env's 10-D action path, as the recorder does (`--placement train`:
the recorder's defaults, the training placement with its noise and the varied hand starts; `standard`:
MetaWorld's own randomisation and hand start), and prints per episode success, steps to success, the number of
downward steps of the hand > 3 mm (the ratchet) and the largest lead of the mocap target over the hand (z).
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch

import lerobot_objectcentric  # noqa: F401
from lerobot_objectcentric.metaworld.config import MetaworldPointcloudEnvConfig
from lerobot_objectcentric.metaworld.record import apply_record_defaults


def batched(obs: dict) -> dict:
    out = {}
    for k, v in obs.items():
        out[k] = batched(v) if isinstance(v, dict) else np.asarray(v)[None]
    return out


def rollout_policy(args) -> dict:
    from lerobot_objectcentric.benchmark.speed import load_policy_chain

    cfg = MetaworldPointcloudEnvConfig(
        task="handle-pull-v3", obs_type="clouds", object_xy=args.xy, episode_length=args.steps
    )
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
    cfg = MetaworldPointcloudEnvConfig(task="handle-pull-v3", obs_type="state")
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

    cfg = MetaworldPointcloudEnvConfig(task="handle-pull-v3", obs_type="state", object_xy=args.xy)
    if args.placement == "train":
        apply_record_defaults(cfg)
    env = cfg.make_env(terminate_on_success=False).unwrapped
    policy = env.expert_policy if args.expert == "metaworld" else experts.SmoothHandlePullV3Policy()
    logs, rows = {}, []
    for seed in args.seeds:
        obs, info = env.reset(seed=seed)
        mw = env._env
        rec = {"hand": [], "joint": [], "success": [], "handle": [], "mocap_lead": []}
        for _ in range(args.steps):
            rec["hand"].append(obs["agent_pos"][:3])
            rec["handle"].append(mw.data.site("handleRight").xpos.copy())
            rec["joint"].append(info["object_joint"])
            obs, _, _, truncated, info = env.step(
                env.metaworld_target(policy.get_action(env.raw_observation))
            )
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


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["policy", "replay", "expert"])
    p.add_argument("paths", nargs="+", help="CKPT OUT / DATASET_ROOT OUT / OUT (expert)")
    p.add_argument("--expert", choices=["metaworld", "smooth"], default="smooth")
    p.add_argument("--placement", choices=["train", "standard"], default="train")
    p.add_argument("--xy", type=float, nargs=2, default=None)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--episodes", type=int, nargs="+", default=[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--override", nargs="*", default=[])
    args = p.parse_args()
    *path, args.out = args.paths
    args.path = path[0] if path else None
    logs = {"policy": rollout_policy, "replay": replay, "expert": run_expert}[args.mode](args)
    np.savez(args.out, **{f"{k}/{f}": v for k, rec in logs.items() for f, v in rec.items()})


if __name__ == "__main__":
    main()
