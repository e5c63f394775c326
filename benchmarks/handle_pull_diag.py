"""Diagnostics of handle-pull-v3 (issue 38): policy rollouts and open-loop replays with per-step logs.

Usage:
  python benchmarks/handle_pull_diag.py policy CKPT OUT.npz [--xy X Y] [--seeds 0 1 2] [--steps 300]
      [--override key=value ...]
  python benchmarks/handle_pull_diag.py replay DATASET_ROOT OUT.npz [--episodes 0 1 2]
  python benchmarks/handle_pull_diag.py expert OUT.npz [--xy X Y] [--seeds 0 1 2] [--steps 300]

Logs per step: hand position, object joint, 10-D action target, p* (policy), first contact, success.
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


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("mode", choices=["policy", "replay"])
    p.add_argument("path")
    p.add_argument("out")
    p.add_argument("--xy", type=float, nargs=2, default=None)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--episodes", type=int, nargs="+", default=[0])
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--override", nargs="*", default=[])
    args = p.parse_args()
    logs = rollout_policy(args) if args.mode == "policy" else replay(args)
    np.savez(args.out, **{f"{k}/{f}": v for k, rec in logs.items() for f, v in rec.items()})


if __name__ == "__main__":
    main()
