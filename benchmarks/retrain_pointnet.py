"""Retrain only the PointNet of a trained `objectcentric_act` checkpoint, keeping its CVAE.

The PointNet learns from its own loss only (no CVAE gradient reaches it, algorithm 3.1), so a new PointNet
with other segmentation options (the vote head, the door-cut, occlusion and sparse-cloud augmentations: the
defaults; the paper's PointNet with `--no-contact_votes --door_cut_probability=0 --occlusion_probability=0
--sparse_cloud_probability=0`) can be measured on the very CVAE that a benchmark evaluated, without the
training-to-training variance of a full retraining. The optimiser, learning-rate schedule, batch size, steps
and gradient clipping follow the checkpoint's own training config.

    python benchmarks/retrain_pointnet.py --checkpoint=<.../pretrained_model> --dataset_root=<dataset> \
        --output_dir=<new pretrained_model> --seed=0

The output is a complete checkpoint (config, weights, processors) for `lerobot-eval --policy.path=...`.
"""

import argparse
import json
import math
import shutil
from pathlib import Path

import numpy as np
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from tqdm import tqdm

import lerobot_objectcentric  # noqa: F401  (registers the policy)
from lerobot_objectcentric.constants import OBS_CONTACT_LABEL, OBS_POINT_CLOUD
from lerobot_objectcentric.geometry import door_rotations
from lerobot_objectcentric.models.pointnet import PointNetSegmentation
from lerobot_objectcentric.policies.objectcentric_act import ObjectCentricACTConfig, ObjectCentricACTPolicy


def load_clouds(root: Path) -> tuple[torch.Tensor, torch.Tensor]:
    """All door clouds (F, N, 3) and contact labels (F, N) of a LeRobotDataset, without decoding its videos."""
    frames = LeRobotDataset(root.name, root=root).hf_dataset.select_columns(
        [OBS_POINT_CLOUD, OBS_CONTACT_LABEL]
    )
    frames = frames.with_format("torch")[:]
    return frames[OBS_POINT_CLOUD].float(), frames[OBS_CONTACT_LABEL].float()


def cosine_factor(step: int, steps: int, warmup: int, floor: float) -> float:
    """LeRobot's cosine decay with linear warm-up, as a factor of the peak learning rate."""
    if step < warmup:
        return (step + 1) / (warmup + 1)
    progress = (step - warmup) / max(1, steps - warmup)
    return floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * progress))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", type=Path, required=True, help="a pretrained_model folder")
    parser.add_argument("--dataset_root", type=Path, required=True)
    parser.add_argument("--output_dir", type=Path, required=True)
    defaults = ObjectCentricACTConfig  # the dataclass's field defaults
    parser.add_argument(
        "--contact_votes", action=argparse.BooleanOptionalAction, default=defaults.contact_votes
    )
    parser.add_argument("--door_cut_probability", type=float, default=defaults.door_cut_probability)
    parser.add_argument("--occlusion_probability", type=float, default=defaults.occlusion_probability)
    parser.add_argument("--sparse_cloud_probability", type=float, default=defaults.sparse_cloud_probability)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=None, help="default: the checkpoint's training steps")
    args = parser.parse_args()

    train_config = json.loads((args.checkpoint / "train_config.json").read_text())
    steps, batch_size = args.steps or train_config["steps"], train_config["batch_size"]
    torch.manual_seed(args.seed)
    generator = np.random.default_rng(args.seed)
    clouds, labels = load_clouds(args.dataset_root)
    rotations = door_rotations(clouds).to(clouds.dtype)  # once per frame, not at every draw of it
    policy = ObjectCentricACTPolicy.from_pretrained(args.checkpoint)
    config = policy.config
    config.contact_votes, config.occlusion_probability = args.contact_votes, args.occlusion_probability
    config.sparse_cloud_probability = args.sparse_cloud_probability
    config.door_cut_probability = args.door_cut_probability
    config.__post_init__()  # validate the new values
    policy.model.segmentation = PointNetSegmentation(
        widths=tuple(config.pointnet_widths),
        head_widths=tuple(config.pointnet_head_widths),
        input_transform=config.pointnet_input_transform,
        vote_head=config.contact_votes,
    )
    parameters = list(policy.model.segmentation.parameters())
    optimizer = torch.optim.AdamW(
        parameters, lr=config.optimizer_lr_segmentation, weight_decay=config.optimizer_weight_decay
    )
    floor = config.scheduler_decay_lr / config.optimizer_lr
    scheduler = torch.optim.lr_scheduler.LambdaLR(
        optimizer,
        lambda step: (
            1.0
            if config.scheduler_decay_steps is None
            else cosine_factor(step, config.scheduler_decay_steps, config.scheduler_warmup_steps, floor)
        ),
    )
    policy.train()
    progress = tqdm(range(steps), desc="PointNet")
    for _ in progress:
        index = torch.from_numpy(generator.integers(0, len(clouds), batch_size))
        loss, info = policy.segmentation_loss(clouds[index], labels[index], rotations[index])
        optimizer.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(parameters, train_config["optimizer"]["grad_clip_norm"])
        optimizer.step()
        scheduler.step()
        progress.set_postfix({k: f"{v:.4f}" for k, v in info.items() if k != "feature_transform_reg"})

    policy.eval()
    policy.save_pretrained(args.output_dir)
    for path in args.checkpoint.iterdir():
        if path.name.startswith("policy_") or path.name == "train_config.json":
            shutil.copy(path, args.output_dir / path.name)
    print(f"saved {args.output_dir}")


if __name__ == "__main__":
    main()
