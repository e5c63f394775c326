"""Inference speed of trained door policies, measured side by side on the same machine and observations.

Each policy is loaded as `lerobot-eval` loads it (`make_policy`, `make_pre_post_processors` from the
checkpoint, the env's processors) and fed real `gym_door` observations through the same chain as
LeRobot's rollout: `preprocess_observation` -> env preprocessor -> policy preprocessor (point-cloud step,
normalisation, ...) -> `select_action` -> postprocessor -> numpy action. Timed per call, after warm-up, as medians over repeats:

- `chunk_ms`: a call that predicts a new chunk (the queue was just reset): segmentation, encoder, decoder,
  transforms, everything the policy runs to produce `n_action_steps` actions.
- `step_ms`: a call served from the queued chunk (the processors still run on every observation, the
  policy only pops its queue).
- `control_steps_per_s` = n_action_steps / (chunk_ms + (n_action_steps - 1) step_ms): the control rate
  the policy sustains when its chunk is executed as `lerobot-eval` executes it.

Usage: `python -m lerobot_objectcentric.benchmark.speed SPEC.json OUT.json`, SPEC as written by the benchmark:
`{"device": "cpu", "policies": {name: {"train_dir": ..., "env": {DoorEnv fields}, "policy": {overrides}}}}`,
`train_dir` absolute or relative to SPEC's folder; an `env` with a `type` is that env type's config
(`{"type": "metaworld_pointcloud", "task": "drawer-open-v3", ...}`), the door's without one.
"""

import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.envs.configs import EnvConfig
from lerobot.envs.factory import make_env, make_env_pre_post_processors
from lerobot.envs.utils import close_envs, preprocess_observation
from lerobot.policies.factory import make_policy, make_pre_post_processors
from lerobot.utils.constants import ACTION

import lerobot_objectcentric  # noqa: F401  (registers the policies, processor steps and the door env)
from lerobot_objectcentric.benchmark.jobs import policy_path
from lerobot_objectcentric.benchmark.paths import relative_paths
from lerobot_objectcentric.env_config import DoorEnv
from lerobot_objectcentric.record import TASK

OBSERVATION_SEED = 100_000


def env_config(env: dict) -> EnvConfig:
    """The env config of a spec entry's `env`: the door's fields, or those of the env type it names."""
    env = dict(env)
    return EnvConfig.get_choice_class(env.pop("type"))(**env) if "type" in env else DoorEnv(**env)


def task_text(env_cfg: EnvConfig) -> str:
    """The `task` string LeRobot's rollout gives the policy: the door's, or the MetaWorld task's description."""
    if isinstance(env_cfg, DoorEnv):
        return TASK
    from lerobot_objectcentric.metaworld.record import task

    return task(env_cfg)


def collect_observations(env_cfg: DoorEnv, count: int) -> list[dict]:
    """`count` batched (n_envs = 1) observations from env resets with consecutive seeds."""
    envs = make_env(env_cfg, n_envs=1, use_async_envs=False)
    env = next(iter(next(iter(envs.values())).values()))
    try:
        return [env.reset(seed=[OBSERVATION_SEED + i])[0] for i in range(count)]
    finally:
        close_envs(envs)


def load_policy(
    checkpoint: Path, env_cfg: DoorEnv, overrides: dict, device: str
) -> tuple[Any, Callable[[dict], dict], Callable[[dict], np.ndarray]]:
    """Load a checkpoint as `lerobot-eval` does, with the chain from a raw env observation to its batch.

    Args:
        checkpoint: A `pretrained_model` folder written by `lerobot-train`.
        env_cfg: The env the observations come from (its processors are part of the pipeline).
        overrides: Policy config fields to change, as `lerobot-eval --policy.<key>=<value>` would.
        device: Torch device of the policy and its processors.

    Returns:
        (policy in eval mode, `to_batch(raw observation) -> preprocessed batch`, `act(raw) -> numpy action`).
    """
    policy, to_batch, to_action = load_policy_chain(checkpoint, env_cfg, overrides, device)

    def act(raw: dict) -> np.ndarray:
        with torch.inference_mode():
            return to_action(policy.select_action(to_batch(raw)))

    return policy, to_batch, act


def load_policy_chain(
    checkpoint: Path, env_cfg: DoorEnv, overrides: dict, device: str
) -> tuple[Any, Callable[[dict], dict], Callable[[torch.Tensor], np.ndarray]]:
    """`load_policy`'s pieces: the policy, `to_batch`, and `to_action(policy action (B, action_dim)) -> numpy
    env action` (post-processor, env post-processor), for callers that handle more than the next action
    (the visualiser post-processes the queued chunk)."""
    policy_cfg = PreTrainedConfig.from_pretrained(
        checkpoint,
        cli_overrides=[f"--{k}={json.dumps(v) if isinstance(v, bool) else v}" for k, v in overrides.items()],
    )
    policy_cfg.pretrained_path = checkpoint
    policy_cfg.device = device
    policy = make_policy(cfg=policy_cfg, env_cfg=env_cfg)
    policy.eval()
    preprocessor, postprocessor = make_pre_post_processors(
        policy_cfg=policy_cfg,
        pretrained_path=str(checkpoint),
        preprocessor_overrides={"device_processor": {"device": device}},
    )
    env_preprocessor, env_postprocessor = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=policy_cfg)
    text = task_text(env_cfg)

    def to_batch(raw: dict) -> dict:
        observation = preprocess_observation(raw)
        observation["task"] = [text]
        return preprocessor(env_preprocessor(observation))

    def to_action(action: torch.Tensor) -> np.ndarray:
        return env_postprocessor({ACTION: postprocessor(action)})[ACTION].to("cpu").numpy()

    return policy, to_batch, to_action


def time_policy(
    checkpoint: Path,
    env_cfg: DoorEnv,
    overrides: dict,
    device: str,
    observations: list[dict],
    warmup: int = 3,
    repeats: int = 10,
    queued_steps: int = 3,
) -> dict:
    """Time one checkpoint's whole inference pipeline on `observations` (see the module docstring).

    Args:
        checkpoint, env_cfg, overrides, device: See `load_policy`.
        observations: Batched raw env observations (`collect_observations`), used in turn.
        warmup: Chunks predicted before timing starts.
        repeats: Timed chunks.
        queued_steps: Timed calls served from the queue after each chunk (at most n_action_steps - 1).

    Returns:
        chunk_ms, step_ms [ms] (medians), n_action_steps, control_steps_per_s, repeats, checkpoint.
    """
    policy, _, act = load_policy(checkpoint, env_cfg, overrides, device)

    def timed(raw: dict) -> float:
        start = time.perf_counter()
        act(raw)
        return (time.perf_counter() - start) * 1000

    n_action_steps = int(getattr(policy.config, "n_action_steps", 1))
    queued = min(queued_steps, n_action_steps - 1)
    chunk_ms, step_ms = [], []
    for i in range(warmup + repeats):
        policy.reset()
        chunk = timed(observations[i % len(observations)])
        steps = [timed(observations[(i + j + 1) % len(observations)]) for j in range(queued)]
        if i >= warmup:
            chunk_ms.append(chunk)
            step_ms.extend(steps)
    chunk = statistics.median(chunk_ms)
    step = statistics.median(step_ms) if step_ms else chunk
    return {
        "chunk_ms": chunk,
        "step_ms": step,
        "n_action_steps": n_action_steps,
        "control_steps_per_s": 1000 * n_action_steps / (chunk + (n_action_steps - 1) * step),
        "repeats": repeats,
        "checkpoint": str(checkpoint),
    }


def measure(spec: dict, num_observations: int = 5) -> dict:
    """Time every policy of `spec` (see the module docstring) in one process, one after the other."""
    results = {}
    for name, entry in spec["policies"].items():
        env_cfg = env_config(entry["env"])
        observations = collect_observations(env_cfg, num_observations)
        checkpoint = policy_path(Path(entry["train_dir"]))
        results[name] = time_policy(checkpoint, env_cfg, entry["policy"], spec["device"], observations)
        print(f"{name}: {results[name]['chunk_ms']:.1f} ms per chunk, "
              f"{results[name]['control_steps_per_s']:.1f} control steps/s")  # fmt: skip
    return {"device": spec["device"], "torch_threads": torch.get_num_threads(), "policies": results}


def main() -> None:
    if len(sys.argv) != 3:
        raise SystemExit("usage: python -m lerobot_objectcentric.benchmark.speed SPEC.json OUT.json")
    spec_path, output = Path(sys.argv[1]), Path(sys.argv[2])
    spec = json.loads(spec_path.read_text())
    for entry in spec["policies"].values():  # training folders relative to the spec's folder
        entry["train_dir"] = str(spec_path.parent / entry["train_dir"])
    # The checkpoints named relative to the results folder (`output`'s), not by this machine's paths.
    output.write_text(json.dumps(relative_paths(measure(spec), output.parent), indent=2))


if __name__ == "__main__":
    main()
